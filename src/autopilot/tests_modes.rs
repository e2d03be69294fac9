//! The autopilot's modes and failsafes, driven as its shells drive it (states, timer ticks, mode
//! requests), each outcome asserted to the text and the command it produces. Written after the
//! first mutation sample (docs/reliability.md "Mutation testing") found the state machine held
//! mostly by MAVLink tests outside the autopilot's group. Seen to fail by breaking the code once
//! each: `err > crash_distance` as `err < crash_distance` (the abort test), `k >= steps` as
//! `k > steps` (the completion test), the timer's `now - l.at <= tmo` as `>=` (the real-time
//! test) and a `Restarted` verdict that leaves the mode as it was (the monitor test).
use ccdrl_sitl::controller::{Ages, Measurement};
use ccdrl_sitl::mission::Mission;
use ccdrl_sitl::node::Severity;
use ccdrl_sitl::timesync::ClockMap;
use ccdrl_sitl::world::Channel;
use ccdrl_sitl::{wire, State, VehicleParams};
use nalgebra::{UnitQuaternion, Vector3};

use super::pilot::{check_output, Fault};
use super::tests::{pid, said, setup};
use super::*;

/// hover.toml's reference point.
pub(super) const HOVER: Vector3<f64> = Vector3::new(0.0, 0.0, 1.5);

fn meas(t: f64, state: State) -> Measurement {
    Measurement { t, state, arms: [0.15; 4], rotors: [0.0; 4], ages: Ages::default() }
}

/// A state at vehicle time `t`, arriving at companion time `t`.
fn feed(ap: &mut Autopilot, t: f64, state: State) -> Vec<Out> {
    ap.on_state(Some(meas(t, state)), wire::time_to_usec(t), t, &Tunables::defaults())
}

/// A lockstep autopilot flying hover.toml from a state at rest on the reference at t = 0.
fn flying() -> Autopilot {
    let mut ap = Autopilot::new(setup()).with_controller(pid());
    let _ = feed(&mut ap, 0.0, State::at_rest(HOVER));
    assert_eq!(ap.set_mode(FlightMode::Mission, &Tunables::defaults()).0, Ok(()));
    ap
}

/// The actuator commands among `outs`: (state stamp, armed, rotors).
fn commands(outs: &[Out]) -> Vec<(u64, bool, [f64; 4])> {
    outs.iter()
        .filter_map(|o| match o {
            Out::Actuate { t_us, cmd, armed, .. } => Some((*t_us, *armed, cmd.rotors)),
            _ => None,
        })
        .collect()
}

#[test]
fn a_mission_aborts_to_hold_beyond_each_failsafe_limit_and_flies_on_within_it() {
    let tilted = |deg: f64| State {
        q: UnitQuaternion::from_axis_angle(&Vector3::x_axis(), f64::to_radians(deg)),
        ..State::at_rest(HOVER)
    };
    let spinning = |wy: f64| State { w: Vector3::new(0.0, wy, 0.0), ..State::at_rest(HOVER) };
    let cases = [
        (State::at_rest(HOVER + Vector3::new(0.0, 4.9, 0.0)), None),
        // At each limit exactly: not beyond it (the second sample's `>=` for `>` aborted here).
        (State::at_rest(HOVER + Vector3::new(0.0, 5.0, 0.0)), None),
        (spinning(-4.0), None),
        (State::at_rest(HOVER + Vector3::new(0.0, 5.1, 0.0)), Some("abort: error 5.10 m > 5.00 m, recovery")),
        (tilted(44.0), None),
        (tilted(46.0), Some("abort: tilt 46 deg > 45, recovery")),
        (spinning(-3.9), None),
        (spinning(-4.1), Some("abort: rate 4.1 rad/s > 4.0, recovery")),
    ];
    for (state, abort) in cases {
        let mut ap = flying();
        let outs = feed(&mut ap, 0.1, state);
        let got = commands(&outs);
        assert_eq!(got.len(), 1, "{abort:?}: one command, {outs:?}");
        assert!(got[0].1, "armed");
        match abort {
            Some(text) => {
                assert!(outs.contains(&Out::Say(Severity::Critical, text.into())), "{outs:?}");
                assert_eq!(ap.mode(), FlightMode::Hold, "{text}");
            }
            None => {
                assert!(said(&outs).iter().all(|t| !t.starts_with("abort")), "{outs:?}");
                assert_eq!(ap.mode(), FlightMode::Mission);
            }
        }
    }
}

