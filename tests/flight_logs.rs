//! Per-flight logs (issue 12): idle time is not logged, a flight gets its own folder from its
//! MISSION_START to its end plus the tail, the size cap removes the oldest flights and never
//! the one in progress, and a `ccdrl serve` killed with SIGKILL mid-flight leaves a .tlog that
//! pymavlink reads back (at most the last record cut).
mod common;
mod gcs_support;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

use ccdrl::flightlog::writer::{list_stored, read_report, FlightLogConfig};
use ccdrl::flightlog::Policy;
use ccdrl::mav::link::PeerMode;
use ccdrl::mav::msgs::{MavCmd, MavMessage, MavResult};
use ccdrl::service::ServicePlan;
use ccdrl::sitl::VehicleParams;
use common::*;

const S: Duration = Duration::from_secs(1);

fn folders(dir: &Path) -> Vec<String> {
    list_stored(dir).unwrap().into_iter().map(|s| s.name).collect()
}

fn size(p: &Path) -> u64 {
    std::fs::metadata(p).map(|m| m.len()).unwrap_or(0)
}

fn hover(p: &VehicleParams) -> ccdrl::sitl::mission::Mission {
    ccdrl::mission_setup::load_mission(Path::new("config/missions/hover.toml"), p).unwrap()
}

fn flights_cfg(dir: &Path, mission: &str, policy: Policy) -> FlightLogConfig {
    FlightLogConfig { dir: dir.to_path_buf(), policy, csv: true, mission: mission.into() }
}

/// Real time, the 5 s hover mission: nothing is written while idle; MISSION_START opens a
/// folder that closes `tail` after "mission complete" although the vehicle keeps holding in
/// the air; the hold after it is not logged; a second MISSION_START opens a second folder.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn idle_time_is_not_logged() {
    let p = VehicleParams::paper();
    let m = hover(&p);
    let dir = temp_dir("flightlog-idle");
    let mut cfg = sitl_config(&p, &m);
    cfg.node.lockstep = false;
    cfg.node.record = false;
    let sitl = SitlTask::start(cfg).await;
    let mut gcs = Gcs::bind().await;
    let mut plan = ServicePlan::new(p, m.clone(), sitl.addr, PeerMode::Fixed(gcs.addr()));
    plan.flight.lockstep = false;
    plan.flights = Some(flights_cfg(&dir, &m.name, Policy { tail_us: 500_000, ..Policy::default() }));
    let svc = ServiceTask::start(plan).await;
    gcs.peer = Some(svc.gcs_addr);

    // 2.5 s idle with traffic flowing (vehicle and companion heartbeats, telemetry).
    let mut frames = 0;
    let _ = gcs
        .until(2500 * S / 1000, |_| {
            frames += 1;
            None::<()>
        })
        .await;
    assert!(frames > 20, "telemetry flows while idle ({frames} frames)");
    assert!(folders(&dir).is_empty(), "idle traffic is not logged: {:?}", folders(&dir));

    let sent_us = ccdrl::mav::link::unix_us();
    assert_eq!(gcs.command(MavCmd::MAV_CMD_MISSION_START, [0.0; 7]).await, Some(MavResult::MAV_RESULT_ACCEPTED));
    gcs.statustext("mission complete", 15 * S).await.expect("the hover mission completes");
    let done_us = ccdrl::mav::link::unix_us();
    // The tail (0.5 s), the tick (0.5 s) and a margin; the vehicle holds in the air meanwhile.
    tokio::time::sleep(1500 * S / 1000).await;
    let f = folders(&dir);
    assert_eq!(f.len(), 1, "{f:?}");
    let one = dir.join(&f[0]);
    assert!(f[0].ends_with("_hover"), "{f:?}");
    let r = read_report(&one).unwrap();
    assert!(r.complete, "closed after the tail: {r:?}");
    let len = size(&one.join("flight.tlog"));
    tokio::time::sleep(2 * S).await;
    assert_eq!(size(&one.join("flight.tlog")), len, "the hold after the mission is not logged");
    assert_eq!(folders(&dir).len(), 1);

    let recs = ccdrl::tlog::read(&one.join("flight.tlog")).unwrap();
    assert_eq!(recs.len() as u64, r.frames);
    let (first, last) = (recs[0].0, recs.last().unwrap().0);
    assert!(first + 2_000 >= sent_us, "the flight starts at MISSION_START, not before ({first} < {sent_us})");
    assert!(last <= done_us + 1_200_000, "and ends with the tail ({last} vs {done_us})");
    assert!(r.duration_s() > 4.5 && r.duration_s() < 8.0, "{}", r.duration_s());
    assert!(r.csv_rows >= 45, "the mission's ticks in the CSV: {}", r.csv_rows);
    assert!(r.statustexts.iter().any(|t| t.contains("mission hover started")), "{:?}", r.statustexts);

    // The next mission from the hold: its own folder.
    assert_eq!(gcs.command(MavCmd::MAV_CMD_MISSION_START, [0.0; 7]).await, Some(MavResult::MAV_RESULT_ACCEPTED));
    tokio::time::sleep(S).await;
    let f2 = folders(&dir);
    assert_eq!(f2.len(), 2, "{f2:?}");
    let rep = svc.stop().await;
    let _ = sitl.stop().await;
    assert!(read_report(&dir.join(&f2[1])).unwrap().complete, "closed at shutdown");
    assert!(rep.flight_frames > 0 && rep.tlog_frames == 0, "no session .tlog, only flights");
    let _ = std::fs::remove_dir_all(dir);
}

