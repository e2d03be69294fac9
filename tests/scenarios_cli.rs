//! `ccdrl scenarios run` and `merge` on a small sweep written into a temp folder: sharded
//! runs (by `--shard`, by the Slurm variables, by the Indexed Job variables) merged equal the
//! unsharded run line for line, `--jobs` does not change the lines, merge refuses a missing or
//! duplicated flight, and a bad sweep file fails naming the file and the key.
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const MISSION: &str = include_str!("missions/short.toml");

const SWEEP: &str = r#"
name = "mini"
missions = ["short.toml"]
controllers = ["pid", "recovery"]
seeds = 2
seed = 3

[[cell]]
name = "nominal"

[[cell]]
name = "mass +20%"
plant.mass = 1.2

[[cell]]
name = "noise"
sensor = { sigma_p = 0.01, sigma_v = 0.05, sigma_att = 0.01, sigma_w = 0.02 }

[[cell]]
name = "gusts"
wind.sigma_g = 1.0
seeds = 3
"#;

/// 1 mission x (1 + 1 + 2 + 3 runs) x 2 controllers.
const FLIGHTS: usize = 14;

/// A fresh folder holding the mission and the sweep file.
fn setup(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ccdrl-scn-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("short.toml"), MISSION).unwrap();
    std::fs::write(dir.join("mini.toml"), SWEEP).unwrap();
    dir
}

/// Runs `ccdrl` with `args`, with no sharding variables but those in `env`.
fn ccdrl(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_ccdrl"));
    c.args(args).env("RUST_BACKTRACE", "0");
    for v in [
        "SLURM_ARRAY_TASK_ID",
        "SLURM_ARRAY_TASK_MIN",
        "SLURM_ARRAY_TASK_COUNT",
        "JOB_COMPLETION_INDEX",
        "CCDRL_SHARDS",
    ] {
        c.env_remove(v);
    }
    c.envs(env.iter().copied());
    c.output().unwrap()
}

