//! `ccdrl train --plan` (issue 9): a short plan of the shipped recipe (the robust PPO config:
//! rotors20, domain randomisation, robust selection), with a scratch stage, a neighbour warm
//! start and a refinement, run twice with the same seed on 2 jobs gives policy files with equal
//! SHA-256; a rerun in the same directory skips the finished units; a policy file names its
//! observation variant.
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn ccdrl(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ccdrl"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env("RUST_BACKTRACE", "0")
        .output()
        .expect("ccdrl runs")
}

fn sha(p: &Path) -> String {
    let b = std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    Sha256::digest(&b).iter().map(|x| format!("{x:02x}")).collect()
}

fn plan_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ccdrl-train-plan-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let ppo = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/ppo_robust.toml");
    std::fs::copy(ppo, d.join("ppo_robust.toml")).unwrap();
    std::fs::write(
        d.join("plan.toml"),
        "name = \"short\"\nppo = \"ppo_robust.toml\"\nseed = 5\n\
         [[stage]]\nname = \"scratch\"\nmodes = [1]\ninit = \"scratch\"\nsteps = 122_880\n\
         [[stage]]\nname = \"neighbours\"\nmodes = [2, 3]\ninit = \"neighbour\"\nsteps = 61_440\n\
         [[stage]]\nname = \"refine\"\nmodes = [2]\ninit = \"self\"\nsteps = 40_960\n",
    )
    .unwrap();
    d
}

