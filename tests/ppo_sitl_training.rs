//! A short PPO run on the real training environment (mode 1, MODEL.md, the shipped
//! `config/ppo.toml` with a 700k-step schedule) clearly improves the deterministic nominal
//! reward over the untrained policy, and writes a loadable policy file, its curve and a
//! checkpoint. About half a minute on 2 cores.
use ccdrl::policy::controller::Policy;
use ccdrl::ppo::config::PpoConfig;
use ccdrl::ppo::eval::nominal_reward;
use ccdrl::ppo::run::{curve_path, policy_path, train_mode, Init, ModeJob};
use ccdrl::ppo::sitl_env::SitlVecEnv;
use ccdrl::ppo::trainer::Trainer;
use ccdrl::sitl::env::EnvConfig;
use ccdrl::sitl::{hover_speeds, VehicleParams};
use std::path::Path;

#[test]
fn a_short_training_run_on_the_sitl_env_clearly_beats_the_untrained_policy() {
    let cfg = PpoConfig::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("config/ppo.toml")).unwrap();
    let p = VehicleParams::paper();
    let env_cfg = EnvConfig::for_mode(p, 1);
    let seed = 3;
    // The untrained policy: the same initialisation the run starts from.
    let hover = hover_speeds(&p, &env_cfg.arms).map(|n| n / p.n_max);
    let untrained =
        Trainer::new(cfg.clone(), SitlVecEnv::new(env_cfg, cfg.n_envs, cfg.n_random_envs(), seed), seed, hover);
    let net = ccdrl::policy::net::PolicyNet::new(&untrained.ac.actor, untrained.obs_norm());
    let before = nominal_reward(&env_cfg, |o| net.mean_action(o));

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
    };
    let r = train_mode(&job, &|_| {}).unwrap();
    eprintln!("untrained {before:.2}, trained {:.2} after {} steps in {:.1} s", r.nominal, r.steps, r.seconds);
    assert!(r.nominal > before + 100.0, "trained {:.2} vs untrained {before:.2}", r.nominal);

    // The written file is the reported policy.
    let pol = Policy::load(&policy_path(&out, 1)).unwrap();
    let again = nominal_reward(&env_cfg, |o| pol.mean_action(o));
    assert!((again - r.nominal).abs() < 1e-6, "{again} vs {}", r.nominal);
    assert!(curve_path(&out, 1).exists() && out.join("checkpoints/mode01.ckpt.safetensors").exists());
    let _ = std::fs::remove_dir_all(&out);
}
