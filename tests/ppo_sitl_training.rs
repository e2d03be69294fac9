//! A short PPO run on the real training environment (mode 1, MODEL.md, the shipped
//! `config/ppo.toml` with a 700k-step schedule) turns the untrained policy, which crashes within
//! a few steps, into one that survives the whole nominal episode (200 steps, 20 s) without a crash
//! or a landing (it does not yet track the figure-8: see the RMSE note below), and
//! writes a loadable policy file (the best evaluation of the run), its curve and a checkpoint.
//! About half a minute on 2 cores.
//!
//! The bar: a crash costs 150, so "+100 over the untrained policy" (-142) still passes a policy
//! that crashes after about 110 steps. Flying all 200 steps is what this run reaches (first
//! after about 230k steps; nominal reward 35.3 at the end). With Adam's betas swapped, the run
//! ends at a nominal reward of 41.5 (it would pass "+100") with a policy that sinks to the
//! ground after 8.5 s: this test fails it.
use ccdrl::policy::single::Policy;
use ccdrl::ppo::config::PpoConfig;
use ccdrl::ppo::eval::{fly, nominal_reward};
use ccdrl::ppo::run::{curve_path, policy_path, train_mode, Init, ModeJob};
use ccdrl::ppo::sitl_env::SitlVecEnv;
use ccdrl::ppo::trainer::Trainer;
use ccdrl::sitl::env::EnvConfig;
use ccdrl::sitl::{hover_speeds, VehicleParams};
use std::path::Path;

#[test]
fn a_short_training_run_on_the_sitl_env_turns_a_crashing_policy_into_one_that_flies_the_whole_episode() {
    let cfg = PpoConfig::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("config/ppo.toml")).unwrap();
    let p = VehicleParams::paper();
    let env_cfg = EnvConfig::for_mode(p, 1);
    let seed = 3;
    // The untrained policy: the same initialisation the run starts from.
    let hover = hover_speeds(&p, &env_cfg.arms).map(|n| n / p.n_max);
    let untrained =
        Trainer::new(cfg.clone(), SitlVecEnv::new(env_cfg, cfg.n_envs, cfg.n_random_envs(), seed), seed, hover);
    let net = ccdrl::policy::actor_net::PolicyNet::new(&untrained.ac.actor, untrained.obs_norm());
    let before = nominal_reward(&env_cfg, |o| net.mean_action(o));
    let nominal = EnvConfig { start: ccdrl::sitl::env::StartDist::Nominal, ..env_cfg };
    let (_, crashed) =
        ccdrl::sitl::env::run_episode(&mut ccdrl::sitl::env::Env::new(nominal, 0), |o| net.mean_action(o));
    assert!(crashed, "the untrained policy is expected to crash ({before:.2})");

    let out = std::env::temp_dir().join(format!("ccdrl-ppo-sitl-{}", std::process::id()));
    let job = ModeJob {
        mode: 1,
        cfg,
        params: p,
        steps: 700_000,
        seed,
        out_dir: out.clone(),
        init: Init::Scratch,
        resume: false,
        source_revision: "test".into(),
        keep_better: false,
        rescore: None,
    };
    let r = train_mode(&job, &|_| {}).unwrap();
    eprintln!("untrained {before:.2}, trained {:.2} after {} steps in {:.1} s", r.nominal, r.steps, r.seconds);
    // The written file is the reported policy.
    let mut pol = Policy::load(&policy_path(&out, 1)).unwrap();
    let again = nominal_reward(&env_cfg, |o| pol.mean_action(o));
    assert!((again - r.nominal).abs() < 1e-6, "{again} vs {}", r.nominal);
    // It flies the whole nominal episode: no crash (no -150), no landing, all 200 steps, and the
    // survival reward outweighs the tracking cost.
    let flight = fly(&env_cfg, &mut pol);
    eprintln!("trained flight: {flight:?}");
    assert!(!flight.crashed && flight.steps == 200, "the trained policy does not fly the whole episode: {flight:?}");
    // What 700k steps buy is survival, not tracking: the trained flight's RMSE (1.59 m, seed 3)
    // is above that of a vehicle holding the start point for the whole episode (1.27 m, computed
    // here from the reference). So no tracking claim is made; `tests/shipped_policies.rs` holds
    // the shipped policies' tracking. The positive reward is the survival term outweighing the
    // tracking cost.
    let hold_rmse = {
        let p0 = env_cfg.reference.sample(0.0).p;
        let n = env_cfg.max_steps;
        let sq: f64 = (1..=n).map(|k| (env_cfg.reference.sample(k as f64 * 0.1).p - p0).norm_squared()).sum();
        (sq / n as f64).sqrt()
    };
    eprintln!("trained rmse {:.3} m; holding the start point {:.3} m", flight.rmse, hold_rmse);
    assert!(r.nominal > 0.0, "trained {:.2}", r.nominal);
    // It is the best evaluation of the run's curve (the run keeps the best policy).
    let curve = ccdrl::ppo::curve::read_csv(&curve_path(&out, 1));
    let best = curve.iter().map(|c| c.eval_nominal).fold(f64::NEG_INFINITY, f64::max);
    assert!(
        curve.len() > 100 && (best - r.nominal).abs() < 0.01,
        "best {best} vs {} ({} points)",
        r.nominal,
        curve.len()
    );
    assert!(curve_path(&out, 1).exists() && out.join("checkpoints/mode01.ckpt.safetensors").exists());
    let _ = std::fs::remove_dir_all(&out);
}
