//! MAVProxy (issue 10), attached as a new user would (`mavproxy.py --master=udpin:...`, the
//! companion's ground-station link sending to it) and driven through its stdin: it locks onto
//! the vehicle, downloads the parameters without an FTP timeout (the vehicle NAKs MAVLink FTP),
//! lists the fence, loads one with wider channels from a file, and starts the mission with
//! `long MISSION_START` (sent to the vehicle, which hands it to the companion). The next flight
//! follows the wider channels' arm plan. Lockstep; MAVProxy is installed by
//! `scripts/install-test-deps.sh` into the test venv.
mod gcs_support;

use std::path::PathBuf;
use std::process::Stdio;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use ccdrl::mav::fence::to_fence;
use ccdrl::mav::geo::Origin;
use ccdrl::mav::link::PeerMode;
use ccdrl::service::ServicePlan;
use ccdrl::sitl::VehicleParams;
use gcs_support::*;
use tokio::io::{AsyncReadExt, AsyncWriteExt};

mod common;

type Lines = Arc<Mutex<Vec<(Instant, String)>>>;

fn mavproxy() -> PathBuf {
    let py = python();
    let bin = py.parent().unwrap().join("mavproxy.py");
    assert!(bin.exists(), "MAVProxy is not installed at {}: run scripts/install-test-deps.sh", bin.display());
    bin
}

