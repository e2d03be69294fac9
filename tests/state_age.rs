//! The companion measures the state's age (issue 20; MAVLINK.md "Time"): its own TIMESYNC with
//! the vehicle maps its clock onto the vehicle's, so in real time the age is the one at actuation
//! and right whatever the vehicle clock's offset; FS_STATE_AGE stops the commands on a state too
//! old, and is refused out of range.
mod common;
use std::time::Duration;

use ccdrl::autopilot::limits::failsafe_section;
use ccdrl::mav::link::PeerMode;
use ccdrl::mav::msgs::{MavCmd, MavResult};
use ccdrl::mav::vehicle::SitlConfig;
use ccdrl::service::ServicePlan;
use ccdrl::sitl::scenario::{Scenario, SensorSpec};
use ccdrl::sitl::VehicleParams;
use common::*;

const S: Duration = Duration::from_secs(1);

fn late(state_latency: f64) -> Scenario {
    Scenario { sensor: SensorSpec { state_latency, ..SensorSpec::default() }, ..Scenario::default() }
}

/// The age (ms) and offset (ms) of a "state age N ms, clock offset X ms" STATUSTEXT.
fn parse(text: &str) -> Option<(f64, f64)> {
    let age = text.strip_prefix("state age ")?.split(' ').next()?.parse().ok()?;
    let off = text.split("clock offset ").nth(1)?.split(' ').next()?.parse().ok()?;
    Some((age, off))
}

/// Real time, the vehicle clock 5 s ahead (`clock_offset_us`) and the state 30 ms late: once
/// the companion's TIMESYNC converged it says the state's age, which is 30 ms plus the time to
/// actuation. The bound, 25 to 500 ms, holds on a loaded machine (its late ticks only add to
/// the age) and fails by seconds if the offset is wrong.
/// Broken by leaving the offset out of `ClockMap::actuation_time`: the age said is 0 ms (the
/// stamps are ahead of the actuation time; `restamped` clamps the age at 0).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn in_real_time_the_state_age_is_right_through_the_vehicle_clocks_offset() {
    let p = VehicleParams::paper();
    let m = figure8(&p);
    let mut cfg = SitlConfig::new(&m, &p, &late(0.03));
    cfg.node.lockstep = false;
    cfg.clock_offset_us = 5_000_000;
    let sitl = SitlTask::start(cfg).await;
    let mut gcs = Gcs::bind().await;
    let mut plan = ServicePlan::new(p, m.clone(), sitl.addr, PeerMode::Fixed(gcs.addr()));
    plan.flight.lockstep = false;
    plan.controller.kind = "pid".into();
    let svc = ServiceTask::start(plan).await;
    gcs.peer = Some(svc.gcs_addr);
    until_vehicle_time(&mut gcs, 0.0, 5 * S).await.expect("vehicle telemetry forwarded");
    assert_eq!(gcs.command(MavCmd::MAV_CMD_MISSION_START, p7(0.0, 0.0)).await, Some(MavResult::MAV_RESULT_ACCEPTED));
    let text = gcs
        .until(15 * S, |g| match &g.msg {
            ccdrl::mav::msgs::MavMessage::STATUSTEXT(s) => {
                let t = ccdrl::mav::messages::text_of(s);
                (t.contains("clock offset") && !t.contains("unknown")).then_some(t)
            }
            _ => None,
        })
        .await;
    let _ = svc.stop().await;
    let _ = sitl.stop().await;
    let text = text.expect("a STATUSTEXT with the converged clock offset");
    let (age, off) = parse(&text).unwrap_or_else(|| panic!("unparsed: {text}"));
    assert!((25.0..=500.0).contains(&age), "{text}");
    // The vehicle clock is 5 s ahead of its node time, which stood still until the flight began
    // (a few seconds after the companion's clock started).
    assert!(off < 5000.0 && off > -10_000.0, "{text}");
}

/// Lockstep, the state 300 ms late (beyond FS_STATE_AGE's default 250 ms): the companion stops
/// commanding and says the age, and the vehicle (waiting for a command) flies no further.
/// Broken by a limit of 1000 ms in the gate (`tun.max_state_age * 4.0`): no such STATUSTEXT.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_state_older_than_fs_state_age_stops_the_commands() {
    let p = VehicleParams::paper();
    let m = figure8(&p);
    let sitl = SitlTask::start(SitlConfig::new(&m, &p, &late(0.3))).await;
    let mut gcs = Gcs::bind().await;
    let mut plan = ServicePlan::new(p, m.clone(), sitl.addr, PeerMode::Fixed(gcs.addr()));
    plan.controller.kind = "pid".into();
    let svc = ServiceTask::start(plan).await;
    gcs.peer = Some(svc.gcs_addr);
    until_vehicle_time(&mut gcs, 0.0, 5 * S).await.expect("vehicle telemetry forwarded");
    assert_eq!(gcs.command(MavCmd::MAV_CMD_MISSION_START, p7(0.0, 0.0)).await, Some(MavResult::MAV_RESULT_ACCEPTED));
    let text = gcs.statustext("FS_STATE_AGE", 10 * S).await;
    let svc = svc.stop().await;
    let sim = sitl.stop().await;
    let text = text.expect("the failsafe says the age");
    assert!(text.starts_with("state 300 ms old > FS_STATE_AGE 250"), "{text}");
    assert!(svc.control.events.iter().any(|e| e.contains("FS_STATE_AGE")), "{:?}", svc.control.events);
    assert!(sim.steps < 10, "the vehicle stepped {} control steps on states that old", sim.steps);
}

/// Broken by widening FS_STATE_AGE's declared range to 0..2000 ms: 5 ms is accepted.
#[test]
fn fs_state_age_out_of_range_is_refused_naming_the_key() {
    let sec = |v: f64| std::collections::BTreeMap::from([("state_age_ms".to_string(), v)]);
    assert!(failsafe_section(&sec(250.0)).is_ok());
    for bad in [5.0, 5000.0] {
        let e = failsafe_section(&sec(bad)).unwrap_err();
        assert_eq!(e.key, "failsafe.state_age_ms");
        assert!(e.reason.contains("[20, 2000] ms"), "{e}");
    }
}
