//! A real MAVLink client (issue 5, "A real client"): `tests/py/gcs_client.py`, a pymavlink
//! ground station, against the SITL and the companion service on loopback. The service's
//! ground-station port runs in server mode (it replies to whoever sends, as `udpin:`), the
//! client connects with `udpout:`. The SITL and the service run in real time (5 s mission).
//! See the client's docstring for what it checks.
//!
//! Python: `$CCDRL_VENV/bin/python`, else `.venv-test/bin/python`, else `python3`; pymavlink
//! must be installed (`scripts/install-test-deps.sh`, which CI runs).
mod common;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use ccdrl::mav::link::PeerMode;
use ccdrl::service::ServicePlan;
use ccdrl::sitl::VehicleParams;
use common::*;

fn python() -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let venv = std::env::var_os("CCDRL_VENV").map(PathBuf::from).unwrap_or_else(|| root.join(".venv-test"));
    let py = venv.join("bin/python");
    if py.exists() {
        py
    } else {
        PathBuf::from("python3")
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_pymavlink_ground_station_flies_the_mission_and_reads_the_tlog_back() {
    let py = python();
    let probe = Command::new(&py).args(["-c", "import pymavlink"]).output();
    match probe {
        Ok(o) if o.status.success() => {}
        Ok(o) => panic!(
            "pymavlink is not installed for {}: run scripts/install-test-deps.sh ({})",
            py.display(),
            String::from_utf8_lossy(&o.stderr).trim()
        ),
        Err(e) => panic!("cannot run {}: {e}; run scripts/install-test-deps.sh", py.display()),
    }

    let p = VehicleParams::paper();
    let mut m = figure8(&p);
    m.duration = 5.0;
    let dir = temp_dir("pymavlink");
    let tlog = dir.join("service.tlog");
    // Real time, as a ground station sees a flight: a lockstep flight sends its telemetry
    // ~1000 times faster, more than a Python client reads before its socket buffer overflows.
    let mut cfg = sitl_config(&p, &m);
    cfg.node.lockstep = false;
    cfg.node.record = false;
    let sitl = SitlTask::start(cfg).await;
    let mut plan = ServicePlan::new(p, m.clone(), sitl.addr, PeerMode::Learn);
    plan.flight.lockstep = false;
    plan.tlog = Some(tlog.clone());
    let svc = ServiceTask::start(plan).await;

    let client = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/py/gcs_client.py");
    let mut cmd = tokio::process::Command::new(&py);
    cmd.arg(&client).args(["--port", &svc.gcs_addr.port().to_string()]).arg("--tlog").arg(&tlog);
    cmd.kill_on_drop(true);
    let out = tokio::time::timeout(Duration::from_secs(120), cmd.output())
        .await
        .expect("the client finishes within 120 s")
        .expect("running the client");
    let svc = svc.stop().await;
    let sim = sitl.stop().await;
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "gcs_client.py failed ({}):\n{stderr}\n{stdout}", out.status);

    let summary: serde_json::Value =
        serde_json::from_str(stdout.lines().last().expect("a summary line")).expect("the summary is JSON");
    eprintln!("{summary}");
    assert_eq!(summary["ok"], true);
    assert_eq!(summary["heartbeats"], serde_json::json!(["1/1", "1/191"]));
    assert_eq!(summary["mission_start"], "ACCEPTED");
    assert_eq!(summary["param_count"].as_u64(), Some(ccdrl::autopilot::limits::PARAMS.len() as u64));
    let texts = summary["statustexts"].as_array().unwrap();
    assert!(texts.iter().any(|t| t.as_str().unwrap().contains("mission complete")));
    // The client's view agrees with the service's and the SITL's.
    assert_eq!(sim.failsafes, 0, "{:?}", sim.events);
    assert!(!sim.report.crashed, "{:?}", sim.report);
    assert!(svc.ops.param_changes.iter().any(|(k, _)| k == "FS_STATE_TMO"));
    let tlog_hil = summary["tlog_counts"]["HIL_ACTUATOR_CONTROLS"].as_u64().unwrap();
    assert!(tlog_hil >= m.steps(&p) as u64, "{tlog_hil} commands in the tlog");
    let _ = std::fs::remove_dir_all(dir);
}