fn ok(o: &Output) -> String {
    assert!(o.status.success(), "{}\n{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn p(path: &Path) -> &str {
    path.to_str().unwrap()
}

fn lines(path: &Path) -> Vec<String> {
    std::fs::read_to_string(path).unwrap().lines().map(str::to_string).collect()
}

fn run_shards(dir: &Path, out: &Path) {
    let file = dir.join("mini.toml");
    ok(&ccdrl(&["scenarios", "run", p(&file), "--out", p(out), "--shard", "0/3", "--jobs", "1"], &[]));
    // A Slurm array task (`--array=1-3`, so the index is ID - MIN) and an Indexed Job pod.
    let slurm = [("SLURM_ARRAY_TASK_ID", "2"), ("SLURM_ARRAY_TASK_MIN", "1"), ("SLURM_ARRAY_TASK_COUNT", "3")];
    let so = ok(&ccdrl(&["scenarios", "run", p(&file), "--out", p(out)], &slurm));
    assert!(so.contains("flights.shard-1-of-3.jsonl"), "{so}");
    let k8s = [("JOB_COMPLETION_INDEX", "2"), ("CCDRL_SHARDS", "3")];
    ok(&ccdrl(&["scenarios", "run", p(&file), "--out", p(out), "--shard", "auto"], &k8s));
}

#[test]
fn sharded_runs_merged_equal_the_unsharded_run_and_jobs_do_not_matter() {
    let dir = setup("shards");
    let file = dir.join("mini.toml");
    let (whole, whole1, shards, merged) =
        (dir.join("whole"), dir.join("whole1"), dir.join("shards"), dir.join("merged"));
    let stdout = ok(&ccdrl(&["scenarios", "run", p(&file), "--out", p(&whole), "--jobs", "2"], &[]));
    assert!(stdout.contains("flights/s"), "{stdout}");
    for f in ["flights.jsonl", "table.md", "summary.md", "heatmap_pid.svg", "heatmap_recovery.png"] {
        assert!(stdout.contains(p(&whole.join(f))), "{f} not reported written: {stdout}");
        assert!(whole.join(f).is_file(), "{f}");
    }
    let all = lines(&whole.join("flights.jsonl"));
    assert_eq!(all.len(), FLIGHTS);
    for (i, l) in all.iter().enumerate() {
        let v: serde_json::Value = serde_json::from_str(l).unwrap();
        assert_eq!(v["index"], i);
        assert!(v["report"]["reward"].is_f64() && v["scenario"]["plant"]["mass"].is_f64() && v["events"].is_array());
    }

    ok(&ccdrl(&["scenarios", "run", p(&file), "--out", p(&whole1), "--jobs", "1"], &[]));
    assert_eq!(lines(&whole1.join("flights.jsonl")), all, "--jobs 1 and --jobs 2 differ");

    run_shards(&dir, &shards);
    let shard0 = lines(&shards.join("flights.shard-0-of-3.jsonl"));
    assert_eq!(shard0.len(), 5);
    assert_eq!(shard0, all.iter().step_by(3).cloned().collect::<Vec<_>>());
    assert!(!shards.join("table.md").exists(), "a shard writes only its JSON lines");
    let out = ok(&ccdrl(&["scenarios", "merge", p(&shards), "--out", p(&merged)], &[]));
    assert!(out.contains(&format!("merged {FLIGHTS} flights")), "{out}");
    assert_eq!(lines(&merged.join("flights.jsonl")), all, "merged shards differ from the unsharded run");
    let table = |d: &Path| std::fs::read_to_string(d.join("table.md")).unwrap();
    assert_eq!(table(&merged), table(&whole));
    assert!(table(&whole).contains("| gusts | 3 |"), "{}", table(&whole));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn merge_refuses_a_missing_or_duplicated_flight() {
    let dir = setup("merge");
    let shards = dir.join("shards");
    run_shards(&dir, &shards);
    let missing = dir.join("missing");
    std::fs::create_dir_all(&missing).unwrap();
    for s in [0, 2] {
        let name = format!("flights.shard-{s}-of-3.jsonl");
        std::fs::copy(shards.join(&name), missing.join(&name)).unwrap();
    }
    let o = ccdrl(&["scenarios", "merge", p(&missing), "--out", p(&dir.join("m1"))], &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(err.contains("5 of the 14 flights of `mini` are missing") && err.contains("indices 1, 4, 7"), "{err}");

    let dup = dir.join("dup");
    std::fs::create_dir_all(&dup).unwrap();
    std::fs::copy(shards.join("flights.shard-1-of-3.jsonl"), dup.join("flights.shard-1-of-3.jsonl")).unwrap();
    let o = ccdrl(&["scenarios", "merge", p(&shards), p(&dup), "--out", p(&dir.join("m2"))], &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(err.contains("flight index 1 is duplicated"), "{err}");
    assert!(!dir.join("m2").join("flights.jsonl").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_bad_sweep_file_fails_naming_the_file_and_the_key() {
    let dir = setup("bad");
    let head = "name = \"mini\"\nmissions = [\"short.toml\"]\ncontrollers = [\"pid\"]\n";
    let cases = [
        ("[[cell]]\nname = \"m\"\nplant.mas = 1.1\n", "key `cell[0].plant`", "unknown field `mas`"),
        ("[[cell]]\nname = \"ok\"\n[[cell]]\nname = \"m\"\nplant.mass = -1.0\n", "key `cell[1].plant.mass`", "> 0"),
        ("[[cell]]\nname = \"m\"\nsensor.latency = 3\n", "key `cell[0].sensor.latency`", "0, 1 or 2"),
        ("[[cell]]\nname = \"m\"\nlatency = 1\n", "key `cell[0].latency`", "unknown key"),
        ("seedz = 4\n", "line 4", "unknown field `seedz`"),
        ("[monte_carlo]\ncases = 3\nmax_rat = 3\n", "line 6", "unknown field `max_rat`"),
        ("[failsafe]\nmax_tilt_deg = 200.0\n", "key `failsafe.max_tilt_deg`", "[5, 180]"),
        ("[failsafe]\nmax_tilt = 30.0\n", "key `failsafe.max_tilt`", "unknown key"),
    ];
    let file = dir.join("bad.toml");
    for (body, key, why) in cases {
        std::fs::write(&file, format!("{head}{body}")).unwrap();
        let o = ccdrl(&["scenarios", "run", p(&file), "--out", p(&dir.join("out"))], &[]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{body}");
        assert!(err.contains(p(&file)) && err.contains(key) && err.contains(why), "{body}: {err}");
    }
    std::fs::write(&file, "name = \"mini\"\nmissions = [\"short.toml\"]\ncontrollers = [\"pid\", \"pidd\"]\n").unwrap();
    let err = String::from_utf8_lossy(&ccdrl(&["scenarios", "run", p(&file)], &[]).stderr).into_owned();
    assert!(
        err.contains(p(&file)) && err.contains("key `controllers[1]`") && err.contains("unknown controller"),
        "{err}"
    );
    let o = ccdrl(&["scenarios", "run", p(&dir.join("mini.toml")), "--shard", "3/3"], &[]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("out of range"));
    std::fs::remove_dir_all(&dir).unwrap();
}
