//! Issue 21's noise cell from the inside: mode 1 flies its figure-8 under noise of 1 cm / 5 cm/s
//! / 0.01 rad / 0.02 rad/s inside the companion's front end (told the sigmas), and the
//! observer's horizontal position error is measured against the raw measurement's and the
//! vehicle's tracking error (docs/training.md cites the printed figures). The observer must
//! estimate better than the sensor measures; seen to fail once with the front end's estimate
//! replaced by the raw measurement (`Companion::with_sensor_noise` skipped).
use ccdrl::policy::blend::mode_file;
use ccdrl::policy::single::Policy;
use ccdrl::sitl::companion::Companion;
use ccdrl::sitl::controller::Controller;
use ccdrl::sitl::env::EnvConfig;
use ccdrl::sitl::scenario::SensorSpec;
use ccdrl::sitl::sensor::Sensor;
use ccdrl::sitl::state::State;
use ccdrl::sitl::stepper::{Course, Stepper};
use ccdrl::sitl::vehicle::{Command, Vehicle};
use ccdrl::sitl::wind::Wind;
use ccdrl::sitl::world::World;
use ccdrl::sitl::VehicleParams;
use std::path::Path;

#[test]
fn the_observer_estimates_the_position_better_than_the_sensor_measures_it() {
    let p = VehicleParams::paper();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/policies");
    let mut pol = Policy::load(&mode_file(&dir, 1)).unwrap();
    let cfg = EnvConfig::for_mode(p, 1);
    let noise = SensorSpec::gaussian(0.01, 0.05, 0.01, 0.02);
    for seed in 1..=3u64 {
        let course = Course {
            reference: cfg.reference,
            world: World { channels: vec![] },
            reward: cfg.reward,
            ground: Default::default(),
            steps: cfg.max_steps,
        };
        let start = State::at_rest(cfg.reference.sample(0.0).p);
        let mut st = Stepper::new(Vehicle::new(p, start, cfg.arms), course, Wind::calm());
        let mut sensor = Sensor::new(noise, seed);
        let mut front = Companion::new(p).with_sensor_noise(&noise);
        pol.reset();
        let (mut est, mut raw, mut trk, mut reward) = (0.0, 0.0, 0.0, 0.0);
        for _ in 0..cfg.max_steps {
            let t = st.t();
            let m = sensor.read(&st, t);
            let r = cfg.reference.sample(t);
            let (me, re) = front.front(&m, &r);
            let truth = st.vehicle.state.p;
            est += (me.state.p - truth).xy().norm_squared();
            raw += (m.state.p - truth).xy().norm_squared();
            trk += (truth - r.p).xy().norm_squared();
            let u = front.back(pol.update(&me, &re));
            reward += st.step(&Command { rotors: u, arm_setpoints: cfg.arms }).reward;
        }
        let n = cfg.max_steps as f64;
        let (est, raw, trk) = ((est / n).sqrt(), (raw / n).sqrt(), (trk / n).sqrt());
        eprintln!(
            "seed {seed}: horizontal RMS: estimate error {:.2} cm, measurement error {:.2} cm, tracking error {:.2} cm; reward {reward:.2}",
            est * 100.0,
            raw * 100.0,
            trk * 100.0
        );
        assert!(est < 0.8 * raw, "seed {seed}: the observer's error {est} is not below the sensor's {raw}");
    }
}
