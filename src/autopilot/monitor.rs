//! Validity checks on each incoming vehicle state (the failsafes): non-finite values
//! or a degenerate attitude, a forward jump of the state time beyond FS_TJUMP, and time going
//! back (a restarted vehicle). Pure: the autopilot decides what to say and do.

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

    /// Checks a state stamped `time_usec` that decoded (`valid`) or did not; `max_jump` in s.
    pub fn check(&mut self, valid: bool, time_usec: u64, max_jump: f64) -> Verdict {
        if !valid {
            let first = self.fault.is_none();
            self.fault = Some(Fault::Invalid);
            return Verdict::Invalid { first };
        }
        let recovered = self.fault.take().map(|_| "invalid state");
        let prev = self.last_us.replace(time_usec);
        if let Some(prev) = prev {
            let (from, to) = (prev as f64 * 1e-6, time_usec as f64 * 1e-6);
            if time_usec < prev {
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

    #[test]
    fn a_nan_state_is_refused_once_loudly_then_quietly_and_recovery_is_reported() {
        let mut m = Monitor::default();
        assert_eq!(m.check(true, 0, 0.5), Verdict::Ok);
        assert_eq!(m.check(false, 100_000, 0.5), Verdict::Invalid { first: true });
        assert_eq!(m.check(false, 100_000, 0.5), Verdict::Invalid { first: false });
        assert_eq!(m.check(true, 200_000, 0.5), Verdict::Recovered("invalid state"));
    }

    #[test]
    fn a_forward_jump_is_skipped_and_the_next_consistent_state_is_used() {
        let mut m = Monitor::default();
        m.check(true, 0, 0.5);
        assert!(matches!(m.check(true, 2_000_000, 0.5), Verdict::Jumped { .. }));
        assert_eq!(m.check(true, 2_100_000, 0.5), Verdict::Ok);
    }

    #[test]
    fn time_going_back_means_a_restart() {
        let mut m = Monitor::default();
        m.check(true, 5_000_000, 0.5);
        assert!(matches!(m.check(true, 0, 0.5), Verdict::Restarted { .. }));
    }
}
