//! A pymavlink ground station that signs (`tests/py/signed_client.py`, PITFALLS.md:
//! `conn.setup_signing(key32, sign_outgoing=True)`, key = SHA-256(passphrase)) against the
//! companion service with signing on and the SITL in real time: its unsigned MISSION_START is
//! denied with a reason, one signed with a wrong key gets no answer, and one signed with the
//! right key is accepted (in a signed ack pymavlink verified) and the mission flies.
//!
//! Python: as `tests/mav_pymavlink.rs` (`scripts/install-test-deps.sh`).
mod common;
mod gcs_support;
use std::time::Duration;

use ccdrl::mav::link::PeerMode;
use ccdrl::sitl::VehicleParams;
use common::*;
use gcs_support::{require, spawn, summary};

const PASSPHRASE: &str = "correct horse battery staple";

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_pymavlink_client_signing_with_the_right_key_gets_its_mission_start_accepted() {
    require("pymavlink");

    let p = VehicleParams::paper();
    let mut m = figure8(&p);
    m.duration = 3.0;
    // Real time: a Python client cannot read a lockstep flight's telemetry stream.
    let (sitl, mut plan) = real_time(p, &m, PeerMode::Learn).await;
    plan.signing = Some((ccdrl::service::signing::key_from_text(PASSPHRASE).unwrap(), 1));
    let svc = ServiceTask::start(plan).await;

    let args = ["--port".to_string(), svc.gcs_addr.port().to_string(), "--passphrase".into(), PASSPHRASE.into()];
    let summary = summary(spawn("signed_client.py", &args), Duration::from_secs(90)).await;
    let svc = svc.stop().await;
    let sim = sitl.stop().await;
    eprintln!("SITL events: {:?}", sim.events);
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