#[test]
fn a_lockstep_mission_completes_after_its_steps_disarms_and_scores_every_row() {
    let mut ap = flying();
    let steps = ap.setup().mission.steps(&ap.setup().params);
    assert_eq!(steps, 50, "hover.toml: 5 s at 10 Hz");
    let mut outs = Vec::new();
    for k in 1..=steps {
        outs = feed(&mut ap, k as f64 * 0.1, State::at_rest(HOVER));
        if k < steps {
            assert_eq!(ap.mode(), FlightMode::Mission, "step {k}");
            assert_eq!(commands(&outs).len(), 1);
        }
    }
    assert!(said(&outs).contains(&"mission complete at t=5.0s (50 steps)"), "{outs:?}");
    assert_eq!(commands(&outs), [(wire::time_to_usec(5.0), false, [0.0; 4])], "motors off, disarmed");
    assert_eq!(ap.mode(), FlightMode::Idle);
    let log = ap.log();
    assert_eq!(log.len(), steps);
    for (k, row) in log.iter().enumerate() {
        assert!((row.t - k as f64 * 0.1).abs() < 1e-9, "row {k} at {}", row.t);
        assert!(row.reward.is_finite(), "row {k} scored from the next state: {}", row.reward);
    }
}

#[test]
fn a_repeated_lockstep_state_gets_the_same_command_again_and_a_new_one_a_new_command() {
    let mut ap = flying();
    let near = State::at_rest(HOVER + Vector3::new(0.1, 0.0, 0.0));
    let first = feed(&mut ap, 0.1, near);
    assert_eq!(commands(&first).len(), 1);
    let again = feed(&mut ap, 0.1, near);
    assert_eq!(again, first.iter().filter(|o| matches!(o, Out::Actuate { .. })).cloned().collect::<Vec<_>>());
    let next = commands(&feed(&mut ap, 0.2, near));
    assert_eq!(next.len(), 1);
    assert_eq!(next[0].0, wire::time_to_usec(0.2));
}

#[test]
fn the_log_row_holds_what_was_measured_tracked_and_commanded_and_the_next_state_scores_it() {
    let mut ap = flying();
    let s = State { v: Vector3::new(0.3, -0.2, 0.1), w: Vector3::new(0.05, 0.0, -0.1), ..State::at_rest(HOVER) };
    let s = State { p: Vector3::new(0.2, -0.1, 1.4), ..s };
    let outs = feed(&mut ap, 0.1, s);
    let Some(Out::Actuate { cmd, .. }) = outs.iter().find(|o| matches!(o, Out::Actuate { .. })) else { panic!() };
    let row = *ap.log().last().unwrap();
    assert_eq!((row.t, row.p, row.v, row.w), (0.1, [0.2, -0.1, 1.4], [0.3, -0.2, 0.1], [0.05, 0.0, -0.1]));
    assert_eq!((row.p_ref, row.v_ref), ([0.0, 0.0, 1.5], [0.0; 3]));
    assert_eq!((row.rotors, row.arm_sp, row.arms), (cmd.rotors, cmd.arm_setpoints, [0.15; 4]));
    assert_eq!((row.state_age, row.euler), (0.0, [0.0; 3]));
    assert!(row.reward.is_nan() && row.clock_offset.is_nan(), "scored by the next state; no clock");
    let _ = feed(&mut ap, 0.2, State::at_rest(HOVER));
    let scored = ap.log()[ap.log().len() - 2];
    let rw = ccdrl_sitl::reward::RewardParams::default();
    let obs = ccdrl_sitl::observation::observe(&State::at_rest(HOVER), &ap.setup().mission.reference.sample(0.2));
    let want = rw.reward(&obs, &row.rotors, ccdrl_sitl::reward::StepKind::of(false, false));
    assert_eq!(scored.reward, want, "eq. 20b from the state measured at 0.2 s");
}

