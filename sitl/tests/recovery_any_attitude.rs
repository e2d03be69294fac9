//! The recovery controller from any attitude (MODEL.md "Initial condition"; issue 8
//! "Recovery"): attitudes uniform on SO(3), body rates uniform in +-5 rad/s, 3 m above the
//! ground. It must be level (tilt < 10 deg, rates < 0.5 rad/s) within 2 s and lose at most 1.5 m
//! of height in at least 99 % of cases, with no ground contact. The small-angle PID flies the
//! same cases for comparison, and the recovery controller must still hold a position once level
//! (also on a heavier plant), hold a point and land softly.
//!
//! Diagnostics (none changes the cases or the criteria unless set): `RQ_DEBUG=1` prints the
//! failing cases and near misses, `RQ_GAINS='alpha_max = 150'` (TOML) overrides the recovery
//! gains, `RQ_SEED`, `RQ_PLANT` and `RQ_SENSOR` fly other case sets, plants and sensors (see
//! [`cases`], [`plant`], [`sensor`]), and the ignored test `trace_case` prints one flight step by
//! step (`RQ_CASE=index`).
use ccdrl_sitl::controller::Controller;
use ccdrl_sitl::metrics::{FlightEnd, FlightReport};
use ccdrl_sitl::pid::{GeometricPid, PidGains};
use ccdrl_sitl::recovery::{Recovery, RecoveryGains};
use ccdrl_sitl::scenario::{InitialSpec, Scenario};
use ccdrl_sitl::sensor::Sensor;
use ccdrl_sitl::stepper::{start_state, Course, Stepper};
use ccdrl_sitl::trajectory::{RefPoint, Reference};
use ccdrl_sitl::wind::Wind;
use ccdrl_sitl::{Command, Vehicle, VehicleParams};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const CASES: usize = 1000;

fn uniform_so3(rng: &mut ChaCha8Rng) -> [f64; 4] {
    // Shoemake's method: uniform unit quaternions.
    let (u1, u2, u3): (f64, f64, f64) = (rng.gen(), rng.gen(), rng.gen());
    let tau = std::f64::consts::TAU;
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    [a * (tau * u2).sin(), a * (tau * u2).cos(), b * (tau * u3).sin(), b * (tau * u3).cos()]
}

