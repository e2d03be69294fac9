//! The SITL vehicle as an autopilot to a ground station (MAVLINK.md "What real ground stations
//! need"), the part of its shell that the companion's control stream never sees:
//! - the ground-station stream set ([`crate::streams::VEHICLE_GCS_SET`], PX4 Normal rates) on the
//!   vehicle's boot clock, each message at its due time (state interpolated between control
//!   steps), after the control stream of each step;
//! - REQUEST_MESSAGE, SET/GET_MESSAGE_INTERVAL, AUTOPILOT_VERSION with the real capabilities,
//!   COMMAND_INT; MISSION_START and NAV_LAND are flown by the companion, so the vehicle hands
//!   them to 1/191 and relays its answer, as an autopilot in offboard mode would;
//! - the mission protocol (mission, rally: stored; fence: the channels, see [`crate::fence`]);
//! - a NAK for MAVLink FTP (no file system).
use std::fmt;
use std::sync::Arc;

use ccdrl_sitl::metrics::FlightEnd;
use ccdrl_sitl::mission::Home;
use ccdrl_sitl::node::{Phase, VehicleNode};
use ccdrl_sitl::wire::{self, WireState};
use ccdrl_sitl::world::Channel;
use mavlink::dialects::common::*;

use crate::fence;
use crate::gcs_telemetry as gt;
use crate::geo::Origin;
use crate::link::RxFrame;
use crate::messages::{self, command_ack_id, command_ack_to};
use crate::mission_protocol::{kind, result, MissionServer, Proto, Reply};
use crate::ops_machine::{self, Command, Decision, Offers};
use crate::streams::{id, BootClock, StreamSet, FORWARDED_STATE_SET, VEHICLE_GCS_SET};

/// What the vehicle answers to the shared commands: REQUEST_MESSAGE for AUTOPILOT_VERSION
/// and the messages `GcsSide::message_now` builds; SET_MESSAGE_INTERVAL for its ground-station
/// set and the state messages the companion forwards; GET_MESSAGE_INTERVAL for its set.
pub const VEHICLE_OFFERS: Offers<'static> = Offers {
    messages: &[
        id::AUTOPILOT_VERSION,
        id::HOME_POSITION,
        id::ATTITUDE,
        id::GLOBAL_POSITION_INT,
        id::GPS_RAW_INT,
        id::VFR_HUD,
    ],
    rates: &SETTABLE,
    intervals: Some(SETTABLE.split_at(VEHICLE_GCS_SET.len()).0),
};

/// The ids of [`VEHICLE_GCS_SET`], then of [`FORWARDED_STATE_SET`].
const SETTABLE: [u32; VEHICLE_GCS_SET.len() + FORWARDED_STATE_SET.len()] = {
    let mut out = [0; VEHICLE_GCS_SET.len() + FORWARDED_STATE_SET.len()];
    let mut i = 0;
    while i < out.len() {
        let n = VEHICLE_GCS_SET.len();
        out[i] = if i < n { VEHICLE_GCS_SET[i].0 } else { FORWARDED_STATE_SET[i - n].0 };
        i += 1;
    }
    out
};

/// The companion's component id.
const COMPANION: (u8, u8) = (1, 191);

/// A check of a fence's channels beyond the vehicle's own ([`fence::basic_check`]): the
/// companion's arm scheduler, when the SITL runs in its process.
#[derive(Clone)]
pub struct FenceCheck(pub Arc<FenceCheckFn>);

/// The function a [`FenceCheck`] holds.
pub type FenceCheckFn = dyn Fn(&[Channel]) -> Result<(), String> + Send + Sync;

impl fmt::Debug for FenceCheck {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("FenceCheck(..)")
    }
}

/// What the shell must send (short-lived: the size of a `MavMessage` is fine here).
#[derive(Debug)]
#[allow(clippy::large_enum_variant)]
pub enum Act {
    /// A message.
    Msg(MavMessage),
    /// A raw payload (id, CRC_EXTRA, bytes): mission-protocol messages with their extensions.
    Raw(u32, u8, Vec<u8>),
    /// A STATUSTEXT.
    Say(MavSeverity, String),
}

#[derive(Debug)]
struct Delegated {
    command: MavCmd,
    from: (u8, u8),
    deadline: f64,
}

/// COMMAND_ACK for `to`.
fn ack(command: u16, result: MavResult, to: (u8, u8)) -> Act {
    let (id, crc) = command_ack_id();
    Act::Raw(id, crc, command_ack_to(command, result, to).to_vec())
}

/// The ground-station side of the SITL shell.
#[derive(Debug)]
pub struct GcsSide {
    origin: Origin,
    streams: StreamSet,
    boot: BootClock,
    prev: Option<(u64, WireState)>,
    missions: MissionServer,
    check: Option<FenceCheck>,
    delegated: Option<Delegated>,
}

fn proto_act(to: (u8, u8), msg: &Proto) -> Act {
    let (id, crc, p) = msg.encode(to);
    Act::Raw(id, crc, p)
}

