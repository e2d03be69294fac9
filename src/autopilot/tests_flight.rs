//! The autopilot's flight against independent replays: a mission started late flies mission
//! time from its start, the last row is scored as the final step (eq. 20b's -c_e |x~|), Land
//! follows the descent from where it started exactly as a recovery controller of its own does,
//! a controller's status change is said once, and each failsafe holds the commands by itself.
//! Seen to fail by breaking the code once each: the pilot's measurement left at vehicle time
//! (`Measurement { ..m }`: the late start), `k >= steps` for the score as
//! `k < steps` (the final row), Land's `m.t - *t0` as `m.t + *t0` (the replay), the status
//! news' `!=` as `==`, the age trip left out of `fault()`, and FS_STATE_TMO's `>` as `>=`.
use std::sync::{Arc, Mutex};

use ccdrl_sitl::controller::{Ages, Controller, Measurement};
use ccdrl_sitl::mission::Mission;
use ccdrl_sitl::node::Severity;
use ccdrl_sitl::recovery::{descent, Recovery, RecoveryGains};
use ccdrl_sitl::reward::{RewardParams, StepKind};
use ccdrl_sitl::trajectory::RefPoint;
use ccdrl_sitl::{wire, State, VehicleParams};
use nalgebra::Vector3;

use super::tests::{pid, said, setup};
use super::tests_modes::HOVER;
use super::*;

fn meas(t: f64, state: State, age: f64) -> Measurement {
    Measurement { t, state, arms: [0.15; 4], rotors: [0.0; 4], ages: Ages { state: age, feedback: 0.0 } }
}

fn feed(ap: &mut Autopilot, t: f64, state: State, tun: &Tunables) -> Vec<Out> {
    ap.on_state(Some(meas(t, state, 0.0)), wire::time_to_usec(t), t, tun)
}

fn rotors(outs: &[Out]) -> Vec<[f64; 4]> {
    outs.iter().filter_map(|o| if let Out::Actuate { cmd, .. } = o { Some(cmd.rotors) } else { None }).collect()
}

#[test]
fn a_mission_started_late_flies_mission_time_from_its_start() {
    let p = VehicleParams::paper();
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mission = Mission::load(&root.join("config/missions/paper_asym.toml"), &p).unwrap();
    let reference = mission.reference;
    let setup = ControlSetup { params: p, plan: mission.arms.clone(), mission, lockstep: true, autostart: false };
    let mut ap = Autopilot::new(setup).with_controller(pid());
    let tun = Tunables::defaults();
    let start = reference.sample(0.0).p;
    let _ = feed(&mut ap, 3.0, State::at_rest(start), &tun);
    assert_eq!(ap.set_mode(FlightMode::Mission, &tun).0, Ok(()));
    let _ = feed(&mut ap, 3.1, State::at_rest(start), &tun);
    let log = ap.log();
    assert_eq!(log.len(), 2);
    for (row, tm) in log.iter().zip([0.0, 0.1]) {
        assert!((row.t - tm).abs() < 1e-9, "row at {} for mission time {tm}", row.t);
        let want = reference.sample(tm).p;
        assert!((Vector3::from(row.p_ref) - want).norm() < 1e-9, "p_ref {:?} for {tm}: {want:?}", row.p_ref);
    }
}

#[test]
fn the_state_after_the_last_step_scores_the_last_row_as_the_final_step() {
    let tun = Tunables::defaults();
    let mut ap = Autopilot::new(setup()).with_controller(pid());
    let _ = feed(&mut ap, 0.0, State::at_rest(HOVER), &tun);
    let _ = ap.set_mode(FlightMode::Mission, &tun);
    let steps = ap.setup().mission.steps(&ap.setup().params);
    for k in 1..steps {
        let _ = feed(&mut ap, k as f64 * 0.1, State::at_rest(HOVER), &tun);
    }
    let off = State::at_rest(HOVER + Vector3::new(0.2, 0.0, 0.0));
    let t_end = steps as f64 * 0.1;
    let _ = feed(&mut ap, t_end, off, &tun);
    let last = *ap.log().last().unwrap();
    let rw = RewardParams::default();
    let obs = ccdrl_sitl::observation::observe(&off, &ap.setup().mission.reference.sample(t_end));
    let fin = rw.reward(&obs, &last.rotors, StepKind::Final);
    assert_eq!(last.reward, fin);
    assert!((rw.reward(&obs, &last.rotors, StepKind::Running) - fin - rw.c_terminal * 0.2).abs() < 1e-9);
}

