//! The core: the companion's autopilot, a pure, synchronous state machine (no sockets, no
//! clock, no files, no logging; it imports only the simulator crate, nalgebra and thiserror, which
//! `tests/core_fence.rs` checks), with its pilot ([`pilot`]), failsafe limits and parameters
//! ([`limits`]), arm scheduler ([`scheduler`]) and replanning ([`replan`]). The MAVLink
//! service's control task (`service::control`) and the in-process flight (`flight::fly`)
//! both drive it, so both decide the same way on the same input; they build its controllers
//! ([`Autopilot::set_controller`]) and map its [`Severity`] and [`Status`] to MAVLink.
//!
//! Inputs: a vehicle state (already decoded from the wire, or `None` when it did not decode) with
//! its time stamp and arrival time, timer ticks, mode requests and vehicle reports. Outputs: a
//! list of [`Out`]s (a STATUSTEXT to say, an actuator command to send).
//!
//! Modes: Idle, Mission (the [`Pilot`]: controller and arm plan), Hold and Land (both flown by the
//! recovery controller, `ccdrl_sitl::recovery`). A mission aborts to Hold on the crash distance,
//! on divergence (tilt or a body rate beyond FS_MAX_TILT / FS_MAX_RATE) and on a controller fault
//! (a non-finite or out-of-range output, withheld and reported); Land descends at
//! [`LAND_RATE`] until the vehicle reports the flight over (touchdown).
pub mod age;
mod arms;
pub mod limits;
mod log_row;
pub mod monitor;
pub mod pilot;
pub mod replan;
pub mod scheduler;
mod tick;
mod types;

use ccdrl_sitl::controller::{Controller, Measurement};
use ccdrl_sitl::mission::{ArmPlan, Mission};
use ccdrl_sitl::node::Severity;
use ccdrl_sitl::recovery::{Recovery, RecoveryGains};
use nalgebra::Vector3;

use arms::ArmAnnouncer;
pub use limits::Tunables;
pub use log_row::LogRow;
use monitor::{Monitor, Verdict};
pub use pilot::{Pilot, Tick};

/// Descent rate of the land mode, m/s (the vehicle's failsafe descends at it too).
pub use ccdrl_sitl::recovery::LAND_RATE;

pub use types::{ControlReport, ControlSetup, ControlStatus, FlightMode, Out, Status};

enum Active {
    None,
    /// `said`: the controller's status last said ([`Pilot::status`]).
    Mission {
        pilot: Box<Pilot>,
        t0: f64,
        steps: usize,
        said: Option<String>,
    },
    Hold {
        rec: Box<Recovery>,
        at: Vector3<f64>,
        arms: [f64; 4],
        t0: f64,
    },
    Land {
        rec: Box<Recovery>,
        from: Vector3<f64>,
        t0: f64,
        arms: [f64; 4],
    },
}

/// The latest usable state: wire time stamp, decoded measurement, arrival time (s).
#[derive(Debug, Clone, Copy)]
struct Latest {
    t_us: u64,
    m: Measurement,
    at: f64,
}

/// The autopilot (see the module docs).
pub struct Autopilot {
    setup: ControlSetup,
    mode: FlightMode,
    active: Active,
    monitor: Monitor,
    latest: Option<Latest>,
    sent_for: Option<(u64, Out)>,
    arms: ArmAnnouncer,
    stale: bool,
    /// The state's age: the TIMESYNC map, FS_STATE_AGE, what was said ([`age`]).
    age: age::AgeWatch,
    report: ControlReport,
    out: Vec<Out>,
    /// The controller the next mission start flies: handed in by the shell
    /// ([`Autopilot::set_controller`]), or the last mission's, flown again after a reset (so a
    /// mission start with an unchanged configuration loads no files and allocates no policies).
    next: Option<Box<dyn Controller>>,
    /// New channels and their arm plan, flown from the next mission start ([`replan`]).
    replanned: Option<Box<(Mission, ArmPlan)>>,
}

/// STATUSTEXTs kept in [`ControlReport::events`].
pub const EVENTS_KEPT: usize = 256;

impl Autopilot {
    /// An idle autopilot for `setup`.
    pub fn new(setup: ControlSetup) -> Self {
        Autopilot {
            setup,
            mode: FlightMode::Idle,
            active: Active::None,
            monitor: Monitor::default(),
            latest: None,
            sent_for: None,
            arms: ArmAnnouncer::default(),
            stale: false,
            age: age::AgeWatch::default(),
            // Held at its full size from the start: a long-running service's list never reallocates.
            report: ControlReport { events: Vec::with_capacity(EVENTS_KEPT), ..ControlReport::default() },
            out: Vec::new(),
            next: None,
            replanned: None,
        }
    }

    /// Real time: the converged TIMESYNC map from the companion's clock (the `now` of
    /// [`Autopilot::on_timer`]) onto the vehicle's, or `None` ([`age`]).
    pub fn set_clock(&mut self, clock: Option<ccdrl_sitl::timesync::ClockMap>) {
        self.age.set_clock(clock);
    }