/// Waits until a line contains `needle`; its arrival time.
async fn line(lines: &Lines, needle: &str, timeout: Duration) -> Instant {
    let end = Instant::now() + timeout;
    loop {
        if let Some((at, _)) = lines.lock().unwrap().iter().find(|(_, l)| l.contains(needle)) {
            return *at;
        }
        if Instant::now() > end {
            let all: Vec<String> = lines.lock().unwrap().iter().map(|l| l.1.clone()).collect();
            panic!("MAVProxy never printed {needle:?}; its output:\n{}", all.join("\n"));
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

/// The fence of `channels` in MAVProxy's (QGC WPL 110) file format.
fn fence_file(channels: &[ccdrl::sitl::world::Channel], home: ccdrl::sitl::mission::Home) -> String {
    let mut s = String::from("QGC WPL 110\n");
    for it in to_fence(channels, &Origin::new(home)) {
        s += &format!(
            "{}\t0\t{}\t{}\t{}\t0\t0\t0\t{:.8}\t{:.8}\t0\t1\n",
            it.seq,
            it.frame,
            it.command,
            it.param[0],
            it.x as f64 * 1e-7,
            it.y as f64 * 1e-7
        );
    }
    s
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn mavproxy_gets_the_parameters_lists_and_loads_a_fence_and_starts_the_mission() {
    let bin = mavproxy();
    let p = VehicleParams::paper();
    let m = ccdrl::mission_setup::load_mission(std::path::Path::new("config/missions/paper_asym.toml"), &p).unwrap();
    let dir = common::temp_dir("mavproxy");
    let mut wide = m.channels.clone();
    wide.iter_mut().for_each(|c| c.width = 0.6);
    let file = dir.join("wide_fence.txt");
    std::fs::write(&file, fence_file(&wide, m.home)).unwrap();

    let port = free_port();
    let mut cfg = common::sitl_config(&p, &m);
    cfg.fence_check = Some(ccdrl::mission_setup::vehicle_fence_check(&m, &p));
    let sitl = common::SitlTask::start(cfg).await;
    let mut plan = ServicePlan::new(p, m.clone(), sitl.addr, PeerMode::Fixed(([127, 0, 0, 1], port).into()));
    plan.flight.plan = ccdrl::mission_setup::plan_arms(&m, &p).unwrap();
    let svc = common::ServiceTask::start(plan).await;

    let mut child = tokio::process::Command::new(python())
        .arg(&bin)
        .arg(format!("--master=udpin:127.0.0.1:{port}"))
        .args(["--source-system=255", "--nowait"])
        .arg(format!("--state-basedir={}", dir.display()))
        .arg(format!("--logfile={}", dir.join("mav.tlog").display()))
        .current_dir(&dir)
        .env("MAVLINK20", "1")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .kill_on_drop(true)
        .spawn()
        .expect("starting MAVProxy");
    let lines: Lines = Arc::default();
    for out in [
        Box::new(child.stdout.take().unwrap()) as Box<dyn tokio::io::AsyncRead + Unpin + Send>,
        Box::new(child.stderr.take().unwrap()),
    ] {
        let lines = lines.clone();
        tokio::spawn(async move {
            // The console writes raw bytes too: keep the printable text of each line.
            let mut out = out;
            let mut buf = vec![0u8; 4096];
            let mut pending = Vec::new();
            while let Ok(n) = out.read(&mut buf).await {
                if n == 0 {
                    break;
                }
                pending.extend_from_slice(&buf[..n]);
                while let Some(i) = pending.iter().position(|&b| b == b'\n') {
                    let l: Vec<u8> = pending.drain(..=i).filter(|b| (0x20..0x7f).contains(b)).collect();
                    lines.lock().unwrap().push((Instant::now(), String::from_utf8_lossy(&l).into_owned()));
                }
            }
        });
    }
    let mut stdin = child.stdin.take().unwrap();
    let online = line(&lines, "online system 1", Duration::from_secs(25)).await;
    let params = line(&lines, "Received 3 parameters", Duration::from_secs(10)).await;
    let fetch = params.duration_since(online);

    stdin.write_all(b"fence list\n").await.unwrap();
    line(&lines, "Requesting 16 fence", Duration::from_secs(5)).await;
    stdin.write_all(format!("fence load {}\n", file.display()).as_bytes()).await.unwrap();
    line(&lines, "Sent all 16 fence", Duration::from_secs(5)).await;
    line(&lines, "fence accepted: 2 channels", Duration::from_secs(5)).await;
    // No sleep for the companion's read-back: it sees the vehicle's MISSION_ACK (and starts
    // the download) before the vehicle's "fence accepted" that follows it on the same link, and
    // a MISSION_START that arrives while the download runs waits for it. The assertions on the
    // re-planned arms below fail if that order breaks.
    stdin.write_all(b"long MISSION_START\n").await.unwrap();
    line(&lines, "Got COMMAND_ACK: MISSION_START: ACCEPTED", Duration::from_secs(5)).await;
    line(&lines, "flight over: completed", Duration::from_secs(10)).await;
    drop(stdin); // EOF: MAVProxy quits
    let _ = tokio::time::timeout(Duration::from_secs(5), child.wait()).await;

    let svc = svc.stop().await;
    let sim = sitl.stop().await;
    let text: Vec<String> = lines.lock().unwrap().iter().map(|l| l.1.clone()).collect();
    eprintln!("{}", text.join("\n"));
    eprintln!("parameters {:.2} s after MAVProxy locked on", fetch.as_secs_f64());
    assert!(fetch < Duration::from_secs(3), "parameter download took {fetch:?} (an FTP timeout?)");
    assert!(!text.iter().any(|l| l.to_lowercase().contains("ftp") && l.to_lowercase().contains("timeout")));
    assert!(svc.control.events.iter().any(|e| e == "arms re-planned for 2 fence channels"), "{:?}", svc.control.events);
    let mut wm = m.clone();
    wm.channels = wide;
    let new = ccdrl::mission_setup::plan_arms(&wm, &p).unwrap();
    assert_eq!(svc.control.log.len(), m.steps(&p));
    assert!(svc.control.log.iter().all(|r| {
        let sp = new.setpoints(r.t, p.l_min);
        (0..4).all(|i| (r.arm_sp[i] - sp[i]).abs() < 1e-9)
    }));
    assert_eq!((sim.report.collisions, sim.report.channel_passes), (0, 4), "{:?}", sim.report);
    let _ = std::fs::remove_dir_all(dir);
}
