//! The companion's ops machine (MAVLINK.md "Service <-> ground station"), pure: no tokio, no
//! socket, no clock. [`on_frame`] takes a frame for the ops task, the parameter table and what
//! it needs of the other tasks ([`Ctx`]), and returns what to do as data ([`OpsOut`]); the ops
//! task ([`super::ops`]) only carries that out.
//!
//! Commands: the rules the vehicle shares ([`ccdrl_mav::ops_machine::decide`] with
//! [`COMPANION_OFFERS`]), then the companion's own: MISSION_START, NAV_LAND and DO_SET_MODE
//! become mode requests to the control task; anything else is MAV_RESULT_UNSUPPORTED.
//! Parameters: the parameter protocol of [`ParamTable::handle`].
use std::collections::HashMap;
use std::time::Duration;

use ccdrl_mav::link::RxFrame;
use ccdrl_mav::messages::{autopilot_version, ftp_nak, statustext};
use ccdrl_mav::ops_machine::{self, is_forwarded, whole, Carrier, Command, Decision, Offers, Rate};
use ccdrl_mav::param_protocol::{ParamReply, ParamTable};
use ccdrl_mav::streams::{id, FORWARDED_STATE_SET};
use mavlink::dialects::common::{MavCmd, MavMessage, MavResult, MavSeverity, MESSAGE_INTERVAL_DATA};

pub use super::control::companion_heartbeat;
use super::COMPANION;
use crate::autopilot::limits::Param;
pub use crate::autopilot::{ControlStatus, FlightMode};

/// Message rates chosen by SET_MESSAGE_INTERVAL, by message id.
pub type Intervals = HashMap<u32, Rate>;

/// Message ids whose rate SET_MESSAGE_INTERVAL may change: SYS_STATUS and the forwarded
/// vehicle telemetry.
pub const STREAMS: [u32; 5] =
    [id::SYS_STATUS, id::ATTITUDE_QUATERNION, id::LOCAL_POSITION_NED, id::ODOMETRY, id::ACTUATOR_OUTPUT_STATUS];

/// What the companion answers to the shared commands: REQUEST_MESSAGE for HEARTBEAT,
/// SYS_STATUS, AUTOPILOT_VERSION and MESSAGE_INTERVAL; the rates of [`STREAMS`]; the interval of
/// any message.
pub const COMPANION_OFFERS: Offers<'static> = Offers {
    messages: &[id::HEARTBEAT, id::SYS_STATUS, id::AUTOPILOT_VERSION, id::MESSAGE_INTERVAL],
    rates: &STREAMS,
    intervals: None,
};

/// The AUTOPILOT_VERSION uid of the companion.
pub const UID: u64 = 0xCCD5_0191;

/// What the machine reads of the other tasks when a frame arrives.
#[derive(Debug, Clone, Copy)]
pub struct Ctx<'a> {
    /// The control task's status.
    pub status: ControlStatus,
    /// The message rates set so far.
    pub intervals: &'a Intervals,
    /// A fence download is running (a MISSION_START waits for it).
    pub fence_busy: bool,
    /// The frame came from the vehicle (its acks go back there).
    pub from_vehicle: bool,
}

/// What the ops task must do (short-lived: the size of a `MavMessage` is fine here).
#[derive(Debug, Clone, PartialEq)]
#[allow(clippy::large_enum_variant)]
pub enum OpsOut {
    /// Send this to the ground station.
    Gcs(MavMessage),
    /// COMMAND_ACK of command `cmd`, to the vehicle if the command came from it.
    Ack {
        /// The command id as received.
        cmd: u16,
        /// The result.
        result: MavResult,
        /// Send it to the vehicle link.
        to_vehicle: bool,
    },
    /// Ask the control task for `mode`; [`mode_answer`] says what follows its answer.
    Mode {
        /// The mode asked for.
        mode: FlightMode,
        /// The command id as received.
        cmd: u16,
        /// Ack to the vehicle link.
        to_vehicle: bool,
    },
    /// Send the companion's SYS_STATUS now (the task measures its load).
    SysStatus,
    /// SYS_STATUS's period is now this (None: not sent).
    SysPeriod(Option<Duration>),
    /// Message `id`'s rate is now this (publish it to the vehicle link task).
    SetInterval(u32, Rate),
    /// A parameter changed to this value (publish the tunables).
    ParamChanged(Param, f32),
    /// Log this and tell the ground station (STATUSTEXT, warning).
    Warn(String),
    /// Keep the frame until the fence download is over, then hand it in again.
    Defer,
}