    /// An autopilot that flies `controller` from the first mission start.
    pub fn with_controller(mut self, controller: Box<dyn Controller>) -> Self {
        self.next = Some(controller);
        self
    }

    /// Flies `controller` from the next mission start (it replaces the one kept from the last
    /// mission). The shell builds it off the control loop.
    pub fn set_controller(&mut self, controller: Box<dyn Controller>) {
        self.next = Some(controller);
    }

    /// True when it holds a controller for the next mission start.
    pub fn has_controller(&self) -> bool {
        self.next.is_some()
    }

    /// Whether a mission start would go ahead now (not already flying one, a state to start
    /// from), so the shell prepares a controller only then.
    pub fn can_start(&self) -> bool {
        self.mode != FlightMode::Mission && self.latest.is_some()
    }

    /// What it flies.
    pub fn setup(&self) -> &ControlSetup {
        &self.setup
    }

    /// The current mode.
    pub fn mode(&self) -> FlightMode {
        self.mode
    }

    /// True while a failsafe holds the commands back.
    pub fn fault(&self) -> bool {
        self.stale || self.age.tripped() || self.monitor.fault().is_some()
    }

    /// The status other tasks read; `commands` as counted by the shell.
    pub fn status(&self) -> ControlStatus {
        ControlStatus {
            mode: self.mode,
            fault: self.fault(),
            t: self.latest.map_or(0.0, |l| l.m.t),
            commands: self.report.commands,
        }
    }

    /// The companion HEARTBEAT's (armed, system status, custom_mode): [`ControlStatus::heartbeat`].
    pub fn heartbeat(&self) -> (bool, Status, u32) {
        self.status().heartbeat()
    }

    /// The current mission's per-tick log so far (cleared at each mission start); the last
    /// row's reward is filled in by the next state.
    pub fn log(&self) -> &[LogRow] {
        &self.report.log
    }

    /// The shell sent a command.
    pub fn count_command(&mut self) {
        self.report.commands += 1;
    }

    /// Ends the autopilot: says so if it was flying, and returns the report.
    pub fn finish(mut self) -> (ControlReport, Vec<Out>) {
        if self.mode != FlightMode::Idle {
            self.say(Severity::Warning, "companion shutting down: commands stop".into());
        }
        let out = std::mem::take(&mut self.out);
        (self.report, out)
    }

    fn say(&mut self, sev: Severity, text: String) {
        // A long-running service keeps only the latest events (the report is for tests and the
        // shutdown summary; every STATUSTEXT is in the flight's .tlog).
        crate::keep_latest(&mut self.report.events, text.clone(), EVENTS_KEPT);
        self.out.push(Out::Say(sev, text));
    }

    fn take(&mut self) -> Vec<Out> {
        std::mem::take(&mut self.out)
    }

    /// No new state for too long while flying (called from a timer, `now` in s).
    pub fn on_watch(&mut self, now: f64, tun: &Tunables) -> Vec<Out> {
        let tmo = tun.state_timeout;
        let age = self.latest.map(|l| now - l.at);
        if self.mode != FlightMode::Idle && !self.stale && age.is_some_and(|a| a > tmo) {
            self.stale = true;
            self.say(Severity::Critical, format!("state stale ({tmo:.2}s): not commanding"));
        }
        self.take()
    }

    /// A new vehicle state: `m` is `None` when it did not decode (NaN, bad quaternion).
    pub fn on_state(&mut self, m: Option<Measurement>, t_us: u64, now: f64, tun: &Tunables) -> Vec<Out> {
        match self.monitor.check(m.is_some(), t_us, tun.max_time_jump) {
            Verdict::Invalid { first } => {
                self.report.invalid_states += 1;
                if first {
                    self.say(Severity::Critical, "invalid state (NaN/bad attitude): not commanding".into());
                }
                return self.take();
            }
            Verdict::Jumped { from, to } => {
                self.say(Severity::Critical, format!("time jumped {from:.1}->{to:.1}s: not commanding"));
                self.latest = None;
                return self.take();
            }
            Verdict::Restarted { from, to } => {
                self.say(Severity::Critical, format!("time went back {from:.1}->{to:.1}s: mission stopped"));
                self.mode = FlightMode::Idle;
                self.set_active(Active::None);
                self.sent_for = None;
            }
            Verdict::Recovered(what) => {
                self.say(Severity::Notice, format!("state valid again ({what}): commanding"));
            }
            Verdict::Ok => {}
        }
        let Some(m) = m else { return self.take() };
        self.latest = Some(Latest { t_us, m, at: now });
        if self.stale {
            self.stale = false;
            self.say(Severity::Notice, "vehicle state fresh again: commanding".into());
        }
        if self.setup.autostart
            && self.mode == FlightMode::Idle
            && self.report.commands == 0
            && matches!(self.active, Active::None)
        {
            let _ = self.request_mode(FlightMode::Mission, tun);
            return self.take();
        }
        if self.setup.lockstep {
            self.lockstep_tick(tun);
        }
        self.take()
    }

