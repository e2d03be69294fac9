//! Which flight is open and when it ends, from the frames' own cues and timestamps (pure: no
//! files, no clock).
use super::Policy;
use ccdrl_mav::codec;
use mavlink::dialects::common::{MavCmd, MavMessage, MavModeFlag};
use serde::{Deserialize, Serialize};

/// What one frame says about flying.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cue {
    /// Nothing about flying.
    None,
    /// The vehicle's (component 1) HEARTBEAT: armed or not.
    VehicleArmed(bool),
    /// The companion's (component 191) HEARTBEAT: in a flying mode (custom_mode != 0) or not.
    CompanionFlying(bool),
    /// A MAV_CMD_MISSION_START.
    MissionStart,
    /// The companion's "mission complete" STATUSTEXT: the flight is over even if the vehicle
    /// holds in the air afterwards (real time), until the next start.
    MissionEnd,
    /// An armed HIL_ACTUATOR_CONTROLS (the companion is commanding the rotors).
    Commanding,
}

/// Reads the cue of one raw MAVLink 2 frame (anything undecodable is [`Cue::None`]).
pub fn cue_of(frame: &[u8]) -> Cue {
    let mut cue = Cue::None;
    codec::decode_datagram(frame, None, |f| {
        let Ok(msg) = &f.msg else { return };
        cue = match msg {
            MavMessage::HEARTBEAT(h) if f.header.component_id == 1 => {
                Cue::VehicleArmed(h.base_mode.contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED))
            }
            MavMessage::HEARTBEAT(h) if f.header.component_id == 191 => Cue::CompanionFlying(h.custom_mode != 0),
            MavMessage::COMMAND_LONG(c) if c.command == MavCmd::MAV_CMD_MISSION_START => Cue::MissionStart,
            MavMessage::STATUSTEXT(t) if f.header.component_id == 191 => {
                let b: &[u8] = &t.text[..];
                if b.starts_with(b"mission complete") {
                    Cue::MissionEnd
                } else if b.starts_with(b"mission ") && b.windows(9).any(|w| w == b" started:") {
                    // The companion's own start (autostart, or MISSION_START to the vehicle).
                    Cue::MissionStart
                } else {
                    Cue::None
                }
            }
            MavMessage::HIL_ACTUATOR_CONTROLS(c) if c.mode.contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED) => {
                Cue::Commanding
            }
            _ => Cue::None,
        };
    });
    cue
}

/// The kind of a log segment.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Kind {
    /// From arming or MISSION_START to the end of the flight plus the tail.
    Flight,
    /// Traffic between flights (only with `idle = true`).
    Idle,
}

/// What the file shell must do for one frame or tick, in this order: close the open segment,
/// open a new one, write the frame to the open segment.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Step {
    /// Close the open segment.
    pub close: bool,
    /// Open a segment of this kind.
    pub open: Option<Kind>,
    /// Write the frame into the (then) open segment.
    pub write: bool,
}

/// Which segment is open, from the frames' cues and times.
///
/// A flight is open while the vehicle is armed or the companion is in a flying mode, and for
/// `tail` after. A completed mission ends the flight even while the vehicle keeps holding in
/// the air (real time); then only a new start (MISSION_START, an arming, the companion
/// leaving idle) opens the next flight. A MISSION_START after a completed mission opens a new
/// flight even inside the tail.
#[derive(Debug, Clone)]
pub struct Tracker {
    policy: Policy,
    open: Option<Kind>,
    vehicle_armed: bool,
    companion_flying: bool,
    done: bool,
    last_active_us: u64,
}

impl Tracker {
    /// Nothing open yet.
    pub fn new(policy: Policy) -> Self {
        Tracker { policy, open: None, vehicle_armed: false, companion_flying: false, done: false, last_active_us: 0 }
    }

    /// The open segment, if any.
    pub fn open(&self) -> Option<Kind> {
        self.open
    }

    fn flying(&self) -> bool {
        !self.done && (self.vehicle_armed || self.companion_flying)
    }

