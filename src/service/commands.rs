//! COMMAND_LONG handling as a pure decision (MAVLINK.md "Service <-> ground station"):
//! which commands are known, which parameters are in range, and what to do. Unknown commands
//! get MAV_RESULT_UNSUPPORTED, out-of-range parameters MAV_RESULT_DENIED.
use mavlink::dialects::common::MavMessage;
use mavlink::Message;

/// MAV_CMD ids handled here.
pub mod id {
    /// MAV_CMD_NAV_LAND.
    pub const NAV_LAND: u16 = 21;
    /// MAV_CMD_DO_SET_MODE.
    pub const DO_SET_MODE: u16 = 176;
    /// MAV_CMD_MISSION_START.
    pub const MISSION_START: u16 = 300;
    /// MAV_CMD_GET_MESSAGE_INTERVAL.
    pub const GET_MESSAGE_INTERVAL: u16 = 510;
    /// MAV_CMD_SET_MESSAGE_INTERVAL.
    pub const SET_MESSAGE_INTERVAL: u16 = 511;
    /// MAV_CMD_REQUEST_MESSAGE.
    pub const REQUEST_MESSAGE: u16 = 512;
    /// MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES (deprecated, older ground stations).
    pub const REQUEST_AUTOPILOT_CAPABILITIES: u16 = 520;
}

pub use crate::autopilot::FlightMode;

/// Messages the companion sends on MAV_CMD_REQUEST_MESSAGE.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Requested {
    /// AUTOPILOT_VERSION (148).
    AutopilotVersion,
    /// HEARTBEAT (0).
    Heartbeat,
    /// SYS_STATUS (1).
    SysStatus,
    /// MESSAGE_INTERVAL (244) for the id in param2.
    MessageInterval(u32),
}

/// A message-rate setting: None = default, Some(None) = off, Some(Some(us)) = interval.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Interval {
    /// The message's default rate (every message for forwarded telemetry).
    Default,
    /// Not sent.
    Off,
    /// At most once per this many microseconds.
    Every(u32),
}

/// What to do with a command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Decision {
    /// Reply with this result and do nothing else.
    Ack(u8),
    /// Ask the control task to change mode; the ack follows its answer.
    Mode(FlightMode),
    /// Send a message, then ACCEPTED.
    Request(Requested),
    /// Change a stream's rate, then ACCEPTED.
    SetInterval(u32, Interval),
}

/// MAV_RESULT values.
pub mod result {
    /// MAV_RESULT_ACCEPTED.
    pub const ACCEPTED: u8 = 0;
    /// MAV_RESULT_TEMPORARILY_REJECTED.
    pub const TEMPORARILY_REJECTED: u8 = 1;
    /// MAV_RESULT_DENIED.
    pub const DENIED: u8 = 2;
    /// MAV_RESULT_UNSUPPORTED.
    pub const UNSUPPORTED: u8 = 3;
}

/// Message ids whose rate SET_MESSAGE_INTERVAL may change: SYS_STATUS and the forwarded
/// vehicle telemetry.
pub const STREAMS: [u32; 5] = [1, 31, 32, 331, 375];

/// A whole number in [0, max] as u32.
fn whole(v: f32, max: f32) -> Option<u32> {
    (v.is_finite() && v.fract() == 0.0 && (0.0..=max).contains(&v)).then_some(v as u32)
}

