//! The recovery controller from any attitude (MODEL.md "Initial condition"; issue 8
//! "Recovery"): attitudes uniform on SO(3), body rates uniform in +-5 rad/s, 3 m above the
//! ground. It must be level (tilt < 10 deg, rates < 0.5 rad/s) within 2 s and lose at most 1.5 m
//! of height in at least 99 % of cases, with no ground contact.
use ccdrl_sitl::controller::Controller;
use ccdrl_sitl::metrics::FlightEnd;
use ccdrl_sitl::recovery::{Recovery, RecoveryGains};
use ccdrl_sitl::reward::RewardParams;
use ccdrl_sitl::scenario::{GroundSpec, InitialSpec};
use ccdrl_sitl::sensor::Sensor;
use ccdrl_sitl::stepper::{start_state, Course, Stepper};
use ccdrl_sitl::trajectory::Reference;
use ccdrl_sitl::wind::Wind;
use ccdrl_sitl::world::World;
use ccdrl_sitl::{Command, Vehicle, VehicleParams};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn uniform_so3(rng: &mut ChaCha8Rng) -> [f64; 4] {
    // Shoemake's method: uniform unit quaternions.
    let (u1, u2, u3): (f64, f64, f64) = (rng.gen(), rng.gen(), rng.gen());
    let tau = std::f64::consts::TAU;
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    [a * (tau * u2).sin(), a * (tau * u2).cos(), b * (tau * u3).sin(), b * (tau * u3).cos()]
}

fn fly(ctrl: &mut dyn Controller, init: &InitialSpec) -> ccdrl_sitl::metrics::FlightReport {
    let p = VehicleParams::paper();
    let p0 = Vector3::new(0.0, 0.0, 1.5);
    let reference = Reference::Hover { position: p0.into() };
    let course =
        Course { reference, world: World { channels: vec![] }, reward: RewardParams::default(), ground: GroundSpec::default(), steps: 50 };
    let mut st = Stepper::new(Vehicle::new(p, start_state(p0, init), [0.15; 4]), course, Wind::calm());
    let mut sensor = Sensor::ideal();
    ctrl.reset();
    while !st.end().is_over() {
        let m = sensor.measure(&st.vehicle, st.t());
        let u = ctrl.update(&m, &reference.sample(m.t));
        st.step(&Command { rotors: u, arm_setpoints: [0.15; 4] });
    }
    st.report()
}

#[test]
fn recovery_levels_from_any_attitude() {
    let p = VehicleParams::paper();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut rec = Recovery::new(p, RecoveryGains::default());
    let (mut ok, n) = (0, 1000);
    let mut worst = (0.0f64, 0.0f64);
    for _ in 0..n {
        let q = uniform_so3(&mut rng);
        let rates = [rng.gen_range(-5.0..=5.0), rng.gen_range(-5.0..=5.0), rng.gen_range(-5.0..=5.0)];
        let init = InitialSpec { quaternion: Some(q), rates, ..Default::default() };
        let r = fly(&mut rec, &init);
        let lvl = r.time_to_level.unwrap_or(f64::INFINITY);
        worst = (worst.0.max(lvl), worst.1.max(r.height_lost));
        if lvl <= 2.0 && r.height_lost <= 1.5 && r.touchdown_speed.is_none() && r.end == FlightEnd::Completed {
            ok += 1;
        } else if std::env::var("RQ_DEBUG").is_ok() {
            eprintln!("fail: q {q:?} rates {rates:?} level {lvl:.2} lost {:.2} end {:?}", r.height_lost, r.end);
        }
    }
    eprintln!("recovered {ok}/{n}; worst time to level {:.2} s, worst height lost {:.2} m", worst.0, worst.1);
    assert!(ok * 100 >= 99 * n, "only {ok} of {n} recovered");
}