/// A real-time SITL and service flying the hover mission, flight logs in `dir`.
async fn realtime_rig(p: &VehicleParams, dir: &Path, policy: Policy) -> (SitlTask, ServiceTask, Gcs) {
    let m = hover(p);
    let mut cfg = sitl_config(p, &m);
    cfg.node.lockstep = false;
    cfg.node.record = false;
    let sitl = SitlTask::start(cfg).await;
    let mut gcs = Gcs::bind().await;
    let mut plan = ServicePlan::new(*p, m.clone(), sitl.addr, PeerMode::Fixed(gcs.addr()));
    plan.flight.lockstep = false;
    plan.flights = Some(flights_cfg(dir, &m.name, policy));
    let svc = ServiceTask::start(plan).await;
    gcs.peer = Some(svc.gcs_addr);
    (sitl, svc, gcs)
}

/// MISSION_START (until accepted: the service needs a state first), then the STATUSTEXTs until
/// "mission complete"; the "log cap: removed" ones are collected.
async fn fly_hover(gcs: &mut Gcs, removed: &mut Vec<String>) {
    let mut ok = false;
    for _ in 0..50 {
        if gcs.command(MavCmd::MAV_CMD_MISSION_START, [0.0; 7]).await == Some(MavResult::MAV_RESULT_ACCEPTED) {
            ok = true;
            break;
        }
        tokio::time::sleep(S / 10).await;
    }
    assert!(ok, "MISSION_START accepted");
    let end = gcs
        .until(15 * S, |g| match &g.msg {
            MavMessage::STATUSTEXT(s) => {
                let t = ccdrl::mav::messages::text_of(s);
                if t.starts_with("log cap: removed") {
                    removed.push(t.clone());
                }
                t.contains("mission complete").then_some(t)
            }
            _ => None,
        })
        .await;
    assert!(end.is_some(), "the mission completes");
}

/// Collects "log cap: removed" STATUSTEXTs for `d`.
async fn collect_removed(gcs: &mut Gcs, d: Duration, removed: &mut Vec<String>) {
    let _ = gcs
        .until(d, |g| match &g.msg {
            MavMessage::STATUSTEXT(s) => {
                let t = ccdrl::mav::messages::text_of(s);
                if t.starts_with("log cap: removed") {
                    removed.push(t);
                }
                None::<()>
            }
            _ => None,
        })
        .await;
}

