//! Validity checks on each incoming vehicle state (the failsafes): non-finite values
//! or a degenerate attitude, a forward jump of the state time beyond FS_TJUMP, and time going
//! back (a restarted vehicle). Pure: the control task decides what to say and do.
use ccdrl_sitl::wire::{self, WireState};

/// What is wrong right now.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fault {
    /// The last state was NaN / had a degenerate quaternion.
    Invalid,
}

/// The verdict on one state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Verdict {
    /// Use it.
    Ok,
    /// Use it; it ends a fault (named).
    Recovered(&'static str),
    /// Do not use it. `first` is true when this starts the fault (say so once).
    Invalid {
        /// First invalid state in a row.
        first: bool,
    },
    /// Time jumped forward by more than allowed: skip this state; the next consistent one is
    /// used again.
    Jumped {
        /// Previous time, s.
        from: f64,
        /// This time, s.
        to: f64,
    },
    /// Time went back: the vehicle restarted. Use it, but stop the mission.
    Restarted {
        /// Previous time, s.
        from: f64,
        /// This time, s.
        to: f64,
    },
}

/// The monitor's memory.
#[derive(Debug, Clone, Default)]
pub struct Monitor {
    last_us: Option<u64>,
    fault: Option<Fault>,
}

impl Monitor {
    /// The current fault, if any.
    pub fn fault(&self) -> Option<Fault> {
        self.fault
    }

    /// Checks `w`; `max_jump` in seconds.
    pub fn check(&mut self, w: &WireState, max_jump: f64) -> Verdict {
        if wire::decode_state(w).is_none() {
            let first = self.fault.is_none();
            self.fault = Some(Fault::Invalid);
            return Verdict::Invalid { first };
        }
        let recovered = self.fault.take().map(|_| "invalid state");
        let prev = self.last_us.replace(w.time_usec);
        if let Some(prev) = prev {
            let (from, to) = (prev as f64 * 1e-6, w.time_usec as f64 * 1e-6);
            if w.time_usec < prev {
                return Verdict::Restarted { from, to };
            }
            if to - from > max_jump {
                return Verdict::Jumped { from, to };
            }
        }
        recovered.map_or(Verdict::Ok, Verdict::Recovered)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ws(t_us: u64) -> WireState {
        WireState {
            time_usec: t_us,
            pos_ned: [0.0; 3],
            q_ned: [1.0, 0.0, 0.0, 0.0],
            vel_frd: [0.0; 3],
            rates_frd: [0.0; 3],
            rotors: [0.0; 4],
            arms: [0.15; 4],
        }
    }

    #[test]
    fn a_nan_state_is_refused_once_loudly_then_quietly_and_recovery_is_reported() {
        let mut m = Monitor::default();
        let mut bad = ws(100_000);
        bad.pos_ned[2] = f32::NAN;
        assert_eq!(m.check(&ws(0), 0.5), Verdict::Ok);
        assert_eq!(m.check(&bad, 0.5), Verdict::Invalid { first: true });
        assert_eq!(m.check(&bad, 0.5), Verdict::Invalid { first: false });
        assert_eq!(m.check(&ws(200_000), 0.5), Verdict::Recovered("invalid state"));
    }

    #[test]
    fn a_forward_jump_is_skipped_and_the_next_consistent_state_is_used() {
        let mut m = Monitor::default();
        m.check(&ws(0), 0.5);
        assert!(matches!(m.check(&ws(2_000_000), 0.5), Verdict::Jumped { .. }));
        assert_eq!(m.check(&ws(2_100_000), 0.5), Verdict::Ok);
    }

    #[test]
    fn time_going_back_means_a_restart() {
        let mut m = Monitor::default();
        m.check(&ws(5_000_000), 0.5);
        assert!(matches!(m.check(&ws(0), 0.5), Verdict::Restarted { .. }));
    }
}
