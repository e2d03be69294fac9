//! The `ccdrl serve` binary as a process (issue 5, "Shutdown" and "the service killed"):
//! SIGTERM and SIGINT stop it gracefully with the .tlog and CSV complete, and when it is
//! killed outright a real-time SITL flies its own failsafe (hover, then descend) and says so.
//! Each with the PID and with the deployed cc-DRL controller (`..::pid`, `..::ccdrl`).
mod common;
use std::net::SocketAddr;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use ccdrl::mav::codec;
use ccdrl::mav::msgs::MavMessage;
use ccdrl::sitl::VehicleParams;
use common::*;

const S: Duration = Duration::from_secs(1);

/// Writes a service config for this test and starts `ccdrl serve` on it, flying `controller`.
fn serve(dir: &Path, sitl: SocketAddr, gcs: SocketAddr, lockstep: bool, controller: &str) -> Child {
    serve_bound(dir, sitl, gcs, lockstep, controller, "127.0.0.1:0".parse().unwrap())
}

/// As [`serve`], its vehicle link bound to `bind`.
fn serve_bound(
    dir: &Path,
    sitl: SocketAddr,
    gcs: SocketAddr,
    lockstep: bool,
    controller: &str,
    bind: SocketAddr,
) -> Child {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let cfg = format!(
        "mission = {:?}\nvehicle = {:?}\nautostart = true\n[controller]\nkind = {controller:?}\npolicies = {:?}\n\
         [sim]\naddress = \"{sitl}\"\nbind = \"{bind}\"\nlockstep = {lockstep}\n\
         [gcs]\naddress = \"{gcs}\"\nbind = \"127.0.0.1:0\"\nmode = \"client\"\n\
         [log]\ntlog = \"service.tlog\"\ncsv = \"service.csv\"\n",
        root.join("config/missions/figure8.toml"),
        root.join("config/vehicle.toml"),
        root.join("config/policies"),
    );
    std::fs::write(dir.join("service.toml"), cfg).unwrap();
    Command::new(env!("CARGO_BIN_EXE_ccdrl"))
        .args(["serve", "--config"])
        .arg(dir.join("service.toml"))
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("starting ccdrl serve")
}

fn signal(child: &Child, sig: &str) {
    let ok = Command::new("kill").args([sig, &child.id().to_string()]).status().expect("kill").success();
    assert!(ok, "kill {sig} failed");
}

/// Waits for the process to exit (at most 10 s); its exit status and stderr.
fn wait(child: Child) -> (std::process::ExitStatus, String) {
    let id = child.id();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(child.wait_with_output());
    });
    match rx.recv_timeout(10 * S) {
        Ok(out) => {
            let out = out.unwrap();
            (out.status, String::from_utf8_lossy(&out.stderr).into_owned())
        }
        Err(_) => {
            let _ = Command::new("kill").args(["-KILL", &id.to_string()]).status();
            panic!("ccdrl serve did not exit within 10 s of the signal");
        }
    }
}

/// Every frame of the .tlog; asserts the file is whole (no cut-off record at the end).
fn tlog_frames(path: &Path) -> Vec<Vec<u8>> {
    let recs = ccdrl::tlog::read(path).unwrap();
    let bytes: usize = recs.iter().map(|(_, f)| 8 + f.len()).sum();
    assert_eq!(bytes as u64, std::fs::metadata(path).unwrap().len(), "the tlog ends on a whole record");
    recs.into_iter().map(|r| r.1).collect()
}

fn texts(frames: &[Vec<u8>]) -> Vec<String> {
    let mut out = Vec::new();
    for f in frames {
        codec::decode_datagram(f, None, |fr| {
            if let Ok(MavMessage::STATUSTEXT(s)) = &fr.msg {
                out.push(ccdrl::mav::messages::text_of(s));
            }
        });
    }
    out
}