    /// Real time: the control-interval timer fired (`now` in s).
    pub fn on_timer(&mut self, now: f64, tun: &Tunables) -> Vec<Out> {
        if !self.setup.lockstep && !self.stale {
            if let Some(l) = self.latest {
                if now - l.at <= tun.state_timeout {
                    let m = self.age.at_actuation(&l.m, now);
                    self.gated_tick(Latest { m, ..l }, tun);
                }
            }
        }
        self.take()
    }

    /// The vehicle reports its flight over (touchdown, crash, end of its run): stop commanding.
    pub fn on_vehicle_ended(&mut self, what: &str) -> Vec<Out> {
        if self.mode != FlightMode::Idle {
            // STATUSTEXT holds 50 characters; `what` goes to the log.
            self.out.push(Out::Note(format!("vehicle reports flight over ({what})")));
            let text = "vehicle: flight over, motors off".to_string();
            self.say(Severity::Info, text);
            self.mode = FlightMode::Idle;
            self.set_active(Active::None);
        }
        self.take()
    }

    /// A mode change asked by the ground station: the answer (Ok, or why not) and the outputs.
    pub fn set_mode(&mut self, mode: FlightMode, tun: &Tunables) -> (Result<(), String>, Vec<Out>) {
        let res = self.request_mode(mode, tun);
        (res, self.take())
    }

    /// Lockstep: one tick per new state time; a repeated state gets the same command again
    /// (the simulator republishes when our command was lost).
    fn lockstep_tick(&mut self, tun: &Tunables) {
        let Some(l) = self.latest else { return };
        if let Some((t, out)) = &self.sent_for {
            if *t == l.t_us {
                self.out.push(out.clone());
                return;
            }
        }
        self.gated_tick(l, tun);
    }

    fn request_mode(&mut self, mode: FlightMode, tun: &Tunables) -> Result<(), String> {
        let latest = self.latest.map(|l| l.m);
        let res = match (mode, latest) {
            (FlightMode::Idle, _) => {
                if self.mode != FlightMode::Idle {
                    return Err("cannot idle in flight; use NAV_LAND".into());
                }
                return Ok(());
            }
            (_, None) => return Err("no vehicle state yet".to_string()),
            (FlightMode::Mission, Some(m)) => self.start_mission(&m),
            (FlightMode::Hold, Some(m)) => {
                if self.mode == FlightMode::Idle {
                    return Err("not flying".into());
                }
                self.enter_hold(&m);
                self.say(Severity::Warning, "abort: recovery hold at the current position".into());
                Ok(())
            }
            (FlightMode::Land, Some(m)) => {
                if self.mode == FlightMode::Idle {
                    return Err("not flying".into());
                }
                let arms = self.arms.last().unwrap_or(m.arms);
                let rec = Box::new(Recovery::new(self.setup.params, RecoveryGains::default()));
                self.set_active(Active::Land { rec, from: m.state.p, t0: m.t, arms });
                self.mode = FlightMode::Land;
                self.say(Severity::Warning, "landing: descending to touchdown".into());
                Ok(())
            }
        };
        if res.is_ok() && self.setup.lockstep && self.mode != FlightMode::Idle {
            // Lockstep: the vehicle is waiting on the state we hold; answer it now.
            if let Some(l) = self.latest {
                let armed_sent = matches!(&self.sent_for, Some((t, Out::Actuate { armed: true, .. })) if *t == l.t_us);
                if !armed_sent {
                    self.tick(l, tun);
                }
            }
        }
        res
    }

    fn start_mission(&mut self, m: &Measurement) -> Result<(), String> {
        if self.mode == FlightMode::Mission {
            return Err("the mission is already running".into());
        }
        let Some(controller) = self.next.take() else {
            return Err("no controller ready".into());
        };
        self.apply_replanned();
        let name = controller.name();
        let mut pilot =
            Pilot::new(self.setup.params, self.setup.mission.reference, self.setup.plan.clone(), controller);
        pilot.reset();
        let steps = self.setup.mission.steps(&self.setup.params);
        self.set_active(Active::Mission { pilot: Box::new(pilot), t0: m.t, steps, said: None });
        self.mode = FlightMode::Mission;
        self.arms = ArmAnnouncer::default();
        self.report.log.clear();
        self.age.mission_started();
        let text = format!("mission {} started: {name}, {:.1}s", self.setup.mission.name, self.setup.mission.duration);
        self.say(Severity::Info, text);
        Ok(())
    }

    /// Replaces the active mode's state; a mission's controller is kept for the next mission
    /// start unless the shell handed in another one meanwhile.
    fn set_active(&mut self, next: Active) {
        if let Active::Mission { pilot, .. } = std::mem::replace(&mut self.active, next) {
            self.next.get_or_insert(pilot.controller);
        }
    }
}

#[cfg(test)]
mod tests;
#[cfg(test)]
mod tests_flight;
#[cfg(test)]
mod tests_modes;
