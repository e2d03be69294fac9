//! The 1-minute soak of the test command (issue 12; docs/reliability.md): `scripts/soak.sh
//! --minutes 1` runs `ccdrl-sitl --realtime` and `ccdrl serve` (this build's binaries) with a
//! pymavlink ground station starting a mission every 25 s, and fails on RSS growth, a missed
//! mission, a p99 state-in -> actuator-out latency over 1 ms, a missed tick or uneven flight
//! sizes. The figures are in `$TMP/ccdrl-soak-<pid>/summary.json`. Where the machine allows it
//! (`chrt -f` and `taskset` work, 2 or more CPUs), the two processes run as they are deployed:
//! SCHED_FIFO 20, pinned to CPU 1 (`--rt 20 --cpus 1`, docs/reliability.md), so other work on the
//! machine does not decide the p99.
mod gcs_support;
use std::path::Path;
use std::process::Command;

#[test]
fn a_one_minute_soak_passes() {
    gcs_support::require("pymavlink");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let bin_dir = Path::new(env!("CARGO_BIN_EXE_ccdrl")).parent().unwrap().to_path_buf();
    if !bin_dir.join("ccdrl-sitl").exists() {
        let ok = Command::new(env!("CARGO"))
            .args(["build", "--release", "-p", "ccdrl-mav", "--bin", "ccdrl-sitl"])
            .current_dir(root)
            .status()
            .unwrap()
            .success();
        assert!(ok, "building ccdrl-sitl");
    }
    let out = std::env::temp_dir().join(format!("ccdrl-soak-{}", std::process::id()));
    let works = |cmd: &[&str]| Command::new(cmd[0]).args(&cmd[1..]).status().is_ok_and(|s| s.success());
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut deploy: Vec<&str> = Vec::new();
    if works(&["chrt", "-f", "20", "true"]) {
        deploy.extend(["--rt", "20"]);
    }
    if cpus >= 2 && works(&["taskset", "-c", "1", "true"]) {
        deploy.extend(["--cpus", "1"]);
    }
    eprintln!("soak flags: {deploy:?}");
    let status = Command::new(root.join("scripts/soak.sh"))
        .args(["--minutes", "1"])
        .args(&deploy)
        .arg("--out")
        .arg(&out)
        .env("CCDRL_BIN_DIR", &bin_dir)
        .env("CCDRL_VENV", gcs_support::python().parent().unwrap().parent().unwrap())
        .status()
        .expect("running scripts/soak.sh");
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap_or_default();
    assert!(status.success(), "the soak failed: {summary}");
    let v: serde_json::Value = serde_json::from_str(&summary).unwrap();
    assert_eq!(v["missed_missions"], 0, "{v}");
    assert!(v["missions_completed"].as_u64().unwrap() >= 2, "{v}");
    assert!(v["latency_samples"].as_u64().unwrap() > 1000, "{v}");
    assert!(v["svc_rss_growth_kb"].as_f64().unwrap() < 1024.0, "{v}");
    assert!(out.join("soak.csv").is_file() && out.join("soak.png").is_file());
    let _ = std::fs::remove_dir_all(out);
}
