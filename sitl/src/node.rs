//! The simulated vehicle as a pure state machine: what `ccdrl-sitl` does with each actuator
//! command and each wall-clock tick, with no sockets and no clock (the async shell in
//! `ccdrl_mav::vehicle` feeds it and carries out its outputs).
//!
//! - Lockstep: one control interval through the [`Stepper`] exactly when the command for the
//!   current state's time stamp arrives; the measured state for the next step is drawn once (the
//!   [`Sensor`]: noise and latency) and republished unchanged until its command comes. When the
//!   flight ends (crash, landing, the mission's last step) the vehicle stops stepping.
//! - Real time: physics follows the wall clock with the last command held; a control step is
//!   scored each `control_dt`, so the report carries the real reward, RMSE and steps. If no
//!   command arrives for `failsafe_timeout` the vehicle flies its own failsafe with the one
//!   recovery controller: level and hold for `failsafe_hover`, then descend at
//!   `failsafe_descent` until touchdown.
use crate::controller::{Controller, Measurement};
use crate::metrics::{FlightEnd, FlightReport, WorldEvent};
use crate::recovery::{Recovery, RecoveryGains};
use crate::sensor::Sensor;
use crate::state::State;
use crate::stepper::{Event, StepOut, Stepper};
use crate::trajectory::RefPoint;
use crate::vehicle::Command;
use nalgebra::Vector3;

/// STATUSTEXT severities the node uses (MAV_SEVERITY values).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Severity {
    Info,
    Notice,
    Warning,
    Critical,
}

/// What the shell must do.
#[derive(Debug, Clone, PartialEq)]
pub enum NodeOut {
    /// Send a STATUSTEXT.
    Say(Severity, String),
    /// Publish the current measured state now.
    Publish,
    /// Send a HEARTBEAT now (the flight status changed).
    Heartbeat,
}

/// Where the vehicle stands.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Phase {
    /// Not armed: physics frozen (on the stand).
    Idle,
    /// Armed and following commands.
    Flying,
    /// Real time: own failsafe since `since` (s, wall) from position `from`.
    Failsafe { since: f64, from: Vector3<f64> },
    /// The flight ended (see the report's `end`).
    Over,
}

/// Settings of the node.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NodeConfig {
    /// Lockstep (true) or real time.
    pub lockstep: bool,
    /// Real time: failsafe after this long without a command, s (MAVLINK.md: 0.5).
    pub failsafe_timeout: f64,
    /// Failsafe: hold this long before descending, s.
    pub failsafe_hover: f64,
    /// Failsafe: descent rate, m/s.
    pub failsafe_descent: f64,
    /// Keep the per-interval trajectory.
    pub record: bool,
}

impl Default for NodeConfig {
    fn default() -> Self {
        NodeConfig {
            lockstep: true,
            failsafe_timeout: 0.5,
            failsafe_hover: 1.0,
            failsafe_descent: crate::recovery::LAND_RATE,
            record: true,
        }
    }
}

/// One control interval as the vehicle flew it (lockstep).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Start of the interval, s.
    pub t: f64,
    /// True state at the start.
    pub state: State,
    /// Actual arm lengths at the start, m.
    pub arms: [f64; 4],
    /// The command applied (decoded from the wire).
    pub cmd: Command,
    /// The interval's reward (eq. 20b).
    pub reward: f64,
}

/// The simulated vehicle (see the module docs).
pub struct VehicleNode {
    cfg: NodeConfig,
    stepper: Stepper,
    sensor: Sensor,
    meas: Measurement,
    phase: Phase,
    cmd: Command,
    last_cmd: f64,
    rejected: u64,
    failsafes: u32,
    stalled_reported: bool,
    recovery: Recovery,
    fs_next: f64,
    traj: Vec<Sample>,
    events: Vec<String>,
}

impl VehicleNode {
    /// A node flying `stepper` (the plant, its course and wind), measured through `sensor`.
    pub fn new(cfg: NodeConfig, mut stepper: Stepper, mut sensor: Sensor) -> Self {
        stepper.keep_history(sensor.spec().history_span());
        let meas = sensor.read(&stepper, 0.0);
        let v = &stepper.vehicle;
        let cmd = Command { rotors: v.rotors, arm_setpoints: v.arms };
        // The failsafe flies the profile the vehicle was built with (an autopilot's own tuning).
        let recovery = Recovery::new(v.params, RecoveryGains::default());
        VehicleNode {
            cfg,
            stepper,
            sensor,
            meas,
            phase: Phase::Idle,
            cmd,
            last_cmd: 0.0,
            rejected: 0,
            failsafes: 0,
            stalled_reported: false,
            recovery,
            fs_next: 0.0,
            traj: Vec::new(),
            events: Vec::new(),
        }
    }

    /// The measured state to publish (time k dT in lockstep, the simulated time in real time),
    /// each signal with its age.
    pub fn measurement(&self) -> Measurement {
        self.meas
    }

