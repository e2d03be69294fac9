//! The cascade as a user flies it (issue 19, "What it must show"): paper_asym, the companion on
//! the nominal profile with its compensation, the plant perturbed in the vehicle only. The
//! flights are the quantised in-process flights, which a lockstep MAVLink flight equals bit for
//! bit (checked here once for the cascade, under the 60 ms motor lag, and for every scenario by
//! `tests/scenario_mavlink.rs`). Also: the tuned gains beat the hand-placed ones on the tuning
//! objective.
mod common;
use std::time::Duration;

use ccdrl::catalog::ControllerOpts;
use ccdrl::flight::{fly, FlightResult, FlyOptions};
use ccdrl::mav::link::PeerMode;
use ccdrl::mav::msgs::{MavCmd, MavResult};
use ccdrl::mav::vehicle::SitlConfig;
use ccdrl::service::ServicePlan;
use ccdrl::sitl::cascade::CascadeGains;
use ccdrl::sitl::mission::Mission;
use ccdrl::sitl::scenario::{PlantSpec, Scenario};
use ccdrl::sitl::VehicleParams;
use common::*;

/// The issue's cells: (name, plant).
fn cells() -> Vec<(&'static str, PlantSpec)> {
    let d = PlantSpec::default();
    vec![
        ("nominal", d),
        ("mass +10 %", PlantSpec { mass: 1.1, ..d }),
        ("mass -10 %", PlantSpec { mass: 0.9, ..d }),
        ("k_f -10 %", PlantSpec { k_f: 0.9, ..d }),
        ("inertia +30 %", PlantSpec { inertia: 1.3, ..d }),
        ("motor lag 30 ms", PlantSpec { motor_tau: Some(0.03), ..d }),
        ("motor lag 60 ms", PlantSpec { motor_tau: Some(0.06), ..d }),
    ]
}

fn paper_asym(p: &VehicleParams) -> (Mission, ccdrl::sitl::mission::ArmPlan) {
    let m = ccdrl::mission_setup::load_mission(std::path::Path::new("config/missions/paper_asym.toml"), p).unwrap();
    let plan = ccdrl::mission_setup::plan_arms(&m, p).unwrap();
    (m, plan)
}

fn fly_quantised(p: &VehicleParams, name: &str, plant: PlantSpec) -> FlightResult {
    let (m, plan) = paper_asym(p);
    let c = ccdrl::catalog::build(name, p, &ControllerOpts::default()).unwrap();
    let sc = Scenario { plant, ..Default::default() };
    fly(&m, p, &plan, c, &FlyOptions { quantise: true, scenario: sc, ..Default::default() })
}

/// `cascade` (built-in gains) and the shipped tuned cascade score >= 182.0 nominal and >= 181.0
/// in each perturbed cell with 4 of 4 passes and no collision. Seen to fail with the hover-thrust
/// estimator's gate at 0.01 sigma (no update) and the built-in integral bound at 0: mass +10 %
/// falls to 172.00.
#[test]
fn the_cascade_holds_the_bar_in_every_cell_of_the_issue() {
    let p = VehicleParams::paper();
    for name in ["cascade", ccdrl::catalog::TUNED[0]] {
        for (cell, plant) in cells() {
            let r = fly_quantised(&p, name, plant).report;
            eprintln!("{name} {cell}: {:.2}, {} passes, {} collisions", r.reward, r.channel_passes, r.collisions);
            let bar = if cell == "nominal" { 182.0 } else { 181.0 };
            assert!(r.reward >= bar, "{name} {cell}: reward {:.3} < {bar}", r.reward);
            assert_eq!((r.channel_passes, r.collisions, r.crashed), (4, 0, false), "{name} {cell}: {r:?}");
        }
    }
}

/// Over MAVLink in lockstep, with the 60 ms lag in the SITL only, the cascade's flight is the
/// quantised in-process flight bit for bit (so the figures above are the MAVLink figures).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn over_mavlink_the_cascade_under_a_60_ms_lag_is_the_in_process_flight() {
    let p = VehicleParams::paper();
    let (m, plan) = paper_asym(&p);
    let sc = Scenario { plant: PlantSpec { motor_tau: Some(0.06), ..Default::default() }, ..Default::default() };
    let sitl = SitlTask::start(SitlConfig::new(&m, &p, &sc)).await;
    let mut gcs = Gcs::bind().await;
    let mut sp = ServicePlan::new(p, m.clone(), sitl.addr, PeerMode::Fixed(gcs.addr()));
    sp.controller.kind = "cascade".into();
    sp.flight.plan = plan;
    let svc = ServiceTask::start(sp).await;
    gcs.peer = Some(svc.gcs_addr);
    until_vehicle_time(&mut gcs, 0.0, Duration::from_secs(5)).await.expect("telemetry forwarded");
    assert_eq!(gcs.command(MavCmd::MAV_CMD_MISSION_START, p7(0.0, 0.0)).await, Some(MavResult::MAV_RESULT_ACCEPTED));
    gcs.statustext("mission complete", Duration::from_secs(60)).await.expect("mission completes");
    let _ = svc.stop().await;
    let sim = sitl.stop().await;
    let q = fly_quantised(&p, "cascade", sc.plant);
    assert_eq!(sim.report, q.report, "same metrics");
    assert!(sim.report.reward >= 181.0, "{:?}", sim.report);
}

/// On the tuning objective (`ccdrl tune`'s: mean eq. 20b reward over config/scenarios/tune.toml
/// plus 4 randomised worlds per mission), the shipped tuned gains beat the built-in hand-placed
/// ones for both variants. Seen to fail by pointing it at a gains file holding the built-in
/// values (equal scores).
#[test]
fn the_tuned_gains_beat_the_hand_placed_ones_on_the_tuning_objective() {
    let p = VehicleParams::paper();
    let set = ccdrl::tune::objective::TuneSet::load(
        std::path::Path::new("config/scenarios/tune.toml"),
        &p,
        4,
        &ControllerOpts::default(),
    )
    .unwrap();
    for (name, file) in [("cascade", "config/gains/cascade.toml"), ("cascade:noff", "config/gains/cascade_noff.toml")] {
        let tuned = CascadeGains::load(std::path::Path::new(file)).unwrap();
        let (a, b) = (set.score(name, &CascadeGains::default()).unwrap(), set.score(name, &tuned).unwrap());
        eprintln!("{name}: hand-placed {a:.4}, tuned {b:.4}");
        assert!(b > a, "{name}: tuned {b} <= hand-placed {a}");
    }
}
