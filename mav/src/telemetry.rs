//! The vehicle's state messages of MAVLINK.md (ODOMETRY, ACTUATOR_OUTPUT_STATUS, the
//! LOCAL_POSITION_NED + ATTITUDE_QUATERNION fallback, the TIMESYNC that stamps them), built from
//! and read back into [`ccdrl_sitl::wire::WireState`], so the SITL encoder and the service decoder
//! use the same quantisation as the in-process flight. The command's message, the other
//! direction, is [`crate::command_msg`].
use mavlink::dialects::common::*;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use ccdrl_sitl::wire::WireState;

/// ODOMETRY (331): position, attitude, body velocity and body rates (LOCAL_NED / BODY_FRD).
pub fn odometry(w: &WireState) -> MavMessage {
    MavMessage::ODOMETRY(ODOMETRY_DATA {
        time_usec: w.state_usec,
        x: w.pos_ned[0],
        y: w.pos_ned[1],
        z: w.pos_ned[2],
        q: w.q_ned,
        vx: w.vel_frd[0],
        vy: w.vel_frd[1],
        vz: w.vel_frd[2],
        rollspeed: w.rates_frd[0],
        pitchspeed: w.rates_frd[1],
        yawspeed: w.rates_frd[2],
        pose_covariance: nan21(),
        velocity_covariance: nan21(),
        frame_id: MavFrame::MAV_FRAME_LOCAL_NED,
        child_frame_id: MavFrame::MAV_FRAME_BODY_FRD,
    })
}

fn nan21() -> [f32; 21] {
    // "If unknown, assign NaN value to first element in the array."
    let mut c = [0.0; 21];
    c[0] = f32::NAN;
    c
}

/// ACTUATOR_OUTPUT_STATUS: actuator[0..4] rotor speeds (rad/s), [4..8] arm lengths (m).
pub fn actuator_status(w: &WireState) -> MavMessage {
    let mut actuator = [0.0f32; 32];
    actuator[..4].copy_from_slice(&w.rotors);
    actuator[4..8].copy_from_slice(&w.arms);
    MavMessage::ACTUATOR_OUTPUT_STATUS(ACTUATOR_OUTPUT_STATUS_DATA { time_usec: w.feedback_usec, active: 8, actuator })
}

/// TIMESYNC (111) request (tc1 = 0) carrying the sender's clock `now_us` in ts1 (ns), as PX4's
/// TIMESYNC stream sends them: published by the vehicle just before each ODOMETRY, so the
/// companion knows the vehicle's clock at publication (in lockstep, the step's time).
pub fn timesync_request(now_us: u64) -> MavMessage {
    MavMessage::TIMESYNC(TIMESYNC_DATA { tc1: 0, ts1: (now_us as i64).saturating_mul(1000) })
}

/// The answer to a TIMESYNC request `req` (tc1 = 0), as PX4 gives it: tc1 = own clock `now_ns`,
/// ts1 echoed. `None` for a message that is not a request (an answer, tc1 != 0).
pub fn timesync_reply(req: &TIMESYNC_DATA, now_ns: i64) -> Option<MavMessage> {
    (req.tc1 == 0).then_some(MavMessage::TIMESYNC(TIMESYNC_DATA { tc1: now_ns, ts1: req.ts1 }))
}

/// World-frame NED velocity of a wire state (for LOCAL_POSITION_NED).
fn vel_ned(w: &WireState) -> [f32; 3] {
    let q = quat(&w.q_ned).unwrap_or_else(UnitQuaternion::identity);
    let v = q * Vector3::new(w.vel_frd[0] as f64, w.vel_frd[1] as f64, w.vel_frd[2] as f64);
    [v.x as f32, v.y as f32, v.z as f32]
}

