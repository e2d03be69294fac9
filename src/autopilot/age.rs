//! The age of the state the autopilot flies on (issue 20; MAVLINK.md "Time"). In real time,
//! once the companion's TIMESYNC with the vehicle has converged (the shell hands in the
//! [`ClockMap`]), each tick's state is seen at the time its command will act on the vehicle:
//! the tick's time on the vehicle clock plus [`PROCESSING_S`] and the one-way link time
//! ([`ClockMap::actuation_time`]), so its age includes the transport time and the controller
//! predicts it to that time ([`ccdrl_sitl::predict::restamped`]). In lockstep, and in real time
//! before convergence, the state keeps the age its stamps give (the vehicle's own publication
//! delay).
//!
//! FS_STATE_AGE: a state older than it is not flown on (no command for that tick); after
//! [`GRACE_TICKS`] such ticks in a row the autopilot stops commanding, as for a stale state
//! (FS_STATE_TMO: the vehicle's own failsafe takes over), and says the age; it resumes on a
//! state within the limit.
use ccdrl_sitl::controller::Measurement;
use ccdrl_sitl::predict::restamped;
use ccdrl_sitl::timesync::ClockMap;

/// Ticks in a row on a state older than FS_STATE_AGE before the autopilot stops commanding
/// (0.3 s at the 10 Hz control rate; in lockstep, the vehicle's republications of the state).
pub const GRACE_TICKS: u32 = 3;
/// The companion's processing from its tick to the command on the wire, s (an upper bound:
/// `ccdrl bench mavlink` measures the state-in to actuator-out p99 well under it).
pub const PROCESSING_S: f64 = 0.001;
/// The state's age is said again when it moved this far from the age last said, s.
pub const SAY_AGE_STEP: f64 = 0.02;
/// The clock offset is said again when it moved this far from the offset last said, s.
pub const SAY_OFFSET_STEP: f64 = 0.005;

/// What to do with a tick's state.
#[derive(Debug, Clone, PartialEq)]
pub enum Gate {
    /// Fly on it.
    Fly,
    /// Too old: no command this tick.
    Skip,
    /// Too old for the whole grace: stop commanding (the text says why).
    Trip(String),
    /// Within the limit again after a trip: fly on it (the text says so).
    Resume(String),
}

/// The clock map, the FS_STATE_AGE state and what was last said (see the module docs).
#[derive(Debug, Clone, Default)]
pub struct AgeWatch {
    clock: Option<ClockMap>,
    over: u32,
    tripped: bool,
    said: Option<(f64, Option<f64>)>,
}

impl AgeWatch {
    /// The converged TIMESYNC map (`None`: not converged, or lockstep).
    pub fn set_clock(&mut self, clock: Option<ClockMap>) {
        self.clock = clock;
    }

    /// The clock offset (vehicle - companion), s, if converged.
    pub fn offset(&self) -> Option<f64> {
        self.clock.map(|c| c.offset_s)
    }

    /// True while FS_STATE_AGE holds the commands back.
    pub fn tripped(&self) -> bool {
        self.tripped
    }

    /// Real time: `m` seen at the time a command computed at local time `now` (s, the clock
    /// the map is for) acts on the vehicle; `m` itself without a converged clock.
    pub fn at_actuation(&self, m: &Measurement, now: f64) -> Measurement {
        match self.clock {
            Some(c) => restamped(m, c.actuation_time(now, PROCESSING_S)),
            None => *m,
        }
    }

    /// The verdict on a tick's state of age `age` against FS_STATE_AGE `limit` (both s).
    pub fn gate(&mut self, age: f64, limit: f64) -> Gate {
        if age <= limit {
            self.over = 0;
            if std::mem::replace(&mut self.tripped, false) {
                return Gate::Resume(format!("state age {:.0} ms: commanding again", age * 1e3));
            }
            return Gate::Fly;
        }
        self.over = self.over.saturating_add(1);
        if self.over >= GRACE_TICKS && !self.tripped {
            self.tripped = true;
            return Gate::Trip(format!("state {:.0} ms old > FS_STATE_AGE {:.0}: no commands", age * 1e3, limit * 1e3));
        }
        Gate::Skip
    }

    /// A new mission: say the age and offset at its first tick.
    pub fn mission_started(&mut self) {
        self.said = None;
    }

