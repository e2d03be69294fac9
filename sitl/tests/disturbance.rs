//! Issue 21: the companion's disturbance estimate and the gust oracle, by their laws.
//!
//! Seen to fail once each: with the sign of the residual flipped in `track_disturbance` (and in
//! `track_disturbance_aged`) the estimate converges to -F/m; without the one-interval check of
//! `Companion::one_step` a measurement 10 ms early still gives an estimate; with the oracle's wind replay started one physics step late the
//! replayed force no longer equals the plant's.
use ccdrl_sitl::companion::Companion;
use ccdrl_sitl::controller::{Controller, Measurement};
use ccdrl_sitl::oracle::GustFeedforward;
use ccdrl_sitl::params::VehicleParams;
use ccdrl_sitl::pid::{GeometricPid, PidGains};
use ccdrl_sitl::scenario::{Scenario, WindSpec};
use ccdrl_sitl::sensor::Sensor;
use ccdrl_sitl::state::State;
use ccdrl_sitl::stepper::{Course, Stepper};
use ccdrl_sitl::trajectory::{RefPoint, Reference};
use ccdrl_sitl::vehicle::{Command, Vehicle};
use ccdrl_sitl::wind::Wind;
use ccdrl_sitl::world::World;
use nalgebra::Vector3;

fn stepper(p: &VehicleParams, wind: Wind) -> Stepper {
    let reference = Reference::figure8();
    let course = Course {
        reference,
        world: World { channels: vec![] },
        reward: Default::default(),
        ground: Default::default(),
        steps: 200,
    };
    Stepper::new(Vehicle::new(*p, State::at_rest(reference.sample(0.0).p), [0.2; 4]), course, wind)
}

#[test]
fn a_constant_force_is_estimated_as_its_acceleration_and_taken_from_the_reference() {
    let p = VehicleParams::paper();
    let f = Vector3::new(0.5, -0.3, 0.2);
    let wind = Wind::new(WindSpec { force: f.into(), ..WindSpec::default() }, 1);
    let mut st = stepper(&p, wind);
    let mut front = Companion::new(p).with_disturbance_feedforward(true);
    let mut pid = GeometricPid::new(p, PidGains::default());
    let mut sensor = Sensor::ideal();
    let reference = Reference::figure8();
    let mut last = RefPoint::new(Vector3::zeros(), Vector3::zeros(), Vector3::zeros());
    for _ in 0..40 {
        let t = st.t();
        let m: Measurement = sensor.read(&st, t);
        let r = reference.sample(t);
        let (mm, rr) = front.front(&m, &r);
        last = RefPoint { a: r.a - rr.a, ..rr };
        let u = pid.update(&mm, &rr);
        st.step(&Command { rotors: front.back(u), arm_setpoints: [0.2; 4] });
    }
    let want = f / p.mass;
    let got = front.disturbance();
    assert!((got - want).norm() < 0.01 * want.norm(), "estimate {got} vs F/m {want}");
    assert!((last.a - got).norm() < 1e-12, "the reference handed over is a_ref - d: {} vs {got}", last.a);
    // Off, nothing is estimated and the reference passes unchanged.
    let mut off = Companion::new(p);
    let m = sensor.read(&st, st.t());
    let r = reference.sample(st.t());
    assert_eq!(off.front(&m, &r).1, r);
    assert_eq!(off.disturbance(), Vector3::zeros());
}

#[test]
fn a_stamped_late_state_gives_the_same_estimate_and_an_irregular_interval_none() {
    let p = VehicleParams::paper();
    let f = Vector3::new(-0.4, 0.3, -0.2);
    let wind = Wind::new(WindSpec { force: f.into(), ..WindSpec::default() }, 1);
    let mut st = stepper(&p, wind);
    let spec = ccdrl_sitl::scenario::SensorSpec { state_latency: 0.03, ..Default::default() };
    st.keep_history(spec.history_span());
    let mut sensor = Sensor::new(spec, 1);
    let mut front = Companion::new(p).with_disturbance_feedforward(true);
    let mut pid = GeometricPid::new(p, PidGains::default());
    let reference = Reference::figure8();
    for _ in 0..40 {
        let t = st.t();
        let m = sensor.read(&st, t);
        assert!(t == 0.0 || m.ages.state > 0.0, "the state is stamped late");
        let (mm, rr) = front.front(&m, &reference.sample(t));
        let u = pid.update(&mm, &rr);
        st.step(&Command { rotors: front.back(u), arm_setpoints: [0.2; 4] });
    }
    let (want, got) = (f / p.mass, front.disturbance());
    assert!((got - want).norm() < 0.01 * want.norm(), "late state: estimate {got} vs F/m {want}");
    // A measurement that is not one control interval after the last one (a real-time link's
    // first ticks) gives no estimate rather than a wrong one.
    let mut early = Sensor::ideal().read(&st, st.t());
    early.t -= 0.01;
    front.front(&early, &reference.sample(early.t));
    front.back([400.0; 4]);
    assert_eq!(front.disturbance(), Vector3::zeros());
}

/// A controller that records the reference acceleration it is handed and commands hover.
struct Probe(Vec<Vector3<f64>>, f64);

impl Controller for Probe {
    fn name(&self) -> String {
        "probe".into()
    }
    fn update(&mut self, _: &Measurement, r: &RefPoint) -> [f64; 4] {
        self.0.push(r.a);
        [self.1; 4]
    }
}

#[test]
fn the_gust_oracle_replays_the_plants_wind_exactly() {
    let p = VehicleParams::paper();
    let sc = Scenario { seed: 7, wind: WindSpec { sigma_g: 0.5, ..WindSpec::default() }, ..Scenario::default() };
    let hover = ccdrl_sitl::hover_speeds(&p, &[0.2; 4])[0];
    let mut oracle = GustFeedforward::new(Probe(Vec::new(), hover), &p, &sc);
    let mut st = stepper(&p, Wind::new(sc.wind, sc.seed));
    // The plant's own force, sampled as the stepper applies it (one physics step at a time).
    let mut plant = Wind::new(sc.wind, sc.seed);
    let zero = RefPoint::new(Vector3::zeros(), Vector3::zeros(), Vector3::zeros());
    let mut sensor = Sensor::ideal();
    let mut want = Vec::new();
    for _ in 0..30 {
        let m = sensor.read(&st, st.t());
        let u = oracle.update(&m, &zero);
        let mut sum = Vector3::zeros();
        for _ in 0..p.substeps() {
            sum += plant.force();
            plant.advance(p.physics_dt);
        }
        want.push(-(sum / p.substeps() as f64) / p.mass);
        st.step(&Command { rotors: u, arm_setpoints: [0.2; 4] });
    }
    assert!(st.vehicle.f_ext.norm() > 0.0, "the plant felt gusts");
    let got = &oracle_probe(oracle).0;
    for (k, (g, w)) in got.iter().zip(&want).enumerate() {
        assert!((g - w).norm() < 1e-12, "tick {k}: {g} vs {w}");
    }
    assert!(want.iter().any(|w| w.norm() > 0.05), "gusts of 0.5 N move 1.7 kg by more than 0.05 m/s^2");
}

fn oracle_probe(o: GustFeedforward<Probe>) -> Probe {
    o.into_inner()
}
