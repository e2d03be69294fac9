//! The command rules the vehicle and the companion share, as a pure decision (no socket, no
//! clock): a COMMAND_LONG / COMMAND_INT read once into a [`Command`], and [`decide`], which
//! answers the commands both components answer the same way (MAVLINK.md "What real ground
//! stations need"): MAV_CMD_REQUEST_MESSAGE, MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES,
//! MAV_CMD_SET_MESSAGE_INTERVAL and MAV_CMD_GET_MESSAGE_INTERVAL, each component with its own
//! [`Offers`]. A command id the dialect does not know is MAV_RESULT_UNSUPPORTED; the rest
//! ([`Decision::Own`]: modes, delegation) each component decides itself
//! (`ccdrl::service::commands` for the companion, [`crate::vehicle_gcs`] for the vehicle).
use mavlink::dialects::common::{MavCmd, MavMessage, MavResult};
use mavlink::Message;

use crate::link::RxFrame;
pub use crate::streams::Rate;
use crate::streams::{rate_of_param, FORWARDED_STATE_SET};

/// COMMAND_LONG's message id.
pub const COMMAND_LONG_ID: u32 = 76;
/// COMMAND_INT's message id.
pub const COMMAND_INT_ID: u32 = 75;
/// COMMAND_ACK's message id.
pub const COMMAND_ACK_ID: u32 = 77;

/// Which of the two command messages carried a [`Command`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Carrier {
    /// COMMAND_LONG (76).
    Long,
    /// COMMAND_INT (75): params 5 and 6 are the integers x and y.
    Int,
}

/// A command as received, read in this one place from the decoded message or, when the dialect
/// does not know the command id, from the payload's bytes (COMMAND_LONG and COMMAND_INT share the
/// layout: seven 4-byte params, the command at bytes 28-29, the target at bytes 30-31).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    /// The carrying message.
    pub carrier: Carrier,
    /// The command id as sent.
    pub id: u16,
    /// The dialect's command, None when it does not know `id` (the frame did not decode).
    pub cmd: Option<MavCmd>,
    /// param1 to param7 (COMMAND_INT's x and y as f32).
    pub p: [f32; 7],
    /// (target_system, target_component).
    pub target: (u8, u8),
    /// The sender's (system, component).
    pub from: (u8, u8),
}

/// The payload's bytes padded to `N` (MAVLink 2 trims trailing zeros).
fn padded<const N: usize>(p: &[u8]) -> [u8; N] {
    let mut full = [0u8; N];
    let n = p.len().min(N);
    full[..n].copy_from_slice(&p[..n]);
    full
}

impl Command {
    /// The command a frame carries; None if it is not a COMMAND_LONG or COMMAND_INT.
    pub fn of_frame(f: &RxFrame) -> Option<Command> {
        let from = (f.header.system_id as u8, f.header.component_id);
        match &f.msg {
            Ok(MavMessage::COMMAND_LONG(c)) => Some(Command {
                carrier: Carrier::Long,
                id: c.command as u16,
                cmd: Some(c.command),
                p: [c.param1, c.param2, c.param3, c.param4, c.param5, c.param6, c.param7],
                target: (c.target_system, c.target_component),
                from,
            }),
            Ok(MavMessage::COMMAND_INT(c)) => Some(Command {
                carrier: Carrier::Int,
                id: c.command as u16,
                cmd: Some(c.command),
                p: [c.param1, c.param2, c.param3, c.param4, c.x as f32, c.y as f32, c.z],
                target: (c.target_system, c.target_component),
                from,
            }),
            _ => Self::of_bytes(f.msg_id, f.payload(), from),
        }
    }

    /// The command in a raw COMMAND_LONG / COMMAND_INT payload.
    fn of_bytes(msg_id: u32, payload: &[u8], from: (u8, u8)) -> Option<Command> {
        let carrier = match msg_id {
            COMMAND_LONG_ID => Carrier::Long,
            COMMAND_INT_ID => Carrier::Int,
            _ => return None,
        };
        let b: [u8; 32] = padded(payload);
        let word = |i: usize| [b[4 * i], b[4 * i + 1], b[4 * i + 2], b[4 * i + 3]];
        let mut p = [0f32; 7];
        for (i, v) in p.iter_mut().enumerate() {
            *v = match (carrier, i) {
                (Carrier::Int, 4 | 5) => i32::from_le_bytes(word(i)) as f32,
                _ => f32::from_le_bytes(word(i)),
            };
        }
        let id = u16::from_le_bytes([b[28], b[29]]);
        // Only a frame the dialect could not decode is read here: its command is not the dialect's.
        Some(Command { carrier, id, cmd: None, p, target: (b[30], b[31]), from })
    }

