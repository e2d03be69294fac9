//! The prediction of a late state estimate to the time its command acts (MODEL.md "Latency"):
//! the believed vehicle (the controller's profile), started from the estimate at the time it
//! was taken, integrated one physics step at a time with the command that was acting in each
//! step, up to the actuation time: a Smith predictor at physics-step resolution for any age (the
//! whole-step one in [`crate::compensate`] covers the stamped-on-arrival latency d = 0, 1, 2).
//!
//! The rotor speeds at the estimate's time come from the rotor feedback: the newest report taken
//! at or before it, carried to it by the first-order response n' = (c - n)/tau under the commands
//! acting meanwhile (for ideal motors, the command acting then).
use crate::controller::Measurement;
use crate::params::VehicleParams;
use crate::state::State;
use crate::vehicle::{Command, Vehicle};
use std::collections::VecDeque;

/// Commands and rotor reports kept, newest last: 0.4 s of 0.1 s control steps and some margin.
pub const KEPT: usize = 8;

/// What the predictor remembers: the commands sent (from when each acts) and the rotor reports.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct History {
    commands: VecDeque<(f64, Command)>,
    reports: VecDeque<(f64, [f64; 4])>,
}

impl History {
    /// Nothing remembered.
    pub fn new() -> Self {
        History { commands: VecDeque::with_capacity(KEPT + 1), reports: VecDeque::with_capacity(KEPT + 1) }
    }

    /// Forgets everything (a new flight).
    pub fn clear(&mut self) {
        self.commands.clear();
        self.reports.clear();
    }

    /// `cmd` acts from time `t` on.
    pub fn sent(&mut self, t: f64, cmd: Command) {
        push(&mut self.commands, (t, cmd));
    }

    /// The rotors were at `rotors` at time `t` (a report's own time stamp).
    pub fn reported(&mut self, t: f64, rotors: [f64; 4]) {
        if self.reports.back().is_some_and(|(t0, _)| *t0 >= t) {
            return; // the same report again, or an older one
        }
        push(&mut self.reports, (t, rotors));
    }

    /// The command acting at time `t` (`None` before the first one remembered).
    pub fn command_at(&self, t: f64) -> Option<&Command> {
        self.commands.iter().rev().find(|(t0, _)| *t0 <= t + 1e-9).map(|(_, c)| c)
    }

    /// The rotor speeds at time `t` for motor lag `tau` (s; 0 = ideal motors), from the newest
    /// report at or before `t` (or the oldest one), carried to `t` under the commands.
    pub fn rotors_at(&self, t: f64, tau: f64) -> Option<[f64; 4]> {
        if tau <= 0.0 {
            if let Some(c) = self.command_at(t) {
                return Some(c.rotors);
            }
        }
        let (t0, n0) = *self.reports.iter().rev().find(|(t0, _)| *t0 <= t + 1e-9).or(self.reports.front())?;
        let mut n = n0;
        let mut from = t0;
        // Every command switch between the report and `t`, then `t` itself.
        let switches = self.commands.iter().map(|(s, _)| *s).filter(|s| *s > t0 && *s < t);
        for to in switches.chain(std::iter::once(t)) {
            if to <= from {
                continue;
            }
            if let Some(c) = self.command_at(from) {
                let e = (-(to - from) / tau).exp();
                n = std::array::from_fn(|i| c.rotors[i] + (n[i] - c.rotors[i]) * e);
            }
            from = to;
        }
        Some(n)
    }
}

fn push<T>(q: &mut VecDeque<T>, x: T) {
    if q.len() == KEPT {
        q.pop_front();
    }
    q.push_back(x);
}

/// The believed vehicle `params` from the estimate `m` (its state taken at `m.t - m.ages.state`,
/// arm lengths as measured) to the time `to`, one physics step at a time with the commands of
/// `h` (before the first remembered command, the rotors are held). Motor lag `tau` is the
/// believed one (0: ideal motors). Returns the predicted vehicle at `to`.
pub fn predict(params: &VehicleParams, m: &Measurement, to: f64, h: &History, tau: f64) -> Vehicle {
    let from = m.t - m.ages.state;
    let p = VehicleParams { motor_tau: tau, ..*params };
    let mut v = Vehicle::new(p, m.state, m.arms);
    v.rotors = h.rotors_at(from, tau).unwrap_or(m.rotors);
    let dt = params.physics_dt;
    let steps = ((to - from) / dt).round().max(0.0) as usize;
    for k in 0..steps {
        let mid = from + (k as f64 + 0.5) * dt;
        let cmd = h.command_at(mid).copied().unwrap_or(Command { rotors: v.rotors, arm_setpoints: v.arms });
        v.substep(&cmd, dt);
    }
    v
}

/// The state of `m` predicted to `to` ([`predict`]).
pub fn predict_state(params: &VehicleParams, m: &Measurement, to: f64, h: &History, tau: f64) -> State {
    predict(params, m, to, h, tau).state
}

/// The measurement `m` seen at time `at` on its clock (the time its command will act, MAVLINK.md
/// "Time"): its signals keep their time stamps (`m.t - age`), so each age grows by `at - m.t`
/// (never below 0). [`predict`] then carries the state to `at`.
pub fn restamped(m: &Measurement, at: f64) -> Measurement {
    let age = |a: f64| (at - (m.t - a)).max(0.0);
    Measurement {
        t: at,
        ages: crate::controller::Ages { state: age(m.ages.state), feedback: age(m.ages.feedback) },
        ..*m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rotor_speeds_follow_the_first_order_response_between_reports() {
        let mut h = History::new();
        let c = |n: f64| Command { rotors: [n; 4], arm_setpoints: [0.15; 4] };
        h.sent(0.0, c(400.0));
        h.sent(0.1, c(500.0));
        h.reported(0.05, [380.0; 4]);
        assert_eq!(h.rotors_at(0.12, 0.0), Some([500.0; 4]), "ideal motors: the command");
        let tau = 0.06;
        let at_switch = 400.0 + (380.0 - 400.0) * (-0.05f64 / tau).exp();
        let want = 500.0 + (at_switch - 500.0) * (-0.02f64 / tau).exp();
        let got = h.rotors_at(0.12, tau).unwrap()[0];
        assert!((got - want).abs() < 1e-9, "{got} vs {want}");
    }
}