impl GcsSide {
    /// The side of a vehicle at `home` (its fence the node's channels) at wall time `now`.
    pub fn new(home: Home, check: Option<FenceCheck>, node: &VehicleNode, now: f64) -> Self {
        let origin = Origin::new(home);
        let mut missions = MissionServer::default();
        missions.set_items(kind::FENCE, fence::to_fence(node.channels(), &origin));
        let t = wire::time_to_usec(node.measurement().t);
        GcsSide {
            origin,
            streams: StreamSet::new(&VEHICLE_GCS_SET),
            boot: BootClock::new(t, now),
            prev: None,
            missions,
            check,
            delegated: None,
        }
    }

    /// The messages of the ground-station set due by now (`now` wall, s; `errors` for
    /// SYS_STATUS), in time order per stream.
    pub fn emit(&mut self, node: &VehicleNode, now: f64, errors: u64) -> Vec<MavMessage> {
        let w1 = wire::encode_state(&node.measurement());
        let b1 = self.boot.update(w1.time_usec, now, node.armed());
        let mut due = Vec::new();
        self.streams.due(b1, &mut due);
        let (b0, w0) = self.prev.unwrap_or((b1, w1));
        let n_max = node.vehicle().params.n_max;
        let crashed = node.report().end.is_crash();
        let landed = match node.phase() {
            Phase::Idle => MavLandedState::MAV_LANDED_STATE_ON_GROUND,
            Phase::Flying => MavLandedState::MAV_LANDED_STATE_IN_AIR,
            Phase::Failsafe { .. } => MavLandedState::MAV_LANDED_STATE_IN_AIR,
            Phase::Over => match node.report().end {
                FlightEnd::Landed | FlightEnd::CrashGround => MavLandedState::MAV_LANDED_STATE_ON_GROUND,
                _ => MavLandedState::MAV_LANDED_STATE_IN_AIR,
            },
        };
        let out = due
            .into_iter()
            .filter_map(|(mid, at)| {
                let f = if b1 > b0 { at.saturating_sub(b0) as f64 / (b1 - b0) as f64 } else { 1.0 };
                let w = gt::lerp(&w0, &w1, f);
                Some(match mid {
                    id::ATTITUDE => gt::attitude(&w, at),
                    id::GLOBAL_POSITION_INT => gt::global_position(&w, &self.origin, at),
                    id::VFR_HUD => gt::vfr_hud(&w, &self.origin, n_max),
                    id::GPS_RAW_INT => gt::gps_raw(&w, &self.origin, at),
                    id::SYS_STATUS => gt::vehicle_sys_status(errors, crashed),
                    id::EXTENDED_SYS_STATE => gt::extended_sys_state(landed),
                    id::HOME_POSITION => gt::home_position(&self.origin),
                    _ => return None,
                })
            })
            .collect();
        self.prev = Some((b1, w1));
        out
    }

    /// A frame for the vehicle that is not an actuator command or a parameter message.
    pub fn on_frame(&mut self, f: &RxFrame, node: &mut VehicleNode, now: f64) -> Vec<Act> {
        let from = (f.header.system_id as u8, f.header.component_id);
        if crate::mission_protocol::IDS.contains(&f.msg_id) {
            return match Proto::parse(f.msg_id, f.payload()) {
                Some((p, (1 | 0, 1 | 0))) => self.mission(from, &p, node, now),
                _ => Vec::new(),
            };
        }
        if let Some(c) = Command::of_frame(f) {
            return if c.target == (1, 1) { self.command(&c, node, now) } else { Vec::new() };
        }
        let Ok(msg) = &f.msg else { return Vec::new() };
        match msg {
            MavMessage::COMMAND_ACK(a) if from == COMPANION => match &self.delegated {
                Some(d) if d.command == a.command => {
                    let to = d.from;
                    self.delegated = None;
                    vec![ack(a.command as u16, a.result, to)]
                }
                _ => Vec::new(),
            },
            MavMessage::FILE_TRANSFER_PROTOCOL(t) if (t.target_system, t.target_component) == (1, 1) => {
                vec![Act::Msg(messages::ftp_nak(from, &t.payload))]
            }
            _ => Vec::new(),
        }
    }

    /// Retries of an upload, and a delegated command the companion did not answer.
    pub fn tick(&mut self, now: f64) -> Vec<Act> {
        let mut out: Vec<Act> = Vec::new();
        for r in self.missions.tick(now) {
            if let Reply::Send { to, msg } = r {
                out.push(proto_act(to, &msg));
            }
        }
        if self.delegated.as_ref().is_some_and(|d| now > d.deadline) {
            let d = self.delegated.take().expect("delegated");
            out.push(ack(d.command as u16, MavResult::MAV_RESULT_FAILED, d.from));
            out.push(Act::Say(MavSeverity::MAV_SEVERITY_WARNING, "the companion (1/191) did not answer".into()));
        }
        out
    }

