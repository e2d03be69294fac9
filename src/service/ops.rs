//! The ops task: owns the parameter table and answers the parameter protocol and
//! COMMAND_LONG (decisions in [`super::commands`]); mode changes go to the control task and
//! are acknowledged with its answer. It also sends SYS_STATUS.
//!
//! Commands come from the ground station, or from the vehicle, which hands the companion the
//! MISSION_START and NAV_LAND a ground station sent it (the ack goes back the way it came).
//! The geofence: like a companion of PX4, the task downloads the vehicle's fence (at start, once
//! the vehicle's HOME_POSITION gives the frame's origin, and whenever the vehicle accepts an
//! upload), turns it into channels and hands them to the autopilot, which re-plans the arms for
//! the next MISSION_START; a MISSION_START that arrives while a download runs waits for it.
use std::sync::Arc;
use std::time::Duration;

use ccdrl_mav::fence::FenceSync;
use ccdrl_mav::link::{Link, RxFrame};
use ccdrl_mav::messages::{
    autopilot_version, command_ack_id, command_ack_payload, ftp_nak, heartbeat, statustext, sys_status, VehicleSensors,
};
use ccdrl_mav::param_protocol::{ParamReply, ParamTable};
use ccdrl_mav::streams::FORWARDED_STATE_SET;
use ccdrl_sitl::world::Channel;
use mavlink::dialects::common::{MavMessage, MavResult, MavSeverity, MavState, MESSAGE_INTERVAL_DATA};
use tokio::sync::{broadcast, mpsc, oneshot, watch};
use tokio::time::Instant;

use super::commands::{decide, id as cmd_id, result, Decision, Interval, Requested};
use super::control::{ControlStatus, ModeRequest, VehicleReport};
use super::links::{raw_target, Intervals};
use super::COMPANION;
use crate::autopilot::limits::Param;
use crate::autopilot::Tunables;

/// The ops task's inputs and outputs.
pub struct Ops {
    /// The parameter table (this task owns it).
    pub params: ParamTable<Param>,
    /// Ground-station link.
    pub gcs: Arc<Link>,
    /// Vehicle link (for error counters).
    pub vehicle: Arc<Link>,
    /// Tunables published to the control task.
    pub tunables: watch::Sender<Tunables>,
    /// Message rates published to the vehicle link task.
    pub intervals: watch::Sender<Intervals>,
    /// The control task's status.
    pub status: watch::Receiver<ControlStatus>,
    /// Mode requests to the control task.
    pub modes: mpsc::Sender<ModeRequest>,
    /// New channels to the control task.
    pub reports: mpsc::Sender<VehicleReport>,
    /// The channels the autopilot flies (as this task last handed them over).
    pub channels: Vec<Channel>,
    /// The vehicle's fence.
    pub fence: FenceSync,
    /// MISSION_STARTs waiting for a fence download: (frame, came from the vehicle).
    pub deferred: Vec<(RxFrame, bool)>,
    /// SYS_STATUS's load and drop rate.
    pub sys: SysMeter,
    /// The sensor bits of the vehicle's last SYS_STATUS, merged into the companion's own.
    pub vehicle_sensors: Option<VehicleSensors>,
}

/// SYS_STATUS's measured fields, each over the time since the previous SYS_STATUS (or since the
/// ops task was built):
/// - `load`: the share of the async runtime's worker time spent running tasks (tokio's busy
///   duration summed over the workers, over workers x wall time), in ‰;
/// - `drop_rate_comm`: received datagrams rejected (malformed on either link, or refused for
///   their signature) over datagrams received on both links, in c%.
#[derive(Debug, Clone, Copy)]
pub struct SysMeter {
    at: std::time::Instant,
    busy: Duration,
    received: u64,
    dropped: u64,
}

impl Default for SysMeter {
    fn default() -> Self {
        SysMeter { at: std::time::Instant::now(), busy: runtime_busy().0, received: 0, dropped: 0 }
    }
}

