//! Laws of the geometric controller on SE(3) (issue 19): its attitude loop on SO(3) takes a
//! tilted vehicle at rest back to level with the error function Psi (Lee et al. 2010)
//! decreasing at every control tick, in a lag-free plant (torque applied exactly, held for the
//! 0.1 s interval); and its position integral removes the height error a 10 % mass error leaves
//! when the thrust-effectiveness estimate is held at 1, within a stated time.
use ccdrl_sitl::controller::{Controller, Measurement};
use ccdrl_sitl::geometric::so3::{self, AttitudeLoop};
use ccdrl_sitl::geometric::{Geometric, GeometricGains};
use ccdrl_sitl::mass::{hub_inertia, mass_props};
use ccdrl_sitl::trajectory::Reference;
use ccdrl_sitl::{Command, State, Vehicle, VehicleParams};
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

/// The attitude loop of the default gains for the paper vehicle, and its inertia at l_min.
fn attitude_loop(p: &VehicleParams) -> (AttitudeLoop, Matrix3<f64>) {
    let c = Geometric::new(*p, GeometricGains::default(), true);
    let j = mass_props(p, &hub_inertia(p), &[p.l_min; 4]).inertia;
    (*c.attitude(), j)
}

/// Rigid-body rotation J w' = M - w x J w, q' = q (0, w) / 2 under a torque held for `dt`, in
/// 1 ms RK4 steps: the lag-free plant.
fn rotate(j: &Matrix3<f64>, m: &Vector3<f64>, q: &mut UnitQuaternion<f64>, w: &mut Vector3<f64>, dt: f64) {
    let ji = j.try_inverse().expect("inertia is invertible");
    let f = |w: &Vector3<f64>| ji * (m - w.cross(&(j * w)));
    let h = 1e-3;
    for _ in 0..(dt / h).round() as usize {
        let k1 = f(w);
        let k2 = f(&(*w + k1 * (h / 2.0)));
        let k3 = f(&(*w + k2 * (h / 2.0)));
        let k4 = f(&(*w + k3 * h));
        let w_mid = *w + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 12.0);
        *q *= UnitQuaternion::from_scaled_axis(w_mid * h);
        *w += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
    }
}

/// Flies the attitude loop `att` from rest at a 0.8 rad tilt about a skew axis toward level
/// in the lag-free plant for `ticks` control intervals: Psi after each.
fn settle(p: &VehicleParams, mut att: AttitudeLoop, j: &Matrix3<f64>, ticks: usize) -> Vec<f64> {
    let mut q = UnitQuaternion::from_scaled_axis(Vector3::new(0.6, -0.5, 0.3).normalize() * 0.8);
    let mut w = Vector3::zeros();
    let rd = Rotation3::identity();
    (0..ticks)
        .map(|_| {
            let r = q.to_rotation_matrix();
            let (e_r, e_w) = so3::errors(&r, &rd, &w, &Vector3::zeros());
            let m = so3::moment(j, &att.alpha(&e_r, &e_w), &w, &r, &rd, &Vector3::zeros());
            att.integrate(&e_r, p.control_dt, [false; 3]);
            rotate(j, &m, &mut q, &mut w, p.control_dt);
            so3::psi(&q.to_rotation_matrix(), &rd)
        })
        .collect()
}

