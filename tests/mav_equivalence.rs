//! Equivalence of the two flight paths (issue 5, "What it must show"): in lockstep, a mission
//! flown over MAVLink (SITL + companion service on loopback, ephemeral ports) is the same
//! computation as the in-process flight with the state and commands quantised to f32 exactly
//! as on the wire: the trajectories agree bit for bit (so certainly to 1e-9 m) and so do the
//! metrics. Against the unquantised in-process flight they agree to within 1e-4 m.
mod common;
use std::time::Duration;

use ccdrl::flight::FlyOptions;
use ccdrl::mav::msgs::MavCmd;
use ccdrl::sitl::VehicleParams;
use common::*;

fn in_process(p: &VehicleParams, m: &ccdrl::sitl::mission::Mission, quantise: bool) -> ccdrl::flight::FlightResult {
    fly_in_process(p, m, "pid", &FlyOptions { quantise, ..Default::default() })
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_lockstep_mavlink_flight_is_the_quantised_in_process_flight_bit_for_bit() {
    let p = VehicleParams::paper();
    let mission = figure8(&p);
    let (sitl, svc, mut gcs) = rig(&p, &mission).await;
    // Wait for the vehicle's state to reach the companion, then start.
    gcs.until(Duration::from_secs(5), |g| matches!(g.msg, ccdrl::mav::msgs::MavMessage::ODOMETRY(_)).then_some(()))
        .await
        .expect("telemetry forwarded");
    let t0 = std::time::Instant::now();
    assert_eq!(
        gcs.command(MavCmd::MAV_CMD_MISSION_START, p7(0.0, 0.0)).await,
        Some(ccdrl::mav::msgs::MavResult::MAV_RESULT_ACCEPTED)
    );
    gcs.statustext("mission complete", Duration::from_secs(60)).await.expect("mission completes");
    let wall = t0.elapsed();
    let svc = svc.stop().await;
    let sim = sitl.stop().await;

    let q = in_process(&p, &mission, true);
    let steps = mission.steps(&p);
    assert_eq!(sim.trajectory.len(), steps, "every interval flown once");
    assert_eq!(q.log.len(), steps);
    for (k, (a, b)) in sim.trajectory.iter().zip(&q.log).enumerate() {
        for i in 0..3 {
            assert_eq!(a.state.p[i].to_bits(), b.p[i].to_bits(), "step {k} axis {i}");
        }
        for i in 0..4 {
            assert_eq!(a.cmd.rotors[i].to_bits(), b.rotors[i].to_bits(), "step {k} rotor {i}");
        }
    }
    for i in 0..3 {
        assert_eq!(sim.final_state.p[i].to_bits(), q.final_state.p[i].to_bits());
    }
    assert_eq!(sim.report, q.report, "same metrics");
    assert_eq!(svc.control.log.len(), steps);
    eprintln!(
        "lockstep 20 s mission over MAVLink in {wall:?}: real-time factor {:.0}",
        mission.duration / wall.as_secs_f64()
    );

    let raw = in_process(&p, &mission, false);
    let worst = sim
        .trajectory
        .iter()
        .zip(&raw.log)
        .map(|(a, b)| (0..3).map(|i| (a.state.p[i] - b.p[i]).abs()).fold(0.0, f64::max))
        .fold(0.0, f64::max);
    eprintln!("largest deviation from the unquantised flight: {worst:.3e} m");
    assert!(worst < 1e-4, "{worst}");
}

/// The same bit-for-bit equivalence with the deployed controller, cc-DRL (default blend, the
/// shipped policies), on `morph_sweep.toml`, where the arms move all the time and the blend
/// weights change every tick.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_lockstep_mavlink_ccdrl_flight_with_moving_arms_is_the_quantised_in_process_flight() {
    let p = VehicleParams::paper();
    let mission =
        ccdrl::mission_setup::load_mission(std::path::Path::new("config/missions/morph_sweep.toml"), &p).unwrap();
    let (sitl, svc, mut gcs) = rig_with(&p, &mission, "ccdrl").await;
    gcs.until(Duration::from_secs(5), |g| matches!(g.msg, ccdrl::mav::msgs::MavMessage::ODOMETRY(_)).then_some(()))
        .await
        .expect("telemetry forwarded");
    assert_eq!(
        gcs.command(MavCmd::MAV_CMD_MISSION_START, p7(0.0, 0.0)).await,
        Some(ccdrl::mav::msgs::MavResult::MAV_RESULT_ACCEPTED)
    );
    gcs.statustext("mission complete", Duration::from_secs(60)).await.expect("mission completes");
    let _ = svc.stop().await;
    let sim = sitl.stop().await;

    let q = fly_in_process(&p, &mission, "ccdrl", &FlyOptions { quantise: true, ..Default::default() });
    assert_eq!(sim.trajectory.len(), q.log.len());
    for (k, (a, b)) in sim.trajectory.iter().zip(&q.log).enumerate() {
        for i in 0..3 {
            assert_eq!(a.state.p[i].to_bits(), b.p[i].to_bits(), "step {k} axis {i}");
        }
        for i in 0..4 {
            assert_eq!(a.cmd.rotors[i].to_bits(), b.rotors[i].to_bits(), "step {k} rotor {i}");
        }
    }
    assert_eq!(sim.report, q.report, "same metrics");
    assert!(!q.report.crashed && q.report.reward > 182.0, "{:?}", q.report);
}
