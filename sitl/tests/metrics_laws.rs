//! The flight report's figures by their definitions (MODEL.md "Flight metrics"): the per-motor
//! power P_i = (1/T) integral (n_i / 100)^2 dt, the tilt of the body z axis, the first time the
//! vehicle is level, the height lost, and which endings count as crashes.
//!
//! Written against the mutants cargo-mutants left alive in `metrics.rs` (docs/reliability.md):
//! `is_crash -> true`, `word -> ""`, the operators of the power integral and `tilt -> 0.0`
//! each make one of these tests fail (checked by making each change by hand once).
use ccdrl_sitl::metrics::{tilt, FlightEnd, MetricsRecorder, LEVEL_TILT};
use ccdrl_sitl::reward::RewardParams;
use ccdrl_sitl::state::State;
use ccdrl_sitl::vehicle::Vehicle;
use ccdrl_sitl::world::{Footprint, World};
use ccdrl_sitl::VehicleParams;
use nalgebra::{UnitQuaternion, Vector3};

const ALL: [FlightEnd; 6] = [
    FlightEnd::Running,
    FlightEnd::Completed,
    FlightEnd::Landed,
    FlightEnd::CrashDistance,
    FlightEnd::CrashGround,
    FlightEnd::CrashNonFinite,
];

fn recorder() -> MetricsRecorder {
    MetricsRecorder::new(RewardParams::default(), World::default(), Footprint { r_prop: 0.05, hub_radius: 0.05 }, 0.0)
}

fn vehicle() -> Vehicle {
    Vehicle::new(VehicleParams::paper(), State::at_rest(Vector3::new(0.0, 0.0, 1.0)), [0.15; 4])
}

#[test]
fn exactly_the_three_crash_endings_are_crashes_and_only_running_is_not_over() {
    let crash: Vec<bool> = ALL.iter().map(|e| e.is_crash()).collect();
    assert_eq!(crash, [false, false, false, true, true, true]);
    let over: Vec<bool> = ALL.iter().map(|e| e.is_over()).collect();
    assert_eq!(over, [false, true, true, true, true, true]);
}

#[test]
fn every_ending_has_its_own_word_that_fits_a_statustext() {
    let words: Vec<&str> = ALL.iter().map(|e| e.word()).collect();
    for (i, w) in words.iter().enumerate() {
        assert!(!w.is_empty() && w.len() <= 30, "{w:?}");
        assert!(!words[..i].contains(w), "{w:?} twice");
    }
    // The words ground stations and tests match on ("flight over: completed", "crash").
    assert_eq!(FlightEnd::Completed.word(), "completed");
    assert!(ALL.iter().all(|e| e.is_crash() == e.word().starts_with("crash")));
}

#[test]
fn the_power_is_the_time_mean_of_the_squared_rotor_speed_in_hundreds() {
    let mut m = recorder();
    let mut v = vehicle();
    m.start_at(&v);
    let dt = 0.002;
    // 0.5 s at one set of speeds, then 1.5 s at another: the mean weights them 1 : 3.
    for k in 1..=1000 {
        v.rotors = if k <= 250 { [300.0, 400.0, 500.0, 0.0] } else { [100.0, 200.0, 700.0, 600.0] };
        v.t = k as f64 * dt;
        m.physics_step(&v);
    }
    let r = m.report();
    assert!((r.duration - 2.0).abs() < 1e-9, "{}", r.duration);
    let want = [(9.0 + 3.0) / 4.0, (16.0 + 3.0 * 4.0) / 4.0, (25.0 + 3.0 * 49.0) / 4.0, (3.0 * 36.0) / 4.0];
    for (i, (got, want)) in r.power.iter().zip(want).enumerate() {
        assert!((got - want).abs() < 1e-9, "motor {i}: {got} vs {want}");
    }
}

#[test]
fn the_tilt_is_the_angle_of_the_body_z_axis_from_the_vertical() {
    for deg in [0.0f64, 5.0, 30.0, 90.0, 135.0, 179.0] {
        let a = deg.to_radians();
        for axis in [Vector3::x_axis(), Vector3::y_axis()] {
            let q = UnitQuaternion::from_axis_angle(&axis, a);
            assert!((tilt(&q) - a).abs() < 1e-9, "{deg} deg about {axis:?}: {}", tilt(&q));
        }
        // A yaw on top changes nothing.
        let q = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 1.0)
            * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), a);
        assert!((tilt(&q) - a).abs() < 1e-9);
    }
}