    fn message_now(&mut self, mid: u32, node: &VehicleNode, now: f64) -> Option<MavMessage> {
        if mid == id::AUTOPILOT_VERSION {
            return Some(messages::autopilot_version_with(0x5349_544c, messages::vehicle_capabilities()));
        }
        let w = wire::encode_state(&node.measurement());
        let b = self.boot.update(w.time_usec, now, node.armed());
        Some(match mid {
            id::HOME_POSITION => gt::home_position(&self.origin),
            id::ATTITUDE => gt::attitude(&w, b),
            id::GLOBAL_POSITION_INT => gt::global_position(&w, &self.origin, b),
            id::GPS_RAW_INT => gt::gps_raw(&w, &self.origin, b),
            id::VFR_HUD => gt::vfr_hud(&w, &self.origin, node.vehicle().params.n_max),
            _ => return None,
        })
    }

    /// A command for the vehicle: the shared rules ([`ops_machine::decide`]) with the vehicle's
    /// [`VEHICLE_OFFERS`]; MISSION_START and NAV_LAND handed to the companion; the rest
    /// UNSUPPORTED.
    fn command(&mut self, c: &Command, node: &VehicleNode, now: f64) -> Vec<Act> {
        use MavResult::*;
        let ack = |r| ack(c.id, r, c.from);
        match ops_machine::decide(c, &VEHICLE_OFFERS) {
            Decision::Ack(r) => vec![ack(r)],
            Decision::Send(mid) => match self.message_now(mid, node, now) {
                Some(m) => vec![Act::Msg(m), ack(MAV_RESULT_ACCEPTED)],
                None => vec![ack(MAV_RESULT_UNSUPPORTED)],
            },
            Decision::Interval(m) => match self.streams.interval_us(m) {
                Some(iv) => vec![
                    Act::Msg(MavMessage::MESSAGE_INTERVAL(MESSAGE_INTERVAL_DATA {
                        interval_us: iv,
                        message_id: m as u16,
                    })),
                    ack(MAV_RESULT_ACCEPTED),
                ],
                None => vec![ack(MAV_RESULT_UNSUPPORTED)],
            },
            Decision::SetRate(mid, rate) => {
                // The state messages' ground-station rates are the companion's, which forwards
                // them (it applies the same command); the controller's stream stays whole.
                self.streams.set(mid, rate);
                vec![ack(MAV_RESULT_ACCEPTED)]
            }
            Decision::Own(cmd @ (MavCmd::MAV_CMD_MISSION_START | MavCmd::MAV_CMD_NAV_LAND)) => {
                if self.delegated.is_some() {
                    return vec![ack(MAV_RESULT_TEMPORARILY_REJECTED)];
                }
                self.delegated = Some(Delegated { command: cmd, from: c.from, deadline: now + 3.0 });
                vec![Act::Msg(messages::command_long(cmd, COMPANION, c.p))]
            }
            Decision::Own(_) => vec![ack(MAV_RESULT_UNSUPPORTED)],
        }
    }

    fn mission(&mut self, from: (u8, u8), p: &Proto, node: &mut VehicleNode, now: f64) -> Vec<Act> {
        let (origin, check, channels) = (&self.origin, &self.check, node.channels().to_vec());
        let idle = node.phase() == Phase::Idle;
        let params = node.vehicle().params;
        let mut says = Vec::new();
        let mut accepted: Option<Vec<Channel>> = None;
        let mut judge = |mt: u8, items: &[crate::mission_protocol::Item]| -> Result<(), (u8, String)> {
            if mt != kind::FENCE {
                if mt == kind::MISSION && !items.is_empty() {
                    says.push("mission stored; the companion flies its own".to_string());
                }
                return Ok(());
            }
            let verdict = (|| {
                if !idle {
                    return Err((result::DENIED, "not while flying".to_string()));
                }
                let ch = fence::from_fence(items, origin, &channels).map_err(|e| (e.result, e.why))?;
                fence::basic_check(&ch, &params).map_err(|e| (result::DENIED, e))?;
                if let Some(c) = check {
                    (c.0)(&ch).map_err(|e| (result::DENIED, e))?;
                }
                Ok(ch)
            })();
            match verdict {
                Ok(ch) => {
                    accepted = Some(ch);
                    Ok(())
                }
                Err((r, why)) => {
                    says.push(format!("fence refused: {why}"));
                    Err((r, why))
                }
            }
        };
        let replies = self.missions.handle(from, p, now, &mut judge);
        let mut out: Vec<Act> = Vec::new();
        let mut warn = false;
        for r in replies {
            match r {
                Reply::Send { to, msg } => {
                    warn |= matches!(msg, Proto::Ack { result, .. } if result != result::ACCEPTED);
                    out.push(proto_act(to, &msg));
                }
                Reply::Committed { mission_type: kind::FENCE } => {
                    let ch = accepted.take().unwrap_or_default();
                    let n = ch.len();
                    if node.set_channels(ch) {
                        says.push(format!("fence accepted: {n} channels"));
                    }
                }
                Reply::Committed { .. } => {}
            }
        }
        let sev = if warn { MavSeverity::MAV_SEVERITY_WARNING } else { MavSeverity::MAV_SEVERITY_INFO };
        out.extend(says.into_iter().map(|s| Act::Say(sev, s)));
        out
    }
}
