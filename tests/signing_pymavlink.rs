//! A pymavlink ground station that signs (`tests/py/signed_client.py`, PITFALLS.md:
//! `conn.setup_signing(key32, sign_outgoing=True)`, key = SHA-256(passphrase)) against the
//! companion service with signing on and the SITL in real time: its unsigned MISSION_START is
//! denied with a reason, one signed with a wrong key gets no answer, and one signed with the
//! right key is accepted (in a signed ack pymavlink verified) and the mission flies.
//!
//! Python: as `tests/mav_pymavlink.rs` (`scripts/install-test-deps.sh`).
mod common;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use ccdrl::mav::link::PeerMode;
use ccdrl::service::ServicePlan;
use ccdrl::sitl::VehicleParams;
use common::*;

const PASSPHRASE: &str = "correct horse battery staple";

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
async fn a_pymavlink_client_signing_with_the_right_key_gets_its_mission_start_accepted() {
    let py = python();
    match Command::new(&py).args(["-c", "import pymavlink"]).output() {
        Ok(o) if o.status.success() => {}
        other => {
            panic!("pymavlink is not installed for {}: run scripts/install-test-deps.sh ({other:?})", py.display())
        }
    }

    let p = VehicleParams::paper();
    let mut m = figure8(&p);
    m.duration = 3.0;
    // Real time: a Python client cannot read a lockstep flight's telemetry stream.
    let mut cfg = sitl_config(&p, &m);
    cfg.node.lockstep = false;
    cfg.node.record = false;
    let sitl = SitlTask::start(cfg).await;
    let mut plan = ServicePlan::new(p, m.clone(), sitl.addr, PeerMode::Learn);
    plan.flight.lockstep = false;
    plan.signing = Some((ccdrl::service::signing::key_from_text(PASSPHRASE).unwrap(), 1));
    let svc = ServiceTask::start(plan).await;

    let client = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/py/signed_client.py");
    let mut cmd = tokio::process::Command::new(&py);
    cmd.arg(&client).args(["--port", &svc.gcs_addr.port().to_string(), "--passphrase", PASSPHRASE]);
    cmd.kill_on_drop(true);
    let out = tokio::time::timeout(Duration::from_secs(90), cmd.output())
        .await
        .expect("the client finishes within 90 s")
        .expect("running the client");
    let svc = svc.stop().await;
    let sim = sitl.stop().await;
    eprintln!("SITL events: {:?}", sim.events);
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "signed_client.py failed ({}):\n{stderr}\n{stdout}", out.status);
    let summary: serde_json::Value =
        serde_json::from_str(stdout.lines().last().expect("a summary line")).expect("the summary is JSON");
    eprintln!("{summary}");
    assert_eq!(summary["unsigned"], "DENIED");
    assert_eq!(summary["wrong_key"], serde_json::Value::Null);
    assert_eq!(summary["signed"], "ACCEPTED");
    assert_eq!(summary["signed_ack_link_id"], 1, "the ack carries the service's link id");

    // Only the correctly signed MISSION_START reached the companion; the others were refused.
    let starts: Vec<_> = svc.ops.acks.iter().filter(|a| a.0 == 300).collect();
    assert_eq!(starts, vec![&(300, 0)], "{:?}", svc.ops.acks);
    assert!(svc.gcs.refused_unsigned >= 2, "{:?}", svc.gcs);
    assert!(svc.control.events.iter().any(|e| e.contains("mission figure8 started")), "{:?}", svc.control.events);
    let flown = svc.control.commands as usize;
    assert!(flown >= m.steps(&p) * 3 / 4, "the accepted mission flew ({flown} commands): {:?}", sim.events);
}
