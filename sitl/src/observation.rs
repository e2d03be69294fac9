//! THE observation builders. [`observe`] is the paper's 12-dim error state (eq. 6); the reward,
//! the crash test and the metrics score it on the true state. [`PolicyInput`] builds what a
//! policy sees, for each [`ObsVariant`]: the training environment, the in-process flight and
//! the MAVLink service all call it, and a policy file names its variant.
use crate::controller::Measurement;
use crate::frames::{euler_rates, euler_zyx};
use crate::state::State;
use crate::trajectory::RefPoint;
use serde::{Deserialize, Serialize};

/// Length of the paper's observation vector (eq. 6).
pub const OBS_DIM: usize = 12;
/// Width of the policy input buffer: the widest variant. Narrower variants are zero-padded, and
/// their networks hold zero weights on the padding, so padding never changes an action.
pub const OBS_MAX: usize = 20;

/// s = [p - p_ref, (phi, theta, psi), v - v_ref, (phi', theta', psi')] (eq. 6, MODEL.md):
/// world ENU errors in m and m/s, ZYX Euler angles wrapped to [-pi, pi], Euler rates in rad/s.
pub fn observe(state: &State, r: &RefPoint) -> [f64; OBS_DIM] {
    let e = euler_zyx(&state.q);
    let er = euler_rates(&e, &state.w);
    let dp = state.p - r.p;
    let dv = state.v - r.v;
    [dp.x, dp.y, dp.z, e[0], e[1], e[2], dv.x, dv.y, dv.z, er[0], er[1], er[2]]
}

/// What a policy observes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObsVariant {
    /// The paper's 12-dim error state (eq. 6), for Table IV.
    #[default]
    Paper12,
    /// eq. 6, then the measured rotor speeds / n_max (4; the service has them from
    /// ACTUATOR_OUTPUT_STATUS) and the policy's previous command / n_max (4): the motor state
    /// and the action history that a lagging or delayed plant hides from eq. 6 (Learning to Fly).
    Rotors20,
    /// eq. 6, then the reference acceleration the companion hands over (3, world ENU, m/s^2):
    /// the trajectory's, in the frame where the companion's disturbance estimate is part of
    /// gravity, as the errors are (issue 21, [`crate::gravity_frame::GravityFrame::reference`]):
    /// the feedforward the classical controllers get.
    Ff15,
}

impl ObsVariant {
    /// Number of meaningful inputs (the rest of [`OBS_MAX`] is zero).
    pub const fn dim(self) -> usize {
        match self {
            ObsVariant::Paper12 => OBS_DIM,
            ObsVariant::Rotors20 => OBS_DIM + 8,
            ObsVariant::Ff15 => OBS_DIM + 3,
        }
    }

    /// The name written in policy files and configs.
    pub const fn name(self) -> &'static str {
        match self {
            ObsVariant::Paper12 => "paper12",
            ObsVariant::Rotors20 => "rotors20",
            ObsVariant::Ff15 => "ff15",
        }
    }

    /// The variant of a name, if known.
    pub fn parse(s: &str) -> Option<Self> {
        [ObsVariant::Paper12, ObsVariant::Rotors20, ObsVariant::Ff15].into_iter().find(|v| v.name() == s)
    }
}

/// The one builder of a policy's input, with the memory a variant needs (the previous command).
/// Start each flight with [`PolicyInput::reset`] and tell it every command with
/// [`PolicyInput::sent`]. Before the first command the previous command is the measured rotor
/// speeds (the same rule in training and in flight).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PolicyInput {
    variant: ObsVariant,
    n_max: f64,
    last: Option<[f64; 4]>,
}

impl PolicyInput {
    /// A builder for `variant`; rotor speeds are scaled by `n_max` (rad/s).
    pub fn new(variant: ObsVariant, n_max: f64) -> Self {
        PolicyInput { variant, n_max, last: None }
    }

    /// The variant built.
    pub fn variant(&self) -> ObsVariant {
        self.variant
    }

    /// Forgets the previous command (a new flight or episode).
    pub fn reset(&mut self) {
        self.last = None;
    }

    /// Records the rotor command (rad/s) just sent.
    pub fn sent(&mut self, u: &[f64; 4]) {
        self.last = Some(*u);
    }

    /// The input for measurement `m` against reference point `r`.
    pub fn build(&self, m: &Measurement, r: &RefPoint) -> [f64; OBS_MAX] {
        let mut x = [0.0; OBS_MAX];
        x[..OBS_DIM].copy_from_slice(&observe(&m.state, r));
        match self.variant {
            ObsVariant::Paper12 => {}
            ObsVariant::Rotors20 => {
                let last = self.last.unwrap_or(m.rotors);
                for i in 0..4 {
                    x[OBS_DIM + i] = m.rotors[i] / self.n_max;
                    x[OBS_DIM + 4 + i] = last[i] / self.n_max;
                }
            }
            ObsVariant::Ff15 => x[OBS_DIM..OBS_DIM + 3].copy_from_slice(r.a.as_slice()),
        }
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    fn meas() -> Measurement {
        let mut s = State::at_rest(Vector3::new(1.0, 2.0, 3.0));
        s.v = Vector3::new(0.1, 0.2, 0.3);
        Measurement { t: 0.0, state: s, arms: [0.2; 4], rotors: [400.0, 410.0, 420.0, 430.0], ages: Default::default() }
    }

    #[test]
    fn paper12_is_eq6_and_zero_padded() {
        let m = meas();
        let r = crate::trajectory::Reference::figure8().sample(0.0);
        let x = PolicyInput::new(ObsVariant::Paper12, 1000.0).build(&m, &r);
        assert_eq!(&x[..OBS_DIM], &observe(&m.state, &r));
        assert!(x[OBS_DIM..].iter().all(|v| *v == 0.0));
    }

    #[test]
    fn rotors20_carries_measured_rotors_and_the_previous_command() {
        let m = meas();
        let r = crate::trajectory::Reference::figure8().sample(0.0);
        let mut b = PolicyInput::new(ObsVariant::Rotors20, 1000.0);
        let x = b.build(&m, &r);
        assert_eq!(&x[12..16], &[0.4, 0.41, 0.42, 0.43]);
        assert_eq!(&x[16..20], &[0.4, 0.41, 0.42, 0.43], "before any command: the measured speeds");
        b.sent(&[500.0, 600.0, 700.0, 800.0]);
        let x = b.build(&m, &r);
        assert_eq!(&x[16..20], &[0.5, 0.6, 0.7, 0.8]);
        b.reset();
        assert_eq!(&b.build(&m, &r)[16..20], &[0.4, 0.41, 0.42, 0.43]);
        assert_eq!(ObsVariant::parse("rotors20"), Some(ObsVariant::Rotors20));
        assert_eq!(ObsVariant::Rotors20.dim(), 20);
    }
}