fn quat(q: &[f32; 4]) -> Option<UnitQuaternion<f64>> {
    let q = Quaternion::new(q[0] as f64, q[1] as f64, q[2] as f64, q[3] as f64);
    let n = q.norm();
    (n.is_finite() && n > 1e-6).then(|| UnitQuaternion::from_quaternion(q))
}

/// LOCAL_POSITION_NED (ground stations show it).
pub fn local_position(w: &WireState) -> MavMessage {
    let v = vel_ned(w);
    MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
        time_boot_ms: (w.state_usec / 1000) as u32,
        x: w.pos_ned[0],
        y: w.pos_ned[1],
        z: w.pos_ned[2],
        vx: v[0],
        vy: v[1],
        vz: v[2],
    })
}

/// ATTITUDE_QUATERNION (ground stations show it).
pub fn attitude(w: &WireState) -> MavMessage {
    MavMessage::ATTITUDE_QUATERNION(ATTITUDE_QUATERNION_DATA {
        time_boot_ms: (w.state_usec / 1000) as u32,
        q1: w.q_ned[0],
        q2: w.q_ned[1],
        q3: w.q_ned[2],
        q4: w.q_ned[3],
        rollspeed: w.rates_frd[0],
        pitchspeed: w.rates_frd[1],
        yawspeed: w.rates_frd[2],
    })
}

/// The oldest state the sensing model makes (its latencies are at most 0.5 s), µs.
pub const MAX_STATE_AGE_US: u64 = 500_000;

/// Reassembles wire states from the state messages, whichever the vehicle sends:
/// ODOMETRY (+ ACTUATOR_OUTPUT_STATUS), or LOCAL_POSITION_NED + ATTITUDE_QUATERNION for
/// autopilots without ODOMETRY. Actuator feedback is the latest ACTUATOR_OUTPUT_STATUS. The
/// state's publication time (`time_usec`) is the ts1 of the vehicle's TIMESYNC request sent just
/// before it when that is not older than the state's own stamp, else the stamp (an autopilot
/// that does not send them: the state is taken as immediate).
#[derive(Debug, Default, Clone)]
pub struct StateAssembler {
    feedback_usec: u64,
    vehicle_now_us: Option<u64>,
    rotors: Option<[f32; 4]>,
    arms: Option<[f32; 4]>,
    seen_odometry: bool,
    lpn: Option<LOCAL_POSITION_NED_DATA>,
    att: Option<ATTITUDE_QUATERNION_DATA>,
}

impl StateAssembler {
    /// Feeds one message; returns a complete wire state when this message completes one.
    /// A state is complete once actuator feedback has been seen.
    pub fn feed(&mut self, msg: &MavMessage) -> Option<WireState> {
        match msg {
            MavMessage::ACTUATOR_OUTPUT_STATUS(a) => {
                let mut r = [0.0; 4];
                let mut l = [0.0; 4];
                r.copy_from_slice(&a.actuator[..4]);
                l.copy_from_slice(&a.actuator[4..8]);
                self.rotors = Some(r);
                self.arms = Some(l);
                self.feedback_usec = a.time_usec;
                None
            }
            MavMessage::TIMESYNC(t) if t.tc1 == 0 && t.ts1 >= 0 => {
                self.vehicle_now_us = Some((t.ts1 / 1000) as u64);
                None
            }
            MavMessage::ODOMETRY(o) => {
                self.seen_odometry = true;
                let ok =
                    o.frame_id == MavFrame::MAV_FRAME_LOCAL_NED && o.child_frame_id == MavFrame::MAV_FRAME_BODY_FRD;
                let (rotors, arms) = (self.rotors?, self.arms?);
                Some(WireState {
                    time_usec: self.now_at(o.time_usec),
                    state_usec: o.time_usec,
                    feedback_usec: self.feedback_usec,
                    pos_ned: [o.x, o.y, o.z],
                    // A frame we do not understand is reported as invalid (NaN) state.
                    q_ned: if ok { o.q } else { [f32::NAN; 4] },
                    vel_frd: [o.vx, o.vy, o.vz],
                    rates_frd: [o.rollspeed, o.pitchspeed, o.yawspeed],
                    rotors,
                    arms,
                })
            }
            MavMessage::LOCAL_POSITION_NED(p) if !self.seen_odometry => {
                self.lpn = Some(p.clone());
                self.pair()
            }
            MavMessage::ATTITUDE_QUATERNION(a) if !self.seen_odometry => {
                self.att = Some(a.clone());
                self.pair()
            }
            _ => None,
        }
    }

