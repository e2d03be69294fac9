//! Scenarios over MAVLink (issue 8): a lockstep flight under sensor noise, latency and gusts
//! equals the quantised in-process flight bit for bit (same seed, same draws, same autopilot),
//! and after a crash the lockstep SITL stops stepping.
mod common;
use std::time::Duration;

use ccdrl::catalog::ControllerOpts;
use ccdrl::flight::FlyOptions;
use ccdrl::mav::link::PeerMode;
use ccdrl::mav::msgs::{MavCmd, MavResult};
use ccdrl::mav::vehicle::SitlConfig;
use ccdrl::service::ServicePlan;
use ccdrl::sitl::metrics::FlightEnd;
use ccdrl::sitl::mission::Mission;
use ccdrl::sitl::scenario::{Scenario, SensorSpec, WindSpec};
use ccdrl::sitl::VehicleParams;
use common::*;

const S: Duration = Duration::from_secs(1);

async fn fly_mavlink(
    p: &VehicleParams,
    m: &Mission,
    sc: &Scenario,
    controller: &str,
) -> ccdrl::mav::vehicle::SitlReport {
    fly_mavlink_with(p, m, sc, controller, &ControllerOpts::default()).await
}

async fn fly_mavlink_with(
    p: &VehicleParams,
    m: &Mission,
    sc: &Scenario,
    controller: &str,
    opts: &ControllerOpts,
) -> ccdrl::mav::vehicle::SitlReport {
    let sitl = SitlTask::start(SitlConfig::new(m, p, sc)).await;
    let mut gcs = Gcs::bind().await;
    let mut plan = ServicePlan::new(*p, m.clone(), sitl.addr, PeerMode::Fixed(gcs.addr()));
    plan.controller.kind = controller.into();
    plan.controller.opts = opts.clone();
    let svc = ServiceTask::start(plan).await;
    gcs.peer = Some(svc.gcs_addr);
    until_vehicle_time(&mut gcs, 0.0, 5 * S).await.expect("vehicle telemetry forwarded");
    gcs.quiet().await; // telemetry off: a loaded machine's slow reader would lose STATUSTEXTs
    assert_eq!(gcs.command(MavCmd::MAV_CMD_MISSION_START, p7(0.0, 0.0)).await, Some(MavResult::MAV_RESULT_ACCEPTED));
    let over = gcs.statustext("flight over", 30 * S).await;
    let crash = over.is_none() && gcs.statustext("crash", S).await.is_some();
    assert!(over.is_some() || crash, "the flight ended");
    // The lockstep vehicle must not step any further after its flight ended.
    tokio::time::sleep(Duration::from_millis(300)).await;
    let _ = svc.stop().await;
    sitl.stop().await
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_lockstep_flight_under_noise_latency_and_gusts_is_the_in_process_flight_bit_for_bit() {
    let p = VehicleParams::paper();
    let m = figure8(&p);
    let sc = Scenario {
        seed: 42,
        sensor: SensorSpec {
            sigma_p: 0.005,
            sigma_v: 0.025,
            sigma_att: 0.005,
            sigma_w: 0.01,
            latency: 1,
            ..Default::default()
        },
        wind: WindSpec { force: [0.2, 0.0, 0.0], sigma_g: 0.5, tau_g: 1.0 },
        ..Default::default()
    };
    // The robust set observes rotors20: the service builds that input from ACTUATOR_OUTPUT_STATUS.
    for controller in ["pid", "ccdrl", "ccdrl@config/policies/robust"] {
        let sim = fly_mavlink(&p, &m, &sc, controller).await;
        let q = fly_in_process(&p, &m, controller, &FlyOptions { quantise: true, scenario: sc, ..Default::default() });
        assert_eq!(sim.trajectory.len(), q.log.len(), "{controller}: same number of steps");
        for (k, (a, b)) in sim.trajectory.iter().zip(&q.log).enumerate() {
            for i in 0..3 {
                assert_eq!(a.state.p[i].to_bits(), b.p[i].to_bits(), "{controller}: step {k} axis {i}");
            }
            for i in 0..4 {
                assert_eq!(a.cmd.rotors[i].to_bits(), b.rotors[i].to_bits(), "{controller}: step {k} rotor {i}");
            }
        }
        assert_eq!(sim.report, q.report, "{controller}: same metrics");
        // The noise really was on: the same flight without it differs.
        let clean = fly_in_process(&p, &m, controller, &FlyOptions { quantise: true, ..Default::default() });
        assert_ne!(clean.report.reward, q.report.reward, "{controller}: the scenario changed the flight");
    }
    // The companion told the sensor noise (`[controller] sensor_noise`): its observer runs on the
    // quantised state from the wire as in process, bit for bit, and changes the flight.
    let told = ControllerOpts::default().told(&sc.sensor);
    let sim = fly_mavlink_with(&p, &m, &sc, "ccdrl", &told).await;
    let c = ccdrl::catalog::build("ccdrl", &p, &told).unwrap();
    let q = ccdrl::flight::fly(&m, &p, &m.arms, c, &FlyOptions { quantise: true, scenario: sc, ..Default::default() });
    assert_eq!(sim.report, q.report, "told: same metrics");
    let untold = fly_in_process(&p, &m, "ccdrl", &FlyOptions { quantise: true, scenario: sc, ..Default::default() });
    assert_ne!(untold.report.reward, q.report.reward, "the observer changed the flight");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn after_a_crash_the_lockstep_sitl_stops_stepping() {
    let p = VehicleParams::paper();
    let m = figure8(&p);
    // Half the thrust the controller believes: it cannot hold height and falls to the ground.
    let sc =
        Scenario { plant: ccdrl::sitl::scenario::PlantSpec { k_f: 0.5, ..Default::default() }, ..Default::default() };
    let sim = fly_mavlink(&p, &m, &sc, "pid").await;
    assert!(sim.report.end.is_crash(), "{:?}", sim.report);
    assert_eq!(sim.report.end, FlightEnd::CrashGround, "{:?}", sim.report);
    assert!(sim.steps < m.steps(&p), "stopped at the crash: {} steps", sim.steps);
    assert_eq!(sim.steps, sim.report.steps, "no step after the end");
    assert_eq!(sim.trajectory.len(), sim.steps);
    assert!(sim.events.iter().any(|e| e.contains("crash")), "{:?}", sim.events);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn over_mavlink_the_companion_finds_a_60_ms_motor_lag_says_so_and_flies_through_it() {
    let p = VehicleParams::paper();
    let m = figure8(&p);
    let sc = Scenario {
        plant: ccdrl::sitl::scenario::PlantSpec { motor_tau: Some(0.06), ..Default::default() },
        ..Default::default()
    };
    let sitl = SitlTask::start(SitlConfig::new(&m, &p, &sc)).await;
    let mut gcs = Gcs::bind().await;
    let mut plan = ServicePlan::new(p, m.clone(), sitl.addr, PeerMode::Fixed(gcs.addr()));
    plan.controller.kind = "ccdrl".into();
    let svc = ServiceTask::start(plan).await;
    gcs.peer = Some(svc.gcs_addr);
    until_vehicle_time(&mut gcs, 0.0, 5 * S).await.expect("vehicle telemetry forwarded");
    gcs.quiet().await; // telemetry off: a loaded machine's slow reader would lose STATUSTEXTs
    assert_eq!(gcs.command(MavCmd::MAV_CMD_MISSION_START, p7(0.0, 0.0)).await, Some(MavResult::MAV_RESULT_ACCEPTED));
    // Found from ACTUATOR_OUTPUT_STATUS within the first ticks, and said to the ground station.
    let said = gcs.statustext("compensating:", 10 * S).await.expect("a STATUSTEXT with the estimate");
    assert!(said == "compensating: delay 0 steps, motor lag 60 ms", "{said}");
    assert!(gcs.statustext("flight over", 30 * S).await.is_some(), "the flight ended");
    let _ = svc.stop().await;
    let r = sitl.stop().await.report;
    assert!(!r.crashed && r.reward > 180.0, "{r:?}");
    // Without the compensation the nominal set diverges here (tests/compensation.rs).
}
