//! Laws of the cascade (issue 19): the thrust-effectiveness estimator converges to the thrust
//! error the plant really has (k_f and mass factors), within a stated time, while the vehicle
//! hovers; and the position integral's anti-windup holds while the tilt limit saturates.
use ccdrl_sitl::cascade::{Cascade, CascadeGains};
use ccdrl_sitl::controller::{Controller, Measurement};
use ccdrl_sitl::trajectory::Reference;
use ccdrl_sitl::{Command, State, Vehicle, VehicleParams};
use nalgebra::Vector3;

/// Flies `c` on `plant` toward `reference` from a level rest at the origin for `secs`, calling
/// `each` after every control tick with the time and the controller.
fn fly(c: &mut Cascade, plant: VehicleParams, reference: Reference, secs: f64, mut each: impl FnMut(f64, &Cascade)) {
    let arms = [plant.l_min; 4];
    let mut v = Vehicle::new(plant, State::at_rest(Vector3::zeros()), arms);
    v.rotors = ccdrl_sitl::hover_speeds(&plant, &arms);
    c.reset();
    let steps = (secs / plant.control_dt).round() as usize;
    for _ in 0..steps {
        let m = Measurement { t: v.t, state: v.state, arms: v.arms, rotors: v.rotors, ages: Default::default() };
        let u = c.update(&m, &reference.sample(v.t));
        v.step(&Command { rotors: u, arm_setpoints: arms });
        each(v.t, c);
    }
}

/// The expected effectiveness of a plant with these k_f and body-mass factors: the specific
/// thrust per command relative to the nominal profile, (k_f,true / k_f) (m / m_true).
fn expected(k_f: f64, body_mass: f64) -> f64 {
    let p = VehicleParams::paper();
    let tips = 4.0 * p.m_tip;
    k_f * p.mass / ((p.mass - tips) * body_mass + tips)
}

/// Hovering, the estimate is within 1 % of the true thrust effectiveness after 2 s (20 ticks)
/// and stays there, for k_f -10 %, body mass +10 % and -10 %. Seen to fail with the innovation
/// gate shrunk to 0.01 sigma in `ThrustEffectiveness::update` (every measurement rejected: the
/// estimate stays at 1).
#[test]
fn the_thrust_effectiveness_converges_to_the_plants_thrust_error_within_two_seconds() {
    let p = VehicleParams::paper();
    for (k_f, mass) in [(0.9, 1.0), (1.0, 1.1), (1.0, 0.9)] {
        let mut plant = p;
        plant.k_f *= k_f;
        let tips = 4.0 * p.m_tip;
        plant.mass = (p.mass - tips) * mass + tips;
        let want = expected(k_f, mass);
        let mut c = Cascade::new(p, CascadeGains::default(), true);
        let mut worst_after: f64 = 0.0;
        fly(&mut c, plant, Reference::Hover { position: [0.0; 3] }, 6.0, |t, c| {
            if t >= 2.0 - 1e-9 {
                worst_after = worst_after.max((c.effectiveness() - want).abs() / want);
            }
        });
        assert!(worst_after < 0.01, "k_f {k_f}, mass {mass}: expected {want:.4}, worst error {worst_after:.4}");
    }
}

/// Flies a 3 m step in x with the tilt limit at 0.15 rad and integral bound `i_limit`: returns
/// (largest x, ticks the x axis was frozen, largest change of the x integral on a frozen tick,
/// final x).
fn step_response(i_limit: f64) -> (f64, usize, f64, f64) {
    let p = VehicleParams::paper();
    let g = CascadeGains { max_tilt: 0.15, i_limit, ..CascadeGains::default() };
    let mut c = Cascade::new(p, g, true);
    let (mut saturated, mut moved, mut x_max) = (0, 0.0f64, 0.0f64);
    let arms = [p.l_min; 4];
    let mut v = Vehicle::new(p, State::at_rest(Vector3::zeros()), arms);
    v.rotors = ccdrl_sitl::hover_speeds(&p, &arms);
    let r = Reference::Hover { position: [3.0, 0.0, 0.0] };
    for _ in 0..300 {
        let m = Measurement { t: v.t, state: v.state, arms: v.arms, rotors: v.rotors, ages: Default::default() };
        let before = c.translation().integral.x;
        let u = c.update(&m, &r.sample(v.t));
        if c.translation().frozen[0] {
            saturated += 1;
            moved = moved.max((c.translation().integral.x - before).abs());
        }
        v.step(&Command { rotors: u, arm_setpoints: arms });
        x_max = x_max.max(v.state.p.x);
    }
    (x_max, saturated, moved, v.state.p.x)
}

/// A 3 m step in x drives the horizontal demand into a 0.15 rad tilt limit for seconds. The x
/// integral does not move on any tick the limit cuts the demand toward the error (conditional
/// integration), and the integral adds less than 5 cm to the overshoot the saturated PD alone
/// has (measured: 4.21 m against 4.17 m with no integral). Seen to fail by integrating always in
/// `Translation::demand`: the integral moves by 0.3 m s on a saturated tick and x reaches 5.11 m.
#[test]
fn the_position_integral_does_not_wind_up_while_the_tilt_limit_saturates() {
    let (x_max, saturated, moved, x_end) = step_response(3.0);
    let (x_max_pd, _, _, _) = step_response(0.0);
    eprintln!("x_max {x_max} (no integral {x_max_pd}), saturated ticks {saturated}");
    assert!(saturated > 10, "the tilt limit saturated ({saturated} ticks)");
    assert!(moved == 0.0, "integral moved while saturated: {moved}");
    assert!(x_max - x_max_pd < 0.05, "the integral added overshoot: {x_max} against {x_max_pd}");
    assert!((x_end - 3.0).abs() < 0.05, "arrived: {x_end}");
}
