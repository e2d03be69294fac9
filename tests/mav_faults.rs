//! Fault integration tests of the companion service and the SITL (issue 5, "Faults"), each on
//! loopback with ephemeral ports: the SITL paused and resumed, the SITL killed and restarted,
//! a crash-distance abort to the recovery hold, NAV_LAND to touchdown (each flown with the PID
//! and with the deployed cc-DRL controller, tests `<name>::pid` and `<name>::ccdrl`), and
//! out-of-range and unknown commands. Signing: `tests/signing_gcs.rs`.
mod common;
use std::time::Duration;

use ccdrl::flight::FlyOptions;
use ccdrl::mav::codec;
use ccdrl::mav::link::PeerMode;
use ccdrl::mav::msgs::*;
use ccdrl::service::ServicePlan;
use ccdrl::sitl::VehicleParams;
use common::*;
use mavlink::MavHeader;

const S: Duration = Duration::from_secs(1);

/// A short version of the shipped figure-8 (the faults happen in its first seconds).
fn short_mission(p: &VehicleParams, duration: f64) -> ccdrl::sitl::mission::Mission {
    let mut m = figure8(p);
    m.duration = duration;
    m
}

async fn start_mission(gcs: &mut Gcs) {
    until_vehicle_time(gcs, 0.0, 5 * S).await.expect("vehicle telemetry forwarded");
    mission_start(gcs).await;
}

/// A lockstep flight's start: the forwarded telemetry off first (at the lockstep's speed a
/// loaded machine's slow reader would overflow this ground station's socket and lose the
/// STATUSTEXTs the test waits for; the crash-distance test lost one so).
async fn start_quiet_mission(gcs: &mut Gcs) {
    until_vehicle_time(gcs, 0.0, 5 * S).await.expect("vehicle telemetry forwarded");
    gcs.quiet().await;
    mission_start(gcs).await;
}

async fn mission_start(gcs: &mut Gcs) {
    assert_eq!(gcs.command(MavCmd::MAV_CMD_MISSION_START, p7(0.0, 0.0)).await, Some(MavResult::MAV_RESULT_ACCEPTED));
}

/// Asserts that the companion flew the mission with `controller` (its "started" STATUSTEXT).
fn assert_flew(events: &[String], controller: &str) {
    let want = format!("started: {controller},");
    assert!(events.iter().any(|e| e.contains(&want)), "not flown with {controller}: {events:?}");
}

/// The companion's HEARTBEAT system_status, next one.
async fn companion_status(gcs: &mut Gcs) -> Option<MavState> {
    gcs.until(5 * S, |g| match &g.msg {
        MavMessage::HEARTBEAT(h) if g.header.component_id == 191 => Some(h.system_status),
        _ => None,
    })
    .await
}

per_controller!(
    a_paused_sitl_makes_the_service_fail_safe_and_say_so_then_it_recovers_and_completes,
    a_killed_sitl_makes_the_service_stop_commanding_and_a_restarted_one_flies_again,
    exceeding_the_crash_distance_aborts_to_the_recovery_hold_which_holds_to_the_missions_end,
    nav_land_descends_until_touchdown_wherever_the_vehicle_is,
);

