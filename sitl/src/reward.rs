//! The reward of eq. 11 / 20b with the coefficients of Table II.
use crate::observation::OBS_DIM;
use serde::{Deserialize, Serialize};

/// Reward coefficients (Table II). Norms are Euclidean; u is in rad/s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RewardParams {
    /// c_x~, trajectory error (0.4).
    pub c_pos: f64,
    /// c_varpi, attitude angle (0.02).
    pub c_att: f64,
    /// c_x~', velocity error (0.03).
    pub c_vel: f64,
    /// c_varpi', attitude rate (0.05).
    pub c_rate: f64,
    /// c_u, control input (1e-4).
    pub c_u: f64,
    /// c_e, terminal trajectory error (10).
    pub c_terminal: f64,
    /// r_c, crash penalty (-150).
    pub crash_penalty: f64,
    /// r_t, survival reward (1).
    pub survival: f64,
    /// D, crash distance, m (5).
    pub crash_distance: f64,
}

impl Default for RewardParams {
    fn default() -> Self {
        RewardParams {
            c_pos: 0.4,
            c_att: 0.02,
            c_vel: 0.03,
            c_rate: 0.05,
            c_u: 1e-4,
            c_terminal: 10.0,
            crash_penalty: -150.0,
            survival: 1.0,
            crash_distance: 5.0,
        }
    }
}

fn norm3(s: &[f64]) -> f64 {
    (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt()
}

/// How a step ended, for the reward's case split (eq. 20b).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepKind {
    /// k < T_f.
    Running,
    /// |x~| > D before the time limit: add r_c.
    Crash,
    /// k = T_e: add -c_e |x~|.
    Final,
}

impl StepKind {
    /// The case of a step that `crashed` (beyond D, or into the ground), or else is the `last`.
    pub fn of(crashed: bool, last: bool) -> Self {
        if crashed {
            StepKind::Crash
        } else if last {
            StepKind::Final
        } else {
            StepKind::Running
        }
    }
}

impl RewardParams {
    /// r_{s,u} of eq. 20b: the weighted norms of the observation `s` (taken after the step) and
    /// the applied rotor speeds `u` (rad/s).
    pub fn running_cost(&self, s: &[f64; OBS_DIM], u: &[f64; 4]) -> f64 {
        let un = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2] + u[3] * u[3]).sqrt();
        self.c_pos * norm3(&s[0..3])
            + self.c_att * norm3(&s[3..6])
            + self.c_vel * norm3(&s[6..9])
            + self.c_rate * norm3(&s[9..12])
            + self.c_u * un
    }

    /// True when the position error exceeds the crash distance D (eq. 12), or is not finite.
    pub fn is_crash(&self, s: &[f64; OBS_DIM]) -> bool {
        let e = norm3(&s[0..3]);
        e.is_nan() || e > self.crash_distance
    }

    /// The reward of one step (eq. 20b).
    pub fn reward(&self, s: &[f64; OBS_DIM], u: &[f64; 4], kind: StepKind) -> f64 {
        let base = -self.running_cost(s, u) + self.survival;
        match kind {
            StepKind::Running => base,
            StepKind::Crash => base + self.crash_penalty,
            StepKind::Final => base - self.c_terminal * norm3(&s[0..3]),
        }
    }
}
