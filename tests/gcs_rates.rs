//! Rates per link (issue 10): a pymavlink ground station (`tests/py/gcs_rates.py`) receives
//! every message of MAVLINK.md's "What real ground stations need" list at its rate, within
//! ±20 %, in lockstep and in real time; SET_MESSAGE_INTERVAL sent to the vehicle changes them.
//! A lockstep demo does not flood a ground station with the default socket buffer: it receives
//! every STATUSTEXT of the flight.
//!
//! Both modes count the rates in the messages' own time stamps (the vehicle's clock), not in
//! the reader's arrival times, which a loaded machine bunches; in real time the vehicle's clock
//! is held to the wall clock once, as a ratio over the 8 s window (0.85 to 1.1).
mod gcs_support;

use std::net::SocketAddr;
use std::time::Duration;

use ccdrl::cli::demo::{fly_over_mavlink_with, MavFlight};
use ccdrl::mav::link::PeerMode;
use ccdrl::service::ServicePlan;
use ccdrl::sitl::VehicleParams;
use gcs_support::*;

mod common;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_lockstep_demo_streams_the_ground_station_set_at_its_rates_in_sim_time_and_loses_no_statustext() {
    require("pymavlink");
    let p = VehicleParams::paper();
    let mission =
        ccdrl::mission_setup::load_mission(std::path::Path::new("config/missions/paper_asym.toml"), &p).unwrap();
    let plan = ccdrl::mission_setup::plan_arms(&mission, &p).unwrap();
    let port = free_port();
    let mut client = spawn("gcs_rates.py", &["listen".into(), "--port".into(), port.to_string()]);
    wait_line(&mut client, "READY", Duration::from_secs(20)).await;
    let flight = MavFlight {
        params: p,
        mission: mission.clone(),
        plan,
        controller: "ccdrl".into(),
        controller_opts: Default::default(),
        scenario: Default::default(),
        realtime: false,
        logs: None,
        verbose: false,
    };
    let external: SocketAddr = ([127, 0, 0, 1], port).into();
    let flown = fly_over_mavlink_with(&flight, Some(external)).await.expect("the demo flies");
    let s = summary(client, Duration::from_secs(30)).await;
    eprintln!("{}", serde_json::to_string_pretty(&s["rates"]).unwrap());
    eprintln!("wall {:.3} s for {:.1} s of flight; counts {}", flown.wall.as_secs_f64(), mission.duration, s["counts"]);

