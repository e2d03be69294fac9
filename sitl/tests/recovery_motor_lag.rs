//! The recovery controller under motor lag (MODEL.md "The ground, uncertainty and disturbances":
//! first-order lag n' = (n_cmd - n)/tau on the plant only; the controller keeps the nominal,
//! lag-free profile and estimates the lag from the measured rotor speeds).
//!
//! - The hand-over: the companion aborts a diverging flight to the recovery controller at a
//!   tilt up to 60 deg, body rates up to 6 rad/s, drifting up to 1 m/s, 1.5 m above the ground,
//!   rotors wherever the aborted controller left them. For motor_tau 30, 60 and 80 ms at least
//!   95 % of 200 seeded cases must be level (tilt < 10 deg, rates < 0.5 rad/s) within 2 s, never
//!   touch the ground or crash, and hold: from 5 s to the end (8 s) within 1 m of the hand-over
//!   point and never tilted past 10 deg.
//! - The acceptance cases of `recovery_any_attitude.rs` (same seed, distribution and criteria)
//!   with a 20 ms lag: at least 95 % recovered.
//! - The lag estimate is the plant's time constant once the rotors have moved.
//!
//! Diagnostics (none changes the cases or the criteria unless set): `RQ_DEBUG=1` prints the
//! failing cases, `RQ_GAINS` (TOML) overrides the gains, `RQ_TAUS='0.03,0.1'` flies other lags
//! (no assertion then), `RQ_SEED` draws other cases, `RQ_PLANT` (TOML of a `PlantSpec`) flies
//! another plant, `RQ_SPREAD` other hand-over rotor speeds
//! (see [`handovers`]), `RQ_SENSOR` (TOML of a `SensorSpec`) adds noise, and the ignored test
//! `trace_handover` prints one case step by step (`RQ_CASE=index`, `RQ_TAU=seconds`).
use ccdrl_sitl::controller::Controller;
use ccdrl_sitl::metrics::{tilt, FlightEnd, FlightReport, LEVEL_TILT};
use ccdrl_sitl::recovery::{Recovery, RecoveryGains};
use ccdrl_sitl::scenario::{InitialSpec, Scenario};
use ccdrl_sitl::sensor::Sensor;
use ccdrl_sitl::stepper::{start_state, Course, Stepper};
use ccdrl_sitl::trajectory::Reference;
use ccdrl_sitl::wind::Wind;
use ccdrl_sitl::{hover_speeds, Command, Vehicle, VehicleParams};
use nalgebra::{UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::TAU;

const HANDOVER_CASES: usize = 200;
const ACCEPTANCE_CASES: usize = 1000;
/// Flight length of a hand-over case (8 s) and the start of the hold window (5 s), control steps.
const HANDOVER_STEPS: usize = 80;
const HOLD_FROM: usize = 50;
/// Largest distance from the hand-over point while holding, m.
const HOLD_RADIUS: f64 = 1.0;

fn gains() -> RecoveryGains {
    match std::env::var("RQ_GAINS") {
        Ok(s) => toml::from_str(&s).expect("RQ_GAINS must be TOML of RecoveryGains fields"),
        Err(_) => RecoveryGains::default(),
    }
}

fn sensor() -> Sensor {
    match std::env::var("RQ_SENSOR") {
        Ok(s) => Sensor::new(toml::from_str(&s).expect("RQ_SENSOR must be TOML of SensorSpec"), 1),
        Err(_) => Sensor::ideal(),
    }
}

/// The case seed: `default`, or `RQ_SEED` for a check that the tuning is not fitted to the cases.
fn seed(default: u64) -> u64 {
    std::env::var("RQ_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(default)
}

/// The nominal vehicle with a first-order motor lag of `tau` seconds (the plant; `RQ_PLANT`,
/// TOML of a `PlantSpec`, changes it further for a robustness check).
fn lagging(tau: f64) -> VehicleParams {
    let mut s = Scenario::default();
    if let Ok(t) = std::env::var("RQ_PLANT") {
        s.plant = toml::from_str(&t).expect("RQ_PLANT must be TOML of PlantSpec");
    }
    s.plant.motor_tau = Some(tau);
    s.plant_params(&VehicleParams::paper())
}

/// One hand-over: the upset and the rotor speeds the aborted controller left (rad/s).
#[derive(Debug, Clone, Copy)]
struct Handover {
    init: InitialSpec,
    rotors: [f64; 4],
}

/// 200 seeded hand-overs (seed 11): tilt uniform in [0, 60] deg about a horizontal axis of uniform
/// direction, yaw uniform, body rates uniform in +-6 rad/s per axis, velocity of uniform
/// direction and magnitude uniform in [0, 1] m/s, each rotor uniform in [0.75, 1.25] of hover
/// (`RQ_SPREAD=0.5` draws them in [0.5, 1.5]: the yaw is so sensitive, k_m / k_f = 1.8 m, that
/// +-25 % already gives up to 200 rad/s^2 of yaw acceleration).
fn handovers() -> Vec<Handover> {
    let spread: f64 = std::env::var("RQ_SPREAD").ok().and_then(|s| s.parse().ok()).unwrap_or(0.25);
    let mut rng = ChaCha8Rng::seed_from_u64(seed(11));
    let p = VehicleParams::paper();
    let hover = hover_speeds(&p, &[0.15; 4]);
    (0..HANDOVER_CASES)
        .map(|_| {
            let (tilt, axis, yaw): (f64, f64, f64) =
                (rng.gen_range(0.0..=60f64.to_radians()), rng.gen_range(0.0..TAU), rng.gen_range(0.0..TAU));
            let q = UnitQuaternion::from_axis_angle(
                &nalgebra::Unit::new_normalize(Vector3::new(axis.cos(), axis.sin(), 0.0)),
                tilt,
            ) * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw);
            let rates = [rng.gen_range(-6.0..=6.0), rng.gen_range(-6.0..=6.0), rng.gen_range(-6.0..=6.0)];
            let (cz, az, speed): (f64, f64, f64) =
                (rng.gen_range(-1.0..=1.0), rng.gen_range(0.0..TAU), rng.gen_range(0.0..=1.0));
            let sz = (1.0 - cz * cz).sqrt();
            let velocity = [speed * sz * az.cos(), speed * sz * az.sin(), speed * cz];
            let c = q.coords;
            let init = InitialSpec { quaternion: Some([c.w, c.x, c.y, c.z]), rates, velocity, ..Default::default() };
            Handover { init, rotors: std::array::from_fn(|i| hover[i] * (1.0 + spread * rng.gen_range(-1.0..=1.0))) }
        })
        .collect()
}

/// Flies `rec` from `init` with the rotors at `rotors` (the hover speeds when `None`), holding the
/// point `p0` on a plant with motor lag `tau`, calling `each` after every control step.
fn fly(
    rec: &mut Recovery,
    tau: f64,
    p0: Vector3<f64>,
    init: &InitialSpec,
    rotors: Option<[f64; 4]>,
    steps: usize,
    mut each: impl FnMut(&Stepper, &Recovery),
) -> FlightReport {
    let reference = Reference::Hover { position: p0.into() };
    let course = Course::open(reference, steps);
    let mut vehicle = Vehicle::new(lagging(tau), start_state(p0, init), [0.15; 4]);
    if let Some(n) = rotors {
        vehicle.rotors = n;
    }
    let mut st = Stepper::new(vehicle, course, Wind::calm());
    let mut sensor = sensor();
    rec.reset();
    while !st.end().is_over() {
        let m = sensor.measure(&st.vehicle, st.t());
        let u = rec.update(&m, &reference.sample(m.t));
        st.step(&Command { rotors: u, arm_setpoints: [0.15; 4] });
        each(&st, rec);
    }
    st.report()
}

/// The outcome of one hand-over flight.
struct Outcome {
    report: FlightReport,
    /// Largest distance from the hand-over point from 5 s on, m.
    hold_error: f64,
    /// Largest tilt from 5 s on, rad.
    hold_tilt: f64,
}

impl Outcome {
    fn ok(&self) -> bool {
        let r = &self.report;
        r.time_to_level.is_some_and(|t| t <= 2.0)
            && r.touchdown_speed.is_none()
            && r.end == FlightEnd::Completed
            && self.hold_error <= HOLD_RADIUS
            && self.hold_tilt < LEVEL_TILT
    }
}

/// The hand-over point: 1.5 m above the ground (at z = -1.5 m).
const HANDOVER_POINT: Vector3<f64> = Vector3::new(0.0, 0.0, 0.0);

fn fly_handover(rec: &mut Recovery, tau: f64, h: &Handover) -> Outcome {
    let (mut hold_error, mut hold_tilt) = (0.0f64, 0.0f64);
    let report = fly(rec, tau, HANDOVER_POINT, &h.init, Some(h.rotors), HANDOVER_STEPS, |st, _| {
        if st.steps() >= HOLD_FROM {
            hold_error = hold_error.max((st.vehicle.state.p - HANDOVER_POINT).norm());
            hold_tilt = hold_tilt.max(tilt(&st.vehicle.state.q));
        }
    });
    if report.steps < HANDOVER_STEPS {
        // The flight ended (a crash) before the hold was over.
        (hold_error, hold_tilt) = (f64::INFINITY, f64::INFINITY);
    }
    Outcome { report, hold_error, hold_tilt }
}

/// Nearest-rank quantile (a never-level flight counts as infinite; NaN of nothing).
fn quantile(mut v: Vec<f64>, p: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let k = ((p * v.len() as f64).ceil() as usize).clamp(1, v.len());
    v[k - 1]
}

/// Flies every hand-over with lag `tau`; returns the number held.
fn handover_figures(tau: f64) -> usize {
    let debug = std::env::var("RQ_DEBUG").is_ok();
    let mut rec = Recovery::new(VehicleParams::paper(), gains());
    let out: Vec<Outcome> = handovers()
        .iter()
        .enumerate()
        .map(|(i, h)| {
            let o = fly_handover(&mut rec, tau, h);
            if debug && !o.ok() {
                let r = &o.report;
                eprintln!(
                    "tau {tau}: fail #{i}: level {:.2} lost {:.2} end {:?} touchdown {:?} hold error {:.2} m tilt {:.1} deg",
                    r.time_to_level.unwrap_or(f64::INFINITY),
                    r.height_lost,
                    r.end,
                    r.touchdown_speed,
                    o.hold_error,
                    o.hold_tilt.to_degrees()
                );
            }
            o
        })
        .collect();
    let held = out.iter().filter(|o| o.ok()).count();
    let level = out.iter().map(|o| o.report.time_to_level.unwrap_or(f64::INFINITY)).collect::<Vec<_>>();
    let lost = out.iter().map(|o| o.report.height_lost).collect::<Vec<_>>();
    let hold = out.iter().map(|o| o.hold_error).filter(|d| d.is_finite()).collect::<Vec<_>>();
    eprintln!(
        "hand-over, motor_tau {:.0} ms: held {held}/{HANDOVER_CASES}; time to level median {:.2} s, p95 {:.2} s; \
         height lost median {:.2} m, p95 {:.2} m, worst {:.2} m; ground contacts {}; crashes {}; \
         distance from the hand-over point after 5 s (flights not crashed) p95 {:.2} m, worst {:.2} m",
        tau * 1e3,
        quantile(level.clone(), 0.5),
        quantile(level, 0.95),
        quantile(lost.clone(), 0.5),
        quantile(lost.clone(), 0.95),
        quantile(lost, 1.0),
        out.iter().filter(|o| o.report.touchdown_speed.is_some()).count(),
        out.iter().filter(|o| o.report.end.is_crash()).count(),
        quantile(hold.clone(), 0.95),
        quantile(hold, 1.0),
    );
    held
}

/// The README ("Recovery from any attitude") claims 200, 199 and 196 of 200 hand-overs held under
/// 30, 60 and 80 ms of motor lag: those counts are the bars. With `RQ_TAUS` set, other lags are
/// flown and each must hold at least 95 % (the assertion is never skipped).
#[test]
fn recovery_holds_the_handover_under_motor_lag() {
    let runs: Vec<(f64, usize)> = match std::env::var("RQ_TAUS") {
        Ok(s) => s
            .split(',')
            .map(|x| x.trim().parse().expect("RQ_TAUS: seconds, comma-separated"))
            .map(|tau| (tau, HANDOVER_CASES * 95 / 100))
            .collect(),
        Err(_) => vec![(0.03, 200), (0.06, 199), (0.08, 196)],
    };
    let mut failed = Vec::new();
    for (tau, bar) in runs {
        let held = handover_figures(tau);
        if held < bar {
            failed.push(format!("motor_tau {tau}: held {held} of {HANDOVER_CASES}, the bar is {bar}"));
        }
    }
    assert!(failed.is_empty(), "{failed:#?}");
}

/// The acceptance cases of `recovery_any_attitude.rs` (Shoemake, seed 7, rates +-5 rad/s).
fn acceptance_cases() -> Vec<InitialSpec> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed(7));
    (0..ACCEPTANCE_CASES)
        .map(|_| {
            let (u1, u2, u3): (f64, f64, f64) = (rng.gen(), rng.gen(), rng.gen());
            let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
            let q = [a * (TAU * u2).sin(), a * (TAU * u2).cos(), b * (TAU * u3).sin(), b * (TAU * u3).cos()];
            let rates = [rng.gen_range(-5.0..=5.0), rng.gen_range(-5.0..=5.0), rng.gen_range(-5.0..=5.0)];
            InitialSpec { quaternion: Some(q), rates, ..Default::default() }
        })
        .collect()
}

