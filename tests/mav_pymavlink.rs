//! A real MAVLink client (issue 5, "A real client"): `tests/py/gcs_client.py`, a pymavlink
//! ground station, against the SITL and the companion service on loopback. The service's
//! ground-station port runs in server mode (it replies to whoever sends, as `udpin:`), the
//! client connects with `udpout:`. The SITL and the service run in real time (5 s mission).
//! See the client's docstring for what it checks.
//!
//! Python: `$CCDRL_VENV/bin/python`, else `.venv-test/bin/python`, else `python3`; pymavlink
//! must be installed (`scripts/install-test-deps.sh`, which CI runs).
mod common;
mod gcs_support;
use std::time::Duration;

use ccdrl::mav::link::PeerMode;
use ccdrl::sitl::VehicleParams;
use common::*;
use gcs_support::{require, spawn, summary};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_pymavlink_ground_station_flies_the_mission_and_reads_the_tlog_back() {
    require("pymavlink");

    let p = VehicleParams::paper();
    let mut m = figure8(&p);
    m.duration = 5.0;
    let dir = temp_dir("pymavlink");
    let tlog = dir.join("service.tlog");
    // Real time, as a ground station sees a flight: a lockstep flight sends its telemetry
    // ~1000 times faster, more than a Python client reads before its socket buffer overflows.
    let (sitl, mut plan) = real_time(p, &m, PeerMode::Learn).await;
    plan.tlog = Some(tlog.clone());
    let svc = ServiceTask::start(plan).await;

    let args = ["--port".to_string(), svc.gcs_addr.port().to_string(), "--tlog".into(), tlog.display().to_string()];
    let summary = summary(spawn("gcs_client.py", &args), Duration::from_secs(120)).await;
    let svc = svc.stop().await;
    let sim = sitl.stop().await;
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
