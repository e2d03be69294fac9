//! The ENU/FLU <-> NED/FRD conversion round-trips and its signs match MAVROS on hand-made
//! cases (x_ned = y_enu, y_ned = x_enu, z_ned = -z_enu; body y, z negated; yaw_ned = pi/2 - yaw_enu).
use ccdrl_sitl::controller::Measurement;
use ccdrl_sitl::frames::*;
use ccdrl_sitl::{wire, State};
use nalgebra::{UnitQuaternion, Vector3};
use std::f64::consts::FRAC_PI_2;

#[test]
fn positions_and_body_vectors_map_as_mavros() {
    assert_eq!(enu_to_ned(&Vector3::new(1.0, 2.0, 3.0)), Vector3::new(2.0, 1.0, -3.0));
    assert_eq!(ned_to_enu(&Vector3::new(2.0, 1.0, -3.0)), Vector3::new(1.0, 2.0, 3.0));
    assert_eq!(flu_to_frd(&Vector3::new(0.1, 0.2, 0.3)), Vector3::new(0.1, -0.2, -0.3));
    assert_eq!(frd_to_flu(&Vector3::new(0.1, -0.2, -0.3)), Vector3::new(0.1, 0.2, 0.3));
}

#[test]
fn facing_east_level_is_yaw_90_degrees_in_ned() {
    let q = quat_enu_to_ned(&UnitQuaternion::identity());
    let (r, p, y) = q.euler_angles();
    assert!(r.abs() < 1e-12 && p.abs() < 1e-12 && (y - FRAC_PI_2).abs() < 1e-12, "{r} {p} {y}");
    // Facing north in ENU (yaw +90 deg) is yaw 0 in NED.
    let q = quat_enu_to_ned(&quat_from_euler(0.0, 0.0, FRAC_PI_2));
    assert!(q.euler_angles().2.abs() < 1e-12);
}

#[test]
fn yaw_becomes_half_pi_minus_yaw_and_roll_pitch_keep_their_sense() {
    for &(roll, pitch, yaw) in &[(0.0, 0.0, 0.3), (0.2, 0.0, 0.0), (0.0, 0.25, 0.0), (0.1, -0.2, 1.0)] {
        let (rn, pn, yn) = quat_enu_to_ned(&quat_from_euler(roll, pitch, yaw)).euler_angles();
        assert!((wrap_pi(yn - (FRAC_PI_2 - yaw))).abs() < 1e-12, "yaw {yaw}: got {yn}");
        // Roll is the same physical rotation about the forward axis (right wing down in both);
        // FLU pitch is nose-down positive, FRD pitch nose-up positive: pitch_frd = -pitch_flu.
        assert!((rn - roll).abs() < 1e-12, "roll {roll}: got {rn}");
        assert!((pn + pitch).abs() < 1e-12, "pitch {pitch}: got {pn}");
    }
}

#[test]
fn a_nose_down_pitch_points_the_body_x_axis_down_in_both_frames() {
    // ENU/FLU: positive pitch about body y (left) tips the nose down (x toward -z).
    let q = quat_from_euler(0.0, 0.3, 0.0);
    assert!((q * Vector3::x()).z < 0.0);
    // NED/FRD: the same attitude has body x pointing down, i.e. +z_ned, which is pitch < 0 in FRD.
    let qn = quat_enu_to_ned(&q);
    assert!((qn * Vector3::x()).z > 0.0);
}

#[test]
fn attitudes_round_trip() {
    for &(r, p, y) in &[(0.3, -0.4, 2.0), (-1.2, 0.8, -3.0), (0.0, 0.0, 0.0)] {
        let q = quat_from_euler(r, p, y);
        let back = quat_ned_to_enu(&quat_enu_to_ned(&q));
        assert!(back.angle_to(&q) < 1e-12);
    }
}

#[test]
fn the_wire_encoding_round_trips_to_f32_precision() {
    let m = Measurement {
        t: 12.3,
        state: State {
            p: Vector3::new(0.7, -0.1, -0.5),
            v: Vector3::new(0.4, 0.05, -0.2),
            q: quat_from_euler(0.1, -0.05, 0.2),
            w: Vector3::new(0.3, -0.2, 0.1),
        },
        arms: [0.25, 0.15, 0.2, 0.18],
        rotors: [370.0, 380.0, 360.0, 390.0],
        ages: Default::default(),
    };
    let w = wire::encode_state(&m);
    assert_eq!(w.time_usec, 12_300_000);
    assert_eq!(w.pos_ned, [-0.1f32, 0.7, 0.5]);
    let back = wire::decode_state(&w).unwrap();
    assert!((back.state.p - m.state.p).norm() < 1e-6);
    assert!((back.state.v - m.state.v).norm() < 1e-6);
    assert!(back.state.q.angle_to(&m.state.q) < 1e-6);
    assert!((back.state.w - m.state.w).norm() < 1e-6);
    // Quantising twice changes nothing more: the wire values are a fixed point.
    let again = wire::quantise_state(&back);
    assert!((again.state.p - back.state.p).norm() < 1e-9);
}

#[test]
fn nan_on_the_wire_is_rejected() {
    let m = Measurement {
        t: 0.0,
        state: State::at_rest(Vector3::zeros()),
        arms: [0.15; 4],
        rotors: [0.0; 4],
        ages: Default::default(),
    };
    let mut w = wire::encode_state(&m);
    w.vel_frd[1] = f32::NAN;
    assert!(wire::decode_state(&w).is_none());
    let mut w = wire::encode_state(&m);
    w.q_ned = [0.0; 4];
    assert!(wire::decode_state(&w).is_none());
}