    /// The phase.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// Settings (the shell may change the failsafe timings through parameters).
    pub fn config_mut(&mut self) -> &mut NodeConfig {
        &mut self.cfg
    }

    /// Armed: following commands or flying the failsafe.
    pub fn armed(&self) -> bool {
        matches!(self.phase, Phase::Flying | Phase::Failsafe { .. })
    }

    /// The flight ended.
    pub fn over(&self) -> bool {
        self.phase == Phase::Over
    }

    /// Flight metrics so far.
    pub fn report(&self) -> FlightReport {
        self.stepper.report()
    }

    /// The true vehicle.
    pub fn vehicle(&self) -> &crate::Vehicle {
        &self.stepper.vehicle
    }

    /// The world's channels.
    pub fn channels(&self) -> &[crate::world::Channel] {
        &self.stepper.course().world.channels
    }

    /// Replaces the world's channels while on the stand (a geofence upload); false once armed.
    pub fn set_channels(&mut self, channels: Vec<crate::world::Channel>) -> bool {
        self.phase == Phase::Idle && self.stepper.set_world(crate::world::World { channels })
    }

    /// Control steps flown.
    pub fn steps(&self) -> usize {
        self.stepper.steps()
    }

    /// Refused actuator commands and failsafe entries.
    pub fn counters(&self) -> (u64, u32) {
        (self.rejected, self.failsafes)
    }

    /// Consumes the node: trajectory and every STATUSTEXT said.
    pub fn into_records(self) -> (Vec<Sample>, Vec<String>) {
        (self.traj, self.events)
    }

    fn say(&mut self, out: &mut Vec<NodeOut>, sev: Severity, text: String) {
        self.events.push(text.clone());
        out.push(NodeOut::Say(sev, text));
    }

    /// An actuator command: `armed` flag, the state time stamp it answers (lockstep) and the
    /// decoded command (`None`: refused as out of range or non-finite). `now` is wall time, s.
    pub fn on_controls(&mut self, armed: bool, t_us: u64, cmd: Option<Command>, now: f64) -> Vec<NodeOut> {
        let mut out = Vec::new();
        if !armed {
            if matches!(self.phase, Phase::Flying) {
                self.phase = Phase::Idle;
                self.say(&mut out, Severity::Info, "disarmed by the companion".into());
                out.push(NodeOut::Publish);
            }
            return out;
        }
        let Some(cmd) = cmd else {
            self.rejected += 1;
            if self.rejected.is_power_of_two() {
                let text = format!("refused bad actuator command ({} so far)", self.rejected);
                self.say(&mut out, Severity::Warning, text);
            }
            return out;
        };
        if self.phase == Phase::Over {
            return out;
        }
        self.last_cmd = now;
        match self.phase {
            Phase::Idle => {
                self.phase = Phase::Flying;
                self.say(&mut out, Severity::Info, "armed: following actuator commands".into());
            }
            Phase::Failsafe { .. } => {
                self.phase = Phase::Flying;
                self.say(&mut out, Severity::Notice, "failsafe cleared: actuator commands resumed".into());
            }
            Phase::Flying | Phase::Over => {}
        }
        self.stalled_reported = false;
        self.cmd = cmd;
        if self.cfg.lockstep {
            if t_us != crate::wire::time_to_usec(self.meas.t) {
                return out; // a late duplicate of an earlier step
            }
            self.step_interval(&mut out);
            // The new state first, then (if the flight ended) the heartbeat that says so.
            let hb = out.iter().position(|o| *o == NodeOut::Heartbeat);
            out.insert(hb.unwrap_or(out.len()), NodeOut::Publish);
        }
        out
    }

    /// One control interval with the current command (lockstep).
    fn step_interval(&mut self, out: &mut Vec<NodeOut>) {
        let v = &self.stepper.vehicle;
        let (t, state, arms) = (self.stepper.t(), v.state, v.arms);
        let s = self.stepper.step(&self.cmd);
        if self.cfg.record {
            self.traj.push(Sample { t, state, arms, cmd: self.cmd, reward: s.reward });
        }
        self.after_step(&s, out);
        let t1 = self.stepper.t();
        self.meas = self.sensor.read(&self.stepper, t1);
    }

    fn after_step(&mut self, s: &StepOut, out: &mut Vec<NodeOut>) {
        let t = self.stepper.vehicle.t;
        for e in &s.events {
            self.event(e, t, out);
        }
        // Real time: the mission's last step ends the score, not the flight (the companion
        // holds after it); the flight ends on the ground, or by a crash.
        if s.end == FlightEnd::Completed && !self.cfg.lockstep {
            let text = format!("mission time complete at t={t:.1}s");
            self.say(out, Severity::Info, text);
            return;
        }
        if s.end.is_over() && self.phase != Phase::Over {
            self.phase = Phase::Over;
            let e = (s.obs[0] * s.obs[0] + s.obs[1] * s.obs[1] + s.obs[2] * s.obs[2]).sqrt();
            let sev = if s.end.is_crash() { Severity::Critical } else { Severity::Info };
            let text = match s.end {
                FlightEnd::CrashDistance => format!("crash: {e:.2} m off the reference at t={t:.1}s"),
                other => format!("flight over: {} at t={t:.1}s", other.word()),
            };
            self.say(out, sev, text);
            out.push(NodeOut::Heartbeat);
        }
    }