    /// One frame seen at `t_us` with cue `cue`.
    pub fn on_frame(&mut self, t_us: u64, cue: Cue) -> Step {
        let was_flying = self.flying();
        let was_done = self.done;
        let starts = match cue {
            Cue::VehicleArmed(a) => {
                let rise = a && !self.vehicle_armed;
                self.vehicle_armed = a;
                rise
            }
            Cue::CompanionFlying(f) => {
                let rise = f && !self.companion_flying;
                self.companion_flying = f;
                rise
            }
            Cue::MissionStart => true,
            Cue::Commanding => !self.done,
            Cue::MissionEnd => {
                self.done = true;
                false
            }
            Cue::None => false,
        };
        if starts {
            self.done = false;
        }
        // The tail counts from the last sign of flying, a disarm or mission end included.
        if starts || was_flying || self.flying() {
            self.last_active_us = self.last_active_us.max(t_us);
        }
        let new_flight = cue == Cue::MissionStart && was_done && self.open == Some(Kind::Flight);
        let mut step = if new_flight {
            self.open = None;
            let mut s = self.advance(t_us, true);
            s.close = true;
            s
        } else {
            self.advance(t_us, starts)
        };
        step.write = self.open.is_some();
        step
    }

    /// Time passes without a frame (closes a flight whose tail is over).
    pub fn on_tick(&mut self, t_us: u64) -> Step {
        self.advance(t_us, false)
    }

    /// The process is ending: close whatever is open.
    pub fn on_end(&mut self) -> Step {
        Step { close: self.open.take().is_some(), open: None, write: false }
    }

