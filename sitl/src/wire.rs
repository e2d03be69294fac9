//! The vehicle state's f32 quantisation exactly as it crosses MAVLink (MAVLINK.md): ODOMETRY in
//! LOCAL_NED / BODY_FRD and ACTUATOR_OUTPUT_STATUS (the command's way back is
//! [`crate::command_wire`]). The SITL encoder, the service decoder and the in-process flight all
//! go through these functions, so a flight over MAVLink and an in-process flight with
//! quantisation are the same computation.
use crate::controller::{Ages, Measurement};
use crate::frames::{enu_to_ned, flu_to_frd, frd_to_flu, ned_to_enu, quat_enu_to_ned, quat_from_wxyz, quat_ned_to_enu};
use crate::state::State;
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