async fn graceful(sig: &str, name: &str, mid_flight: bool, controller: &str) {
    let p = VehicleParams::paper();
    let m = figure8(&p);
    let dir = temp_dir(&format!("{name}-{controller}"));
    // Mid-flight in real time (a lockstep flight is over in milliseconds).
    let mut cfg = sitl_config(&p, &m);
    cfg.node.lockstep = !mid_flight;
    cfg.node.record = false;
    let sitl = SitlTask::start(cfg).await;
    let mut gcs = Gcs::bind().await;
    let child = serve(&dir, sitl.addr, gcs.addr(), !mid_flight, controller);
    let started = gcs.statustext("mission figure8 started", 20 * S).await.expect("autostart");
    assert!(started.contains(&format!("started: {controller},")), "{started}");
    if mid_flight {
        until_vehicle_time(&mut gcs, 2.0, 20 * S).await.expect("flying");
    } else {
        gcs.statustext("mission complete", 60 * S).await.expect("mission completes");
    }
    signal(&child, sig);
    if mid_flight {
        gcs.statustext("shutting down", 5 * S).await.expect("the service says it stops commanding");
    }
    let (status, stderr) = wait(child);
    sitl.stop().await;
    assert!(status.success(), "{sig}: exit {status:?}\n{stderr}");
    assert!(stderr.contains("ccdrl serve: stopped"), "{stderr}");

    let frames = tlog_frames(&dir.join("service.tlog"));
    let reported: usize = stderr
        .split(" tlog frames")
        .next()
        .and_then(|s| s.rsplit(", ").next())
        .and_then(|n| n.trim().parse().ok())
        .unwrap_or_else(|| panic!("no tlog frame count in: {stderr}"));
    assert_eq!(frames.len(), reported, "every frame the service logged is in the file");
    let t = texts(&frames);
    let last = if mid_flight { "shutting down" } else { "mission complete" };
    assert!(t.iter().any(|x| x.contains(last)), "{last} not in the tlog: {t:?}");
    let commands =
        frames.iter().filter(|f| f.len() > 9 && u32::from_le_bytes([f[7], f[8], f[9], 0]) == 93 && f[6] == 191).count();
    let rows = std::fs::read_to_string(dir.join("service.csv")).unwrap().lines().count() - 1;
    assert!(rows > 0 && commands >= rows, "{commands} commands, {rows} CSV rows");
    if !mid_flight {
        assert_eq!(rows, m.steps(&p), "the CSV has every control step");
    }
    let _ = std::fs::remove_dir_all(dir);
}

per_controller!(
    sigterm_stops_ccdrl_serve_gracefully_with_the_tlog_and_csv_complete,
    sigint_mid_flight_stops_ccdrl_serve_gracefully_and_it_says_so,
    a_killed_service_makes_the_realtime_sitl_hover_then_descend_and_say_so,
);

async fn sigterm_stops_ccdrl_serve_gracefully_with_the_tlog_and_csv_complete(controller: &str) {
    graceful("-TERM", "sigterm", false, controller).await;
}

async fn sigint_mid_flight_stops_ccdrl_serve_gracefully_and_it_says_so(controller: &str) {
    graceful("-INT", "sigint", true, controller).await;
}

async fn a_killed_service_makes_the_realtime_sitl_hover_then_descend_and_say_so(controller: &str) {
    let p = VehicleParams::paper();
    let m = figure8(&p);
    let dir = temp_dir(&format!("svc-killed-{controller}"));
    let mut cfg = sitl_config(&p, &m);
    cfg.node.lockstep = false;
    cfg.node.failsafe_hover = 0.5;
    cfg.node.failsafe_descent = 0.4;
    cfg.node.record = false;
    let sitl = SitlTask::start(cfg).await;
    let mut gcs = Gcs::bind().await;
    // The service's vehicle port, known, so that the test can take it over once the service is
    // dead and hear the SITL (which keeps sending there) say it landed.
    let port = std::net::UdpSocket::bind("127.0.0.1:0").unwrap().local_addr().unwrap();
    let child = serve_bound(&dir, sitl.addr, gcs.addr(), false, controller, port);
    let started = gcs.statustext("mission figure8 started", 20 * S).await.expect("autostart");
    assert!(started.contains(&format!("started: {controller},")), "{started}");
    gcs.statustext("armed", 20 * S).await.expect("the SITL follows the service's commands");
    until_vehicle_time(&mut gcs, 1.0, 10 * S).await.expect("flying in real time");
    signal(&child, "-KILL");
    let (status, _) = wait(child);
    assert!(!status.success());
    // 0.5 s to notice, 0.5 s hover, then descent at 0.4 m/s from about 0 m to the ground at
    // -1.5 m (under 4 s): waited for as the SITL's own "flight over" STATUSTEXT (not a fixed
    // sleep, which a loaded machine's slow real-time SITL could outlast), at most 30 s.
    let ear = tokio::net::UdpSocket::bind(port).await.expect("the dead service's vehicle port");
    let over = until_raw(&ear, 30 * S, |id, _, pl| {
        let text = String::from_utf8_lossy(pl.get(1..).unwrap_or_default()).into_owned();
        (id == 253 && text.contains("flight over")).then_some(text)
    })
    .await;
    let r = sitl.stop().await;
    assert!(over.is_some(), "the SITL did not say its flight is over within 30 s: {:?}", r.events);
    assert_eq!(r.failsafes, 1, "{:?}", r.events);
    let pos = |needle: &str| r.events.iter().position(|e| e.contains(needle));
    let (fs, landed) = (pos("failsafe: no command"), pos("flight over: landed"));
    assert!(fs.is_some() && landed > fs, "events: {:?}", r.events);
    assert!(!r.report.crashed, "{:?}", r.report);
    assert_eq!(r.report.end, ccdrl::sitl::metrics::FlightEnd::Landed, "{:?}", r.report);
    assert!(r.report.touchdown_speed.is_some_and(|v| v <= 0.5), "{:?}", r.report);
    let _ = std::fs::remove_dir_all(dir);
}