#[test]
fn a_silent_vehicle_is_stale_after_fs_state_tmo_in_flight_only_and_fresh_again_on_its_next_state() {
    let tun = Tunables::defaults();
    let mut idle = Autopilot::new(setup()).with_controller(pid());
    let _ = feed(&mut idle, 0.0, State::at_rest(HOVER));
    assert!(idle.on_watch(10.0, &tun).is_empty() && !idle.fault(), "idle: not stale");
    let mut ap = flying();
    assert!(ap.on_watch(0.29, &tun).is_empty());
    let outs = ap.on_watch(0.31, &tun);
    assert_eq!(outs, [Out::Say(Severity::Critical, "state stale (0.30s): not commanding".into())]);
    assert!(ap.fault() && ap.heartbeat().1 == Status::Critical);
    assert!(ap.on_watch(0.5, &tun).is_empty(), "said once");
    let outs = ap.on_state(Some(meas(0.1, State::at_rest(HOVER))), wire::time_to_usec(0.1), 0.6, &tun);
    assert!(said(&outs).contains(&"vehicle state fresh again: commanding"), "{outs:?}");
    assert_eq!(commands(&outs).len(), 1);
    assert!(!ap.fault());
}

#[test]
fn an_invalid_state_a_time_jump_and_a_restart_each_stop_the_commands_as_the_monitor_says() {
    let tun = Tunables::defaults();
    let mut ap = flying();
    let outs = ap.on_state(None, wire::time_to_usec(0.1), 0.1, &tun);
    assert_eq!(outs, [Out::Say(Severity::Critical, "invalid state (NaN/bad attitude): not commanding".into())]);
    assert!(ap.on_state(None, wire::time_to_usec(0.2), 0.2, &tun).is_empty(), "said once");
    assert_eq!(ap.report.invalid_states, 2);
    assert!(ap.fault());
    let outs = feed(&mut ap, 0.3, State::at_rest(HOVER));
    assert!(said(&outs).contains(&"state valid again (invalid state): commanding"), "{outs:?}");
    assert_eq!(commands(&outs).len(), 1);
    let outs = feed(&mut ap, 2.0, State::at_rest(HOVER));
    assert_eq!(outs, [Out::Say(Severity::Critical, "time jumped 0.3->2.0s: not commanding".into())]);
    assert!(!ap.can_start(), "the jumped state is not kept");
    assert_eq!(commands(&feed(&mut ap, 2.1, State::at_rest(HOVER))).len(), 1, "the next consistent one flies");
    let outs = feed(&mut ap, 0.0, State::at_rest(HOVER));
    assert_eq!(said(&outs), ["time went back 2.1->0.0s: mission stopped"]);
    assert!(commands(&outs).is_empty());
    assert_eq!(ap.mode(), FlightMode::Idle);
}

