//! A controller that fails (docs/mavlink.md "Failsafes"): after a few good ticks it returns a NaN
//! rotor command, or 2·n_max on every rotor. The companion withholds that output, says so, and
//! hands the vehicle over to the recovery controller, which holds it: no faulty command ever
//! reaches the vehicle, no tick goes without a command, and the vehicle does not crash.
//!
//! Flown twice: through the in-process flight (`ccdrl::flight::fly`: the stepper, the sensor and
//! the companion's autopilot in lockstep) and against the pure `Autopilot` in real-time mode
//! (timer ticks), checking every `Out` it returns. The failing controller wraps the PID or the
//! deployed cc-DRL controller.
mod common;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

use ccdrl::autopilot::Tunables;
use ccdrl::autopilot::{Autopilot, ControlSetup, FlightMode, Out};
use ccdrl::flight::{fly, FlyOptions};
use ccdrl::sitl::command_wire::controls_in_range;
use ccdrl::sitl::controller::{Controller, Measurement};
use ccdrl::sitl::mission::Mission;
use ccdrl::sitl::scenario::Scenario;
use ccdrl::sitl::stepper::Stepper;
use ccdrl::sitl::trajectory::RefPoint;
use ccdrl::sitl::{wire, VehicleParams};
use common::*;

/// How the controller fails.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Failure {
    /// Rotor 1 NaN, the others as the wrapped controller says.
    Nan,
    /// 2·n_max on every rotor.
    Over,
}

/// The wrapped controller for `good` ticks, then `how` on every tick; counts its calls.
struct Failing {
    inner: Box<dyn Controller>,
    good: usize,
    how: Failure,
    n_max: f64,
    calls: Arc<AtomicUsize>,
}

impl Controller for Failing {
    fn name(&self) -> String {
        format!("failing-{}", self.inner.name())
    }
    fn reset(&mut self) {
        self.calls.store(0, Ordering::Relaxed);
        self.inner.reset();
    }
    fn update(&mut self, m: &Measurement, r: &RefPoint) -> [f64; 4] {
        let k = self.calls.fetch_add(1, Ordering::Relaxed);
        let u = self.inner.update(m, r);
        if k < self.good {
            return u;
        }
        match self.how {
            Failure::Nan => [f64::NAN, u[1], u[2], u[3]],
            Failure::Over => [2.0 * self.n_max; 4],
        }
    }
}

/// Good ticks before the failure (1 s of flight).
const GOOD: usize = 10;

fn failing(p: &VehicleParams, inner: &str, how: Failure) -> (Failing, Arc<AtomicUsize>) {
    let calls = Arc::new(AtomicUsize::new(0));
    let inner = ccdrl::catalog::build(inner, p, &Default::default()).unwrap();
    (Failing { inner, good: GOOD, how, n_max: p.n_max, calls: calls.clone() }, calls)
}

/// The shipped figure-8, 8 s: 1 s of the controller, then 7 s under the recovery hold.
fn mission(p: &VehicleParams) -> Mission {
    let mut m = figure8(p);
    m.duration = 8.0;
    m
}

fn assert_command_ok(rotors: &[f64; 4], p: &VehicleParams, what: &str) {
    assert!(rotors.iter().all(|u| u.is_finite() && (0.0..=p.n_max).contains(u)), "{what}: applied {rotors:?}");
}

/// The controller's fault is withheld and reported, recovery takes over, and the flight goes on
/// to the mission's end without a crash and without a faulty command reaching the vehicle.
fn in_process(inner: &str, how: Failure) {
    let p = VehicleParams::paper();
    let m = mission(&p);
    let (ctrl, calls) = failing(&p, inner, how);
    let r = fly(&m, &p, &m.arms, Box::new(ctrl), &FlyOptions::default());
    let what = format!("{inner} {how:?}");
    let ev = &r.companion.events;
    eprintln!("{what}: {:?} {ev:?}", r.report);
    assert_eq!(r.companion.withheld, 1, "{what}: the one faulty output withheld: {ev:?}");
    assert_eq!(calls.load(Ordering::Relaxed), GOOD + 1, "{what}: the failed controller is not asked again");
    let said = |needle: &str| ev.iter().any(|e| e.contains(needle));
    assert!(said("withheld") && said("recovery"), "{what}: {ev:?}");
    assert!(!ev.iter().any(|e| e.starts_with("recovery ")), "{what}: the recovery controller failed too: {ev:?}");
    // Every control step was flown, with a command in range.
    assert_eq!(r.log.len(), m.steps(&p), "{what}: a tick without a command");
    for row in &r.log {
        assert_command_ok(&row.rotors, &p, &format!("{what} t={:.1}", row.t));
    }
    assert!(!r.report.crashed, "{what}: crashed under recovery: {:?}", r.report);
    // The hold: the vehicle stays near where the fault happened and comes to rest.
    let at = r.log[GOOD].p;
    let last = r.log.last().unwrap();
    let drift = (0..3).map(|i| (last.p[i] - at[i]).powi(2)).sum::<f64>().sqrt();
    let speed = last.v.iter().map(|v| v * v).sum::<f64>().sqrt();
    eprintln!("{what}: drift {drift:.3} m, final speed {speed:.3} m/s");
    assert!(drift < 0.05 && speed < 0.05, "{what}: drift {drift} m, speed {speed} m/s");
}