#[test]
fn a_plan_run_twice_with_one_seed_gives_bit_identical_policies_and_a_rerun_skips_done_units() {
    let d = plan_dir("twice");
    let plan = d.join("plan.toml");
    let (a, b) = (d.join("a"), d.join("b"));
    for out in [&a, &b] {
        let o = ccdrl(&["train", "--plan", plan.to_str().unwrap(), "--out", out.to_str().unwrap(), "--jobs", "2"]);
        let text = format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
        assert!(o.status.success(), "{text}");
        assert!(text.contains("neighbours mode  2 (from 1)") && text.contains("refine mode  2 (from 2)"), "{text}");
    }
    for k in [1, 2, 3] {
        let f = format!("mode{k:02}.safetensors");
        assert_eq!(sha(&a.join(&f)), sha(&b.join(&f)), "{f} differs between two runs of one seed");
    }
    // The set holds the refined mode 2, and the stages keep their own files.
    assert_eq!(sha(&a.join("mode02.safetensors")), sha(&a.join("stages/refine/mode02.safetensors")));
    assert!(a.join("stages/neighbours/mode02.done.json").exists());
    let summary = std::fs::read_to_string(a.join("summary.md")).unwrap();
    assert!(summary.contains("| 2 | refine | 2 |") && summary.contains("| 4 | - | - | not trained"), "{summary}");
    let f = ccdrl::policy::file::PolicyFile::load(&a.join("mode03.safetensors")).unwrap();
    assert_eq!(f.meta.variant, ccdrl_sitl::observation::ObsVariant::Rotors20);
    assert_eq!(f.meta.warm_start_from, Some(1));
    // A rerun finds every unit done and only reassembles.
    let before = sha(&a.join("mode02.safetensors"));
    let o = ccdrl(&["train", "--plan", plan.to_str().unwrap(), "--out", a.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(o.status.success() && text.contains("4 unit(s) already done"), "{text}");
    assert_eq!(sha(&a.join("mode02.safetensors")), before);
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn shards_split_the_units_and_a_bad_shard_or_plan_is_refused() {
    let d = plan_dir("bad");
    let plan = d.join("plan.toml");
    let o = ccdrl(&["train", "--plan", plan.to_str().unwrap(), "--shard", "2/2"]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && e.contains("--shard 2/2") && e.contains("out of range"), "{e}");
    std::fs::write(d.join("bad.toml"), "name = \"x\"\nppo = \"ppo_robust.toml\"\nseed = 1\n[[stage]]\nname = \"r\"\nmodes = [3]\ninit = \"self\"\nsteps = 10\n").unwrap();
    let o = ccdrl(&["train", "--plan", d.join("bad.toml").to_str().unwrap()]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && e.contains("bad.toml") && e.contains("no earlier policy"), "{e}");
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn a_blend_selected_stage_keeps_a_policy_whose_reported_mission_reward_is_what_ccdrl_flies() {
    let d = std::env::temp_dir().join(format!("ccdrl-train-plan-blend-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    std::fs::copy(root.join("config/ppo.toml"), d.join("ppo.toml")).unwrap();
    let mission = root.join("config/missions/paper_asym.toml");
    std::fs::write(
        d.join("plan.toml"),
        format!(
            "name = \"blend\"\nppo = \"ppo.toml\"\nseed = 3\n\
             [[stage]]\nname = \"a\"\nmodes = \"all\"\ninit = \"scratch\"\nsteps = 4096\n\
             [[stage]]\nname = \"b\"\nmodes = [1]\ninit = \"self\"\nsteps = 8192\n\
             select_missions = [\"{}\"]\n",
            mission.display()
        ),
    )
    .unwrap();
    let plan = d.join("plan.toml");
    let (a, b) = (d.join("a"), d.join("b"));
    for out in [&a, &b] {
        let o = ccdrl(&["train", "--plan", plan.to_str().unwrap(), "--out", out.to_str().unwrap(), "--jobs", "2"]);
        let text = format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
        assert!(o.status.success() && text.contains("b mode  1 (from 1)"), "{text}");
        assert!(text.contains("cc-DRL on the selection missions"), "{text}");
    }
    assert_eq!(sha(&a.join("mode01.safetensors")), sha(&b.join("mode01.safetensors")));
    let done: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("stages/b/mode01.done.json")).unwrap()).unwrap();
    let claimed = done["blend_reward"].as_f64().expect("the marker records the blend reward");
    // The assembled set, flown as a user flies it: the reward the plan selected by.
    let o = ccdrl(
        &["fly", mission.to_str().unwrap(), "--policies", a.to_str().unwrap(), "--json", "--out"]
            .into_iter()
            .chain([d.join("fly").to_str().unwrap()])
            .collect::<Vec<_>>(),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let flown: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(flown["reward"].as_f64().unwrap(), claimed, "{flown}");
    std::fs::remove_dir_all(&d).ok();
}

/// `ccdrl train --all` is a plan generated from its flags on the same runner: the scratch mode
/// first, a neighbour from it (done markers under `stages/`, the policies straight in `--out`),
/// mode k seeded `--seed` + k; `--only` starts a mode no neighbour in the run reaches from a
/// neighbour's file in `--out`, `--from K` from mode K's file at any distance, and a rerun
/// without `--resume` trains again. Breaks if the `--only` disk neighbour is dropped (mode 3
/// would fail with "no mode can start") or the seeds stop being `--seed` + k.
#[test]
fn train_all_runs_a_plan_of_its_flags_on_the_plan_runner() {
    let d = std::env::temp_dir().join(format!("ccdrl-train-all-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    let out = d.to_str().unwrap();
    let all = |extra: &[&str]| {
        let mut args = vec!["train", "--all", "--steps", "4096", "--warm-steps", "4096", "--seed", "3", "--out", out];
        args.extend_from_slice(extra);
        let o = ccdrl(&args);
        let text = format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
        assert!(o.status.success(), "{text}");
        text
    };
    let meta =
        |k: usize| ccdrl::policy::file::PolicyFile::load(&d.join(format!("mode{k:02}.safetensors"))).unwrap().meta;
    let text = all(&["--only", "1,2", "--jobs", "2"]);
    assert!(text.contains("scratch mode  1 (scratch)") && text.contains("neighbour mode  2 (from 1)"), "{text}");
    assert!(d.join("stages/neighbour/mode02.done.json").exists() && d.join("curves/summary.md").exists());
    assert_eq!((meta(1).seed, meta(2).seed, meta(2).warm_start_from), (4, 5, Some(1)));
    let text = all(&["--only", "3"]);
    assert!(text.contains("file mode  3 (from 1)"), "{text}");
    let text = all(&["--only", "8", "--from", "2"]);
    assert!(text.contains("file mode  8 (from 2)"), "{text}");
    assert_eq!(meta(8).warm_start_from, Some(2));
    let text = all(&["--only", "1,2"]);
    assert!(text.contains("scratch mode  1 (scratch)") && !text.contains("already done"), "{text}");
    std::fs::remove_dir_all(&d).ok();
}

/// The shipped sensing plan's shape in miniature: a paper12 stage, then a stage with its own PPO
/// config (`ppo = ...`: the `ff15` input, trained in the companion's loop) refining it. Two runs
/// of one seed give equal files, and the set's policy is the widened `ff15` one. Seen to fail with
/// the stage's config ignored (the plan's config for every unit).
#[test]
fn a_stage_with_its_own_ppo_config_widens_the_input_and_stays_deterministic() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let d = std::env::temp_dir().join(format!("ccdrl-train-plan-own-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    for f in ["ppo.toml", "ppo_sensing_ff15.toml"] {
        std::fs::copy(root.join("config").join(f), d.join(f)).unwrap();
    }
    let plan = d.join("plan.toml");
    std::fs::write(
        &plan,
        "name = \"own\"\nppo = \"ppo.toml\"\nseed = 9\n\
         [[stage]]\nname = \"a\"\nmodes = [1]\ninit = \"scratch\"\nsteps = 8192\n\
         [[stage]]\nname = \"b\"\nmodes = [1]\ninit = \"self\"\nsteps = 8192\nppo = \"ppo_sensing_ff15.toml\"\n",
    )
    .unwrap();
    let (a, b) = (d.join("a"), d.join("b"));
    for out in [&a, &b] {
        let o = ccdrl(&["train", "--plan", plan.to_str().unwrap(), "--out", out.to_str().unwrap(), "--jobs", "2"]);
        let text = format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
        assert!(o.status.success(), "{text}");
    }
    assert_eq!(sha(&a.join("mode01.safetensors")), sha(&b.join("mode01.safetensors")));
    let f = ccdrl::policy::file::PolicyFile::load(&a.join("mode01.safetensors")).unwrap();
    assert_eq!(f.meta.variant, ccdrl_sitl::observation::ObsVariant::Ff15);
    let g = ccdrl::policy::file::PolicyFile::load(&a.join("stages/a/mode01.safetensors")).unwrap();
    assert_eq!(g.meta.variant, ccdrl_sitl::observation::ObsVariant::Paper12);
    std::fs::remove_dir_all(&d).ok();
}