/// The period of SYS_STATUS at `rate` with parameter SYS_RATE at `hz`.
fn sys_period(rate: Rate, hz: f32) -> Option<Duration> {
    match rate {
        Rate::Off => None,
        Rate::Default => Some(Duration::from_secs_f32(1.0 / hz)),
        Rate::Every(us) => Some(Duration::from_micros(us)),
    }
}

/// What to do with a frame for the ops task.
pub fn on_frame(params: &mut ParamTable<Param>, cx: &Ctx, f: &RxFrame) -> Vec<OpsOut> {
    if let Some(c) = Command::of_frame(f) {
        return on_command(params, cx, &c);
    }
    match &f.msg {
        Ok(MavMessage::FILE_TRANSFER_PROTOCOL(t)) if (t.target_system, t.target_component) == COMPANION => {
            vec![OpsOut::Gcs(ftp_nak((f.header.system_id as u8, f.header.component_id), &t.payload))]
        }
        Ok(m @ (MavMessage::PARAM_REQUEST_LIST(_) | MavMessage::PARAM_REQUEST_READ(_) | MavMessage::PARAM_SET(_))) => {
            on_param(params, cx, m)
        }
        _ => Vec::new(),
    }
}

/// A command: the shared rules, then the companion's own.
fn on_command(params: &ParamTable<Param>, cx: &Ctx, c: &Command) -> Vec<OpsOut> {
    use MavResult::*;
    if c.target == (1, 1) {
        // A ground station's SET_MESSAGE_INTERVAL to the vehicle (forwarded to it, and answered
        // by it): the forwarded state messages' rates are this link's.
        return match (c.cmd, ops_machine::decide(c, &COMPANION_OFFERS)) {
            (Some(MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL), Decision::SetRate(m, r)) if is_forwarded(m) => {
                vec![OpsOut::SetInterval(m, r)]
            }
            _ => Vec::new(),
        };
    }
    // COMMAND_INT: none is the companion's (AUTOPILOT_VERSION does not claim it); it answers
    // only those addressed to its component.
    let for_us = match c.carrier {
        Carrier::Long => c.is_for(COMPANION),
        Carrier::Int => c.target == COMPANION,
    };
    if !for_us {
        return Vec::new();
    }
    let to_vehicle = cx.from_vehicle;
    let ack = |result| OpsOut::Ack { cmd: c.id, result, to_vehicle };
    if c.carrier == Carrier::Int {
        return vec![ack(MAV_RESULT_UNSUPPORTED)];
    }
    match ops_machine::decide(c, &COMPANION_OFFERS) {
        Decision::Ack(r) => vec![ack(r)],
        Decision::Send(m) => vec![message_now(m, cx), ack(MAV_RESULT_ACCEPTED)],
        Decision::Interval(m) => {
            let interval_us = interval_us(m, cx.intervals, params.get(Param::SysRate));
            let msg = MavMessage::MESSAGE_INTERVAL(MESSAGE_INTERVAL_DATA { interval_us, message_id: m as u16 });
            vec![OpsOut::Gcs(msg), ack(MAV_RESULT_ACCEPTED)]
        }
        Decision::SetRate(m, r) => {
            let mut out = Vec::new();
            if m == id::SYS_STATUS {
                out.push(OpsOut::SysPeriod(sys_period(r, params.get(Param::SysRate))));
            }
            out.extend([OpsOut::SetInterval(m, r), ack(MAV_RESULT_ACCEPTED)]);
            out
        }
        Decision::Own(MavCmd::MAV_CMD_MISSION_START) if cx.fence_busy => vec![OpsOut::Defer],
        Decision::Own(cmd) => match own_mode(cmd, c.p) {
            Ok(mode) => vec![OpsOut::Mode { mode, cmd: c.id, to_vehicle }],
            Err(r) => vec![ack(r)],
        },
    }
}