async fn a_paused_sitl_makes_the_service_fail_safe_and_say_so_then_it_recovers_and_completes(controller: &str) {
    let p = VehicleParams::paper();
    let m = short_mission(&p, 6.0);
    let (sitl, gate, svc, mut gcs) = rig_gated_with(&p, &m, None, controller).await;
    gate.close_at(2.0);
    start_quiet_mission(&mut gcs).await;
    let text = gcs.statustext("stale", 10 * S).await.expect("the service says the state is stale");
    assert!(text.contains("not commanding"), "{text}");
    assert_eq!(companion_status(&mut gcs).await, Some(MavState::MAV_STATE_CRITICAL));
    tokio::time::sleep(S).await;
    gate.set_open(true);
    gcs.statustext("fresh again", 10 * S).await.expect("the service says it commands again");
    gcs.statustext("mission complete", 30 * S).await.expect("the mission completes after the pause");
    let svc = svc.stop().await;
    let sim = sitl.stop().await;
    assert_eq!(sim.trajectory.len(), m.steps(&p), "every interval flown exactly once");
    assert!(!sim.report.crashed, "no crash: {:?}", sim.report);
    assert!(svc.control.events.iter().any(|e| e.contains("stale")));
    assert_flew(&svc.control.events, controller);
    let long: Vec<_> = svc.control.events.iter().chain(&sim.events).filter(|e| e.len() > 50).collect();
    assert!(long.is_empty(), "longer than a STATUSTEXT holds: {long:?}");
    // A lockstep pause changes nothing: the flight is the undisturbed one.
    let q = fly_in_process(&p, &m, controller, &FlyOptions { quantise: true, ..Default::default() });
    assert_eq!(sim.report, q.report, "{controller}: the paused flight is the undisturbed one");
}

async fn a_killed_sitl_makes_the_service_stop_commanding_and_a_restarted_one_flies_again(controller: &str) {
    let p = VehicleParams::paper();
    let m = short_mission(&p, 4.0);
    let dir = temp_dir(&format!("sitl-killed-{controller}"));
    let tlog = dir.join("service.tlog");
    let (sitl, gate, svc, mut gcs) = rig_gated_with(&p, &m, Some(tlog.clone()), controller).await;
    let addr = sitl.addr;
    gate.close_at(1.0);
    start_quiet_mission(&mut gcs).await;
    gcs.statustext("stale", 10 * S).await.expect("the service says the state is stale");
    let flown = sitl.stop().await.steps;
    assert_eq!(companion_status(&mut gcs).await, Some(MavState::MAV_STATE_CRITICAL));
    tokio::time::sleep(S).await;

    // A new simulator on the same port: time starts again at 0.
    let sitl = SitlTask::start_at(sitl_config(&p, &m), addr).await;
    gate.set_open(true);
    gcs.statustext("went back", 10 * S).await.expect("the service notices the restart");
    mission_start(&mut gcs).await;
    gcs.statustext("mission complete", 30 * S).await.expect("the second flight completes");
    let svc = svc.stop().await;
    let sim = sitl.stop().await;
    assert_eq!(sim.steps, m.steps(&p));
    assert!(flown > 0 && flown < m.steps(&p), "the first flight was cut short ({flown} steps)");

    // From the "stale" statement to the restart, not one actuator command went out.
    let recs = ccdrl::tlog::read(&tlog).unwrap();
    let text_at = |needle: &str| {
        recs.iter().position(|(_, f)| {
            let mut hit = false;
            codec::decode_datagram(f, None, |fr| {
                if let Ok(MavMessage::STATUSTEXT(s)) = &fr.msg {
                    hit |= fr.header.component_id == 191 && ccdrl::mav::messages::text_of(s).contains(needle);
                }
            });
            hit
        })
    };
    let (stale, back) = (text_at("stale").expect("logged"), text_at("went back").expect("logged"));
    let commands_between = recs[stale..back]
        .iter()
        .filter(|(_, f)| f.len() > 9 && u32::from_le_bytes([f[7], f[8], f[9], 0]) == 93 && f[6] == 191)
        .count();
    assert_eq!(commands_between, 0, "HIL_ACTUATOR_CONTROLS sent while the vehicle was gone");
    assert!(svc.control.commands as usize >= flown + sim.steps);
    assert!(!sim.report.crashed, "{controller}: the second flight did not crash: {:?}", sim.report);
    assert_flew(&svc.control.events, controller);
    let _ = std::fs::remove_dir_all(dir);
}

