//! The channels as a geofence (issue 10), edited by a pymavlink ground station
//! (`tests/py/gcs_fence.py`) as QGroundControl's fence editor would: it downloads the vehicle's
//! fence (two exclusion polygons per channel), moves the walls, uploads it and flies.
//! - Wider channels: the vehicle accepts them (its world changes), the companion downloads them
//!   and the next flight follows the arm plan of the wider channels, through them, untouched.
//! - Channels narrower than the retracted vehicle: refused with a MISSION_ACK error and a
//!   STATUSTEXT that says why; the fence, the world and the arm plan stay the old ones.
//!
//! Lockstep (the flights take milliseconds); the SITL checks fences with the companion's
//! scheduler, as in `ccdrl demo`.
mod gcs_support;

use std::time::Duration;

use ccdrl::mav::link::PeerMode;
use ccdrl::service::ServicePlan;
use ccdrl::sitl::mission::{ArmPlan, Mission};
use ccdrl::sitl::VehicleParams;
use gcs_support::*;

mod common;

struct Flown {
    summary: serde_json::Value,
    log: Vec<ccdrl::flight::LogRow>,
    events: Vec<String>,
    sim: ccdrl::mav::vehicle::SitlReport,
}

async fn edit_and_fly(p: &VehicleParams, m: &Mission, width: f64) -> Flown {
    require("pymavlink");
    let mut cfg = common::sitl_config(p, m);
    cfg.fence_check = Some(ccdrl::mission_setup::vehicle_fence_check(m, p));
    let sitl = common::SitlTask::start(cfg).await;
    let mut plan = ServicePlan::new(*p, m.clone(), sitl.addr, PeerMode::Learn);
    plan.flight.plan = ccdrl::mission_setup::plan_arms(m, p).unwrap();
    let svc = common::ServiceTask::start(plan).await;
    let args = ["--port".to_string(), svc.gcs_addr.port().to_string(), "--width".into(), width.to_string()];
    let summary = summary(spawn("gcs_fence.py", &args), Duration::from_secs(40)).await;
    let svc = svc.stop().await;
    let sim = sitl.stop().await;
    Flown { summary, log: svc.control.log, events: svc.control.events, sim }
}

fn paper_asym(p: &VehicleParams) -> Mission {
    ccdrl::mission_setup::load_mission(std::path::Path::new("config/missions/paper_asym.toml"), p).unwrap()
}

/// Every logged arm setpoint is `plan`'s at that time.
fn follows(log: &[ccdrl::flight::LogRow], plan: &ArmPlan, p: &VehicleParams) -> bool {
    log.iter().all(|r| {
        let sp = plan.setpoints(r.t, p.l_min).map(|l| l.clamp(p.l_min, p.l_max));
        (0..4).all(|i| (r.arm_sp[i] - sp[i]).abs() < 1e-9)
    })
}

fn has(texts: &serde_json::Value, comp: u64, needle: &str) -> bool {
    texts.as_array().unwrap().iter().any(|t| t[0] == comp && t[1].as_str().unwrap().contains(needle))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn uploading_a_fence_with_wider_channels_changes_the_next_flights_arm_plan() {
    let p = VehicleParams::paper();
    let m = paper_asym(&p);
    let f = edit_and_fly(&p, &m, 0.60).await;
    let s = &f.summary;
    eprintln!("{}\n{:?}", s["texts"], f.events);
    assert_eq!(s["upload_result"], 0, "MAV_MISSION_ACCEPTED");
    assert_ne!(s["before"], s["after"], "the vehicle stores the new fence");
    assert!(has(&s["texts"], 1, "fence accepted: 2 channels"));
    assert!(has(&s["texts"], 191, "fence: 2 channels, arms re-planned"));
    assert_eq!(s["mission_start"], serde_json::json!([1, 0]), "started through the vehicle");
    assert!(f.events.iter().any(|e| e == "arms re-planned for 2 fence channels"), "{:?}", f.events);

    let old = ccdrl::mission_setup::plan_arms(&m, &p).unwrap();
    let mut wide = m.clone();
    wide.channels.iter_mut().for_each(|c| c.width = 0.60);
    let new = ccdrl::mission_setup::plan_arms(&wide, &p).unwrap();
    assert_ne!(old, new);
    assert_eq!(f.log.len(), m.steps(&p), "the whole mission flown");
    assert!(follows(&f.log, &new, &p), "the flight follows the wide channels' plan");
    assert!(!follows(&f.log, &old, &p));
    // Through the vehicle's new, wider world: no retraction, no wall touched, every pass made.
    let r = &f.sim.report;
    assert_eq!((r.collisions, r.channel_passes, r.crashed), (0, 4, false), "{r:?}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_infeasible_fence_is_refused_and_the_old_plan_stays() {
    let p = VehicleParams::paper();
    let m = paper_asym(&p);
    let f = edit_and_fly(&p, &m, 0.30).await;
    let s = &f.summary;
    eprintln!("{}\n{:?}", s["texts"], f.events);
    assert_eq!(s["upload_result"], 14, "MAV_MISSION_DENIED");
    assert!(has(&s["texts"], 1, "fence refused: ch 1"), "the STATUSTEXT says why");
    assert_eq!(s["before"], s["after"], "the old fence stays");
    assert!(!f.events.iter().any(|e| e.contains("re-planned")), "{:?}", f.events);
    let old = ccdrl::mission_setup::plan_arms(&m, &p).unwrap();
    assert_eq!(f.log.len(), m.steps(&p));
    assert!(follows(&f.log, &old, &p), "the flight follows the old plan");
    let r = &f.sim.report;
    assert_eq!((r.collisions, r.channel_passes, r.crashed), (0, 4, false), "{r:?}");
}
