//! Evaluation of a deterministic controller on a mode: the nominal figure-8 reward, seeded random
//! starts, and a full flight with the flight metrics (MODEL.md "Flight metrics").

use ccdrl_sitl::controller::Controller;
use ccdrl_sitl::env::{run_episode, Env, EnvConfig, StartDist};
use ccdrl_sitl::metrics::FlightReport;
use ccdrl_sitl::observation::OBS_MAX;
use ccdrl_sitl::scenario::GroundSpec;
use ccdrl_sitl::scenario::{PlantSpec, Scenario, SensorSpec, WindSpec};
use ccdrl_sitl::sensor::Sensor;
use ccdrl_sitl::stepper::{Course, Stepper};
use ccdrl_sitl::vehicle::{Command, Vehicle};
use ccdrl_sitl::wind::Wind;
use ccdrl_sitl::world::World;
use ccdrl_sitl::State;
use serde::Serialize;

/// Undiscounted reward of the nominal episode (p_ref(0), level, at rest) under `policy` (obs -> a0).
pub fn nominal_reward(cfg: &EnvConfig, policy: impl FnMut(&[f64; OBS_MAX]) -> [f64; 4]) -> f64 {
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
    mut policy: impl FnMut(&[f64; OBS_MAX]) -> [f64; 4],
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

/// The single-perturbation cells of the robustness table (`config/scenarios/robustness.toml`,
/// issue 9's goals) as the training task sees them: each alone, on the mode's figure-8 from the
/// nominal start. Random cells (noise, gusts) fly `seeds` seeds each.
pub fn robustness_cells(seeds: u64) -> Vec<(String, Scenario)> {
    let plant = |name: &str, p: PlantSpec| (name.to_string(), Scenario { plant: p, ..Scenario::default() });
    let d = PlantSpec::default();
    let mut cells = vec![
        plant("mass -10%", PlantSpec { mass: 0.9, ..d }),
        plant("mass +10%", PlantSpec { mass: 1.1, ..d }),
        plant("k_f -10%", PlantSpec { k_f: 0.9, ..d }),
        plant("inertia +30%", PlantSpec { inertia: 1.3, ..d }),
        plant("motor_tau 60 ms", PlantSpec { motor_tau: Some(0.060), ..d }),
        (
            "latency 1 step".to_string(),
            Scenario { sensor: SensorSpec { latency: 1, ..SensorSpec::default() }, ..Scenario::default() },
        ),
    ];
    for seed in 1..=seeds {
        let noise = SensorSpec::gaussian(0.01, 0.05, 0.01, 0.02);
        cells.push((format!("noise high #{seed}"), Scenario { seed, sensor: noise, ..Scenario::default() }));
        let wind = WindSpec { sigma_g: 1.0, ..WindSpec::default() };
        cells.push((format!("gusts 1 N #{seed}"), Scenario { seed, wind, ..Scenario::default() }));
    }
    cells
}

/// A policy's score on [`robustness_cells`]: the selection rule of a training plan ranks by
/// crashes (fewest first), then by the nominal reward.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct RobustScore {
    /// Cells flown.
    pub cells: usize,
    /// Cells that crashed.
    pub crashes: usize,
    /// Mean undiscounted reward over the cells.
    pub mean_reward: f64,
    /// Lowest reward of a cell.
    pub min_reward: f64,
}

/// Flies every robustness cell once with `policy` on `cfg`'s task (nominal start):
/// (cell, reward, crashed) per cell.
pub fn robust_cells(
    cfg: &EnvConfig,
    seeds: u64,
    mut policy: impl FnMut(&[f64; OBS_MAX]) -> [f64; 4],
) -> Vec<(String, f64, bool)> {
    let mut c = *cfg;
    c.start = StartDist::Nominal;
    c.randomise = None;
    robustness_cells(seeds)
        .into_iter()
        .map(|(name, sc)| {
            let mut env = Env::new(c, 0);
            env.fixed = Some(sc);
            let (ret, crashed) = run_episode(&mut env, &mut policy);
            (name, ret, crashed)
        })
        .collect()
}

/// [`robust_cells`] summed up.
pub fn robust_score(cfg: &EnvConfig, seeds: u64, policy: impl FnMut(&[f64; OBS_MAX]) -> [f64; 4]) -> RobustScore {
    let cells = robust_cells(cfg, seeds, policy);
    let n = cells.len();
    RobustScore {
        cells: n,
        crashes: cells.iter().filter(|c| c.2).count(),
        mean_reward: cells.iter().map(|c| c.1).sum::<f64>() / n.max(1) as f64,
        min_reward: cells.iter().map(|c| c.1).fold(f64::INFINITY, f64::min),
    }
}