    fn advance(&mut self, t_us: u64, starts: bool) -> Step {
        let mut step = Step::default();
        match self.open {
            Some(Kind::Flight) => {
                let over = !self.flying() && t_us.saturating_sub(self.last_active_us) > self.policy.tail_us;
                if over && !starts {
                    step.close = true;
                    self.open = None;
                }
            }
            Some(Kind::Idle) if starts => {
                step.close = true;
                self.open = None;
            }
            _ => {}
        }
        if self.open.is_none() {
            let kind = if starts {
                Some(Kind::Flight)
            } else if self.policy.idle {
                Some(Kind::Idle)
            } else {
                None
            };
            if let Some(k) = kind {
                step.open = Some(k);
                self.open = Some(k);
            }
        }
        step
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const S: u64 = 1_000_000;

    fn pol(idle: bool) -> Policy {
        Policy { idle, tail_us: 3 * S, ..Policy::default() }
    }

    #[test]
    fn idle_traffic_opens_nothing_and_is_not_written() {
        let mut t = Tracker::new(pol(false));
        for i in 0..100 {
            let s = t.on_frame(i * S / 10, if i % 10 == 0 { Cue::VehicleArmed(false) } else { Cue::None });
            assert_eq!(s, Step::default(), "frame {i}");
        }
        assert_eq!(t.on_tick(20 * S), Step::default());
        assert_eq!(t.open(), None);
    }

    #[test]
    fn a_flight_runs_from_mission_start_to_disarm_plus_the_tail() {
        let mut t = Tracker::new(pol(false));
        assert!(!t.on_frame(S, Cue::None).write);
        let s = t.on_frame(2 * S, Cue::MissionStart);
        assert_eq!(s, Step { close: false, open: Some(Kind::Flight), write: true });
        assert!(t.on_frame(3 * S, Cue::VehicleArmed(true)).write);
        // Armed for 30 s with no further cue: the flight stays open however long.
        assert!(t.on_frame(30 * S, Cue::None).write);
        assert_eq!(t.on_tick(32 * S), Step::default());
        assert!(t.on_frame(33 * S, Cue::VehicleArmed(false)).write);
        // The tail: 3 s from the disarm.
        let s = t.on_frame(35 * S + 9 * S / 10, Cue::None);
        assert!(s.write && !s.close, "{s:?}");
        let s = t.on_tick(36 * S + S / 2);
        assert!(s.close, "{s:?}");
        assert!(!t.on_frame(37 * S, Cue::None).write);
        assert_eq!(t.open(), None);
    }

    #[test]
    fn companion_commands_alone_keep_a_flight_open_and_a_new_start_in_the_tail_continues_it() {
        let mut t = Tracker::new(pol(false));
        assert_eq!(t.on_frame(S, Cue::Commanding).open, Some(Kind::Flight));
        for i in 1..50 {
            let s = t.on_frame(S + i * S / 10, Cue::Commanding);
            assert!(s.write && !s.close && s.open.is_none());
        }
        // Commands stop; 2 s later (in the tail) a new MISSION_START: same flight.
        let s = t.on_frame(8 * S, Cue::MissionStart);
        assert!(s.write && !s.close && s.open.is_none(), "{s:?}");
        assert!(t.on_tick(12 * S).close);
    }

    #[test]
    fn with_idle_logging_idle_segments_alternate_with_flights() {
        let mut t = Tracker::new(pol(true));
        assert_eq!(t.on_frame(S, Cue::None), Step { close: false, open: Some(Kind::Idle), write: true });
        assert_eq!(t.on_frame(2 * S, Cue::MissionStart), Step { close: true, open: Some(Kind::Flight), write: true });
        assert!(t.on_frame(3 * S, Cue::CompanionFlying(true)).write);
        assert!(t.on_frame(9 * S, Cue::CompanionFlying(false)).write);
        assert_eq!(t.on_frame(13 * S, Cue::None), Step { close: true, open: Some(Kind::Idle), write: true });
        assert_eq!(t.on_end(), Step { close: true, open: None, write: false });
    }

    #[test]
    fn a_completed_mission_ends_the_flight_while_the_vehicle_holds_and_the_next_start_opens_another() {
        let mut t = Tracker::new(pol(false));
        assert_eq!(t.on_frame(S, Cue::MissionStart).open, Some(Kind::Flight));
        assert!(t.on_frame(S + S / 10, Cue::Commanding).write);
        assert!(t.on_frame(2 * S, Cue::VehicleArmed(true)).write);
        assert!(t.on_frame(2 * S, Cue::CompanionFlying(true)).write);
        assert!(t.on_frame(21 * S, Cue::MissionEnd).write);
        // Holding in the air after the mission: armed heartbeats and commands, but no flight.
        let s = t.on_frame(22 * S, Cue::VehicleArmed(true));
        assert!(s.write && !s.close);
        assert!(t.on_frame(23 * S, Cue::Commanding).write, "in the tail");
        let s = t.on_frame(24 * S + 1, Cue::Commanding);
        assert!(s.close && !s.write && s.open.is_none(), "{s:?}");
        assert!(!t.on_frame(25 * S, Cue::CompanionFlying(true)).write);
        // The next mission: a new flight.
        assert_eq!(t.on_frame(26 * S, Cue::MissionStart), Step { close: false, open: Some(Kind::Flight), write: true });
        assert!(t.on_frame(47 * S, Cue::MissionEnd).write);
        // A start inside the tail of a completed mission: close that flight, open the next.
        assert_eq!(t.on_frame(48 * S, Cue::MissionStart), Step { close: true, open: Some(Kind::Flight), write: true });
        // An abort to Hold (no mission end): the flight stays open while the vehicle holds.
        assert!(t.on_frame(60 * S, Cue::None).write);
        assert!(!t.on_tick(100 * S).close);
    }

    #[test]
    fn cues_come_from_real_frames() {
        use ccdrl_mav::messages::heartbeat;
        use mavlink::dialects::common::{MavSeverity, MavState};
        use mavlink::MavHeader;
        let h = |comp| MavHeader { system_id: 1, component_id: comp, sequence: 0 };
        let f = codec::encode(h(1), &heartbeat(true, true, MavState::MAV_STATE_ACTIVE, 0), None);
        assert_eq!(cue_of(f.as_slice()), Cue::VehicleArmed(true));
        let f = codec::encode(h(191), &heartbeat(false, false, MavState::MAV_STATE_ACTIVE, 1), None);
        assert_eq!(cue_of(f.as_slice()), Cue::CompanionFlying(true));
        let f = codec::encode(h(191), &ccdrl_mav::command_msg::actuator_controls(1, &[0.5; 8], true, true), None);
        assert_eq!(cue_of(f.as_slice()), Cue::Commanding);
        let f = codec::encode(h(191), &ccdrl_mav::command_msg::actuator_controls(1, &[0.0; 8], false, true), None);
        assert_eq!(cue_of(f.as_slice()), Cue::None);
        let say = |comp, t: &str| {
            codec::encode(h(comp), &ccdrl_mav::messages::statustext(MavSeverity::MAV_SEVERITY_INFO, t), None)
        };
        assert_eq!(cue_of(say(191, "mission hover started: pid, 5.0s").as_slice()), Cue::MissionStart);
        assert_eq!(cue_of(say(191, "mission complete at t=5.0s (50 steps)").as_slice()), Cue::MissionEnd);
        assert_eq!(cue_of(say(1, "mission complete at t=5.0s").as_slice()), Cue::None);
        assert_eq!(cue_of(say(191, "arms extending").as_slice()), Cue::None);
        assert_eq!(cue_of(&[0xFD, 3, 0]), Cue::None);
    }
}
