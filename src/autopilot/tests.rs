//! The autopilot's contract with its shells, as sentences. Seen to fail by making
//! `set_active` drop the mission's controller (the second start is refused), by starting a
//! mission without a controller with a PID built inside the core (the first test's refusal goes),
//! and by swapping Standby and Active in `heartbeat`.
use std::path::Path;

use ccdrl_sitl::controller::{Controller, Measurement};
use ccdrl_sitl::mission::Mission;
use ccdrl_sitl::pid::{GeometricPid, PidGains};
use ccdrl_sitl::{wire, State, VehicleParams};
use nalgebra::Vector3;

use super::*;

pub(super) fn setup() -> ControlSetup {
    let p = VehicleParams::paper();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mission = Mission::load(&root.join("config/missions/hover.toml"), &p).expect("hover.toml");
    ControlSetup { params: p, plan: mission.arms.clone(), mission, lockstep: true, autostart: false }
}

pub(super) fn pid() -> Box<dyn Controller> {
    Box::new(GeometricPid::new(VehicleParams::paper(), PidGains::default()))
}

fn state_at(ap: &mut Autopilot, t: f64) -> Vec<Out> {
    let p = VehicleParams::paper();
    let m = Measurement {
        t,
        state: State::at_rest(Vector3::new(0.0, 0.0, 1.0)),
        arms: [p.l_max; 4],
        rotors: [0.0; 4],
        ages: Default::default(),
    };
    ap.on_state(Some(m), wire::time_to_usec(t), t, &Tunables::defaults())
}

pub(super) fn said(outs: &[Out]) -> Vec<&str> {
    outs.iter().filter_map(|o| if let Out::Say(_, t) = o { Some(t.as_str()) } else { None }).collect()
}

#[test]
fn a_mission_start_without_a_controller_is_refused_and_one_handed_in_is_flown() {
    let mut ap = Autopilot::new(setup());
    let _ = state_at(&mut ap, 0.0);
    assert!(ap.can_start() && !ap.has_controller());
    let (res, _) = ap.set_mode(FlightMode::Mission, &Tunables::defaults());
    assert_eq!(res, Err("no controller ready".to_string()));
    assert_eq!(ap.mode(), FlightMode::Idle);
    ap.set_controller(pid());
    let (res, outs) = ap.set_mode(FlightMode::Mission, &Tunables::defaults());
    assert_eq!(res, Ok(()));
    assert!(said(&outs).iter().any(|t| t.starts_with("mission hover started")), "{outs:?}");
    assert!(outs.iter().any(|o| matches!(o, Out::Actuate { armed: true, .. })), "lockstep: answered at once");
}

#[test]
fn the_last_missions_controller_is_kept_for_the_next_start_and_a_handed_in_one_replaces_it() {
    let mut ap = Autopilot::new(setup()).with_controller(pid());
    let tun = Tunables::defaults();
    let _ = state_at(&mut ap, 0.0);
    assert_eq!(ap.set_mode(FlightMode::Mission, &tun).0, Ok(()));
    assert!(!ap.has_controller(), "the controller flies");
    let _ = ap.on_vehicle_ended("touchdown");
    assert!(ap.has_controller(), "and comes back when the mission ends");
    let _ = state_at(&mut ap, 0.1);
    assert_eq!(ap.set_mode(FlightMode::Mission, &tun).0, Ok(()));
    assert!(!ap.can_start(), "a running mission is not started again");
}

#[test]
fn the_heartbeat_says_standby_when_idle_active_when_flying_and_critical_on_a_fault() {
    let mut ap = Autopilot::new(setup()).with_controller(pid());
    assert_eq!(ap.heartbeat(), (false, Status::Standby, 0));
    let _ = state_at(&mut ap, 0.0);
    let _ = ap.set_mode(FlightMode::Mission, &Tunables::defaults());
    assert_eq!(ap.heartbeat(), (true, Status::Active, 1));
    let _ = ap.on_state(None, wire::time_to_usec(0.1), 0.1, &Tunables::defaults());
    assert_eq!(ap.heartbeat().1, Status::Critical);
}

#[test]
fn the_vehicles_reason_for_ending_goes_to_the_log_and_a_short_statustext_to_the_ground() {
    let mut ap = Autopilot::new(setup()).with_controller(pid());
    let _ = state_at(&mut ap, 0.0);
    let _ = ap.set_mode(FlightMode::Mission, &Tunables::defaults());
    let outs = ap.on_vehicle_ended("landed at t=12.3 s after a long descent");
    assert!(outs.contains(&Out::Note("vehicle reports flight over (landed at t=12.3 s after a long descent)".into())));
    assert_eq!(said(&outs), ["vehicle: flight over, motors off"]);
    assert_eq!(ap.mode(), FlightMode::Idle);
}

/// FS_STATE_AGE watches the states the autopilot flies on, not those it idles on: idle, a run of
/// old states says nothing; in a mission the same run stops the commands and says so. Seen to
/// fail with `&&` for the first `||` of `gated_tick`'s idle guard (the mutation sample's).
#[test]
fn an_old_state_stops_the_commands_in_flight_and_is_not_news_when_idle() {
    let p = VehicleParams::paper();
    let tun = Tunables { max_state_age: 0.03, ..Tunables::defaults() };
    let old = |t: f64| Measurement {
        t,
        state: State::at_rest(Vector3::new(0.0, 0.0, 1.0)),
        arms: [p.l_max; 4],
        rotors: [0.0; 4],
        ages: ccdrl_sitl::controller::Ages { state: 0.1, feedback: 0.0 },
    };
    let mut ap = Autopilot::new(setup()).with_controller(pid());
    let mut idle = Vec::new();
    for k in 0..10 {
        let t = 0.01 * k as f64;
        idle.extend(ap.on_state(Some(old(t)), wire::time_to_usec(t), t, &tun));
    }
    assert!(said(&idle).is_empty(), "idle: {idle:?}");
    let (res, _) = ap.set_mode(FlightMode::Mission, &tun);
    assert_eq!(res, Ok(()));
    let mut flying = Vec::new();
    for k in 10..20 {
        let t = 0.01 * k as f64;
        flying.extend(ap.on_state(Some(old(t)), wire::time_to_usec(t), t, &tun));
    }
    assert!(said(&flying).iter().any(|t| t.contains("FS_STATE_AGE")), "flying: {flying:?}");
}