/// The seeded cases: attitude uniform on SO(3), body rates uniform in +-5 rad/s per axis. The
/// seed is 7 (`RQ_SEED` draws other sets, for a check that the tuning is not fitted to these).
fn cases() -> Vec<InitialSpec> {
    let seed = std::env::var("RQ_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(7);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..CASES)
        .map(|_| {
            let q = uniform_so3(&mut rng);
            let rates = [rng.gen_range(-5.0..=5.0), rng.gen_range(-5.0..=5.0), rng.gen_range(-5.0..=5.0)];
            InitialSpec { quaternion: Some(q), rates, ..Default::default() }
        })
        .collect()
}

fn recovery_gains() -> RecoveryGains {
    match std::env::var("RQ_GAINS") {
        Ok(s) => toml::from_str(&s).expect("RQ_GAINS must be TOML of RecoveryGains fields"),
        Err(_) => RecoveryGains::default(),
    }
}

/// Flies `ctrl` from `init` at the hover point 3 m above the ground (5 s) on the plant `plant`,
/// calling `each` after every control step.
fn fly_with<C: Controller + ?Sized>(
    ctrl: &mut C,
    plant: VehicleParams,
    init: &InitialSpec,
    steps: usize,
    mut each: impl FnMut(&Stepper, &C),
) -> FlightReport {
    let p0 = Vector3::new(0.0, 0.0, 1.5);
    let reference = Reference::Hover { position: p0.into() };
    let course = Course::open(reference, steps);
    let mut st = Stepper::new(Vehicle::new(plant, start_state(p0, init), [0.15; 4]), course, Wind::calm());
    let mut sensor = sensor();
    ctrl.reset();
    while !st.end().is_over() {
        let m = sensor.measure(&st.vehicle, st.t());
        let u = ctrl.update(&m, &reference.sample(m.t));
        st.step(&Command { rotors: u, arm_setpoints: [0.15; 4] });
        each(&st, ctrl);
    }
    st.report()
}

/// The plant of the any-attitude cases: the nominal vehicle (`RQ_PLANT`, TOML of a
/// `PlantSpec`, changes it for a robustness check; the controller keeps the nominal one).
fn plant() -> VehicleParams {
    let nominal = VehicleParams::paper();
    match std::env::var("RQ_PLANT") {
        Ok(s) => {
            Scenario { plant: toml::from_str(&s).expect("RQ_PLANT must be TOML of PlantSpec"), ..Default::default() }
                .plant_params(&nominal)
        }
        Err(_) => nominal,
    }
}

/// The sensor of the any-attitude cases: ideal (`RQ_SENSOR`, TOML of a `SensorSpec`, adds noise
/// and latency for a robustness check).
fn sensor() -> Sensor {
    match std::env::var("RQ_SENSOR") {
        Ok(s) => Sensor::new(toml::from_str(&s).expect("RQ_SENSOR must be TOML of SensorSpec"), 1),
        Err(_) => Sensor::ideal(),
    }
}

fn fly(ctrl: &mut dyn Controller, init: &InitialSpec) -> FlightReport {
    fly_with(ctrl, plant(), init, 50, |_, _| {})
}

/// The acceptance criterion for one flight.
fn recovered(r: &FlightReport) -> bool {
    let lvl = r.time_to_level.unwrap_or(f64::INFINITY);
    lvl <= 2.0 && r.height_lost <= 1.5 && r.touchdown_speed.is_none() && r.end == FlightEnd::Completed
}

/// The figures of one controller over the cases.
struct Figures {
    recovered: usize,
    level_median: f64,
    level_p99: f64,
    lost_median: f64,
    lost_p99: f64,
    ground_contacts: usize,
    crashes: usize,
    error_p99: f64,
    lost_max: f64,
    error_max: f64,
}

/// Nearest-rank quantile of `v` (sorted in place; a never-level flight counts as infinite).
fn quantile(v: &mut [f64], p: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    let k = ((p * v.len() as f64).ceil() as usize).clamp(1, v.len());
    v[k - 1]
}

fn figures(name: &str, ctrl: &mut dyn Controller) -> Figures {
    let debug = std::env::var("RQ_DEBUG").is_ok();
    let reports: Vec<FlightReport> = cases()
        .iter()
        .enumerate()
        .map(|(i, init)| {
            let r = fly(ctrl, init);
            if debug && (!recovered(&r) || r.max_error > 4.0 || r.height_lost > 1.2) {
                eprintln!(
                    "{name} {} #{i}: q {:?} rates {:?} level {:.2} lost {:.2} end {:?} max error {:.2}",
                    if recovered(&r) { "near miss" } else { "fail" },
                    init.quaternion.unwrap_or_default(),
                    init.rates,
                    r.time_to_level.unwrap_or(f64::INFINITY),
                    r.height_lost,
                    r.end,
                    r.max_error
                );
            }
            r
        })
        .collect();
    if debug {
        let near = reports.iter().filter(|r| r.max_error > 4.0 || r.height_lost > 1.3).count();
        eprintln!("{name}: {near} cases beyond 4 m from the start or 1.3 m of height lost");
    }
    let mut level: Vec<f64> = reports.iter().map(|r| r.time_to_level.unwrap_or(f64::INFINITY)).collect();
    let mut lost: Vec<f64> = reports.iter().map(|r| r.height_lost).collect();
    let f = Figures {
        recovered: reports.iter().filter(|r| recovered(r)).count(),
        level_median: quantile(&mut level, 0.5),
        level_p99: quantile(&mut level, 0.99),
        lost_median: quantile(&mut lost, 0.5),
        lost_p99: quantile(&mut lost, 0.99),
        ground_contacts: reports.iter().filter(|r| r.touchdown_speed.is_some()).count(),
        crashes: reports.iter().filter(|r| r.end.is_crash()).count(),
        error_p99: quantile(&mut reports.iter().map(|r| r.max_error).collect::<Vec<_>>(), 0.99),
        lost_max: quantile(&mut lost, 1.0),
        error_max: quantile(&mut reports.iter().map(|r| r.max_error).collect::<Vec<_>>(), 1.0),
    };
    eprintln!(
        "{name}: recovered {}/{CASES}; time to level median {:.2} s, p99 {:.2} s; height lost median {:.2} m, \
         p99 {:.2} m; ground contacts {}; crashes {}; largest distance from the start p99 {:.2} m; \
         worst height lost {:.2} m, worst distance {:.2} m",
        f.recovered,
        f.level_median,
        f.level_p99,
        f.lost_median,
        f.lost_p99,
        f.ground_contacts,
        f.crashes,
        f.error_p99,
        f.lost_max,
        f.error_max
    );
    f
}

#[test]
fn recovery_levels_from_any_attitude() {
    let mut rec = Recovery::new(VehicleParams::paper(), recovery_gains());
    let f = figures("recovery", &mut rec);
    // README "Recovery from any attitude" claims 1,000 of 1,000; the bar is the claim.
    assert_eq!(f.recovered, CASES, "only {} of {CASES} recovered", f.recovered);
}

/// The small-angle PID on the same cases, for comparison: it must do worse (that is the point of
/// an attitude-first failsafe; MODEL.md cites Lee, Leok and McClamroch 2010 for why).
#[test]
fn the_small_angle_pid_does_worse() {
    let p = VehicleParams::paper();
    let pid = figures("pid", &mut GeometricPid::new(p, PidGains::default()));
    let rec = figures("recovery", &mut Recovery::new(p, recovery_gains()));
    assert!(pid.recovered < rec.recovered, "pid {} vs recovery {}", pid.recovered, rec.recovered);
    assert!(pid.lost_p99 > rec.lost_p99 && pid.level_p99 > rec.level_p99);
    assert!(pid.ground_contacts + pid.crashes > rec.ground_contacts + rec.crashes);
}

/// Once level the recovery controller is a position hold: from level hover 1 m off the target
/// (six directions), on a plant 20 % heavier (body mass) than the controller believes, it settles
/// within 0.1 m within 8 s and does not crash.
#[test]
fn recovery_holds_position_on_a_heavier_plant() {
    let nominal = VehicleParams::paper();
    let mut rec = Recovery::new(nominal, recovery_gains());
    for dir in [Vector3::x(), -Vector3::x(), Vector3::y(), -Vector3::y(), Vector3::z(), -Vector3::z()] {
        let mut s = Scenario::default();
        s.plant.mass = 1.2;
        s.initial.position = dir.into();
        let plant = s.plant_params(&nominal);
        assert!(plant.mass > nominal.mass * 1.1);
        let target = Vector3::new(0.0, 0.0, 1.5);
        let mut last_out = 0.0;
        let r = fly_with(&mut rec, plant, &s.initial, 120, |st, _| {
            if (st.vehicle.state.p - target).norm() > 0.1 {
                last_out = st.t();
            }
        });
        eprintln!("offset {dir:?}: outside 0.1 m until {last_out:.1} s, max error {:.2} m", r.max_error);
        assert_eq!(r.end, FlightEnd::Completed, "offset {dir:?}: {:?}", r.end);
        assert!(r.touchdown_speed.is_none());
        assert!(last_out <= 8.0, "offset {dir:?}: outside 0.1 m until {last_out} s");
    }
}

/// The failsafe's other two jobs (the companion's Hold and Land, the SITL's own failsafe): taken
/// over while flying at figure-8 speed it holds one point to a few cm, and on a reference that
/// descends at the land rate (0.3 m/s) it touches down softly (a landing, not a crash).
#[test]
fn recovery_holds_a_point_and_lands_softly() {
    let p = VehicleParams::paper();
    let mut rec = Recovery::new(p, recovery_gains());
    let init = InitialSpec { velocity: [0.6, 0.0, 0.6], ..Default::default() };
    let mut late = Vec::new();
    let r = fly_with(&mut rec, p, &init, 100, |st, _| {
        if st.t() >= 6.0 {
            late.push(st.vehicle.state.p);
        }
    });
    let spread = late.iter().map(|x| (x - late[0]).norm()).fold(0.0, f64::max);
    eprintln!("hold: max error {:.2} m, spread over the last 4 s {spread:.4} m", r.max_error);
    assert_eq!(r.end, FlightEnd::Completed);
    assert!(spread < 0.05, "hold spread {spread} m");

    let p0 = Vector3::new(0.0, 0.0, 1.5);
    let reference = Reference::Hover { position: p0.into() };
    let course = Course::open(reference, 200);
    let mut st =
        Stepper::new(Vehicle::new(p, start_state(p0, &InitialSpec::default()), [0.15; 4]), course, Wind::calm());
    let mut sensor = Sensor::ideal();
    rec.reset();
    while !st.end().is_over() {
        let m = sensor.measure(&st.vehicle, st.t());
        let descent = 0.3;
        let r = RefPoint::new(p0 - Vector3::z() * (descent * m.t), -Vector3::z() * descent, Vector3::zeros());
        let u = rec.update(&m, &r);
        st.step(&Command { rotors: u, arm_setpoints: [0.15; 4] });
    }
    let r = st.report();
    eprintln!("land: {:?} at {:.1} s, touchdown {:?} m/s", r.end, r.duration, r.touchdown_speed);
    assert_eq!(r.end, FlightEnd::Landed, "{r:?}");
    assert!(r.touchdown_speed.is_some_and(|v| v <= 0.5), "{r:?}");
}