    // Lockstep: the flight took far less wall time than it simulated, so these are sim-time rates.
    assert!(flown.wall.as_secs_f64() < mission.duration / 4.0, "not a lockstep flight: {:?}", flown.wall);
    let bad = rate_errors(&s["rates"], &GCS_RATES, 0.2);
    assert!(bad.is_empty(), "rates off:\n{}", bad.join("\n"));
    // The socket had the default buffer (Linux reports twice the requested size), and no
    // STATUSTEXT of either component was lost.
    assert!(s["rcvbuf"].as_u64().unwrap() <= 2 * 212_992, "{}", s["rcvbuf"]);
    assert_eq!(s["bad_data"], 0);
    let texts: Vec<(u64, String)> = s["texts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| (t[0].as_u64().unwrap(), t[1].as_str().unwrap().to_string()))
        .collect();
    let cut = |t: &str| t.chars().take(50).collect::<String>();
    for e in &flown.sim.events {
        assert!(texts.contains(&(1, cut(e))), "vehicle STATUSTEXT {e:?} lost; got {texts:?}");
    }
    for e in &flown.svc.control.events {
        assert!(texts.contains(&(191, cut(e))), "companion STATUSTEXT {e:?} lost; got {texts:?}");
    }
    assert!(flown.svc.control.events.len() >= 5, "{:?}", flown.svc.control.events);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn in_real_time_the_rates_hold_on_the_wall_clock_and_set_message_interval_to_the_vehicle_changes_them() {
    require("pymavlink");
    let p = VehicleParams::paper();
    let m = common::figure8(&p);
    let mut cfg = common::sitl_config(&p, &m);
    cfg.node.lockstep = false;
    cfg.node.record = false;
    let sitl = common::SitlTask::start(cfg).await;
    let mut plan = ServicePlan::new(p, m.clone(), sitl.addr, PeerMode::Learn);
    plan.flight.lockstep = false;
    let svc = common::ServiceTask::start(plan).await;
    let client = spawn("gcs_rates.py", &["realtime".into(), "--port".into(), svc.gcs_addr.port().to_string()]);
    let s = summary(client, Duration::from_secs(40)).await;
    let svc = svc.stop().await;
    let sim = sitl.stop().await;
    eprintln!("{}", serde_json::to_string_pretty(&s).unwrap());

    let bad = rate_errors(&s["rates"], &GCS_RATES, 0.2);
    assert!(bad.is_empty(), "real-time rates off:\n{}", bad.join("\n"));
    // The vehicle's clock runs at the wall clock's speed (its stamps span the arrivals' span).
    // A gap over 100 ms (a stalled process) is not simulated, so a heavily loaded machine's
    // vehicle clock runs a few % slow: 0.96 with two busy loops on both cores, about 0.93 once
    // under heavier load (2026-12-22).
    // Broken by stepping the real-time SITL by 0.8 of each wall-clock gap (`dt.as_secs_f64() *
    // 0.8` in mav/src/vehicle.rs): 0.741, under load.
    let ratio = s["clock_ratio"].as_f64().expect("clock_ratio");
    assert!((0.85..=1.1).contains(&ratio), "the vehicle clock ran at {ratio:.3} x the wall clock");
    // SET_MESSAGE_INTERVAL to 1/1: ATTITUDE (the vehicle's stream) 5 Hz, ATTITUDE_QUATERNION (the
    // state message the companion forwards) 2 Hz; the others keep theirs; the controller's own
    // stream is whole (the flight is the usual one).
    assert_eq!(s["set_acks"]["30"], serde_json::json!([1, 0]));
    assert_eq!(s["set_acks"]["31"], serde_json::json!([1, 0]));
    let after = [("ATTITUDE", 5.0), ("ATTITUDE_QUATERNION", 2.0), ("GLOBAL_POSITION_INT", 5.0), ("VFR_HUD", 4.0)];
    let bad = rate_errors(&s["rates_after_set"], &after, 0.2);
    assert!(bad.is_empty(), "rates after SET_MESSAGE_INTERVAL:\n{}", bad.join("\n"));
    assert!(svc.control.commands as usize >= 100, "{} commands", svc.control.commands);
    assert_eq!(sim.failsafes, 0, "{:?}", sim.events);

    let c = &s["checks"];
    assert_eq!(c["mission_start"], 0, "MISSION_START to the vehicle is accepted (relayed from 1/191)");
    let caps = c["capabilities"].as_u64().unwrap();
    for (bit, name) in [
        (8192, "MAVLINK2"),
        (4, "MISSION_INT"),
        (8, "COMMAND_INT"),
        (16384, "MISSION_FENCE"),
        (131072, "PARAM_ENCODE_C_CAST"),
    ] {
        assert!(caps & bit != 0, "AUTOPILOT_VERSION lacks {name}: {caps:#x}");
    }
    assert_eq!(c["ftp"]["opcode"], 129, "an FTP NAK");
    assert_eq!(
        (c["ftp"]["seq"].as_u64(), c["ftp"]["req_opcode"].as_u64(), c["ftp"]["error"].as_u64()),
        (Some(8), Some(4), Some(10))
    );
    assert_eq!(c["fix_type"], 3);
    let home = ccdrl::sitl::mission::Home::default();
    assert_eq!(c["home"][0].as_i64(), Some((home.lat * 1e7).round() as i64));
    assert_eq!(c["home"][1].as_i64(), Some((home.lon * 1e7).round() as i64));
    let lat = c["global"][0].as_i64().unwrap() as f64 * 1e-7;
    assert!((lat - home.lat).abs() < 1e-4, "the map position is near home: {lat}");
    let sensors = c["sensors"].as_array().unwrap();
    assert!(sensors.iter().all(|v| v == &sensors[0]), "present = enabled = healthy: {sensors:?}");
    assert_eq!(sensors[0].as_u64().unwrap() & 0x27, 0x27, "gyro, accel, mag and GPS present");
    assert_eq!(c["landed_state"], 2, "in the air during the flight");
}
