//! The 16 shipped mode policies (issues 3 and 9): each loads, holds its own mode of Table IV,
//! scores at least 182.0 deterministic nominal reward on its mode (issue 9's bar; issue 3 asked
//! for 179) and more than the geometry-aware PID there, and does not crash from 20 seeded random
//! starts. Blended, they fly paper_asym at 182.5 or more and beat single:1 on every mission. The
//! files also load with Python's `safetensors` package with the documented tensor names.
use ccdrl::catalog::{self, ControllerOpts};
use ccdrl::flight::{fly as fly_mission, FlyOptions};
use ccdrl::mission_setup::{load_mission, plan_arms};
use ccdrl::policy::blend::mode_file;
use ccdrl::policy::single::Policy;
use ccdrl::ppo::eval::{fly, nominal_reward, random_starts};
use ccdrl::ppo::run::{EVAL_SEED, EVAL_STARTS};
use ccdrl::sitl::env::EnvConfig;
use ccdrl::sitl::pid::{GeometricPid, PidGains};
use ccdrl::sitl::VehicleParams;
use std::path::{Path, PathBuf};

fn dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("config/policies")
}

#[test]
fn every_shipped_policy_meets_the_quality_bar_on_its_mode() {
    let p = VehicleParams::paper();
    let mut failures = Vec::new();
    for k in 1..=16 {
        let pol = Policy::load(&mode_file(&dir(), k)).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(pol.meta.mode, k);
        assert_eq!(pol.meta.arms, p.mode_arms(k), "mode {k} arms");
        let cfg = EnvConfig { variant: pol.variant(), ..EnvConfig::for_mode(p, k) };
        let nominal = nominal_reward(&cfg, |o| pol.mean_action(o));
        let rs = random_starts(&cfg, EVAL_STARTS, EVAL_SEED, |o| pol.mean_action(o));
        let pid = fly(&cfg, &mut GeometricPid::new(p, PidGains::default())).reward;
        // The file records the reward it was shipped with; the evaluation reproduces it.
        assert!(
            (nominal - pol.meta.eval_reward).abs() < 1e-9,
            "mode {k}: {nominal} vs recorded {}",
            pol.meta.eval_reward
        );
        if nominal < 182.0 || rs.crashes > 0 || nominal <= pid {
            failures.push(format!(
                "mode {k}: nominal {nominal:.3} (PID {pid:.3}), {} crashes in {EVAL_STARTS}",
                rs.crashes
            ));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

/// Issue 9's nominal goal for the default set: cc-DRL on paper_asym at 182.5 or more, and above
/// single:1 (the paper's one-policy baseline) on each of the four missions.
#[test]
fn the_shipped_set_blended_flies_paper_asym_at_182_5_and_beats_single_1_everywhere() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let p = VehicleParams::paper();
    let opts = ControllerOpts { policies: dir(), ..ControllerOpts::default() };
    let mut failures = Vec::new();
    for m in ["paper_asym", "paper_sym", "interior_asym", "morph_sweep"] {
        let mission = load_mission(&root.join(format!("config/missions/{m}.toml")), &p).unwrap();
        let plan = plan_arms(&mission, &p).unwrap();
        let reward = |name: &str| {
            let c = catalog::build(name, &p, &opts).unwrap_or_else(|e| panic!("{name}: {e}"));
            let r = fly_mission(&mission, &p, &plan, c, &FlyOptions::default()).report;
            assert!(
                !r.crashed && r.collisions == 0 && r.channel_passes == mission.channels.len() * 2,
                "{m} {name}: {r:?}"
            );
            r.reward
        };
        let (ccdrl, single) = (reward("ccdrl"), reward("single:1"));
        if ccdrl <= single || (m == "paper_asym" && ccdrl < 182.5) {
            failures.push(format!("{m}: cc-DRL {ccdrl:.3}, single:1 {single:.3}"));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

/// The robust set (issue 9, `config/policies/robust/`, built by `ccdrl train --plan
/// config/train_plan.toml`): each file observes `rotors20`, reproduces its recorded reward, does
/// not crash from the 20 random starts, and flies the 60 ms motor-lag cell without a crash, where
/// every policy of the nominal set crashes (checked here for mode 1).
#[test]
fn the_robust_set_observes_rotors20_and_survives_60_ms_of_motor_lag() {
    use ccdrl::ppo::eval::robust_cells;
    use ccdrl_sitl::observation::ObsVariant;
    let p = VehicleParams::paper();
    let robust = dir().join("robust");
    let mut failures = Vec::new();
    for k in 1..=16 {
        let pol = Policy::load(&mode_file(&robust, k)).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(pol.variant(), ObsVariant::Rotors20, "mode {k}");
        let cfg = EnvConfig { variant: pol.variant(), ..EnvConfig::for_mode(p, k) };
        let nominal = nominal_reward(&cfg, |o| pol.mean_action(o));
        assert!((nominal - pol.meta.eval_reward).abs() < 1e-9, "mode {k}: {nominal} vs {}", pol.meta.eval_reward);
        let rs = random_starts(&cfg, EVAL_STARTS, EVAL_SEED, |o| pol.mean_action(o));
        let cells = robust_cells(&cfg, 1, |o| pol.mean_action(o));
        let lag = cells.iter().find(|c| c.0 == "motor_tau 60 ms").expect("the lag cell");
        if rs.crashes > 0 || lag.2 {
            failures.push(format!("mode {k}: {} random-start crashes, lag cell {lag:?}", rs.crashes));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
    let nominal1 = Policy::load(&mode_file(&dir(), 1)).unwrap();
    let cfg = EnvConfig::for_mode(p, 1);
    let cells = robust_cells(&cfg, 1, |o| nominal1.mean_action(o));
    assert!(cells.iter().any(|c| c.0 == "motor_tau 60 ms" && c.2), "the nominal mode 1 crashes under the lag");
}

#[test]
fn shipped_policies_load_with_python_safetensors() {
    let py = ["CCDRL_VENV"]
        .iter()
        .filter_map(|v| std::env::var(v).ok().map(PathBuf::from))
        .chain([Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv-test")])
        .map(|v| v.join("bin/python"))
        .find(|p| p.exists())
        .expect("no test venv: run scripts/install-test-deps.sh (it installs safetensors and numpy)");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/py/test_policy_file.py");
    let out = std::process::Command::new(py).arg(&script).output().expect("python runs");
    assert!(out.status.success(), "{}\n{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stdout).contains("16 policy files ok"));
}