#[test]
fn recovery_levels_from_any_attitude_with_20ms_motor_lag() {
    let mut rec = Recovery::new(VehicleParams::paper(), gains());
    let p0 = Vector3::new(0.0, 0.0, 1.5);
    let reports: Vec<FlightReport> =
        acceptance_cases().iter().map(|init| fly(&mut rec, 0.02, p0, init, None, 50, |_, _| {})).collect();
    let recovered = reports
        .iter()
        .filter(|r| {
            r.time_to_level.is_some_and(|t| t <= 2.0)
                && r.height_lost <= 1.5
                && r.touchdown_speed.is_none()
                && r.end == FlightEnd::Completed
        })
        .count();
    eprintln!(
        "any attitude, motor_tau 20 ms: recovered {recovered}/{ACCEPTANCE_CASES}; time to level p99 {:.2} s; \
         height lost p99 {:.2} m; ground contacts {}; crashes {}",
        quantile(reports.iter().map(|r| r.time_to_level.unwrap_or(f64::INFINITY)).collect(), 0.99),
        quantile(reports.iter().map(|r| r.height_lost).collect(), 0.99),
        reports.iter().filter(|r| r.touchdown_speed.is_some()).count(),
        reports.iter().filter(|r| r.end.is_crash()).count(),
    );
    // README: 989 of 1,000 under 20 ms of lag; the claim is the bar.
    assert!(recovered >= 989, "only {recovered} of {ACCEPTANCE_CASES} recovered (README claims 989)");
}