#[test]
fn land_follows_the_descent_from_where_it_started_as_its_own_recovery_controller_would() {
    let tun = Tunables::defaults();
    let mut ap = Autopilot::new(setup()).with_controller(pid());
    let at = HOVER + Vector3::new(0.3, -0.2, 0.0);
    let _ = feed(&mut ap, 0.0, State::at_rest(at), &tun);
    let _ = ap.set_mode(FlightMode::Mission, &tun);
    let _ = feed(&mut ap, 0.1, State::at_rest(at), &tun);
    let (res, outs) = ap.set_mode(FlightMode::Land, &tun);
    assert!(res.is_ok() && rotors(&outs).is_empty(), "this state was answered already");
    let mut own = Recovery::new(ap.setup().params, RecoveryGains::default());
    for k in 2..30 {
        let t = k as f64 * 0.1;
        let s =
            State { v: Vector3::new(0.0, 0.0, -0.1), ..State::at_rest(at - Vector3::new(0.0, 0.0, 0.05 * k as f64)) };
        let got = rotors(&feed(&mut ap, t, s, &tun));
        let want = Controller::update(&mut own, &meas(t, s, 0.0), &descent(at, t - 0.1, LAND_RATE));
        assert_eq!(got, [want], "t = {t}");
    }
    assert_eq!(ap.mode(), FlightMode::Land);
}

/// A controller that reports what it sees, as the blended controller reports its weights.
struct Talking {
    inner: Box<dyn Controller>,
    status: Arc<Mutex<Option<String>>>,
}

impl Controller for Talking {
    fn name(&self) -> String {
        "talking".into()
    }
    fn update(&mut self, m: &Measurement, r: &RefPoint) -> [f64; 4] {
        self.inner.update(m, r)
    }
    fn status(&self) -> Option<String> {
        self.status.lock().unwrap().clone()
    }
}

#[test]
fn a_controllers_status_is_said_when_it_changes_and_once() {
    let tun = Tunables::defaults();
    let status = Arc::new(Mutex::new(Some("weights: mode 1".to_string())));
    let talking = Talking { inner: pid(), status: Arc::clone(&status) };
    let mut ap = Autopilot::new(setup()).with_controller(Box::new(talking));
    let _ = feed(&mut ap, 0.0, State::at_rest(HOVER), &tun);
    let (_, outs) = ap.set_mode(FlightMode::Mission, &tun);
    assert!(outs.contains(&Out::Say(Severity::Notice, "weights: mode 1".into())), "{outs:?}");
    assert!(!said(&feed(&mut ap, 0.1, State::at_rest(HOVER), &tun)).contains(&"weights: mode 1"), "said once");
    *status.lock().unwrap() = Some("weights: modes 1 and 2".into());
    let outs = feed(&mut ap, 0.2, State::at_rest(HOVER), &tun);
    assert!(outs.contains(&Out::Say(Severity::Notice, "weights: modes 1 and 2".into())), "{outs:?}");
}

#[test]
fn each_failsafe_alone_holds_the_commands_and_fs_state_tmo_exactly_is_not_yet_stale() {
    let tun = Tunables { max_state_age: 0.03, ..Tunables::defaults() };
    let flying = || {
        let mut ap = Autopilot::new(setup()).with_controller(pid());
        let _ = feed(&mut ap, 0.0, State::at_rest(HOVER), &tun);
        assert_eq!(ap.set_mode(FlightMode::Mission, &tun).0, Ok(()));
        ap
    };
    // FS_STATE_AGE alone: a run of old states trips it.
    let mut ap = flying();
    for k in 1..10 {
        let t = 0.1 * k as f64;
        let _ = ap.on_state(Some(meas(t, State::at_rest(HOVER), 0.1)), wire::time_to_usec(t), t, &tun);
    }
    assert!(ap.fault() && ap.heartbeat().1 == Status::Critical, "the age trip alone is a fault");
    // FS_STATE_TMO: at the timeout exactly the state is not yet stale; beyond it, it is.
    let mut ap = flying();
    assert!(ap.on_watch(tun.state_timeout, &tun).is_empty() && !ap.fault());
    assert!(!ap.on_watch(tun.state_timeout + 1e-6, &tun).is_empty() && ap.fault());
    // Lockstep flies on states, never on the timer.
    let mut ap = flying();
    assert!(ap.on_timer(0.05, &tun).is_empty());
}
