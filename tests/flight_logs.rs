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
/// The close is waited for and the flight's length is held to this run's own MISSION_START ->
/// "mission complete" span plus the tail, so a loaded machine's slow flight does not fail it.
/// Broken by a tail twice as long in the tracker (`> 2 * self.policy.tail_us`): 6.10 s for a
/// span of 5.10 s (2026-12-22).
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
    // The tail (0.5 s) and the tick (0.5 s), waited for (the log thread may lag the links on a
    // loaded machine); the vehicle holds in the air meanwhile.
    let f = new_folder(&dir, &[]).await;
    let one = dir.join(&f);
    let mut removed = Vec::new();
    until_closed(&mut gcs, &dir, &f, &mut removed).await;
    let f = folders(&dir);
    assert_eq!(f.len(), 1, "{f:?}");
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
    // From MISSION_START to "mission complete" as this ground station saw them, plus the tail:
    // the flight's length in this run, however slow a loaded machine made it.
    let span = (done_us - sent_us) as f64 * 1e-6;
    assert!(r.duration_s() > 4.5 && r.duration_s() < span + 0.55, "{} s, span {span:.2} s", r.duration_s());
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

/// A lockstep SITL and service flying the hover mission, flight logs in `dir`, the ground
/// station's forwarded telemetry off (at the lockstep's speed it would bury the STATUSTEXTs the
/// test collects). A lockstep run ends with its mission, so each flight gets a fresh SITL
/// ([`next_vehicle`]).
async fn lockstep_rig(p: &VehicleParams, dir: &Path, policy: Policy) -> (SitlTask, ServiceTask, Gcs) {
    let m = hover(p);
    let sitl = SitlTask::start(sitl_config(p, &m)).await;
    let mut gcs = Gcs::bind().await;
    let mut plan = ServicePlan::new(*p, m.clone(), sitl.addr, PeerMode::Fixed(gcs.addr()));
    plan.flights = Some(flights_cfg(dir, &m.name, policy));
    let svc = ServiceTask::start(plan).await;
    gcs.peer = Some(svc.gcs_addr);
    until_vehicle_time(&mut gcs, 0.0, 10 * S).await.expect("vehicle telemetry forwarded");
    gcs.quiet().await;
    (sitl, svc, gcs)
}