    /// True if the command is addressed to component `me` (system and component, 0 a broadcast).
    pub fn is_for(&self, me: (u8, u8)) -> bool {
        (self.target.0 == me.0 || self.target.0 == 0) && (self.target.1 == me.1 || self.target.1 == 0)
    }
}

/// The target of a frame the dialect could not decode: a command's, or a COMMAND_ACK's
/// (extension bytes 8-9; None when absent: a broadcast).
pub fn frame_target(f: &RxFrame) -> Option<(u8, u8)> {
    if f.msg_id == COMMAND_ACK_ID {
        let b: [u8; 10] = padded(f.payload());
        return (b[8] != 0).then_some((b[8], b[9]));
    }
    Command::of_bytes(f.msg_id, f.payload(), (0, 0)).map(|c| c.target)
}

/// What a component answers to the shared commands.
#[derive(Debug, Clone, Copy)]
pub struct Offers<'a> {
    /// Message ids MAV_CMD_REQUEST_MESSAGE sends (AUTOPILOT_VERSION, 148, also answers
    /// REQUEST_AUTOPILOT_CAPABILITIES; MESSAGE_INTERVAL, 244, reports param2's interval).
    pub messages: &'a [u32],
    /// Message ids whose rate MAV_CMD_SET_MESSAGE_INTERVAL changes.
    pub rates: &'a [u32],
    /// Message ids whose interval MAV_CMD_GET_MESSAGE_INTERVAL reports; None: any id.
    pub intervals: Option<&'a [u32]>,
}

/// What to do with a command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Decision {
    /// Acknowledge with this result, nothing else.
    Ack(MavResult),
    /// Send the message with this id now, then ACCEPTED.
    Send(u32),
    /// Send MESSAGE_INTERVAL for this id, then ACCEPTED.
    Interval(u32),
    /// Set the rate of this id, then ACCEPTED.
    SetRate(u32, Rate),
    /// Not a shared command: the component decides.
    Own(MavCmd),
}

/// The largest message id (24 bits).
const MAX_ID: f32 = 16_777_215.0;

/// A whole number in [0, max] as u32.
pub fn whole(v: f32, max: f32) -> Option<u32> {
    (v.is_finite() && v.fract() == 0.0 && (0.0..=max).contains(&v)).then_some(v as u32)
}

/// A message id the dialect knows.
fn known(id: u32) -> bool {
    MavMessage::default_message_from_id(id).is_some()
}

/// Decides a command with a component's `offers`. Malformed parameters are DENIED, a message
/// the dialect knows but the component does not offer UNSUPPORTED, an unknown id DENIED.
#[allow(deprecated)] // REQUEST_AUTOPILOT_CAPABILITIES and GET_MESSAGE_INTERVAL: older clients
pub fn decide(c: &Command, offers: &Offers) -> Decision {
    use Decision::*;
    use MavResult::*;
    let Some(cmd) = c.cmd else { return Ack(MAV_RESULT_UNSUPPORTED) };
    let interval = |m: u32| match offers.intervals {
        Some(ids) if !ids.contains(&m) => Ack(MAV_RESULT_UNSUPPORTED),
        _ => Interval(m),
    };
    let unoffered = |m: u32| Ack(if known(m) { MAV_RESULT_UNSUPPORTED } else { MAV_RESULT_DENIED });
    match cmd {
        MavCmd::MAV_CMD_REQUEST_MESSAGE => match whole(c.p[0], MAX_ID) {
            None => Ack(MAV_RESULT_DENIED),
            Some(244) if offers.messages.contains(&244) => match whole(c.p[1], MAX_ID) {
                Some(m) => interval(m),
                None => Ack(MAV_RESULT_DENIED),
            },
            Some(m) if offers.messages.contains(&m) => Send(m),
            Some(m) => unoffered(m),
        },
        MavCmd::MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES => {
            if c.p[0] == 1.0 && offers.messages.contains(&148) {
                Send(148)
            } else {
                Ack(MAV_RESULT_DENIED)
            }
        }
        MavCmd::MAV_CMD_GET_MESSAGE_INTERVAL => match whole(c.p[0], MAX_ID) {
            Some(m) => interval(m),
            None => Ack(MAV_RESULT_DENIED),
        },
        MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL => match (whole(c.p[0], MAX_ID), rate_of_param(c.p[1])) {
            (Some(m), Some(r)) if offers.rates.contains(&m) => SetRate(m, r),
            (Some(m), Some(_)) => unoffered(m),
            _ => Ack(MAV_RESULT_DENIED),
        },
        other => Own(other),
    }
}

/// True if `id` is one of the vehicle's state messages the companion forwards (and whose
/// ground-station rates are the companion's).
pub fn is_forwarded(id: u32) -> bool {
    FORWARDED_STATE_SET.iter().any(|s| s.0 == id)
}

#[cfg(test)]
#[path = "ops_machine_tests.rs"]
mod tests;