/// The mode a command of the companion's own asks for, or the ack that refuses it.
fn own_mode(cmd: MavCmd, p: [f32; 7]) -> Result<FlightMode, MavResult> {
    match cmd {
        // One mission: first and last item must be 0 (or left at 0).
        MavCmd::MAV_CMD_MISSION_START if p[0] == 0.0 && p[1] == 0.0 => Ok(FlightMode::Mission),
        MavCmd::MAV_CMD_NAV_LAND => Ok(FlightMode::Land),
        MavCmd::MAV_CMD_DO_SET_MODE => {
            // param1: base mode, must say "custom mode enabled" (bit 0); param2: custom mode.
            let base_ok = whole(p[0], 255.0).is_some_and(|b| b & 1 == 1);
            match (base_ok, FlightMode::from_param(p[1])) {
                (true, Some(m)) => Ok(m),
                _ => Err(MavResult::MAV_RESULT_DENIED),
            }
        }
        MavCmd::MAV_CMD_MISSION_START => Err(MavResult::MAV_RESULT_DENIED),
        _ => Err(MavResult::MAV_RESULT_UNSUPPORTED),
    }
}

/// The message REQUEST_MESSAGE asked for (one of [`COMPANION_OFFERS`]' messages).
fn message_now(m: u32, cx: &Ctx) -> OpsOut {
    match m {
        id::HEARTBEAT => OpsOut::Gcs(companion_heartbeat(&cx.status)),
        id::AUTOPILOT_VERSION => OpsOut::Gcs(autopilot_version(UID)),
        _ => OpsOut::SysStatus,
    }
}

/// MESSAGE_INTERVAL's interval of message `m` (µs; -1 off, 0 not sent by the companion):
/// SYS_STATUS at SYS_RATE (`sys_hz`), HEARTBEAT at 1 Hz, the forwarded telemetry at its rate.
fn interval_us(m: u32, intervals: &Intervals, sys_hz: f32) -> i32 {
    match (m, intervals.get(&m).copied().unwrap_or(Rate::Default)) {
        (_, Rate::Off) => -1,
        (_, Rate::Every(us)) => us.min(i32::MAX as u64) as i32,
        (id::SYS_STATUS, Rate::Default) => (1e6 / sys_hz) as i32,
        (id::HEARTBEAT, _) => 1_000_000,
        (_, Rate::Default) => FORWARDED_STATE_SET.iter().find(|s| s.0 == m).map_or(0, |s| (1e6 / s.1).round() as i32),
    }
}

/// A parameter message.
fn on_param(params: &mut ParamTable<Param>, cx: &Ctx, m: &MavMessage) -> Vec<OpsOut> {
    match params.handle(m, COMPANION) {
        ParamReply::None => Vec::new(),
        ParamReply::All => (0..params.len()).map(|i| OpsOut::Gcs(params.value_msg(i))).collect(),
        ParamReply::One(i) => vec![OpsOut::Gcs(params.value_msg(i))],
        ParamReply::Changed(i) => {
            let (p, v) = (Param::ALL[i], params.get(Param::ALL[i]));
            let mut out = vec![OpsOut::ParamChanged(p, v)];
            if p == Param::SysRate {
                let rate = cx.intervals.get(&id::SYS_STATUS).copied().unwrap_or(Rate::Default);
                out.push(OpsOut::SysPeriod(sys_period(rate, v)));
            }
            out.push(OpsOut::Gcs(params.value_msg(i)));
            out
        }
        ParamReply::Refused { index, error } => {
            let mut out: Vec<OpsOut> = index.map(|i| OpsOut::Gcs(params.value_msg(i))).into_iter().collect();
            out.push(OpsOut::Warn(error.to_string()));
            out
        }
    }
}

/// What follows the control task's answer to an [`OpsOut::Mode`]: ACCEPTED, or
/// TEMPORARILY_REJECTED and a STATUSTEXT saying why.
pub fn mode_answer(cmd: u16, to_vehicle: bool, answer: Result<(), String>) -> Vec<OpsOut> {
    match answer {
        Ok(()) => vec![OpsOut::Ack { cmd, result: MavResult::MAV_RESULT_ACCEPTED, to_vehicle }],
        Err(why) => vec![
            OpsOut::Ack { cmd, result: MavResult::MAV_RESULT_TEMPORARILY_REJECTED, to_vehicle },
            OpsOut::Gcs(statustext(MavSeverity::MAV_SEVERITY_WARNING, &format!("cmd {cmd} rejected: {why}"))),
        ],
    }
}

#[cfg(test)]
#[path = "commands_tests.rs"]
mod tests;