/// The last flight's SITL stopped and a fresh one on its address (time starts again at 0); the
/// companion says so before the next MISSION_START.
async fn next_vehicle(p: &VehicleParams, sitl: SitlTask, gcs: &mut Gcs) -> SitlTask {
    let addr = sitl.addr;
    let _ = sitl.stop().await;
    let sitl = SitlTask::start_at(sitl_config(p, &hover(p)), addr).await;
    gcs.statustext("time went back", 10 * S).await.expect("the companion sees the new vehicle");
    sitl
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
        .until(30 * S, |g| match &g.msg {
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

/// Collects "log cap: removed" STATUSTEXTs until the flight folder `name` says it is complete
/// (closed after its tail; the log thread may lag the links on a loaded machine), and 0.5 s more.
async fn until_closed(gcs: &mut Gcs, dir: &Path, name: &str, removed: &mut Vec<String>) {
    let mut collect = |g: &Got| {
        if let MavMessage::STATUSTEXT(s) = &g.msg {
            let t = ccdrl::mav::messages::text_of(s);
            if t.starts_with("log cap: removed") {
                removed.push(t);
            }
        }
        None::<()>
    };
    for _ in 0..100 {
        if read_report(&dir.join(name)).is_ok_and(|r| r.complete) {
            let _ = gcs.until(S / 2, &mut collect).await;
            return;
        }
        let _ = gcs.until(S / 5, &mut collect).await;
    }
    panic!("flight {name} not closed within 20 s of its end");
}

/// The newest flight folder once it is not one of `seen` (the log thread may lag the links).
async fn new_folder(dir: &Path, seen: &[String]) -> String {
    for _ in 0..100 {
        if let Some(n) = folders(dir).last().filter(|n| !seen.contains(n)) {
            return n.clone();
        }
        tokio::time::sleep(S / 10).await;
    }
    panic!("no new flight folder in 10 s: {:?} (seen {seen:?})", folders(dir));
}

/// The total cap removes the oldest flights first, says so in a STATUSTEXT, and never touches
/// the flight in progress (the 5 s hover mission flown 4 times, cap at 2.5 flights).
///
/// Simulated time: each flight is a lockstep flight from the ground (a fresh SITL), so its log
/// is the same size on a loaded machine as on an idle one (the real-time version sized its
/// cap from a probe flight whose size varied with the load: the real-time SITL publishes per
/// timer tick, and a loaded machine drops ticks). What is left to the wall clock is the
/// companion's and the vehicle's 1 Hz messages in the 0.5 s tail, a few frames.
/// Broken by `evict` taking the newest flights first (its sort reversed, `b.name.cmp(&a.name)`):
/// flights 1 and 2 were removed and flight 0 kept (2026-12-22).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_cap_removes_the_oldest_flight_and_never_the_current_one() {
    let p = VehicleParams::paper();
    let policy = Policy { tail_us: 500_000, ..Policy::default() };
    let mut removed = Vec::new();

    // One flight without a cap: its size on disk.
    let probe = temp_dir("flightlog-probe");
    let (sitl, svc, mut gcs) = lockstep_rig(&p, &probe, policy).await;
    fly_hover(&mut gcs, &mut removed).await;
    let name = new_folder(&probe, &[]).await;
    until_closed(&mut gcs, &probe, &name, &mut removed).await;
    let _ = svc.stop().await;
    let _ = sitl.stop().await;
    let one = list_stored(&probe).unwrap();
    assert_eq!(one.len(), 1, "{one:?}");
    let flight_bytes = one[0].bytes;
    assert!(flight_bytes > 20_000, "a hover flight logs its traffic: {flight_bytes} bytes");

    // Cap at 2.5 flights; fly 4.
    let dir = temp_dir("flightlog-cap");
    let cap = flight_bytes * 5 / 2;
    // The cap is checked at each open and close and every eighth of the cap written (256 KB at
    // most; docs/reliability.md): in between, a flight in progress may pass it by that much.
    let check_every = (cap / 8).min(256 << 10);
    let (mut sitl, svc, mut gcs) = lockstep_rig(&p, &dir, Policy { max_total_bytes: cap, ..policy }).await;
    let mut seen: Vec<String> = Vec::new();
    let mut sizes = Vec::new();
    for k in 0..4 {
        if k > 0 {
            sitl = next_vehicle(&p, sitl, &mut gcs).await;
        }
        fly_hover(&mut gcs, &mut removed).await;
        // While it is open this flight is the current one: it has its folder, the newest.
        let newest = new_folder(&dir, &seen).await;
        let total: u64 = list_stored(&dir).unwrap().iter().map(|s| s.bytes).sum();
        assert!(k < 3 || total <= cap + check_every + 300, "flight {k}: {total} B stored, cap {cap} B");
        until_closed(&mut gcs, &dir, &newest, &mut removed).await;
        assert!(folders(&dir).contains(&newest), "flight {k} closed is kept: {:?}", folders(&dir));
        sizes.push(list_stored(&dir).unwrap().iter().find(|s| s.name == newest).map_or(0, |s| s.bytes));
        seen.push(newest);
    }
    let _ = svc.stop().await;
    let _ = sitl.stop().await;
    eprintln!("probe flight {flight_bytes} B, cap {cap} B, flights {sizes:?} B, removed {removed:?}");
    let left = folders(&dir);
    assert_eq!(left, seen[2..].to_vec(), "the two oldest flights went, the newest stayed (cap {cap} B, {sizes:?})");
    let total: u64 = list_stored(&dir).unwrap().iter().map(|s| s.bytes).sum();
    assert!(total <= cap, "{total} > {cap}");
    for name in &left {
        let r = read_report(&dir.join(name)).unwrap();
        assert!(r.complete, "{r:?}");
        let recs = ccdrl::tlog::read(&dir.join(name).join("flight.tlog")).unwrap();
        assert_eq!(recs.len() as u64, r.frames, "{name} is whole");
        assert!(r.statustexts.iter().any(|t| t.contains("mission hover started")), "{name}: {:?}", r.statustexts);
    }
    // Each removal told: "log cap: removed NAME", or "log cap: removed N flights" for several.
    let told: usize = removed
        .iter()
        .map(|t| match t.strip_suffix(" flights") {
            Some(n) => n.rsplit(' ').next().and_then(|n| n.parse().ok()).unwrap_or(0),
            None => usize::from(seen[..2].iter().any(|name| t.ends_with(name.as_str()))),
        })
        .sum();
    assert_eq!(told, 2, "the ground station was told of both removals: {removed:?}");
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