#[test]
fn the_time_to_level_is_the_first_step_tilted_less_than_ten_degrees_and_slow() {
    let mut m = recorder();
    let mut v = vehicle();
    v.state.q = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.5);
    m.start_at(&v);
    let dt = 0.002;
    // Tilt falls linearly from 0.5 rad by 0.001 rad a step; level below LEVEL_TILT (0.1745 rad),
    // but the body rate is 0.6 rad/s (too fast) until step 400.
    let mut want = None;
    for k in 1..=500 {
        let a = 0.5 - 0.001 * k as f64;
        v.state.q = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), a);
        v.state.w = Vector3::new(if k < 400 { 0.6 } else { 0.1 }, 0.0, 0.0);
        v.t = k as f64 * dt;
        m.physics_step(&v);
        if want.is_none() && a < LEVEL_TILT && k >= 400 {
            want = Some(k as f64 * dt);
        }
    }
    let got = m.report().time_to_level.expect("level");
    assert!((got - want.unwrap()).abs() < 1e-9, "{got} vs {want:?}");
}

#[test]
fn the_height_lost_is_the_start_height_less_the_lowest_height() {
    let mut m = recorder();
    let mut v = vehicle();
    m.start_at(&v);
    for (k, z) in [0.8, 0.3, 0.6, 1.4].into_iter().enumerate() {
        v.state.p.z = z;
        v.t = (k + 1) as f64 * 0.002;
        m.physics_step(&v);
    }
    assert!((m.report().height_lost - 0.7).abs() < 1e-12, "{}", m.report().height_lost);
}

/// A wall contact counts once however many physics steps it lasts: 3 steps in the wall, 2 clear
/// of it and 3 in again are 2 collisions, each reported at its first step. Seen to fail with the
/// `!` of `!self.colliding` deleted in `MetricsRecorder::physics_step` (the second mutation
/// sample's): the contacts' later steps are counted instead.
#[test]
fn a_wall_contact_counts_once_however_long_it_lasts() {
    use ccdrl_sitl::metrics::WorldEvent;
    use ccdrl_sitl::world::Channel;
    let world = World { channels: vec![Channel::paper(0.0)] };
    let mut m = MetricsRecorder::new(RewardParams::default(), world, Footprint { r_prop: 0.05, hub_radius: 0.05 }, 0.0);
    let mut v = vehicle();
    m.start_at(&v);
    let (wall, clear) = (Vector3::new(0.0, 0.2, -0.5), Vector3::new(2.0, 0.0, 1.0));
    let path = [wall, wall, wall, clear, clear, wall, wall, wall];
    let mut began = Vec::new();
    for (k, p) in path.into_iter().enumerate() {
        v.state.p = p;
        v.t = (k + 1) as f64 * 0.002;
        began.push(m.physics_step(&v) == Some(WorldEvent::Collision));
    }
    assert_eq!(began, [true, false, false, false, false, true, false, false]);
    let r = m.report();
    assert_eq!(r.collisions, 2);
    assert!(r.min_clearance.is_some_and(|c| c < 0.0), "{:?}", r.min_clearance);
}

/// RMSE and the maximum error are over the position error's Euclidean norm, per control step
/// (MODEL.md "Flight metrics"), and the reward is the sum of the steps' eq. 20b rewards. Every
/// axis nonzero, so no term can hide. (Seen to fail with the norm's `obs[0] * obs[0]` as
/// `obs[0] + obs[0]`, the third sample's survivor.)
#[test]
fn rmse_and_the_maximum_error_are_over_the_position_errors_norm() {
    let mut m = recorder();
    let rw = RewardParams::default();
    let mut errs = vec![];
    let mut total = 0.0;
    for (k, e) in [[0.03, -0.04, 0.12], [-0.02, 0.06, -0.03], [0.1, 0.02, 0.05]].iter().enumerate() {
        let mut obs = [0.0; ccdrl_sitl::observation::OBS_DIM];
        obs[..3].copy_from_slice(e);
        obs[6] = 0.1;
        let u = [380.0, 370.0, 375.0, 372.0];
        let (r, end) = m.control_step(&obs, &u, k == 2, false);
        assert_eq!(end, if k == 2 { FlightEnd::Completed } else { FlightEnd::Running });
        let kind = ccdrl_sitl::reward::StepKind::of(false, k == 2);
        assert_eq!(r, rw.reward(&obs, &u, kind), "step {k}");
        total += r;
        errs.push((e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt());
    }
    let rep = m.report();
    let rmse = (errs.iter().map(|e| e * e).sum::<f64>() / 3.0).sqrt();
    assert!((rep.rmse - rmse).abs() < 1e-15, "{} vs {rmse}", rep.rmse);
    assert!((rep.max_error - 0.13).abs() < 1e-15, "{}", rep.max_error);
    assert_eq!((rep.reward, rep.steps), (total, 3));
}