#[test]
fn mode_requests_are_refused_with_the_reason_or_change_the_mode_and_say_so() {
    let tun = Tunables::defaults();
    let mut ap = Autopilot::new(setup()).with_controller(pid());
    let no = |r: Result<(), String>| r.unwrap_err();
    assert_eq!(no(ap.set_mode(FlightMode::Mission, &tun).0), "no vehicle state yet");
    let _ = feed(&mut ap, 0.0, State::at_rest(HOVER));
    assert_eq!(no(ap.set_mode(FlightMode::Hold, &tun).0), "not flying");
    assert_eq!(no(ap.set_mode(FlightMode::Land, &tun).0), "not flying");
    assert_eq!(ap.set_mode(FlightMode::Idle, &tun).0, Ok(()));
    assert_eq!(ap.set_mode(FlightMode::Mission, &tun).0, Ok(()));
    assert_eq!(no(ap.set_mode(FlightMode::Mission, &tun).0), "the mission is already running");
    assert_eq!(no(ap.set_mode(FlightMode::Idle, &tun).0), "cannot idle in flight; use NAV_LAND");
    let (res, outs) = ap.set_mode(FlightMode::Hold, &tun);
    assert_eq!((res, said(&outs)), (Ok(()), vec!["abort: recovery hold at the current position"]));
    assert!(commands(&outs).is_empty(), "this state was answered already");
    assert_eq!(ap.mode(), FlightMode::Hold);
    assert_eq!(commands(&feed(&mut ap, 0.1, State::at_rest(HOVER))).len(), 1);
    let (res, outs) = ap.set_mode(FlightMode::Land, &tun);
    assert_eq!((res, said(&outs)), (Ok(()), vec!["landing: descending to touchdown"]));
    assert_eq!(ap.mode(), FlightMode::Land);
    let land = commands(&feed(&mut ap, 0.2, State::at_rest(HOVER)));
    assert!(land.len() == 1 && land[0].1, "{land:?}");
    let (_, outs) = ap.finish();
    assert_eq!(outs, [Out::Say(Severity::Warning, "companion shutting down: commands stop".into())]);
    let (_, outs) = Autopilot::new(setup()).finish();
    assert!(outs.is_empty(), "idle: nothing to say at shutdown");
}

#[test]
fn a_lockstep_hold_ends_with_the_missions_time_motors_off() {
    let mut ap = flying();
    let _ = ap.set_mode(FlightMode::Hold, &Tunables::defaults());
    for k in 1..50 {
        let outs = feed(&mut ap, k as f64 * 0.1, State::at_rest(HOVER));
        assert_eq!(commands(&outs).len(), 1);
        assert!(commands(&outs)[0].1, "armed at step {k}");
    }
    let outs = feed(&mut ap, 5.0, State::at_rest(HOVER));
    assert!(said(&outs).contains(&"mission time over: motors off"), "{outs:?}");
    assert_eq!(commands(&outs), [(wire::time_to_usec(5.0), false, [0.0; 4])]);
    assert_eq!(ap.mode(), FlightMode::Idle);
}

#[test]
fn in_real_time_the_timer_flies_the_latest_state_until_fs_state_tmo_aged_to_its_actuation() {
    let tun = Tunables::defaults();
    let mut ap = Autopilot::new(ControlSetup { lockstep: false, ..setup() }).with_controller(pid());
    assert!(commands(&feed(&mut ap, 0.0, State::at_rest(HOVER))).is_empty(), "a state is no tick");
    let (res, outs) = ap.set_mode(FlightMode::Mission, &tun);
    assert!(res.is_ok() && commands(&outs).is_empty());
    assert_eq!(commands(&ap.on_timer(0.1, &tun)).len(), 1);
    assert_eq!(commands(&ap.on_timer(0.3, &tun)).len(), 1, "0.3 s: within FS_STATE_TMO");
    assert!(ap.on_timer(0.31, &tun).is_empty(), "older than FS_STATE_TMO: no command");
    // With the clock known, the state is aged to its actuation: 0.2 + 1 ms processing + 1 ms
    // link - 150 ms offset = 52 ms on the vehicle clock.
    ap.set_clock(Some(ClockMap { offset_s: -0.15, one_way_s: 0.001 }));
    let outs = ap.on_timer(0.2, &tun);
    assert!(said(&outs).contains(&"state age 52 ms, clock offset -150.0 ms"), "{outs:?}");
    assert_eq!(commands(&outs).len(), 1);
    let row = ap.log().last().unwrap();
    assert!((row.state_age - 0.052).abs() < 1e-9 && row.clock_offset == -0.15, "{row:?}");
    ap.count_command();
    ap.count_command();
    assert_eq!(ap.status().commands, 2);
    assert_eq!(ap.status().t, 0.0, "the latest state's own time");
}

