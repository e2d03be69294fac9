//! Issue 21: the training environment steps the companion's front end the service flies a
//! policy in. A mode policy flown in the environment with `companion` on (observer told the
//! cell's sigmas, latency predictor, motor-lag compensation) scores, cell for cell, exactly what
//! the in-process flight of the same figure-8 with the policy inside `Compensated` scores (the
//! flight `ccdrl eval` reports as "compensated" and `ccdrl fly` and the service fly). Seen to fail
//! once: with `Env::measure` building the input from the raw measurement instead of the front
//! end's, the noise, lag and latency cells differ.
use ccdrl::flight::{fly, FlyOptions};
use ccdrl::policy::blend::mode_file;
use ccdrl::policy::single::Policy;
use ccdrl::ppo::eval::{robust_cells, robustness_cells};
use ccdrl::sitl::compensate::Compensated;
use ccdrl::sitl::env::EnvConfig;
use ccdrl::sitl::mission::{ArmPlan, Mission};
use ccdrl::sitl::scenario::{Scenario, SensorSpec};
use ccdrl::sitl::VehicleParams;
use std::path::Path;

fn flight(pol: &Policy, p: &VehicleParams, sc: Scenario) -> f64 {
    let arms = ArmPlan::Fixed { lengths: pol.meta.arms };
    let mission = Mission::figure8("figure8".into(), pol.meta.arms);
    let c = Compensated::new(pol.clone(), *p).with_sensor_noise(&sc.sensor);
    let opts = FlyOptions { scenario: sc, ..Default::default() };
    fly(&mission, p, &arms, Box::new(c), &opts).report.reward
}

#[test]
fn the_environment_with_the_companion_scores_every_cell_as_the_compensated_flight() {
    let p = VehicleParams::paper();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/policies");
    let pol = Policy::load(&mode_file(&dir, 1)).unwrap();
    let cfg = EnvConfig { variant: pol.variant(), companion: true, ..EnvConfig::for_mode(p, 1) };
    let bare = EnvConfig { companion: false, ..cfg };
    let mut cells = robustness_cells(1);
    // The sub-step stamped state latency of issue 20, which the front end predicts away.
    let late = SensorSpec { state_latency: 0.03, ..SensorSpec::default() };
    cells.push(("state 30 ms late".into(), Scenario { sensor: late, ..Scenario::default() }));
    let mut differs = 0;
    let in_envs = robust_cells_with(&cfg, &cells, &pol);
    for ((name, sc), (_, in_env, _)) in cells.iter().zip(&in_envs) {
        let flown = flight(&pol, &p, *sc);
        eprintln!("{name:<18} environment {in_env:9.4}  flight {flown:9.4}");
        assert!((in_env - flown).abs() < 1e-9, "{name}: environment {in_env} vs flight {flown}");
        let (_, raw, _) = &robust_cells_with(&bare, &[(name.clone(), *sc)], &pol)[0];
        differs += usize::from((raw - flown).abs() > 1e-6);
    }
    // The bare environment differs wherever the front end acts: noise, lag, both latencies.
    assert!(differs >= 4, "only {differs} cells differ from the bare environment");
    // And robust_cells (the plan's selection) flies its cells through it.
    let sel = robust_cells(&cfg, 1, |o| pol.mean_action(o));
    for ((name, r, _), (_, mine, _)) in sel.iter().zip(&in_envs) {
        assert_eq!(r, mine, "{name}");
    }
}

/// `cells` flown in environments of `cfg` (nominal start), as `robust_cells` flies its own.
fn robust_cells_with(cfg: &EnvConfig, cells: &[(String, Scenario)], pol: &Policy) -> Vec<(String, f64, bool)> {
    use ccdrl::sitl::env::{run_episode, Env};
    cells
        .iter()
        .map(|(name, sc)| {
            let mut env = Env::new(*cfg, 0);
            env.fixed = Some(*sc);
            let (ret, crashed) = run_episode(&mut env, |o| pol.mean_action(o));
            (name.clone(), ret, crashed)
        })
        .collect()
}