async fn exceeding_the_crash_distance_aborts_to_the_recovery_hold_which_holds_to_the_missions_end(controller: &str) {
    let p = VehicleParams::paper();
    let m = short_mission(&p, 20.0);
    // A steady 1 N side wind: cc-DRL tracks the nominal figure-8 within 0.034 m, under this wind
    // it drifts to about 0.09 m (the PID to about 0.2 m), beyond the 0.05 m set below.
    let mut windy = ccdrl::sitl::scenario::Scenario::default();
    windy.wind.force = [1.0, 0.0, 0.0];
    let (sitl, svc, mut gcs) = rig_in(&p, &m, controller, &windy).await;
    let mut id = [0u8; 16];
    id[..13].copy_from_slice(b"FS_CRASH_DIST");
    gcs.send(&MavMessage::PARAM_SET(PARAM_SET_DATA {
        param_value: 0.05,
        target_system: 1,
        target_component: 191,
        param_id: id.into(),
        param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
    }))
    .await;
    let echo = gcs
        .until(5 * S, |g| match &g.msg {
            MavMessage::PARAM_VALUE(v) if g.header.component_id == 191 && v.param_id[..13] == id[..13] => {
                Some(v.param_value)
            }
            _ => None,
        })
        .await;
    assert_eq!(echo, Some(0.05), "PARAM_VALUE echoes the new crash distance");
    start_quiet_mission(&mut gcs).await;
    let text = gcs.statustext("recovery", 30 * S).await.expect("abort announced");
    assert!(text.contains("0.05"), "{text}");
    // Lockstep: the run goes on under the recovery hold until the mission's time is over, then
    // stops there (a run never continues past the mission).
    gcs.statustext("mission time over", 30 * S).await.expect("the hold flies to the mission's end");
    let svc = svc.stop().await;
    let sim = sitl.stop().await;
    assert!(!sim.report.crashed, "the hold did not crash: {:?}", sim.report);
    assert_eq!(sim.steps, m.steps(&p), "stepped to the mission's end and no further");
    // The last 10 s of the hold stayed within a few cm of one point.
    let hover: Vec<_> = sim.trajectory.iter().filter(|s| s.t >= 10.0).collect();
    assert!(hover.len() >= 90, "{} samples", hover.len());
    let c = hover[0].state.p;
    let spread = hover.iter().map(|s| (s.state.p - c).norm()).fold(0.0, f64::max);
    assert!(spread < 0.05, "hold spread {spread} m");
    assert!(svc.ops.param_changes.iter().any(|(k, v)| k == "FS_CRASH_DIST" && *v == 0.05));
    assert_flew(&svc.control.events, controller);
    let long: Vec<_> = svc.control.events.iter().chain(&sim.events).filter(|e| e.len() > 50).collect();
    assert!(long.is_empty(), "longer than a STATUSTEXT holds: {long:?}");
}