    /// The publication time of a state stamped `stamp` (see the type's docs).
    /// The publication time of a state stamped `stamp`: the vehicle's last TIMESYNC request if it
    /// is at most [`MAX_STATE_AGE_US`] newer than the stamp, else the stamp. A request on another
    /// clock (a ground station's TIMESYNC, which carries its wall clock and may reach this link
    /// through the vehicle) would otherwise make every state look years old.
    fn now_at(&self, stamp: u64) -> u64 {
        match self.vehicle_now_us {
            Some(n) if n >= stamp && n - stamp <= MAX_STATE_AGE_US => n,
            _ => stamp,
        }
    }

    fn pair(&mut self) -> Option<WireState> {
        let (p, a) = (self.lpn.clone()?, self.att.clone()?);
        if p.time_boot_ms != a.time_boot_ms {
            return None;
        }
        let (rotors, arms) = (self.rotors?, self.arms?);
        self.lpn = None;
        self.att = None;
        let q_ned = [a.q1, a.q2, a.q3, a.q4];
        let v = match quat(&q_ned) {
            Some(q) => q.inverse() * Vector3::new(p.vx as f64, p.vy as f64, p.vz as f64),
            None => Vector3::repeat(f64::NAN),
        };
        let stamp = p.time_boot_ms as u64 * 1000;
        Some(WireState {
            time_usec: self.now_at(stamp),
            state_usec: stamp,
            feedback_usec: self.feedback_usec,
            pos_ned: [p.x, p.y, p.z],
            q_ned,
            vel_frd: [v.x as f32, v.y as f32, v.z as f32],
            rates_frd: [a.rollspeed, a.pitchspeed, a.yawspeed],
            rotors,
            arms,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ws() -> WireState {
        let q = UnitQuaternion::from_euler_angles(0.1, -0.2, 0.3);
        WireState {
            time_usec: 1_200_000,
            state_usec: 1_200_000,
            feedback_usec: 1_200_000,
            pos_ned: [1.0, -2.0, -0.5],
            q_ned: [q.w as f32, q.i as f32, q.j as f32, q.k as f32],
            vel_frd: [0.5, 0.25, -0.125],
            rates_frd: [0.01, 0.02, 0.03],
            rotors: [300.0, 310.0, 320.0, 330.0],
            arms: [0.15, 0.2, 0.25, 0.15],
        }
    }

    #[test]
    fn odometry_and_actuator_status_reassemble_the_wire_state_bit_for_bit() {
        let mut a = StateAssembler::default();
        assert_eq!(a.feed(&odometry(&ws())), None, "no actuator feedback yet");
        assert_eq!(a.feed(&actuator_status(&ws())), None);
        assert_eq!(a.feed(&odometry(&ws())), Some(ws()));
    }

    #[test]
    fn local_position_and_attitude_alone_give_a_state_close_to_odometry() {
        let mut a = StateAssembler::default();
        a.feed(&actuator_status(&ws()));
        a.feed(&local_position(&ws()));
        let got = a.feed(&attitude(&ws())).expect("a pair completes a state");
        assert_eq!((got.pos_ned, got.q_ned, got.time_usec), (ws().pos_ned, ws().q_ned, ws().time_usec));
        for i in 0..3 {
            assert!((got.vel_frd[i] - ws().vel_frd[i]).abs() < 1e-6);
        }
    }
}