/// The total cap removes the oldest flights first, says so in a STATUSTEXT, and never touches
/// the flight in progress (real time, the 5 s hover mission, flown 4 times from the hold).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_cap_removes_the_oldest_flight_and_never_the_current_one() {
    let p = VehicleParams::paper();
    let policy = Policy { tail_us: 500_000, ..Policy::default() };
    let mut removed = Vec::new();

    // One flight without a cap: its size on disk.
    let probe = temp_dir("flightlog-probe");
    let (sitl, svc, mut gcs) = realtime_rig(&p, &probe, policy).await;
    fly_hover(&mut gcs, &mut removed).await;
    tokio::time::sleep(1500 * S / 1000).await;
    let _ = svc.stop().await;
    let _ = sitl.stop().await;
    let one = list_stored(&probe).unwrap();
    assert_eq!(one.len(), 1, "{one:?}");
    let flight_bytes = one[0].bytes;
    assert!(flight_bytes > 20_000, "a hover flight logs its traffic: {flight_bytes} bytes");

    // Cap at 2.5 flights; fly 4.
    let dir = temp_dir("flightlog-cap");
    let cap = flight_bytes * 5 / 2;
    let (sitl, svc, mut gcs) = realtime_rig(&p, &dir, Policy { max_total_bytes: cap, ..policy }).await;
    let mut seen: Vec<String> = Vec::new();
    for k in 0..4 {
        fly_hover(&mut gcs, &mut removed).await;
        // In its tail this flight is the current one: it has its folder, the newest.
        let now = folders(&dir);
        let newest = now.last().cloned().expect("the current flight has a folder");
        assert!(!seen.contains(&newest), "flight {k} has a new folder: {now:?}");
        seen.push(newest);
        let total: u64 = list_stored(&dir).unwrap().iter().map(|s| s.bytes).sum();
        assert!(k < 3 || total <= cap + flight_bytes / 5, "flight {k}: {total} B stored, cap {cap} B");
        collect_removed(&mut gcs, 1500 * S / 1000, &mut removed).await;
    }
    let _ = svc.stop().await;
    let _ = sitl.stop().await;
    let left = folders(&dir);
    assert_eq!(left, seen[2..].to_vec(), "the two oldest flights went, the newest stayed (cap {cap} B)");
    let total: u64 = list_stored(&dir).unwrap().iter().map(|s| s.bytes).sum();
    assert!(total <= cap, "{total} > {cap}");
    for name in &left {
        let r = read_report(&dir.join(name)).unwrap();
        assert!(r.complete, "{r:?}");
        let recs = ccdrl::tlog::read(&dir.join(name).join("flight.tlog")).unwrap();
        assert_eq!(recs.len() as u64, r.frames, "{name} is whole");
        assert!(r.statustexts.iter().any(|t| t.contains("mission hover started")), "{name}: {:?}", r.statustexts);
    }
    assert!(!removed.is_empty(), "the ground station was told");
    assert!(removed.iter().all(|t| t.len() <= 50), "{removed:?}");
    let _ = std::fs::remove_dir_all(probe);
    let _ = std::fs::remove_dir_all(dir);
}

fn serve_with_flight_logs(dir: &Path, sitl: std::net::SocketAddr, gcs: std::net::SocketAddr) -> std::process::Child {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let cfg = format!(
        "mission = {:?}\nvehicle = {:?}\nautostart = true\n[controller]\nkind = \"pid\"\n\
         [sim]\naddress = \"{sitl}\"\nbind = \"127.0.0.1:0\"\nlockstep = false\n\
         [gcs]\naddress = \"{gcs}\"\nbind = \"127.0.0.1:0\"\nmode = \"client\"\n\
         [log]\ndir = \"flights\"\ntail = 3.0\n",
        root.join("config/missions/figure8.toml"),
        root.join("config/vehicle.toml"),
    );
    std::fs::write(dir.join("service.toml"), cfg).unwrap();
    Command::new(env!("CARGO_BIN_EXE_ccdrl"))
        .args(["serve", "--config"])
        .arg(dir.join("service.toml"))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("starting ccdrl serve")
}

