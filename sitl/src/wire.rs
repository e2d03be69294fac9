//! The f32 quantisation of state and commands exactly as they cross MAVLink (MAVLINK.md):
//! ODOMETRY in LOCAL_NED / BODY_FRD, ACTUATOR_OUTPUT_STATUS, HIL_ACTUATOR_CONTROLS. The SITL
//! encoder, the service decoder and the in-process flight all go through these functions, so a
//! flight over MAVLink and an in-process flight with quantisation are the same computation.
use crate::controller::{Ages, Measurement};
use crate::frames::{enu_to_ned, flu_to_frd, frd_to_flu, ned_to_enu, quat_enu_to_ned, quat_from_wxyz, quat_ned_to_enu};
use crate::params::VehicleParams;
use crate::state::State;
use crate::vehicle::Command;
use nalgebra::{UnitQuaternion, Vector3};

/// The vehicle state as carried on the wire.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WireState {
    /// The vehicle's clock when it published the state, µs (lockstep: the step's time, which the
    /// HIL_ACTUATOR_CONTROLS answering it echoes; sent as the TIMESYNC request's ts1).
    pub time_usec: u64,
    /// When the state estimate was taken, µs (ODOMETRY.time_usec; MODEL.md "Latency").
    pub state_usec: u64,
    /// When the rotor speeds and arm lengths were taken, µs (ACTUATOR_OUTPUT_STATUS.time_usec).
    pub feedback_usec: u64,
    /// Position, LOCAL_NED, m.
    pub pos_ned: [f32; 3],
    /// Attitude FRD -> NED as (w, x, y, z).
    pub q_ned: [f32; 4],
    /// Velocity in the child frame BODY_FRD, m/s (MAVLink ODOMETRY convention).
    pub vel_frd: [f32; 3],
    /// Body rates FRD, rad/s.
    pub rates_frd: [f32; 3],
    /// Actual rotor speeds, rad/s (ACTUATOR_OUTPUT_STATUS actuator[0..3]).
    pub rotors: [f32; 4],
    /// Actual arm lengths, m (ACTUATOR_OUTPUT_STATUS actuator[4..7]).
    pub arms: [f32; 4],
}

fn f32x3(v: &Vector3<f64>) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

fn f64x3(v: &[f32; 3]) -> Vector3<f64> {
    Vector3::new(v[0] as f64, v[1] as f64, v[2] as f64)
}

/// Time in µs on the wire, rounded to the nearest microsecond.
pub fn time_to_usec(t: f64) -> u64 {
    (t.max(0.0) * 1e6).round() as u64
}

/// Encodes a measurement (ENU/FLU, f64) for the wire.
pub fn encode_state(m: &Measurement) -> WireState {
    let s = &m.state;
    let q = quat_enu_to_ned(&s.q);
    let v_body = s.q.inverse() * s.v;
    WireState {
        time_usec: time_to_usec(m.t),
        state_usec: time_to_usec(m.t - m.ages.state),
        feedback_usec: time_to_usec(m.t - m.ages.feedback),
        pos_ned: f32x3(&enu_to_ned(&s.p)),
        q_ned: [q.w as f32, q.i as f32, q.j as f32, q.k as f32],
        vel_frd: f32x3(&flu_to_frd(&v_body)),
        rates_frd: f32x3(&flu_to_frd(&s.w)),
        rotors: m.rotors.map(|x| x as f32),
        arms: m.arms.map(|x| x as f32),
    }
}

