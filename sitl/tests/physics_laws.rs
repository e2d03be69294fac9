//! Physical laws hold in the integrator: with no thrust and no gravity the world-frame angular
//! momentum R J omega is conserved (also while the arms move, by the J' omega term) and so is
//! the rotational energy with fixed arms, both to 1e-9 relative; halving the physics step
//! changes a 20 s closed-loop flight by less than 1e-4 m.
use ccdrl_sitl::controller::{Controller, Measurement};
use ccdrl_sitl::pid::{GeometricPid, PidGains};
use ccdrl_sitl::trajectory::Reference;
use ccdrl_sitl::{Command, State, Vehicle, VehicleParams};
use nalgebra::{UnitQuaternion, Vector3};

fn free_vehicle(arms: [f64; 4]) -> Vehicle {
    let p = VehicleParams { gravity: 0.0, ..VehicleParams::paper() };
    let s = State {
        p: Vector3::zeros(),
        v: Vector3::new(0.3, -0.2, 0.1),
        q: UnitQuaternion::from_euler_angles(0.2, -0.3, 0.5),
        w: Vector3::new(1.2, -0.7, 0.4),
    };
    Vehicle::new(p, s, arms)
}

fn momentum(v: &Vehicle) -> Vector3<f64> {
    v.state.q * (v.mass_props().inertia * v.state.w)
}

fn energy(v: &Vehicle) -> f64 {
    0.5 * v.state.w.dot(&(v.mass_props().inertia * v.state.w)) + 0.5 * v.params.mass * v.state.v.norm_squared()
}

#[test]
fn free_flight_conserves_angular_momentum_and_energy() {
    let arms = [0.25, 0.15, 0.2, 0.17];
    let mut v = free_vehicle(arms);
    let (h0, e0) = (momentum(&v), energy(&v));
    let cmd = Command { rotors: [0.0; 4], arm_setpoints: arms };
    for _ in 0..50 {
        v.step(&cmd);
    }
    let dh = (momentum(&v) - h0).norm() / h0.norm();
    let de = (energy(&v) - e0).abs() / e0;
    assert!(dh < 1e-9, "angular momentum drift {dh:e}");
    assert!(de < 1e-9, "energy drift {de:e}");
    assert!((v.state.q.norm() - 1.0).abs() < 1e-12);
}

#[test]
fn free_flight_with_moving_arms_conserves_angular_momentum() {
    let mut v = free_vehicle([0.15; 4]);
    let h0 = momentum(&v);
    // Arms move at the 0.1 m/s limit for the whole window (they reach 0.25 at t = 1 s).
    let cmd = Command { rotors: [0.0; 4], arm_setpoints: [0.25, 0.25, 0.2, 0.25] };
    for _ in 0..9 {
        v.step(&cmd);
    }
    assert!(v.arms[0] > 0.23 && v.arms[0] < 0.25, "arms should still be moving, at {:?}", v.arms);
    let dh = (momentum(&v) - h0).norm() / h0.norm();
    assert!(dh < 1e-9, "angular momentum drift {dh:e}");
}

fn flight(physics_dt: f64) -> Vec<Vector3<f64>> {
    let p = VehicleParams { physics_dt, ..VehicleParams::paper() };
    let reference = Reference::figure8();
    let mut v = Vehicle::new(p, State::at_rest(reference.sample(0.0).p), [0.15; 4]);
    let mut pid = GeometricPid::new(p, PidGains::default());
    let mut out = vec![];
    for k in 0..200 {
        let t = k as f64 * p.control_dt;
        let m = Measurement { t, state: v.state, arms: v.arms, rotors: v.rotors, ages: Default::default() };
        let rotors = pid.update(&m, &reference.sample(t));
        // Arms expand and retract during the flight, so the moving-mass terms are exercised.
        let sp = if ((t / 4.0) as usize).is_multiple_of(2) { [0.25, 0.2, 0.15, 0.22] } else { [0.15; 4] };
        v.step(&Command { rotors, arm_setpoints: sp });
        out.push(v.state.p);
    }
    out
}

#[test]
fn halving_the_physics_step_changes_a_20_s_flight_by_less_than_0_1_mm() {
    let a = flight(2e-3);
    let b = flight(1e-3);
    let worst = a.iter().zip(&b).map(|(x, y)| (x - y).norm()).fold(0.0, f64::max);
    eprintln!("largest difference over 20 s: {worst:e} m");
    assert!(worst < 1e-4, "difference {worst} m");
}