async fn nav_land_descends_until_touchdown_wherever_the_vehicle_is(controller: &str) {
    // Real time: NAV_LAND at about 1 s into the figure-8, from wherever the vehicle is (about
    // 1.5 m above the ground), descending at the land rate until the SITL reports touchdown.
    let p = VehicleParams::paper();
    let m = short_mission(&p, 20.0);
    let mut cfg = sitl_config(&p, &m);
    cfg.node.lockstep = false;
    cfg.node.record = false;
    let sitl = SitlTask::start(cfg).await;
    let mut gcs = Gcs::bind().await;
    let mut plan = ServicePlan::new(p, m.clone(), sitl.addr, PeerMode::Fixed(gcs.addr()));
    plan.flight.lockstep = false;
    plan.controller.kind = controller.into();
    let svc = ServiceTask::start(plan).await;
    gcs.peer = Some(svc.gcs_addr);
    start_mission(&mut gcs).await;
    until_vehicle_time(&mut gcs, 1.0, 10 * S).await.expect("flying in real time");
    assert_eq!(gcs.command(MavCmd::MAV_CMD_NAV_LAND, p7(0.0, 0.0)).await, Some(MavResult::MAV_RESULT_ACCEPTED));
    // The vehicle's "flight over: landed" and the companion's "motors off", in either order.
    let mut seen = Vec::new();
    let off = gcs
        .until(15 * S, |g| match &g.msg {
            MavMessage::STATUSTEXT(t) => {
                seen.push((g.header.component_id, ccdrl::mav::messages::text_of(t)));
                let has = |c: u8, n: &str| seen.iter().any(|(k, t)| *k == c && t.contains(n));
                (has(1, "flight over: landed") && has(191, "motors off")).then_some(())
            }
            _ => None,
        })
        .await;
    let svc = svc.stop().await;
    let sim = sitl.stop().await;
    assert!(off.is_some(), "touchdown and motors off: {seen:?}");
    assert_eq!(sim.report.end, ccdrl::sitl::metrics::FlightEnd::Landed, "{:?}", sim.report);
    assert!(sim.report.touchdown_speed.is_some_and(|v| v <= 0.5), "{:?}", sim.report);
    assert!(sim.final_state.p.z >= -1.5 && sim.final_state.p.z < -1.3, "on the ground: {:?}", sim.final_state.p);
    assert!(svc.control.events.iter().any(|e| e.starts_with("landing")), "{:?}", svc.control.events);
    assert_flew(&svc.control.events, controller);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn out_of_range_command_parameters_are_denied_and_unknown_commands_unsupported() {
    let p = VehicleParams::paper();
    let m = short_mission(&p, 2.0);
    let (sitl, svc, mut gcs) = rig(&p, &m).await;
    until_vehicle_time(&mut gcs, 0.0, 5 * S).await.unwrap();
    use MavResult::*;
    for (cmd, a, b) in [
        (MavCmd::MAV_CMD_MISSION_START, 3.0, 0.0),
        (MavCmd::MAV_CMD_DO_SET_MODE, 1.0, 9.0),
        (MavCmd::MAV_CMD_REQUEST_MESSAGE, -1.0, 0.0),
        (MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL, 331.0, f32::NAN),
    ] {
        assert_eq!(gcs.command(cmd, p7(a, b)).await, Some(MAV_RESULT_DENIED), "{cmd:?} {a} {b}");
    }
    // A command the dialect knows but the companion does not handle.
    assert_eq!(gcs.command(MavCmd::MAV_CMD_NAV_TAKEOFF, p7(0.0, 0.0)).await, Some(MAV_RESULT_UNSUPPORTED));
    // A command id no dialect knows, as raw bytes: the ack is decoded by hand.
    let mut payload = [0u8; 33];
    payload[28..30].copy_from_slice(&31_999u16.to_le_bytes());
    payload[30] = 1;
    payload[31] = 191;
    let (id, crc) = (76, <MavMessage as mavlink::Message>::extra_crc(76));
    let h = MavHeader { system_id: 255, component_id: 190, sequence: 99 };
    gcs.send_raw(codec::encode_payload(h, id, crc, &payload, None).as_slice()).await;
    let ack = until_raw(&gcs.sock, 5 * S, |id, h, pl| {
        let mut full = [0u8; 3];
        full[..pl.len().min(3)].copy_from_slice(&pl[..pl.len().min(3)]);
        (id == 77 && h.component_id == 191 && u16::from_le_bytes([full[0], full[1]]) == 31_999).then_some(full[2])
    })
    .await;
    assert_eq!(ack, Some(MAV_RESULT_UNSUPPORTED as u8));
    // The good commands still work.
    assert_eq!(gcs.command(MavCmd::MAV_CMD_REQUEST_MESSAGE, p7(148.0, 0.0)).await, Some(MAV_RESULT_ACCEPTED));
    let svc = svc.stop().await;
    sitl.stop().await;
    let denied = svc.ops.acks.iter().filter(|a| a.1 == 2).count();
    let unsupported = svc.ops.acks.iter().filter(|a| a.1 == 3).count();
    assert_eq!((denied, unsupported), (4, 2), "{:?}", svc.ops.acks);
}