    /// The STATUSTEXT on the state's age `age` (s) and the clock offset, at a mission's first
    /// tick and when either moved by more than its step ([`SAY_AGE_STEP`], [`SAY_OFFSET_STEP`])
    /// or the clock became known. Nothing while the age is 0 and no clock is known (lockstep
    /// on an immediate state: nothing to say).
    pub fn news(&mut self, age: f64) -> Option<String> {
        let off = self.offset();
        let moved = match self.said {
            None => age > 0.0 || off.is_some(),
            Some((a, o)) => {
                (age - a).abs() > SAY_AGE_STEP
                    || match (o, off) {
                        (Some(o), Some(n)) => (n - o).abs() > SAY_OFFSET_STEP,
                        (o, n) => o.is_some() != n.is_some(),
                    }
            }
        };
        if !moved {
            return None;
        }
        self.said = Some((age, off));
        // At most 50 characters (a STATUSTEXT).
        Some(match off {
            Some(o) => format!("state age {:.0} ms, clock offset {:+.1} ms", age * 1e3, o * 1e3),
            None => format!("state age {:.0} ms, clock offset unknown", age * 1e3),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Broken by tripping on the first over-age tick (no grace): the first assertion fails.
    #[test]
    fn an_old_state_is_skipped_then_trips_after_the_grace_and_resumes_when_fresh() {
        let mut w = AgeWatch::default();
        assert_eq!(w.gate(0.1, 0.25), Gate::Fly);
        for _ in 1..GRACE_TICKS {
            assert_eq!(w.gate(0.3, 0.25), Gate::Skip);
        }
        let Gate::Trip(text) = w.gate(0.3, 0.25) else { panic!("no trip") };
        assert_eq!(text, "state 300 ms old > FS_STATE_AGE 250: no commands");
        assert!(text.len() <= 50 && w.tripped());
        assert_eq!(w.gate(0.3, 0.25), Gate::Skip, "said once");
        assert!(matches!(w.gate(0.02, 0.25), Gate::Resume(_)));
        assert!(!w.tripped());
    }

    /// Broken by comparing the offset against the age step: the offset's 6 ms move is not said.
    #[test]
    fn age_and_offset_are_said_at_the_start_and_when_they_move_by_their_steps() {
        let mut w = AgeWatch::default();
        assert_eq!(w.news(0.0), None, "nothing to say on an immediate state without a clock");
        // A late state is said without a clock too (the second sample's `<` for `>` kept it quiet).
        let mut late = AgeWatch::default();
        assert_eq!(late.news(0.04).as_deref(), Some("state age 40 ms, clock offset unknown"));
        w.set_clock(Some(ClockMap { offset_s: 5.0, one_way_s: 1e-4 }));
        let t = w.news(0.03).unwrap();
        assert_eq!(t, "state age 30 ms, clock offset +5000.0 ms");
        assert!(t.len() <= 50);
        assert_eq!(w.news(0.045), None, "15 ms is within the age step");
        assert!(w.news(0.055).is_some(), "25 ms is not");
        w.set_clock(Some(ClockMap { offset_s: 5.006, one_way_s: 1e-4 }));
        assert!(w.news(0.055).is_some(), "the offset moved by 6 ms");
        w.mission_started();
        assert!(w.news(0.055).is_some(), "a new mission says it again");
    }

    /// A move of exactly a step is not news (0.02 and 0.005 are the steps' own doubles); the
    /// clock becoming known is. Broken by `>=` for the age step's `>`: the age's assertion fails.
    #[test]
    fn a_move_of_exactly_a_step_is_not_news_and_a_clock_becoming_known_is() {
        let mut w = AgeWatch::default();
        w.set_clock(Some(ClockMap { offset_s: 0.0, one_way_s: 1e-4 }));
        assert!(w.news(0.0).is_some(), "the first tick with a clock");
        assert_eq!(w.news(SAY_AGE_STEP), None, "the age moved by exactly its step");
        w.set_clock(Some(ClockMap { offset_s: SAY_OFFSET_STEP, one_way_s: 1e-4 }));
        assert_eq!(w.news(SAY_AGE_STEP), None, "the offset moved by exactly its step");
        let mut late = AgeWatch::default();
        assert!(late.news(0.04).is_some());
        assert_eq!(late.news(0.04), None, "no clock before or now: nothing moved");
        late.set_clock(Some(ClockMap { offset_s: -0.1, one_way_s: 1e-4 }));
        assert_eq!(late.news(0.04).as_deref(), Some("state age 40 ms, clock offset -100.0 ms"));
    }
}
