//! The ops task: owns the parameter table and answers the parameter protocol and
//! COMMAND_LONG (decisions in [`super::commands`]); mode changes go to the control task and
//! are acknowledged with its answer. It also sends SYS_STATUS.
use std::sync::Arc;
use std::time::Duration;

use ccdrl_mav::link::{Link, RxFrame};
use ccdrl_mav::messages::{autopilot_version, command_ack_id, command_ack_payload, heartbeat, statustext, sys_status};
use ccdrl_mav::params::{ParamReply, ParamTable};
use mavlink::dialects::common::{MavMessage, MavResult, MavSeverity, MavState, MESSAGE_INTERVAL_DATA};
use tokio::sync::{broadcast, mpsc, oneshot, watch};

use super::commands::{decide, result, Decision, Interval, Requested};
use super::control::{ControlStatus, ModeRequest};
use super::links::{raw_target, Intervals};
use super::params::{Tunables, SYS_RATE};
use super::COMPANION;

/// The ops task's inputs and outputs.
pub struct Ops {
    /// The parameter table (this task owns it).
    pub params: ParamTable,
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
}

/// What the ops task did.
#[derive(Debug, Clone, Default)]
pub struct OpsReport {
    /// COMMAND_ACKs sent: (command id, result).
    pub acks: Vec<(u16, u8)>,
    /// Parameter changes applied: (id, value).
    pub param_changes: Vec<(String, f32)>,
}

impl Ops {
    /// Runs until shutdown.
    pub async fn run(mut self, mut inbox: mpsc::Receiver<RxFrame>, mut shutdown: broadcast::Receiver<()>) -> OpsReport {
        let mut rep = OpsReport::default();
        let mut sys = tokio::time::interval(Duration::from_secs_f32(1.0 / self.params.get(SYS_RATE)));
        let mut sys_off = false;
        loop {
            tokio::select! {
                biased;
                _ = shutdown.recv() => break,
                Some(f) = inbox.recv() => self.on_frame(f, &mut rep, &mut sys, &mut sys_off).await,
                _ = sys.tick(), if !sys_off => self.sys_status().await,
            }
        }
        rep
    }

    async fn sys_status(&self) {
        let g = self.gcs.stats.snapshot();
        let v = self.vehicle.stats.snapshot();
        let errors = g.bad_datagrams + v.bad_datagrams + g.refused_unsigned;
        let healthy = !self.status.borrow().fault;
        self.gcs.send(&sys_status(errors, 0, healthy)).await;
    }

    async fn ack(&self, rep: &mut OpsReport, cmd: u16, res: u8) {
        let (id, crc) = command_ack_id();
        let r = match res {
            result::ACCEPTED => MavResult::MAV_RESULT_ACCEPTED,
            result::TEMPORARILY_REJECTED => MavResult::MAV_RESULT_TEMPORARILY_REJECTED,
            result::DENIED => MavResult::MAV_RESULT_DENIED,
            _ => MavResult::MAV_RESULT_UNSUPPORTED,
        };
        self.gcs.send_payload(id, crc, &command_ack_payload(cmd, r)).await;
        rep.acks.push((cmd, res));
    }

    async fn on_frame(&mut self, f: RxFrame, rep: &mut OpsReport, sys: &mut tokio::time::Interval, sys_off: &mut bool) {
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
                        let v = self.params.get(d.id);
                        rep.param_changes.push((d.id.to_string(), v));
                        let _ = self.tunables.send(Tunables::from_table(&self.params));
                        if d.id == SYS_RATE {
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
                match decide(cmd, p) {
                    Decision::Ack(r) => self.ack(rep, cmd, r).await,
                    Decision::Mode(mode) => {
                        let (tx, rx) = oneshot::channel();
                        let answer = match self.modes.send(ModeRequest { mode, reply: tx }).await {
                            Ok(()) => rx.await.unwrap_or_else(|_| Err("control task stopped".into())),
                            Err(_) => Err("control task stopped".into()),
                        };
                        match answer {
                            Ok(()) => self.ack(rep, cmd, result::ACCEPTED).await,
                            Err(why) => {
                                self.ack(rep, cmd, result::TEMPORARILY_REJECTED).await;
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
                                    (1, Interval::Default) => (1e6 / self.params.get(SYS_RATE)) as i32,
                                    (0, _) => 1_000_000,
                                    (_, Interval::Default) => 0,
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
                                    *sys =
                                        tokio::time::interval(Duration::from_secs_f32(1.0 / self.params.get(SYS_RATE)));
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
