//! MAVSDK (issue 10; the `mavsdk` package's asyncio API, `tests/py/gcs_mavsdk.py`), attached as
//! a new user would: it listens for the vehicle on UDP, where the companion's ground-station
//! link sends, finds the autopilot (1/1) and receives position, attitude, armed state, health and
//! STATUSTEXT while the mission flies in real time. MAVSDK is installed by
//! `scripts/install-test-deps.sh` into the test venv.
mod gcs_support;

use std::time::Duration;

use ccdrl::mav::link::PeerMode;
use ccdrl::mav::msgs::{MavCmd, MavMessage, MavResult, COMMAND_LONG_DATA};
use ccdrl::sitl::VehicleParams;
use gcs_support::*;

mod common;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn mavsdk_sees_position_attitude_armed_health_and_statustext() {
    require("mavsdk");
    let p = VehicleParams::paper();
    let m = ccdrl::mission_setup::load_mission(std::path::Path::new("config/missions/paper_asym.toml"), &p).unwrap();
    let port = free_port();
    let (sitl, mut plan) = common::real_time(p, &m, PeerMode::Fixed(([127, 0, 0, 1], port).into())).await;
    plan.flight.plan = ccdrl::mission_setup::plan_arms(&m, &p).unwrap();
    let svc = common::ServiceTask::start(plan).await;

    let mut client = spawn("gcs_mavsdk.py", &["--port".into(), port.to_string(), "--seconds".into(), "8".into()]);
    wait_line(&mut client, "SUBSCRIBED", Duration::from_secs(25)).await;
    // Another ground station starts the mission (the companion's link answers it, too).
    let mut gcs = common::Gcs::bind().await;
    gcs.peer = Some(svc.gcs_addr);
    gcs.send(&MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        command: MavCmd::MAV_CMD_MISSION_START,
        target_system: 1,
        target_component: 191,
        ..Default::default()
    }))
    .await;
    let s = summary(client, Duration::from_secs(30)).await;
    let svc = svc.stop().await;
    sitl.stop().await;
    eprintln!("{}", serde_json::to_string_pretty(&s).unwrap());
    assert!(svc.ops.acks.contains(&(MavCmd::MAV_CMD_MISSION_START as u16, MavResult::MAV_RESULT_ACCEPTED as u8)));

    let home = m.home;
    let pos = &s["position"][1];
    assert!((pos[0].as_f64().unwrap() - home.lat).abs() < 1e-4, "position near home: {pos}");
    assert!((pos[1].as_f64().unwrap() - home.lon).abs() < 1e-4, "position near home: {pos}");
    assert!(s["counts"]["position"].as_u64().unwrap() >= 10, "GLOBAL_POSITION_INT at 5 Hz");
    assert!(s["counts"]["attitude_quaternion"].as_u64().unwrap() >= 10, "{}", s["counts"]);
    assert!(s["counts"]["attitude_euler"].as_u64().unwrap() >= 10, "{}", s["counts"]);
    let q = s["attitude_quaternion"][1].as_array().unwrap();
    let norm: f64 = q.iter().map(|v| v.as_f64().unwrap().powi(2)).sum();
    assert!((norm - 1.0).abs() < 1e-3, "a unit quaternion: {q:?}");
    assert_eq!(s["armed_seen"], serde_json::json!([false, true]), "disarmed on the stand, then armed");
    // Health from SYS_STATUS bits and HOME_POSITION: all good, and it stays good (MAVSDK reads
    // the companion's SYS_STATUS as the system's too; it merges the vehicle's bits).
    assert_eq!(s["health_all_ok_seen"], true, "{}", s["health"]);
    assert_eq!(s["health_lost_after_ok"], 0, "health flapped: {}", s["health"]);
    assert_eq!(s["home"][1][0].as_f64().map(|v| (v - home.lat).abs() < 1e-6), Some(true), "{}", s["home"]);
    let texts: Vec<&str> = s["status_text"].as_array().unwrap().iter().map(|t| t.as_str().unwrap()).collect();
    assert!(texts.iter().any(|t| t.contains("armed: following actuator commands")), "{texts:?}");
    assert!(texts.iter().any(|t| t.contains("mission paper_asym started")), "{texts:?}");
}
