//! Evaluation of a deterministic controller on a mode: the nominal figure-8 reward, seeded random
//! starts, and a full flight with the flight metrics (MODEL.md "Flight metrics").

use ccdrl_sitl::controller::Controller;
use ccdrl_sitl::env::{run_episode, Env, EnvConfig, StartDist};
use ccdrl_sitl::metrics::FlightReport;
use ccdrl_sitl::observation::OBS_DIM;
use ccdrl_sitl::scenario::GroundSpec;
use ccdrl_sitl::sensor::Sensor;
use ccdrl_sitl::stepper::{Course, Stepper};
use ccdrl_sitl::vehicle::{Command, Vehicle};
use ccdrl_sitl::wind::Wind;
use ccdrl_sitl::world::World;
use ccdrl_sitl::State;
use serde::Serialize;

/// Undiscounted reward of the nominal episode (p_ref(0), level, at rest) under `policy` (obs -> a0).
pub fn nominal_reward(cfg: &EnvConfig, policy: impl FnMut(&[f64; OBS_DIM]) -> [f64; 4]) -> f64 {
    let mut c = *cfg;
    c.start = StartDist::Nominal;
    run_episode(&mut Env::new(c, 0), policy).0
}

/// Results of seeded random starts.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct RandomStarts {
    /// Episodes flown.
    pub episodes: usize,
    /// Episodes that crashed.
    pub crashes: usize,
    /// Mean undiscounted reward.
    pub mean_reward: f64,
    /// Lowest undiscounted reward.
    pub min_reward: f64,
}

/// `n` episodes from `StartDist::default_random()` starts drawn from ChaCha8(`seed`).
pub fn random_starts(
    cfg: &EnvConfig,
    n: usize,
    seed: u64,
    mut policy: impl FnMut(&[f64; OBS_DIM]) -> [f64; 4],
) -> RandomStarts {
    let mut c = *cfg;
    c.start = StartDist::default_random();
    let mut env = Env::new(c, seed);
    let mut r = RandomStarts { episodes: n, crashes: 0, mean_reward: 0.0, min_reward: f64::INFINITY };
    for _ in 0..n {
        let (ret, crashed) = run_episode(&mut env, &mut policy);
        r.crashes += crashed as usize;
        r.mean_reward += ret / n as f64;
        r.min_reward = r.min_reward.min(ret);
    }
    r
}

/// Flies `ctrl` along the env's reference from the nominal start with the mode's fixed arms for
/// `cfg.max_steps` control intervals (or until a crash) through the one stepper, and reports the
/// flight metrics.
pub fn fly(cfg: &EnvConfig, ctrl: &mut dyn Controller) -> FlightReport {
    let p = cfg.params;
    let r0 = cfg.reference.sample(0.0);
    let course = Course {
        reference: cfg.reference,
        world: World { channels: vec![] },
        reward: cfg.reward,
        ground: GroundSpec::default(),
        steps: cfg.max_steps,
    };
    let mut st = Stepper::new(Vehicle::new(p, State::at_rest(r0.p), cfg.arms), course, Wind::calm());
    let mut sensor = Sensor::ideal();
    ctrl.reset();
    while !st.end().is_over() {
        let m = sensor.measure(&st.vehicle, st.t());
        let u = ctrl.update(&m, &cfg.reference.sample(m.t));
        st.step(&Command { rotors: u, arm_setpoints: cfg.arms });
    }
    st.report()
}