const PY_READ: &str = r#"
import json, os, sys
os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil
log = mavutil.mavlink_connection(sys.argv[1], dialect="common")
counts = {}
n = 0
while True:
    m = log.recv_match()
    if m is None:
        break
    n += 1
    t = m.get_type()
    counts[t] = counts.get(t, 0) + 1
print(json.dumps({"messages": n, "counts": counts}))
"#;

/// SIGKILL during a real-time flight: the flight's .tlog is readable by pymavlink to its last
/// whole record, and `ccdrl logs show` reports the flight from its files.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn kill_9_during_a_flight_leaves_a_tlog_pymavlink_reads_back() {
    gcs_support::require("pymavlink");
    let p = VehicleParams::paper();
    let m = figure8(&p);
    let dir = temp_dir("flightlog-kill");
    let mut cfg = sitl_config(&p, &m);
    cfg.node.lockstep = false;
    cfg.node.record = false;
    let sitl = SitlTask::start(cfg).await;
    let mut gcs = Gcs::bind().await;
    let mut child = serve_with_flight_logs(&dir, sitl.addr, gcs.addr());
    gcs.statustext("mission figure8 started", 20 * S).await.expect("autostart");
    until_vehicle_time(&mut gcs, 2.0, 10 * S).await.expect("flying in real time");
    let ok = Command::new("kill").args(["-KILL", &child.id().to_string()]).status().unwrap().success();
    assert!(ok);
    let status = child.wait().unwrap();
    assert!(!status.success());
    let _ = sitl.stop().await;

    let flights: PathBuf = dir.join("flights");
    let f = folders(&flights);
    assert_eq!(f.len(), 1, "{f:?}");
    let one = flights.join(&f[0]);
    let tlog = one.join("flight.tlog");
    let recs = ccdrl::tlog::read(&tlog).unwrap();
    let whole: usize = recs.iter().map(|(_, fr)| 8 + fr.len()).sum();
    let len = size(&tlog) as usize;
    assert!(len >= whole && len - whole < 8 + 280, "at most the last record is cut: {len} vs {whole}");
    assert!(recs.len() > 100, "{} frames in 2 s of flight", recs.len());

    let out = Command::new(gcs_support::python()).arg("-c").arg(PY_READ).arg(&tlog).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(out.stdout.trim_ascii()).unwrap();
    let counts = &v["counts"];
    assert!(counts.get("BAD_DATA").is_none(), "pymavlink reads it cleanly: {counts}");
    assert_eq!(v["messages"].as_u64().unwrap(), recs.len() as u64, "pymavlink reads every whole record: {counts}");
    for t in ["HEARTBEAT", "ODOMETRY", "HIL_ACTUATOR_CONTROLS", "ACTUATOR_OUTPUT_STATUS", "STATUSTEXT"] {
        assert!(counts[t].as_u64().unwrap_or(0) > 0, "{t} in the tlog: {counts}");
    }

    let r = read_report(&one).unwrap();
    assert!(!r.complete, "a killed flight is reported incomplete");
    assert_eq!(r.frames, recs.len() as u64);
    let show = Command::new(env!("CARGO_BIN_EXE_ccdrl"))
        .args(["logs", "show", "last", "--dir"])
        .arg(&flights)
        .output()
        .unwrap();
    assert!(show.status.success(), "{}", String::from_utf8_lossy(&show.stderr));
    let text = String::from_utf8_lossy(&show.stdout);
    assert!(text.contains("incomplete") && text.contains(&format!("frames      {}", recs.len())), "{text}");
    assert!(text.contains("mission figure8 started"), "{text}");
    let list =
        Command::new(env!("CARGO_BIN_EXE_ccdrl")).args(["logs", "list", "--dir"]).arg(&flights).output().unwrap();
    assert!(list.status.success());
    assert!(String::from_utf8_lossy(&list.stdout).contains(&f[0]));
    let _ = std::fs::remove_dir_all(dir);
}
