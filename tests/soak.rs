//! The 1-minute soak of the test command (issue 12; docs/reliability.md): `scripts/soak.sh
//! --minutes 1` runs `ccdrl-sitl --realtime` and `ccdrl serve` (this build's binaries) with a
//! pymavlink ground station starting a mission every 25 s, and fails on RSS growth, a missed
//! mission, a p99 state-in -> actuator-out latency over 1 ms, a missed tick or uneven flight
//! sizes. The figures are in `$TMP/ccdrl-soak-<pid>/summary.json`.
//!
//! The wall clock of a loaded CI machine cannot hold a 1 ms p99, so this test does not promise
//! it: its latency bar is 20 ms (a fifth of the 0.1 s control interval, where a late command
//! would change the flight). The 1 ms p99 is measured by `ccdrl bench mavlink` and by
//! `scripts/soak.sh` run on its own (`--rt 20 --cpus 1`, as deployed; docs/reliability.md).
mod gcs_support;
use std::path::Path;
use std::process::Command;

#[test]
fn a_one_minute_soak_passes() {
    gcs_support::require("pymavlink");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let bin_dir = gcs_support::bin_dir_with_sitl();
    let out = std::env::temp_dir().join(format!("ccdrl-soak-{}", std::process::id()));
    let status = Command::new(root.join("scripts/soak.sh"))
        .args(["--minutes", "1", "--p99-max-us", "20000"])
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
