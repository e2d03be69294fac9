//! The service's live heap over many missions (issue 22, "the soak, finished"): a counting
//! allocator in this test binary measures the bytes the companion service holds between
//! missions while it flies paper_asym with cc-DRL again and again, flight logs on, as the soak
//! does, but in lockstep (simulated time: the figures do not depend on the machine's load).
//! What a mission leaves behind shows up here as a slope, bytes per mission, long before a
//! soak's RSS (page-sized, and locked) moves.
mod common;
use std::alloc::{GlobalAlloc, Layout, System};
use std::path::Path;
use std::sync::atomic::{AtomicIsize, Ordering};
use std::time::Duration;

use ccdrl::flightlog::writer::{list_stored, read_report, FlightLogConfig};
use ccdrl::flightlog::Policy;
use ccdrl::mav::link::PeerMode;
use ccdrl::mav::msgs::{MavCmd, MavResult};
use ccdrl::service::ServicePlan;
use ccdrl::sitl::VehicleParams;
use common::*;

/// Bytes allocated and not yet freed, by the whole test process.
static LIVE: AtomicIsize = AtomicIsize::new(0);

struct Counting;

// SAFETY: every call is passed to the system allocator unchanged; only a counter is kept.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(l) };
        if !p.is_null() {
            LIVE.fetch_add(l.size() as isize, Ordering::Relaxed);
        }
        p
    }
    unsafe fn alloc_zeroed(&self, l: Layout) -> *mut u8 {
        let p = unsafe { System.alloc_zeroed(l) };
        if !p.is_null() {
            LIVE.fetch_add(l.size() as isize, Ordering::Relaxed);
        }
        p
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) };
        LIVE.fetch_sub(l.size() as isize, Ordering::Relaxed);
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new: usize) -> *mut u8 {
        let q = unsafe { System.realloc(p, l, new) };
        if !q.is_null() {
            LIVE.fetch_add(new as isize - l.size() as isize, Ordering::Relaxed);
        }
        q
    }
}

#[global_allocator]
static ALLOC: Counting = Counting;

const S: Duration = Duration::from_secs(1);

/// Waits until the newest flight folder under `dir`, not one of `seen`, is closed; its name.
async fn closed_flight(dir: &Path, seen: &[String]) -> String {
    for _ in 0..300 {
        let stored = list_stored(dir).unwrap();
        if let Some(s) = stored.last().filter(|s| !seen.contains(&s.name)) {
            if read_report(&dir.join(&s.name)).is_ok_and(|r| r.complete) {
                return s.name.clone();
            }
        }
        tokio::time::sleep(S / 20).await;
    }
    panic!("no closed flight in 15 s");
}

/// Flies `missions` lockstep missions through one service (a fresh SITL for each: a lockstep
/// run ends with its mission); the live heap after each, with the flight closed and the SITL
/// gone, and the service's report.
async fn live_heap_per_mission(missions: usize) -> (Vec<isize>, ccdrl::service::ServiceReport) {
    let p = VehicleParams::paper();
    let m = ccdrl::mission_setup::load_mission(Path::new("config/missions/paper_asym.toml"), &p).unwrap();
    let dir = temp_dir("service-memory");
    let first = SitlTask::start(sitl_config(&p, &m)).await;
    let addr = first.addr;
    let mut sitl = Some(first);
    let mut gcs = Gcs::bind().await;
    let mut plan = ServicePlan::new(p, m.clone(), addr, PeerMode::Fixed(gcs.addr()));
    plan.controller.kind = "ccdrl".into();
    let policy = Policy { tail_us: 200_000, ..Policy::default() };
    plan.flights = Some(FlightLogConfig { dir: dir.clone(), policy, csv: true, mission: m.name.clone() });
    let svc = ServiceTask::start(plan).await;
    gcs.peer = Some(svc.gcs_addr);
    until_vehicle_time(&mut gcs, 0.0, 10 * S).await.expect("vehicle telemetry forwarded");
    gcs.quiet().await;
    let mut live = Vec::new();
    let mut seen = Vec::new();
    for k in 0..missions {
        if k > 0 {
            sitl = Some(SitlTask::start_at(sitl_config(&p, &m), addr).await);
            gcs.statustext("time went back", 10 * S).await.expect("the companion sees the new vehicle");
        }
        let r = gcs.command(MavCmd::MAV_CMD_MISSION_START, [0.0; 7]).await;
        assert_eq!(r, Some(MavResult::MAV_RESULT_ACCEPTED), "mission {k}");
        gcs.statustext("mission complete", 60 * S).await.unwrap_or_else(|| panic!("mission {k} completes"));
        seen.push(closed_flight(&dir, &seen).await);
        let _ = sitl.take().expect("a SITL").stop().await;
        // The last STATUSTEXTs and the log thread's last writes settle.
        let _ = gcs.until(S / 5, |_| None::<()>).await;
        live.push(LIVE.load(Ordering::Relaxed));
    }
    let rep = svc.stop().await;
    let _ = std::fs::remove_dir_all(dir);
    (live, rep)
}

/// 40 missions; from the 10th to the 40th the live heap may grow by what the service keeps on
/// purpose (its last 1,000 STATUSTEXTs and acks: about 0.3 kB a mission) and by a channel's
/// block (about 19 kB), not by 2 kB a mission. Measured on 2026-12-22, idle and with both cores
/// loaded alike: +27 kB over the 30 missions (933 B a mission), of it one 19 kB step at the 29th
/// mission (heaptrack on this binary, exited there: a tokio channel's block of 32 frames) and
/// the kept STATUSTEXTs.
/// Broken by not clearing the per-tick log at a mission start (`self.report.log.clear()` in
/// `Autopilot::start_mission`): 56,639 B a mission (2026-12-22).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_services_live_heap_is_flat_over_many_missions() {
    let n = 40;
    let (live, rep) = live_heap_per_mission(n).await;
    let kb = |b: isize| b as f64 / 1024.0;
    eprintln!("live heap after each mission (kB): {:?}", live.iter().map(|&b| kb(b).round()).collect::<Vec<_>>());
    let (a, b) = (live[9], live[n - 1]);
    let per = (b - a) as f64 / (n - 10) as f64;
    eprintln!(
        "missions 10 -> {n}: {:.1} kB -> {:.1} kB, {per:.0} B per mission; {} events, {} acks, {} controller builds",
        kb(a),
        kb(b),
        rep.control.events.len(),
        rep.ops.acks.len(),
        rep.control.controller_builds
    );
    assert_eq!(rep.control.controller_builds, 1, "the controller is built once and flown again");
    assert!(per < 2048.0, "the live heap grows by {per:.0} B a mission (missions 10 to {n})");
}