/// Decodes a wire state back to a measurement. `None` if a value is not finite or the
/// quaternion has (near) zero norm.
pub fn decode_state(w: &WireState) -> Option<Measurement> {
    let all = w.pos_ned.iter().chain(&w.q_ned).chain(&w.vel_frd).chain(&w.rates_frd).chain(&w.rotors).chain(&w.arms);
    if all.clone().any(|x| !x.is_finite()) {
        return None;
    }
    let [qw, qx, qy, qz] = w.q_ned.map(|x| x as f64);
    let q_ned: UnitQuaternion<f64> = quat_from_wxyz(qw, qx, qy, qz)?;
    let q = quat_ned_to_enu(&q_ned);
    let v_body = frd_to_flu(&f64x3(&w.vel_frd));
    Some(Measurement {
        t: w.time_usec as f64 * 1e-6,
        state: State { p: ned_to_enu(&f64x3(&w.pos_ned)), v: q * v_body, q, w: frd_to_flu(&f64x3(&w.rates_frd)) },
        rotors: w.rotors.map(|x| x as f64),
        arms: w.arms.map(|x| x as f64),
        ages: Ages { state: age_s(w.time_usec, w.state_usec), feedback: age_s(w.time_usec, w.feedback_usec) },
    })
}

/// How long before `now_us` a signal stamped `stamp_us` was taken, s (0 for a stamp ahead of it).
fn age_s(now_us: u64, stamp_us: u64) -> f64 {
    now_us.saturating_sub(stamp_us) as f64 * 1e-6
}

impl WireState {
    /// The same state published at `now_us` on another clock (every stamp moved with it, the
    /// ages kept): the SITL's vehicle clock, which may run offset from its simulated time.
    pub fn rebased(mut self, now_us: u64) -> Self {
        let (s, f) = (
            self.time_usec - self.state_usec.min(self.time_usec),
            self.time_usec - self.feedback_usec.min(self.time_usec),
        );
        self.time_usec = now_us;
        self.state_usec = now_us.saturating_sub(s);
        self.feedback_usec = now_us.saturating_sub(f);
        self
    }
}

/// A measurement after a round trip through the wire encoding.
pub fn quantise_state(m: &Measurement) -> Measurement {
    decode_state(&encode_state(m)).unwrap_or(*m)
}

/// HIL_ACTUATOR_CONTROLS.controls[0..8]: rotors n_i / n_max in [0, 1], arm setpoints mapped
/// linearly from [l_min, l_max] to [-1, 1]. Non-finite inputs become 0 rotor speed / l_min... they
/// never reach the wire: every value is clamped into range.
pub fn encode_command(c: &Command, p: &VehicleParams) -> [f32; 8] {
    let mut out = [0.0f32; 8];
    for i in 0..4 {
        let n = c.rotors[i] / p.n_max;
        out[i] = if n.is_finite() { n.clamp(0.0, 1.0) as f32 } else { 0.0 };
        let a = 2.0 * (c.arm_setpoints[i] - p.l_min) / (p.l_max - p.l_min) - 1.0;
        out[4 + i] = if a.is_finite() { a.clamp(-1.0, 1.0) as f32 } else { -1.0 };
    }
    out
}

/// Every control is finite, rotors in [0, 1] and arms in [-1, 1] (MAVLINK.md), the eight of
/// HIL_ACTUATOR_CONTROLS (false when fewer are given).
pub fn controls_in_range(c: &[f32]) -> bool {
    c.len() >= 8
        && c[..4].iter().all(|x| x.is_finite() && (0.0..=1.0).contains(x))
        && c[4..8].iter().all(|x| x.is_finite() && (-1.0..=1.0).contains(x))
}

/// Decodes HIL_ACTUATOR_CONTROLS.controls back to a command. `None` if a value is not finite
/// or outside its range ([`controls_in_range`]).
pub fn decode_command(controls: &[f32], p: &VehicleParams) -> Option<Command> {
    if !controls_in_range(controls) {
        return None;
    }
    let mut rotors = [0.0; 4];
    let mut arms = [0.0; 4];
    for i in 0..4 {
        let (n, a) = (controls[i] as f64, controls[4 + i] as f64);
        rotors[i] = n * p.n_max;
        arms[i] = p.l_min + (a + 1.0) / 2.0 * (p.l_max - p.l_min);
    }
    Some(Command { rotors, arm_setpoints: arms })
}

/// A command after a round trip through the wire encoding.
pub fn quantise_command(c: &Command, p: &VehicleParams) -> Command {
    decode_command(&encode_command(c, p), p).unwrap_or(*c)
}
