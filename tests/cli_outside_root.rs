//! The commands that read the repository's `config/` work from any current directory when given
//! the files (`--policy`, `--vehicle`, `--config`, `--policies`), and without them fail with a
//! message naming the missing file and the option that sets it.
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// An empty temporary directory, the current directory of the commands below.
fn elsewhere(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ccdrl-cwd-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn ccdrl(cwd: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ccdrl"))
        .current_dir(cwd)
        .args(args)
        .env("RUST_BACKTRACE", "0")
        .env("RUST_LIB_BACKTRACE", "0")
        .output()
        .expect("running ccdrl")
}

fn abs(rel: &str) -> String {
    root().join(rel).display().to_string()
}

fn ok(o: &Output) -> String {
    assert!(
        o.status.success(),
        "failed: {}\n{}",
        String::from_utf8_lossy(&o.stderr),
        String::from_utf8_lossy(&o.stdout)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn fails_naming(o: &Output, file: &str, option: &str) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "succeeded without {file}");
    assert!(err.contains(file) && err.contains(option), "the error does not name {file} and {option}: {err}");
}

#[test]
fn eval_runs_from_another_directory_with_absolute_policy_and_vehicle_paths() {
    let cwd = elsewhere("eval");
    let policy = abs("config/policies/mode01.safetensors");
    let out = ccdrl(
        &cwd,
        &["eval", "--policy", &policy, "--vehicle", &abs("config/vehicle.toml"), "--episodes", "2", "--json"],
    );
    let v: serde_json::Value = serde_json::from_str(&ok(&out)).expect("JSON");
    assert_eq!(v["mode"], 1);
    let nominal = v["nominal_reward"].as_f64().unwrap();
    assert!(nominal > 180.0, "nominal reward {nominal}");
    assert_eq!(v["random_starts"]["episodes"], 2);
    // The cells twice: bare on the training environment, and as the companion flies the policy
    // (the in-process flight, inside the compensation). The compensation turns the lag and
    // latency crashes into flights, its observer, told the sensor noise, flies the noise cells
    // better, and in the plant and gust cells the disturbance it estimates, shown to the policy
    // as part of gravity (issue 21), flies them better too.
    let (bare, served) =
        (v["robustness_cells"].as_array().unwrap(), v["robustness_cells_compensated"].as_array().unwrap());
    assert_eq!(bare.len(), served.len());
    for (b, s) in bare.iter().zip(served) {
        let cell = b["cell"].as_str().unwrap();
        assert_eq!(b["cell"], s["cell"]);
        if cell.starts_with("motor_tau") || cell.starts_with("latency") {
            assert!(b["crashed"].as_bool().unwrap() && !s["crashed"].as_bool().unwrap(), "{b} {s}");
            assert!(s["reward"].as_f64().unwrap() > 180.0, "{s}");
        } else {
            assert!(s["reward"].as_f64().unwrap() > b["reward"].as_f64().unwrap(), "{cell}: {b} {s}");
        }
    }
    // A named profile of the same file.
    let out = ccdrl(
        &cwd,
        &[
            "eval",
            "--policy",
            &policy,
            "--vehicle",
            &abs("config/vehicle.toml"),
            "--profile",
            "paper",
            "--episodes",
            "1",
        ],
    );
    assert!(ok(&out).contains("nominal reward"));
    // Without --vehicle the default config/vehicle.toml is not here: the error says so.
    fails_naming(&ccdrl(&cwd, &["eval", "--policy", &policy]), "config/vehicle.toml", "--vehicle");
    fails_naming(&ccdrl(&cwd, &["eval", "--policy", "nope.safetensors"]), "nope.safetensors", "--policy");
    let bad =
        ccdrl(&cwd, &["eval", "--policy", &policy, "--vehicle", &abs("config/vehicle.toml"), "--profile", "nope"]);
    fails_naming(&bad, "profiles.nope", "--profile");
    let _ = std::fs::remove_dir_all(cwd);
}

#[test]
fn train_and_the_benches_take_their_files_from_options() {
    let cwd = elsewhere("train");
    let vehicle = abs("config/vehicle.toml");
    let config = abs("config/ppo.toml");
    let out_dir = cwd.join("policies");
    let o = ccdrl(
        &cwd,
        &[
            "train",
            "--mode",
            "1",
            "--steps",
            "4096",
            "--config",
            &config,
            "--vehicle",
            &vehicle,
            "--out",
            out_dir.to_str().unwrap(),
        ],
    );
    ok(&o);
    assert!(out_dir.join("mode01.safetensors").exists(), "no policy written");
    fails_naming(&ccdrl(&cwd, &["train", "--mode", "1", "--steps", "4096"]), "config/ppo.toml", "--config");
    fails_naming(&ccdrl(&cwd, &["train", "--mode", "1", "--config", &config]), "config/vehicle.toml", "--vehicle");

    ok(&ccdrl(&cwd, &["bench", "train", "--n", "1", "--config", &config, "--vehicle", &vehicle]));
    fails_naming(&ccdrl(&cwd, &["bench", "train", "--n", "1", "--vehicle", &vehicle]), "config/ppo.toml", "--config");
    ok(&ccdrl(&cwd, &["bench", "sim", "--steps", "2000", "--batch", "4", "--vehicle", &vehicle]));
    fails_naming(&ccdrl(&cwd, &["bench", "sim", "--steps", "2000"]), "config/vehicle.toml", "--vehicle");
    let tick =
        ok(&ccdrl(&cwd, &["bench", "tick", "--n", "20", "--policies", &abs("config/policies"), "--vehicle", &vehicle]));
    assert!(tick.contains("simplex"), "{tick}");
    let weights = ok(&ccdrl(&cwd, &["bench", "weights", "--n", "500"]));
    assert!(weights.contains("batch"), "{weights}");
    let _ = std::fs::remove_dir_all(cwd);
}