    fn event(&mut self, e: &Event, t: f64, out: &mut Vec<NodeOut>) {
        let (sev, text) = match e {
            Event::World(WorldEvent::Collision) => {
                (Severity::Critical, format!("collision with a channel wall at t={t:.1}s"))
            }
            Event::World(WorldEvent::Passed(i)) => (Severity::Info, format!("passed channel {} at t={t:.1}s", i + 1)),
            Event::Touchdown { speed, landed: true } => (Severity::Info, format!("touchdown {speed:.2} m/s: landed")),
            Event::Touchdown { speed, landed: false } => {
                (Severity::Critical, format!("touchdown {speed:.2} m/s: crash on the ground"))
            }
        };
        self.say(out, sev, text);
    }

    /// Lockstep: no command for the failsafe timeout; say so once (`now` wall time, s).
    pub fn on_lockstep_watch(&mut self, now: f64) -> Vec<NodeOut> {
        let mut out = Vec::new();
        if matches!(self.phase, Phase::Flying)
            && !self.stalled_reported
            && now - self.last_cmd > self.cfg.failsafe_timeout
        {
            self.stalled_reported = true;
            let text =
                format!("lockstep: no command for {:.1}s, holding t={:.1}s", self.cfg.failsafe_timeout, self.meas.t);
            self.say(&mut out, Severity::Warning, text);
        }
        out
    }

    /// Real time: advance by `dt` of wall time (`now`, s); `stalled` when the shell saw a gap too
    /// long to integrate (then `dt` is its nominal period). Republishing is the shell's.
    pub fn on_realtime(&mut self, now: f64, dt: f64, stalled: bool) -> Vec<NodeOut> {
        let mut out = Vec::new();
        if stalled && !matches!(self.phase, Phase::Idle | Phase::Over) {
            self.say(&mut out, Severity::Warning, "sim stalled: the gap is not simulated".into());
        }
        match self.phase {
            Phase::Idle => return out,
            Phase::Over => {}
            Phase::Flying => {
                if now - self.last_cmd > self.cfg.failsafe_timeout {
                    self.failsafes += 1;
                    self.phase = Phase::Failsafe { since: now, from: self.stepper.vehicle.state.p };
                    self.recovery.reset();
                    self.fs_next = self.stepper.vehicle.t;
                    let text = format!("failsafe: no command for {:.1}s, recover+descend", self.cfg.failsafe_timeout);
                    self.say(&mut out, Severity::Critical, text);
                    out.push(NodeOut::Heartbeat);
                }
            }
            Phase::Failsafe { since, from } => self.failsafe_tick(now - since, from),
        }
        let (events, scored) = self.stepper.advance(&self.cmd, dt);
        let t = self.stepper.vehicle.t;
        for e in &events {
            self.event(e, t, &mut out);
        }
        for s in &scored {
            self.after_step(s, &mut out);
        }
        let end = self.stepper.end();
        let grounded = self.stepper.resting() || (end.is_over() && end != FlightEnd::Completed);
        if grounded && self.phase != Phase::Over {
            // Ended between control steps (a touchdown, also after the mission's time): no step
            // was scored after it.
            let v = &self.stepper.vehicle;
            let obs = crate::observation::observe(&v.state, &self.stepper.course().reference.sample(v.t));
            let end = if end == FlightEnd::Completed { FlightEnd::Landed } else { end };
            let s = StepOut { obs, reward: 0.0, end, events: Vec::new() };
            self.after_step(&s, &mut out);
        }
        if self.phase == Phase::Over && self.stepper.resting() {
            // On the ground: motors off.
            self.cmd.rotors = [0.0; 4];
        }
        self.meas = self.sensor.read(&self.stepper, t);
        out
    }

    /// The failsafe's command, ticked at the control interval of vehicle time.
    fn failsafe_tick(&mut self, since: f64, from: Vector3<f64>) {
        let v = &self.stepper.vehicle;
        if v.t < self.fs_next {
            return;
        }
        self.fs_next = v.t + v.params.control_dt;
        let r = if since > self.cfg.failsafe_hover {
            crate::recovery::descent(from, since - self.cfg.failsafe_hover, self.cfg.failsafe_descent)
        } else {
            RefPoint::new(from, Vector3::zeros(), Vector3::zeros())
        };
        let rotors = self.recovery.update(&self.meas, &r);
        if rotors.iter().all(|x| x.is_finite()) {
            self.cmd = Command { rotors, arm_setpoints: v.arms };
        }
    }
}