#[test]
fn autostart_starts_on_the_first_state_and_not_again_after_commands_were_sent() {
    let mut ap = Autopilot::new(ControlSetup { autostart: true, ..setup() }).with_controller(pid());
    let outs = feed(&mut ap, 0.0, State::at_rest(HOVER));
    assert!(said(&outs).iter().any(|t| t.starts_with("mission hover started")), "{outs:?}");
    assert_eq!(ap.mode(), FlightMode::Mission);
    ap.count_command();
    let _ = ap.on_vehicle_ended("touchdown");
    let _ = feed(&mut ap, 0.1, State::at_rest(HOVER));
    assert_eq!(ap.mode(), FlightMode::Idle, "a flown companion does not start again by itself");
}

#[test]
fn a_fence_that_cannot_be_planned_changes_nothing_and_a_planned_one_flies_from_the_next_start() {
    let p = VehicleParams::paper();
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mission = Mission::load(&root.join("config/missions/paper_asym.toml"), &p).unwrap();
    let plan = scheduler::plan_arms(&mission, &p).unwrap();
    let setup = ControlSetup { params: p, plan, mission, lockstep: true, autostart: false };
    let mut ap = Autopilot::new(setup).with_controller(pid());
    let narrow = Channel { width: 0.1, ..Channel::paper(-0.5) };
    let e = ap.set_channels(vec![narrow]).unwrap_err();
    assert!(e.starts_with("ch 1 too narrow"), "{e}");
    assert_eq!(ap.setup().mission.channels.len(), 2);
    assert_eq!(ap.set_channels(vec![Channel::paper(0.6)]), Ok(()));
    assert_eq!(ap.setup().mission.channels.len(), 2, "not before the next mission start");
    let _ = feed(&mut ap, 0.0, State::at_rest(Vector3::new(0.0, 0.0, 0.0)));
    let (res, outs) = ap.set_mode(FlightMode::Mission, &Tunables::defaults());
    assert!(res.is_ok() && said(&outs).contains(&"arms re-planned for 1 fence channels"), "{outs:?}");
    assert_eq!(ap.setup().mission.channels, [Channel::paper(0.6)]);
}

#[test]
fn an_output_is_checked_finite_and_within_n_max_to_a_relative_tolerance_of_1e_9() {
    let n = 1000.0;
    assert_eq!(check_output(&[0.0, n, 500.0, n * (1.0 + 5e-10)], n), Ok(()));
    assert_eq!(check_output(&[-5e-7, 0.0, 0.0, 0.0], n), Ok(()));
    // The tolerance is inclusive at both ends (the second sample's `<=` for `<` moved this).
    let tol = 1e-9 * n;
    assert_eq!(check_output(&[-tol, 0.0, 0.0, n + tol], n), Ok(()));
    let over = [0.0, 0.0, 0.0, n * (1.0 + 2e-9)];
    assert_eq!(check_output(&over, n), Err(Fault::OutOfRange(over)));
    assert!(matches!(check_output(&[-2e-6, 0.0, 0.0, 0.0], n), Err(Fault::OutOfRange(_))));
    assert!(matches!(check_output(&[f64::NAN, 0.0, 0.0, 0.0], n), Err(Fault::NonFinite(_))));
    assert!(matches!(check_output(&[0.0, f64::INFINITY, 0.0, 0.0], n), Err(Fault::NonFinite(_))));
    assert_eq!(Fault::OutOfRange([-900.0, 0.0, 0.0, 850.0]).to_string(), "output -900 rad/s out of range");
    assert_eq!(Fault::NonFinite([f64::NAN; 4]).to_string(), "non-finite output");
    for (v, m) in
        [(0.0, FlightMode::Idle), (1.0, FlightMode::Mission), (2.0, FlightMode::Hold), (3.0, FlightMode::Land)]
    {
        assert_eq!(FlightMode::from_param(v), Some(m));
        assert_eq!(m as u32 as f32, v, "custom_mode is the same number");
    }
    assert_eq!(FlightMode::from_param(1.5), None);
    assert_eq!(FlightMode::from_param(4.0), None);
}
