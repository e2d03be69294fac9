//! The companion's autopilot: a pure, synchronous state machine (no sockets, no clock) that the
//! MAVLink service's control task ([`crate::service::control`]) and the in-process flight
//! ([`crate::flight::fly`]) both drive, so both decide the same way on the same input.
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
mod arms;
pub mod fence;
pub mod monitor;
mod tick;
mod types;

use ccdrl_sitl::controller::Measurement;
use ccdrl_sitl::mission::{ArmPlan, Mission};
use ccdrl_sitl::recovery::{Recovery, RecoveryGains};
use mavlink::dialects::common::{MavSeverity, MavState};
use nalgebra::Vector3;

use crate::catalog::BuildKey;
use crate::flight::Pilot;
use crate::service::tunables::Tunables;
use arms::ArmAnnouncer;
use monitor::{Monitor, Verdict};
pub use tick::controls_in_range;

/// Descent rate of the land mode, m/s.
pub const LAND_RATE: f64 = 0.3;

pub use types::{ControlReport, ControlSetup, ControlStatus, FlightMode, Out};

enum Active {
    None,
    /// `said`: the controller's status last said ([`Pilot::status`]); `key`: what the
    /// controller was built from (`None`: handed in by [`Autopilot::with_controller`]).
    Mission {
        pilot: Box<Pilot>,
        key: Option<Box<BuildKey>>,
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
    report: ControlReport,
    out: Vec<Out>,
    custom: Option<Box<dyn ccdrl_sitl::Controller>>,
    /// New channels and their arm plan, flown from the next mission start ([`fence`]).
    replanned: Option<Box<(Mission, ArmPlan)>>,
    /// The last mission's controller and what it was built from, flown again (after a reset)
    /// while nothing it depends on changed: a mission start loads no files and allocates no
    /// policies (the 16 modes are about 0.8 MB).
    shelf: Option<(Box<BuildKey>, Box<dyn ccdrl_sitl::Controller>)>,
}

/// STATUSTEXTs kept in [`ControlReport::events`].
pub const EVENTS_KEPT: usize = 1000;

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
            report: ControlReport::default(),
            out: Vec::new(),
            custom: None,
            replanned: None,
            shelf: None,
        }
    }

    /// Flies `controller` at the next mission start instead of building `setup.controller` by
    /// name (the in-process flight and tests of controller faults).
    pub fn with_controller(mut self, controller: Box<dyn ccdrl_sitl::Controller>) -> Self {
        self.custom = Some(controller);
        self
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
        self.stale || self.monitor.fault().is_some()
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

    /// The companion HEARTBEAT's (armed, system_status, custom_mode).
    pub fn heartbeat(&self) -> (bool, MavState, u32) {
        let st = match (self.mode, self.fault()) {
            (_, true) => MavState::MAV_STATE_CRITICAL,
            (FlightMode::Idle, _) => MavState::MAV_STATE_STANDBY,
            _ => MavState::MAV_STATE_ACTIVE,
        };
        (self.mode != FlightMode::Idle, st, self.mode as u32)
    }

    /// The current mission's per-tick log so far (cleared at each mission start); the last
    /// row's reward is filled in by the next state.
    pub fn log(&self) -> &[crate::flight::LogRow] {
        &self.report.log
    }

    /// The shell sent a command.
    pub fn count_command(&mut self) {
        self.report.commands += 1;
    }

    /// Ends the autopilot: says so if it was flying, and returns the report.
    pub fn finish(mut self) -> (ControlReport, Vec<Out>) {
        if self.mode != FlightMode::Idle {
            self.say(MavSeverity::MAV_SEVERITY_WARNING, "companion shutting down: commands stop".into());
        }
        let out = std::mem::take(&mut self.out);
        (self.report, out)
    }

    fn say(&mut self, sev: MavSeverity, text: String) {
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
            self.say(MavSeverity::MAV_SEVERITY_CRITICAL, format!("state stale ({tmo:.2}s): not commanding"));
        }
        self.take()
    }

    /// A new vehicle state: `m` is `None` when it did not decode (NaN, bad quaternion).
    pub fn on_state(&mut self, m: Option<Measurement>, t_us: u64, now: f64, tun: &Tunables) -> Vec<Out> {
        match self.monitor.check(m.is_some(), t_us, tun.max_time_jump) {
            Verdict::Invalid { first } => {
                self.report.invalid_states += 1;
                if first {
                    self.say(
                        MavSeverity::MAV_SEVERITY_CRITICAL,
                        "invalid state (NaN/bad attitude): not commanding".into(),
                    );
                }
                return self.take();
            }
            Verdict::Jumped { from, to } => {
                self.say(
                    MavSeverity::MAV_SEVERITY_CRITICAL,
                    format!("time jumped {from:.1}->{to:.1}s: not commanding"),
                );
                self.latest = None;
                return self.take();
            }
            Verdict::Restarted { from, to } => {
                self.say(
                    MavSeverity::MAV_SEVERITY_CRITICAL,
                    format!("time went back {from:.1}->{to:.1}s: mission stopped"),
                );
                self.mode = FlightMode::Idle;
                self.set_active(Active::None);
                self.sent_for = None;
            }
            Verdict::Recovered(what) => {
                self.say(MavSeverity::MAV_SEVERITY_NOTICE, format!("state valid again ({what}): commanding"));
            }
            Verdict::Ok => {}
        }
        let Some(m) = m else { return self.take() };
        self.latest = Some(Latest { t_us, m, at: now });
        if self.stale {
            self.stale = false;
            self.say(MavSeverity::MAV_SEVERITY_NOTICE, "vehicle state fresh again: commanding".into());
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
                    self.tick(l, tun);
                }
            }
        }
        self.take()
    }

    /// The vehicle reports its flight over (touchdown, crash, end of its run): stop commanding.
    pub fn on_vehicle_ended(&mut self, what: &str) -> Vec<Out> {
        if self.mode != FlightMode::Idle {
            // STATUSTEXT holds 50 characters; `what` goes to the log.
            tracing::info!(target: "service", "vehicle reports flight over ({what})");
            let text = "vehicle: flight over, motors off".to_string();
            self.say(MavSeverity::MAV_SEVERITY_INFO, text);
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
        self.tick(l, tun);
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
            (FlightMode::Mission, Some(m)) => self.start_mission(&m, tun),
            (FlightMode::Hold, Some(m)) => {
                if self.mode == FlightMode::Idle {
                    return Err("not flying".into());
                }
                self.enter_hold(&m);
                self.say(MavSeverity::MAV_SEVERITY_WARNING, "abort: recovery hold at the current position".into());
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
                self.say(MavSeverity::MAV_SEVERITY_WARNING, "landing: descending to touchdown".into());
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

    fn start_mission(&mut self, m: &Measurement, tun: &Tunables) -> Result<(), String> {
        if self.mode == FlightMode::Mission {
            return Err("the mission is already running".into());
        }
        self.apply_replanned();
        let kind = if tun.force_pid { "pid".to_string() } else { self.setup.controller.clone() };
        let mut opts = self.setup.controller_opts.clone();
        if let Some(b) = tun.blend_method() {
            opts.blend = b;
        }
        let (controller, key) = match self.custom.take() {
            Some(c) => (c, None),
            None => {
                let key = BuildKey::of(&kind, &self.setup.params, &opts);
                let c = match self.shelf.take() {
                    Some((k, c)) if *k == key => c,
                    _ => {
                        self.report.controller_builds += 1;
                        crate::catalog::build(&kind, &self.setup.params, &opts).map_err(|e| format!("{e:#}"))?
                    }
                };
                (c, Some(Box::new(key)))
            }
        };
        let name = controller.name();
        let mut pilot =
            Pilot::new(self.setup.params, self.setup.mission.reference, self.setup.plan.clone(), controller);
        pilot.reset();
        let steps = self.setup.mission.steps(&self.setup.params);
        self.set_active(Active::Mission { pilot: Box::new(pilot), key, t0: m.t, steps, said: None });
        self.mode = FlightMode::Mission;
        self.arms = ArmAnnouncer::default();
        self.report.log.clear();
        let text = format!("mission {} started: {name}, {:.1}s", self.setup.mission.name, self.setup.mission.duration);
        self.say(MavSeverity::MAV_SEVERITY_INFO, text);
        Ok(())
    }

    /// Replaces the active mode's state; a mission's controller built by name goes on the shelf.
    fn set_active(&mut self, next: Active) {
        if let Active::Mission { pilot, key: Some(key), .. } = std::mem::replace(&mut self.active, next) {
            self.shelf = Some((key, pilot.controller));
        }
    }

    fn enter_hold(&mut self, m: &Measurement) {
        let arms = self.arms.last().unwrap_or(m.arms);
        let mut rec = Box::new(Recovery::new(self.setup.params, RecoveryGains::default()));
        ccdrl_sitl::Controller::reset(rec.as_mut());
        let t0 = match self.active {
            Active::Mission { t0, .. } | Active::Hold { t0, .. } | Active::Land { t0, .. } => t0,
            Active::None => m.t,
        };
        self.set_active(Active::Hold { rec, at: m.state.p, arms, t0 });
        self.mode = FlightMode::Hold;
    }
}