#[test]
fn a_pid_that_returns_nan_is_withheld_and_recovery_holds_the_vehicle() {
    in_process("pid", Failure::Nan);
}

#[test]
fn a_pid_that_returns_twice_n_max_is_withheld_and_recovery_holds_the_vehicle() {
    in_process("pid", Failure::Over);
}

#[test]
fn a_ccdrl_controller_that_returns_nan_is_withheld_and_recovery_holds_the_vehicle() {
    in_process("ccdrl", Failure::Nan);
}

#[test]
fn a_ccdrl_controller_that_returns_twice_n_max_is_withheld_and_recovery_holds_the_vehicle() {
    in_process("ccdrl", Failure::Over);
}

/// The pure autopilot in real-time mode: states arrive as they are measured, the 0.1 s timer
/// ticks the controller. Every timer tick must give exactly one `Out::Actuate`, finite and in
/// range on the wire, and the fault must be said.
fn pure_autopilot(inner: &str, how: Failure) {
    let p = VehicleParams::paper();
    let m = mission(&p);
    let what = format!("{inner} {how:?}");
    let (ctrl, calls) = failing(&p, inner, how);
    let setup = ControlSetup { params: p, mission: m.clone(), plan: m.arms.clone(), lockstep: false, autostart: false };
    let tun = Tunables::defaults();
    let mut ap = Autopilot::new(setup).with_controller(Box::new(ctrl));
    let mut st = Stepper::for_mission(&m, &p, &Scenario::default());
    let meas = |st: &Stepper| {
        let v = &st.vehicle;
        Measurement { t: st.t(), state: v.state, arms: v.arms, rotors: v.rotors, ages: Default::default() }
    };
    let now = |st: &Stepper| st.t() + 0.01; // arrival time on the companion's clock
    let m0 = meas(&st);
    assert!(ap.on_state(Some(m0), wire::time_to_usec(m0.t), now(&st), &tun).is_empty());
    let (res, _) = ap.set_mode(FlightMode::Mission, &tun);
    assert_eq!(res, Ok(()));
    let mut said = Vec::new();
    for k in 0..m.steps(&p) {
        let outs = ap.on_timer(now(&st) + 0.001, &tun);
        let mut actuate = Vec::new();
        for o in outs {
            match o {
                Out::Say(_, text) => said.push(text),
                Out::Note(_) => {}
                Out::Actuate { cmd, controls, armed, .. } => {
                    assert!(controls_in_range(&controls), "{what} tick {k}: sends {controls:?}");
                    assert_command_ok(&cmd.rotors, &p, &format!("{what} tick {k}"));
                    assert!(armed, "{what} tick {k}: disarmed");
                    actuate.push(cmd);
                }
            }
        }
        assert_eq!(actuate.len(), 1, "{what} tick {k}: {} commands; said {said:?}", actuate.len());
        let out = st.step(&actuate[0]);
        assert!(!out.end.is_over() || k + 1 == m.steps(&p), "{what} tick {k}: flight over ({:?})", out.end);
        let mk = meas(&st);
        let outs = ap.on_state(Some(mk), wire::time_to_usec(mk.t), now(&st), &tun);
        assert!(!outs.iter().any(|o| matches!(o, Out::Actuate { .. })), "real time: no command on a state");
    }
    assert!(said.iter().any(|t| t.contains("withheld") && t.contains("recovery")), "{what}: said {said:?}");
    assert_eq!(ap.mode(), FlightMode::Hold, "{what}");
    assert_eq!(calls.load(Ordering::Relaxed), GOOD + 1, "{what}");
    let (report, _) = ap.finish();
    assert_eq!(report.withheld, 1, "{what}");
    assert!(!st.report().crashed, "{what}: {:?}", st.report());
}

#[test]
fn the_pure_autopilot_in_real_time_never_sends_a_nan_command_and_keeps_commanding() {
    pure_autopilot("pid", Failure::Nan);
    pure_autopilot("ccdrl", Failure::Nan);
}

#[test]
fn the_pure_autopilot_in_real_time_never_sends_an_out_of_range_command_and_keeps_commanding() {
    pure_autopilot("pid", Failure::Over);
    pure_autopilot("ccdrl", Failure::Over);
}