/// Total busy time of the current tokio runtime's workers, and their number.
fn runtime_busy() -> (Duration, usize) {
    match tokio::runtime::Handle::try_current() {
        Ok(h) => {
            let m = h.metrics();
            let n = m.num_workers();
            ((0..n).map(|w| m.worker_total_busy_duration(w)).sum(), n)
        }
        Err(_) => (Duration::ZERO, 0),
    }
}

impl SysMeter {
    /// `(load ‰, drop rate c%)` since the previous call, from the links' running totals of
    /// datagrams `received` and `dropped`.
    pub fn measure(&mut self, received: u64, dropped: u64) -> (u16, u16) {
        let (at, (busy, workers)) = (std::time::Instant::now(), runtime_busy());
        let wall = at.duration_since(self.at).as_secs_f64() * workers as f64;
        let load =
            if wall > 0.0 { (busy.saturating_sub(self.busy).as_secs_f64() / wall * 1000.0).round() } else { 0.0 };
        let (r, d) = (received.saturating_sub(self.received), dropped.saturating_sub(self.dropped));
        let drop_rate = (d.min(r) * 10_000).checked_div(r).unwrap_or(0) as u16;
        *self = SysMeter { at, busy, received, dropped };
        (load.min(1000.0) as u16, drop_rate)
    }
}

/// What the ops task did (for tests and the shutdown summary; every ack and change is in the
/// .tlog). A long-running service keeps only the latest [`REPORT_KEPT`] of each.
#[derive(Debug, Clone, Default)]
pub struct OpsReport {
    /// COMMAND_ACKs sent: (command id, result).
    pub acks: Vec<(u16, u8)>,
    /// Parameter changes applied: (id, value).
    pub param_changes: Vec<(String, f32)>,
}

/// Entries of each [`OpsReport`] list kept.
pub const REPORT_KEPT: usize = 1000;

impl Ops {
    /// Runs until shutdown.
    /// `inbox`: frames from the ground station; `vinbox`: frames from the vehicle.
    pub async fn run(
        mut self,
        mut inbox: mpsc::Receiver<RxFrame>,
        mut vinbox: mpsc::Receiver<RxFrame>,
        mut shutdown: broadcast::Receiver<()>,
    ) -> OpsReport {
        let mut rep = OpsReport::default();
        let mut sys = tokio::time::interval(Duration::from_secs_f32(1.0 / self.params.get(Param::SysRate)));
        let mut sys_off = false;
        let mut retry = tokio::time::interval(Duration::from_millis(100));
        let epoch = Instant::now();
        loop {
            tokio::select! {
                biased;
                _ = shutdown.recv() => break,
                Some(f) = vinbox.recv() => {
                    let now = epoch.elapsed().as_secs_f64();
                    self.on_vehicle(f, now, &mut rep, &mut sys, &mut sys_off).await;
                }
                Some(f) = inbox.recv() => self.on_frame(f, false, &mut rep, &mut sys, &mut sys_off).await,
                _ = sys.tick(), if !sys_off => self.sys_status().await,
                _ = retry.tick() => {
                    let outs = self.fence.tick(epoch.elapsed().as_secs_f64(), &self.channels);
                    self.fence_outs(outs, &mut rep, &mut sys, &mut sys_off).await;
                }
            }
        }
        rep
    }

    async fn sys_status(&mut self) {
        let g = self.gcs.stats.snapshot();
        let v = self.vehicle.stats.snapshot();
        let errors = g.bad_datagrams + v.bad_datagrams + g.refused_unsigned;
        let (load, drop_rate) = self.sys.measure(g.datagrams + v.datagrams, errors);
        let healthy = !self.status.borrow().fault;
        self.gcs.send(&sys_status(errors, load, drop_rate, healthy, self.vehicle_sensors)).await;
    }

    async fn ack(&self, rep: &mut OpsReport, cmd: u16, res: u8) {
        self.ack_to(rep, cmd, res, false).await;
    }

