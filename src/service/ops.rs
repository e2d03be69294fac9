//! The ops task: owns the parameter table and carries out what the pure ops machine
//! ([`super::commands::on_frame`]) decides for the parameter protocol and the commands: a thin
//! loop (receive, call the machine, send what it returned). Mode changes go to the control task
//! and are acknowledged with its answer. It also sends SYS_STATUS.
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
use ccdrl_mav::messages::{command_ack_id, command_ack_payload, statustext, sys_status, VehicleSensors};
use ccdrl_mav::param_protocol::ParamTable;
use ccdrl_sitl::world::Channel;
use mavlink::dialects::common::{MavResult, MavSeverity};
use tokio::sync::{broadcast, mpsc, oneshot, watch};
use tokio::time::Instant;

use super::commands::{self, mode_answer, Ctx, FlightMode, OpsOut};
use super::control::{ControlStatus, ModeRequest, VehicleReport};
use super::links::Intervals;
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
    /// COMMAND_ACKs sent: (command id, MAV_RESULT).
    pub acks: Vec<(u16, u8)>,
    /// Parameter changes applied: (id, value).
    pub param_changes: Vec<(String, f32)>,
}

/// Entries of each [`OpsReport`] list kept.
pub const REPORT_KEPT: usize = 1000;

/// SYS_STATUS's timer: its period, or off.
pub(super) struct SysTimer {
    every: tokio::time::Interval,
    off: bool,
}

impl SysTimer {
    fn new(period: Duration) -> Self {
        SysTimer { every: tokio::time::interval(period), off: false }
    }

    fn set(&mut self, period: Option<Duration>) {
        self.off = period.is_none();
        if let Some(p) = period {
            self.every = tokio::time::interval(p);
        }
    }

    async fn tick(&mut self) {
        if self.off {
            std::future::pending::<()>().await;
        }
        self.every.tick().await;
    }
}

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
        let mut sys = SysTimer::new(Duration::from_secs_f32(1.0 / self.params.get(Param::SysRate)));
        let mut retry = tokio::time::interval(Duration::from_millis(100));
        let epoch = Instant::now();
        loop {
            tokio::select! {
                biased;
                _ = shutdown.recv() => break,
                Some(f) = vinbox.recv() => {
                    let now = epoch.elapsed().as_secs_f64();
                    self.on_vehicle(f, now, &mut rep, &mut sys).await;
                }
                Some(f) = inbox.recv() => self.on_frame(f, false, &mut rep, &mut sys).await,
                _ = sys.tick() => self.sys_status().await,
                _ = retry.tick() => {
                    let outs = self.fence.tick(epoch.elapsed().as_secs_f64(), &self.channels);
                    self.fence_outs(outs, &mut rep, &mut sys).await;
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

    /// The ack of a command from the ground station, or from the vehicle (`to_vehicle`).
    async fn ack_to(&self, rep: &mut OpsReport, cmd: u16, res: MavResult, to_vehicle: bool) {
        let (id, crc) = command_ack_id();
        let link = if to_vehicle { &self.vehicle } else { &self.gcs };
        link.send_payload(id, crc, &command_ack_payload(cmd, res)).await;
        crate::keep_latest(&mut rep.acks, (cmd, res as u8), REPORT_KEPT);
    }

    /// A frame for the ops task (`from_vehicle`: handed over by the vehicle): the machine's
    /// decisions carried out.
    pub(super) async fn on_frame(&mut self, f: RxFrame, from_vehicle: bool, rep: &mut OpsReport, sys: &mut SysTimer) {
        let outs = {
            let intervals = self.intervals.borrow();
            let status = *self.status.borrow();
            let cx = Ctx { status, intervals: &intervals, fence_busy: self.fence.busy(), from_vehicle };
            commands::on_frame(&mut self.params, &cx, &f)
        };
        if outs.contains(&OpsOut::Defer) {
            self.deferred.push((f, from_vehicle));
            return;
        }
        for o in outs {
            match o {
                OpsOut::Mode { mode, cmd, to_vehicle } => {
                    let answer = self.ask_mode(mode).await;
                    for a in mode_answer(cmd, to_vehicle, answer) {
                        self.carry_out(a, rep, sys).await;
                    }
                }
                o => self.carry_out(o, rep, sys).await,
            }
        }
    }

    /// The control task's answer to a mode request.
    async fn ask_mode(&self, mode: FlightMode) -> Result<(), String> {
        let (tx, rx) = oneshot::channel();
        match self.modes.send(ModeRequest { mode, reply: tx }).await {
            Ok(()) => rx.await.unwrap_or_else(|_| Err("control task stopped".into())),
            Err(_) => Err("control task stopped".into()),
        }
    }

    /// One of the machine's decisions (all but [`OpsOut::Mode`] and [`OpsOut::Defer`]).
    async fn carry_out(&mut self, o: OpsOut, rep: &mut OpsReport, sys: &mut SysTimer) {
        match o {
            OpsOut::Gcs(m) => {
                self.gcs.send(&m).await;
            }
            OpsOut::Ack { cmd, result, to_vehicle } => self.ack_to(rep, cmd, result, to_vehicle).await,
            OpsOut::SysStatus => self.sys_status().await,
            OpsOut::SysPeriod(p) => sys.set(p),
            OpsOut::SetInterval(id, rate) => {
                self.intervals.send_modify(|m| {
                    m.insert(id, rate);
                });
            }
            OpsOut::ParamChanged(p, v) => {
                let d = ccdrl_sitl::param_def::ParamId::def(p);
                crate::keep_latest(&mut rep.param_changes, (d.id.to_string(), v), REPORT_KEPT);
                let _ = self.tunables.send(Tunables::from_values(|p| self.params.get(p)));
            }
            OpsOut::Warn(text) => {
                tracing::warn!("{text}");
                self.gcs.send(&statustext(MavSeverity::MAV_SEVERITY_WARNING, &text)).await;
            }
            OpsOut::Mode { .. } | OpsOut::Defer => {}
        }
    }
}