/// From rest at a 0.8 rad tilt (Psi 0.30), the proportional-derivative part of the attitude law
/// (the integral's bound at 0) brings Psi down at every tick, to below 1e-9 within 3 s. With the
/// integral on (the defaults), Psi falls to 2.8e-4 at 0.4 s, then the integral, charged on the
/// way, overshoots (Psi peaks at 3.7e-3, about 5 degrees, at 0.7 s) and decays with the 1 s
/// integral pole: Psi stays below 5e-3 from 0.4 s on and is below 1e-6 at 5 s (measured 6.5e-7),
/// not monotonic, so only that is asserted. Seen to fail by flipping the sign of e_R in
/// `so3::errors` (Psi grows at the first tick).
#[test]
fn from_rest_at_a_tilt_the_attitude_error_function_decreases_at_every_tick() {
    let p = VehicleParams::paper();
    let (att, j) = attitude_loop(&p);
    let pd = settle(&p, AttitudeLoop { i_limit: 0.0, ..att }, &j, 30);
    let start = 1.0 - 0.8f64.cos();
    for (k, w) in std::iter::once(&start).chain(&pd).collect::<Vec<_>>().windows(2).enumerate() {
        assert!(w[1] < w[0] || *w[0] < 1e-12, "tick {}: Psi {} >= {}", k + 1, w[1], w[0]);
    }
    assert!(pd[29] < 1e-9, "PD: Psi {} at 3 s", pd[29]);
    let pid = settle(&p, att, &j, 50);
    let peak = pid[3..].iter().fold(0.0f64, |a, &b| a.max(b));
    assert!(peak < 5e-3 && pid[49] < 1e-6, "PID: Psi peaks at {peak} from 0.4 s, {} at 5 s", pid[49]);
}

/// Hovers `c` on `plant` at the origin from a level rest for `secs`; returns the height error
/// (m) at each tick.
fn hover(c: &mut Geometric, plant: VehicleParams, secs: f64) -> Vec<f64> {
    let arms = [plant.l_min; 4];
    let mut v = Vehicle::new(plant, State::at_rest(Vector3::zeros()), arms);
    v.rotors = ccdrl_sitl::hover_speeds(&plant, &arms);
    c.reset();
    let r = Reference::Hover { position: [0.0; 3] };
    (0..(secs / plant.control_dt).round() as usize)
        .map(|_| {
            let m = Measurement { t: v.t, state: v.state, arms: v.arms, rotors: v.rotors, ages: Default::default() };
            let u = c.update(&m, &r.sample(v.t));
            v.step(&Command { rotors: u, arm_setpoints: arms });
            v.state.p.z
        })
        .collect()
}

/// Body mass +10 %, the thrust-effectiveness estimate held at 1 (`ht_slew` 0), so only the
/// position integral can answer the missing thrust: the vehicle sags up to 11 cm, then the height
/// error is below 1 cm from 8 s on (measured: from 7.0 s) and below 2 mm at 15 s (0.2 mm), while
/// with the integral's bound at 0 it stays 12.9 cm low at 15 s (the PD's steady error). Seen to
/// fail with `ki` set to 0 in `AxisGains` of the force loop (`ForceLoop::new`): the error stays
/// at 12.9 cm.
#[test]
fn the_position_integral_removes_a_mass_error_within_eight_seconds() {
    let p = VehicleParams::paper();
    let mut plant = p;
    let tips = 4.0 * p.m_tip;
    plant.mass = (p.mass - tips) * 1.1 + tips;
    let g = GeometricGains { ht_slew: 0.0, ..GeometricGains::default() };
    let with = hover(&mut Geometric::new(p, g, true), plant, 15.0);
    let without = hover(&mut Geometric::new(p, GeometricGains { i_limit: 0.0, ..g }, true), plant, 15.0);
    let worst_after = with[79..].iter().fold(0.0f64, |a, z| a.max(z.abs()));
    let settled = with.iter().rposition(|z| z.abs() >= 0.01).map_or(0, |k| k + 1);
    eprintln!("below 1 cm from tick {settled}");
    eprintln!("worst after 8 s {worst_after:.4} m, at 15 s {:.4} m; no integral {:.4} m", with[149], without[149]);
    assert!(worst_after < 0.01, "height error after 8 s: {worst_after}");
    assert!(with[149].abs() < 0.002, "at 15 s: {}", with[149]);
    assert!(without[149] < -0.03, "without the integral the vehicle sags: {}", without[149]);
}
