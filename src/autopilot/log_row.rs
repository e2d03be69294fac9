//! One row of the per-step flight log: what a control step measured, tracked and commanded.
//! The in-process flight (the true state) and the autopilot (the measured state) build it the
//! same way ([`LogRow::new`]).
use ccdrl_sitl::frames::euler_zyx;
use ccdrl_sitl::trajectory::RefPoint;
use ccdrl_sitl::{Command, State};

/// One control step of a flight: time, state, reference, actions, arm lengths, reward.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogRow {
    /// Start of the control interval, s.
    pub t: f64,
    /// Position (m), velocity (m/s) world ENU; Euler angles (rad); body rates FLU (rad/s).
    pub p: [f64; 3],
    pub v: [f64; 3],
    pub euler: [f64; 3],
    pub w: [f64; 3],
    /// Reference position and velocity.
    pub p_ref: [f64; 3],
    pub v_ref: [f64; 3],
    /// Commanded rotor speeds, rad/s.
    pub rotors: [f64; 4],
    /// Actual arm lengths at the start of the interval, m.
    pub arms: [f64; 4],
    /// Arm setpoints, m.
    pub arm_sp: [f64; 4],
    /// Reward of this step (eq. 20b).
    pub reward: f64,
    /// The state's age when flown on, s (0 in the in-process flight's true-state log).
    pub state_age: f64,
    /// The TIMESYNC clock offset (vehicle - companion), s; NaN when not known.
    pub clock_offset: f64,
}

impl LogRow {
    /// The row of a step starting at `t` in state `s` with arm lengths `arms`, tracking `r`
    /// with command `cmd`; `reward` NaN until known.
    pub fn new(t: f64, s: &State, r: &RefPoint, cmd: &Command, arms: [f64; 4], reward: f64) -> Self {
        LogRow {
            t,
            p: s.p.into(),
            v: s.v.into(),
            euler: euler_zyx(&s.q),
            w: s.w.into(),
            p_ref: r.p.into(),
            v_ref: r.v.into(),
            rotors: cmd.rotors,
            arms,
            arm_sp: cmd.arm_setpoints,
            reward,
            state_age: 0.0,
            clock_offset: f64::NAN,
        }
    }

    /// The row with the state's age `age` (s) and the clock offset (s, if known).
    pub fn timed(self, age: f64, offset: Option<f64>) -> Self {
        LogRow { state_age: age, clock_offset: offset.unwrap_or(f64::NAN), ..self }
    }
}