    /// The ack of a command from the ground station, or from the vehicle (`to_vehicle`).
    async fn ack_to(&self, rep: &mut OpsReport, cmd: u16, res: u8, to_vehicle: bool) {
        let (id, crc) = command_ack_id();
        let r = match res {
            result::ACCEPTED => MavResult::MAV_RESULT_ACCEPTED,
            result::TEMPORARILY_REJECTED => MavResult::MAV_RESULT_TEMPORARILY_REJECTED,
            result::DENIED => MavResult::MAV_RESULT_DENIED,
            _ => MavResult::MAV_RESULT_UNSUPPORTED,
        };
        let link = if to_vehicle { &self.vehicle } else { &self.gcs };
        link.send_payload(id, crc, &command_ack_payload(cmd, r)).await;
        crate::keep_latest(&mut rep.acks, (cmd, res), REPORT_KEPT);
    }

    pub(super) async fn on_frame(
        &mut self,
        f: RxFrame,
        from_vehicle: bool,
        rep: &mut OpsReport,
        sys: &mut tokio::time::Interval,
        sys_off: &mut bool,
    ) {
        if let Ok(MavMessage::COMMAND_LONG(c)) = &f.msg {
            if (c.target_system, c.target_component) == (1, 1) {
                // A ground station's SET_MESSAGE_INTERVAL to the vehicle (forwarded to it, and
                // answered by it): the forwarded state messages' rates are this link's.
                if let Decision::SetInterval(id, iv) =
                    decide(c.command as u16, [c.param1, c.param2, 0., 0., 0., 0., 0.])
                {
                    if c.command as u16 == cmd_id::SET_MESSAGE_INTERVAL && FORWARDED_STATE_SET.iter().any(|s| s.0 == id)
                    {
                        self.intervals.send_modify(|m| {
                            m.insert(id, iv);
                        });
                    }
                }
                return;
            }
            if c.command as u16 == cmd_id::MISSION_START && self.fence.busy() {
                self.deferred.push((f, from_vehicle));
                return;
            }
        }
        if let Ok(MavMessage::FILE_TRANSFER_PROTOCOL(t)) = &f.msg {
            if (t.target_system, t.target_component) == COMPANION {
                let to = (f.header.system_id as u8, f.header.component_id);
                self.gcs.send(&ftp_nak(to, &t.payload)).await;
            }
            return;
        }
        let msg = match f.msg {
            Ok(m) => m,
            Err(_) if f.msg_id == 76 || f.msg_id == 75 => {
                // A command id the dialect does not know: UNSUPPORTED, if it is for us.
                let t = raw_target(&f).unwrap_or((0, 0));
                if (t.0 == COMPANION.0 || t.0 == 0) && (t.1 == COMPANION.1 || t.1 == 0) {
                    let p = f.payload();
                    let at = if f.msg_id == 76 { 28 } else { 30 };
                    let cmd = if p.len() >= at + 2 { u16::from_le_bytes([p[at], p[at + 1]]) } else { 0 };
                    self.ack(rep, cmd, result::UNSUPPORTED).await;
                }
                return;
            }
            Err(_) => return,
        };
        match &msg {
            MavMessage::PARAM_REQUEST_LIST(_) | MavMessage::PARAM_REQUEST_READ(_) | MavMessage::PARAM_SET(_) => {
                match self.params.handle(&msg, COMPANION) {
                    ParamReply::None => {}
                    ParamReply::All => {
                        for i in 0..self.params.len() {
                            self.gcs.send(&self.params.value_msg(i)).await;
                        }
                    }
                    ParamReply::One(i) => {
                        self.gcs.send(&self.params.value_msg(i)).await;
                    }
                    ParamReply::Changed(i) => {
                        let d = self.params.defs()[i];
                        let v = self.params.get(Param::ALL[i]);
                        crate::keep_latest(&mut rep.param_changes, (d.id.to_string(), v), REPORT_KEPT);
                        let _ = self.tunables.send(Tunables::from_values(|p| self.params.get(p)));
                        if Param::ALL[i] == Param::SysRate {
                            *sys = tokio::time::interval(Duration::from_secs_f32(1.0 / v));
                        }
                        self.gcs.send(&self.params.value_msg(i)).await;
                    }
                    ParamReply::Refused { index, error } => {
                        if let Some(i) = index {
                            self.gcs.send(&self.params.value_msg(i)).await;
                        }
                        let text = error.to_string();
                        tracing::warn!("{text}");
                        self.gcs.send(&statustext(MavSeverity::MAV_SEVERITY_WARNING, &text)).await;
                    }
                }
            }
            MavMessage::COMMAND_LONG(c) => {
                let for_us = (c.target_system == COMPANION.0 || c.target_system == 0)
                    && (c.target_component == COMPANION.1 || c.target_component == 0);
                if !for_us {
                    return;
                }
                let cmd = c.command as u16;
                let p = [c.param1, c.param2, c.param3, c.param4, c.param5, c.param6, c.param7];
                let v = from_vehicle;
                match decide(cmd, p) {
                    Decision::Ack(r) => self.ack_to(rep, cmd, r, v).await,
                    Decision::Mode(mode) => {
                        let (tx, rx) = oneshot::channel();
                        let answer = match self.modes.send(ModeRequest { mode, reply: tx }).await {
                            Ok(()) => rx.await.unwrap_or_else(|_| Err("control task stopped".into())),
                            Err(_) => Err("control task stopped".into()),
                        };
                        match answer {
                            Ok(()) => self.ack_to(rep, cmd, result::ACCEPTED, v).await,
                            Err(why) => {
                                self.ack_to(rep, cmd, result::TEMPORARILY_REJECTED, v).await;
                                self.gcs
                                    .send(&statustext(
                                        MavSeverity::MAV_SEVERITY_WARNING,
                                        &format!("cmd {cmd} rejected: {why}"),
                                    ))
                                    .await;
                            }
                        }
                    }
                    Decision::Request(what) => {
                        match what {
                            Requested::AutopilotVersion => {
                                self.gcs.send(&autopilot_version(0xCCD5_0191)).await;
                            }
                            Requested::Heartbeat => {
                                let s = *self.status.borrow();
                                let st =
                                    if s.fault { MavState::MAV_STATE_CRITICAL } else { MavState::MAV_STATE_ACTIVE };
                                self.gcs.send(&heartbeat(false, s.mode as u32 != 0, st, s.mode as u32)).await;
                            }
                            Requested::SysStatus => self.sys_status().await,
                            Requested::MessageInterval(id) => {
                                let iv = self.intervals.borrow().get(&id).copied().unwrap_or(Interval::Default);
                                let interval_us = match (id, iv) {
                                    (_, Interval::Off) => -1,
                                    (_, Interval::Every(us)) => us as i32,
                                    (1, Interval::Default) => (1e6 / self.params.get(Param::SysRate)) as i32,
                                    (0, _) => 1_000_000,
                                    (_, Interval::Default) => FORWARDED_STATE_SET
                                        .iter()
                                        .find(|s| s.0 == id)
                                        .map_or(0, |s| (1e6 / s.1).round() as i32),
                                };
                                self.gcs
                                    .send(&MavMessage::MESSAGE_INTERVAL(MESSAGE_INTERVAL_DATA {
                                        interval_us,
                                        message_id: id as u16,
                                    }))
                                    .await;
                            }
                        }
                        self.ack(rep, cmd, result::ACCEPTED).await;
                    }
                    Decision::SetInterval(id, iv) => {
                        if id == 1 {
                            match iv {
                                Interval::Off => *sys_off = true,
                                Interval::Default => {
                                    *sys_off = false;
                                    *sys = tokio::time::interval(Duration::from_secs_f32(
                                        1.0 / self.params.get(Param::SysRate),
                                    ));
                                }
                                Interval::Every(us) => {
                                    *sys_off = false;
                                    *sys = tokio::time::interval(Duration::from_micros(us as u64));
                                }
                            }
                        }
                        self.intervals.send_modify(|m| {
                            m.insert(id, iv);
                        });
                        self.ack(rep, cmd, result::ACCEPTED).await;
                    }
                }
            }
            MavMessage::COMMAND_INT(c) if c.target_component == COMPANION.1 => {
                self.ack(rep, c.command as u16, result::UNSUPPORTED).await;
            }
            _ => {}
        }
    }
}