/// The controller's lag estimate (from what it commanded and the rotor speeds it then measured)
/// is the plant's time constant from the second tick on (the first hold's outcome is seen
/// then), none without a lag or with one under a tenth of the hold, and reset forgets it.
#[test]
fn the_lag_estimate_finds_the_plant_time_constant() {
    let h = handovers()[0];
    for (tau, expected) in
        [(0.0, 0.0), (0.005, 0.0), (0.015, 0.015), (0.03, 0.03), (0.06, 0.06), (0.08, 0.08), (0.15, 0.15)]
    {
        let mut rec = Recovery::new(VehicleParams::paper(), gains());
        let mut est = Vec::new();
        // `each` runs after the step: est[k] is the estimate the controller used at tick k.
        fly(&mut rec, tau, HANDOVER_POINT, &h.init, Some(h.rotors), 10, |_, r| est.push(r.motor_tau_estimate()));
        eprintln!("motor_tau {tau}: estimates {est:.4?}");
        assert_eq!(est.len(), 10);
        assert_eq!(est[0], 0.0, "the first tick assumes the profile's (ideal) motors");
        for (k, e) in est.iter().enumerate().skip(1) {
            assert!((e - expected).abs() <= 0.01 * expected + 1e-9, "tau {tau}, tick {k}: estimate {e}");
        }
        rec.reset();
        assert_eq!(rec.motor_tau_estimate(), 0.0, "reset clears the estimate");
    }
}