/// Decides what to do with command `cmd` and its seven parameters.
pub fn decide(cmd: u16, p: [f32; 7]) -> Decision {
    use result::*;
    match cmd {
        id::MISSION_START => {
            // One mission: first and last item must be 0 (or left at 0).
            if p[0] == 0.0 && p[1] == 0.0 {
                Decision::Mode(FlightMode::Mission)
            } else {
                Decision::Ack(DENIED)
            }
        }
        id::NAV_LAND => Decision::Mode(FlightMode::Land),
        id::DO_SET_MODE => {
            // param1: base mode, must say "custom mode enabled" (bit 0); param2: custom mode.
            let base_ok = whole(p[0], 255.0).is_some_and(|b| b & 1 == 1);
            match (base_ok, FlightMode::from_param(p[1])) {
                (true, Some(m)) => Decision::Mode(m),
                _ => Decision::Ack(DENIED),
            }
        }
        id::REQUEST_MESSAGE => match whole(p[0], 16_777_215.0) {
            None => Decision::Ack(DENIED),
            Some(148) => Decision::Request(Requested::AutopilotVersion),
            Some(0) => Decision::Request(Requested::Heartbeat),
            Some(1) => Decision::Request(Requested::SysStatus),
            Some(244) => match whole(p[1], 16_777_215.0) {
                Some(m) => Decision::Request(Requested::MessageInterval(m)),
                None => Decision::Ack(DENIED),
            },
            Some(m) if MavMessage::default_message_from_id(m).is_some() => Decision::Ack(UNSUPPORTED),
            Some(_) => Decision::Ack(DENIED),
        },
        id::REQUEST_AUTOPILOT_CAPABILITIES => {
            if p[0] == 1.0 {
                Decision::Request(Requested::AutopilotVersion)
            } else {
                Decision::Ack(DENIED)
            }
        }
        id::GET_MESSAGE_INTERVAL => match whole(p[0], 16_777_215.0) {
            Some(m) => Decision::Request(Requested::MessageInterval(m)),
            None => Decision::Ack(DENIED),
        },
        id::SET_MESSAGE_INTERVAL => {
            let Some(m) = whole(p[0], 16_777_215.0) else { return Decision::Ack(DENIED) };
            let iv = p[1];
            let interval = if iv == -1.0 {
                Interval::Off
            } else if iv == 0.0 {
                Interval::Default
            } else if (1000.0..=60e6).contains(&iv) {
                Interval::Every(iv as u32)
            } else {
                return Decision::Ack(DENIED);
            };
            if STREAMS.contains(&m) {
                Decision::SetInterval(m, interval)
            } else if MavMessage::default_message_from_id(m).is_some() {
                Decision::Ack(UNSUPPORTED)
            } else {
                Decision::Ack(DENIED)
            }
        }
        _ => Decision::Ack(UNSUPPORTED),
    }
}

#[cfg(test)]
mod tests {
    use super::result::*;
    use super::*;

    fn p(a: f32, b: f32) -> [f32; 7] {
        [a, b, 0.0, 0.0, 0.0, 0.0, 0.0]
    }

    #[test]
    fn mission_start_land_and_set_mode_become_mode_changes() {
        assert_eq!(decide(id::MISSION_START, p(0.0, 0.0)), Decision::Mode(FlightMode::Mission));
        assert_eq!(decide(id::NAV_LAND, p(0.0, 0.0)), Decision::Mode(FlightMode::Land));
        assert_eq!(decide(id::DO_SET_MODE, p(1.0, 2.0)), Decision::Mode(FlightMode::Hold));
    }

    #[test]
    fn out_of_range_parameters_are_denied() {
        for (c, a, b) in [
            (id::DO_SET_MODE, 1.0, 9.0),
            (id::DO_SET_MODE, 0.0, 2.0),
            (id::MISSION_START, 3.0, 0.0),
            (id::REQUEST_MESSAGE, -1.0, 0.0),
            (id::REQUEST_MESSAGE, 1.5, 0.0),
            (id::SET_MESSAGE_INTERVAL, 331.0, -5.0),
            (id::SET_MESSAGE_INTERVAL, 331.0, f32::NAN),
        ] {
            assert_eq!(decide(c, p(a, b)), Decision::Ack(DENIED), "{c} {a} {b}");
        }
    }

    #[test]
    fn unknown_commands_are_unsupported() {
        assert_eq!(decide(31_999, p(0.0, 0.0)), Decision::Ack(UNSUPPORTED));
        assert_eq!(decide(22, p(0.0, 0.0)), Decision::Ack(UNSUPPORTED));
    }

    #[test]
    fn autopilot_version_can_be_requested_both_ways() {
        assert_eq!(decide(id::REQUEST_MESSAGE, p(148.0, 0.0)), Decision::Request(Requested::AutopilotVersion));
        assert_eq!(
            decide(id::REQUEST_AUTOPILOT_CAPABILITIES, p(1.0, 0.0)),
            Decision::Request(Requested::AutopilotVersion)
        );
    }

    #[test]
    fn telemetry_rates_can_be_set_off_default_or_to_an_interval() {
        assert_eq!(decide(id::SET_MESSAGE_INTERVAL, p(331.0, -1.0)), Decision::SetInterval(331, Interval::Off));
        assert_eq!(decide(id::SET_MESSAGE_INTERVAL, p(32.0, 0.0)), Decision::SetInterval(32, Interval::Default));
        assert_eq!(decide(id::SET_MESSAGE_INTERVAL, p(1.0, 5e5)), Decision::SetInterval(1, Interval::Every(500_000)));
        assert_eq!(decide(id::SET_MESSAGE_INTERVAL, p(30.0, 5e5)), Decision::Ack(UNSUPPORTED));
    }
}
