//! The controller task: owns the [`Pilot`], the flight mode and the state failsafes, ticks
//! once per control interval (on every new state in lockstep, on a 0.1 s timer in real time)
//! and sends HIL_ACTUATOR_CONTROLS. It also sends the companion's 1 Hz HEARTBEAT, so a
//! heartbeat means the control loop is alive (MAVLINK.md).
use std::sync::Arc;
use std::time::Duration;

use ccdrl_sitl::controller::{Controller, Measurement};
use ccdrl_sitl::frames::euler_zyx;
use ccdrl_mav::link::Link;
use ccdrl_mav::messages::{heartbeat, statustext};
use ccdrl_mav::telemetry;
use ccdrl_sitl::mission::{ArmPlan, Mission};
use ccdrl_sitl::pid::{GeometricPid, PidGains};
use ccdrl_sitl::trajectory::RefPoint;
use ccdrl_sitl::wire::{self, WireState};
use ccdrl_sitl::{Command, VehicleParams};
use mavlink::dialects::common::{MavSeverity, MavState};
use nalgebra::Vector3;
use tokio::sync::{broadcast, mpsc, oneshot, watch};
use tokio::time::Instant;

use super::commands::FlightMode;
use super::monitor::{Monitor, Verdict};
use super::params::Tunables;
use crate::flight::{LogRow, Pilot};

/// A new vehicle state from the vehicle link.
#[derive(Debug, Clone, Copy)]
pub struct StateIn {
    /// The state as on the wire.
    pub wire: WireState,
    /// When it arrived.
    pub at: Instant,
}

/// A mode change asked by the ground station; the answer is Ok or the reason for refusing
/// (sent as MAV_RESULT_TEMPORARILY_REJECTED and STATUSTEXT).
#[derive(Debug)]
pub struct ModeRequest {
    /// The mode asked for.
    pub mode: FlightMode,
    /// The answer.
    pub reply: oneshot::Sender<Result<(), String>>,
}

/// What other tasks may read of the control task.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlStatus {
    /// Current mode.
    pub mode: FlightMode,
    /// A failsafe is holding the commands back.
    pub fault: bool,
    /// Latest vehicle time, s.
    pub t: f64,
    /// Commands sent.
    pub commands: u64,
}

/// What the control task needs to fly.
#[derive(Debug, Clone)]
pub struct ControlSetup {
    /// Vehicle parameters.
    pub params: VehicleParams,
    /// The mission flown on MISSION_START.
    pub mission: Mission,
    /// Its arm plan (a scheduled plan already planned).
    pub plan: ArmPlan,
    /// The configured controller (`controllers::build` name).
    pub controller: String,
    /// Its policies and blend.
    pub controller_opts: crate::controllers::ControllerOpts,
    /// Lockstep simulator.
    pub lockstep: bool,
    /// Start the mission on the first valid state.
    pub autostart: bool,
}

/// What the control task did, returned at shutdown.
#[derive(Debug, Clone, Default)]
pub struct ControlReport {
    /// Per-tick log of what the companion measured and commanded (mission ticks only).
    pub log: Vec<LogRow>,
    /// Commands sent.
    pub commands: u64,
    /// Every STATUSTEXT the control task sent.
    pub events: Vec<String>,
    /// States refused as invalid (NaN, bad quaternion).
    pub invalid_states: u64,
    /// Commands withheld because an encoded value was out of range.
    pub withheld: u64,
}

enum Active {
    None,
    Mission { pilot: Pilot, t0: f64, steps: usize },
    Hold { pid: GeometricPid, at: Vector3<f64>, arms: [f64; 4] },
    Land { pid: GeometricPid, from: Vector3<f64>, t0: f64, arms: [f64; 4] },
}

/// Descent rate of the land mode, m/s, and how far it descends before cutting the motors, m.
const LAND_RATE: f64 = 0.5;
const LAND_DROP: f64 = 1.0;

/// The task's state (one owner: this task).
pub struct Control {
    setup: ControlSetup,
    vehicle: Arc<Link>,
    gcs: Arc<Link>,
    tun: watch::Receiver<Tunables>,
    status: watch::Sender<ControlStatus>,
    mode: FlightMode,
    active: Active,
    monitor: Monitor,
    latest: Option<(WireState, Measurement, Instant)>,
    sent_for: Option<(u64, [f32; 8], bool)>,
    last_sp: Option<[f64; 4]>,
    /// Direction of the arm movement in progress (announced once per movement).
    arm_motion: Option<&'static str>,
    stale: bool,
    report: ControlReport,
}

impl Control {
    /// A control task for `setup`, sending on the two links.
    pub fn new(
        setup: ControlSetup,
        vehicle: Arc<Link>,
        gcs: Arc<Link>,
        tun: watch::Receiver<Tunables>,
        status: watch::Sender<ControlStatus>,
    ) -> Self {
        Control {
            setup,
            vehicle,
            gcs,
            tun,
            status,
            mode: FlightMode::Idle,
            active: Active::None,
            monitor: Monitor::default(),
            latest: None,
            sent_for: None,
            last_sp: None,
            arm_motion: None,
            stale: false,
            report: ControlReport::default(),
        }
    }

    /// Runs until shutdown; returns the report.
    pub async fn run(
        mut self,
        mut states: mpsc::Receiver<StateIn>,
        mut modes: mpsc::Receiver<ModeRequest>,
        mut shutdown: broadcast::Receiver<()>,
    ) -> ControlReport {
        let mut hb = tokio::time::interval(Duration::from_secs(1));
        let mut ctl = tokio::time::interval(Duration::from_secs_f64(self.setup.params.control_dt));
        ctl.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
        let mut watch = tokio::time::interval(Duration::from_millis(50));
        loop {
            tokio::select! {
                biased;
                _ = shutdown.recv() => break,
                Some(s) = states.recv() => self.on_state(s).await,
                Some(r) = modes.recv() => {
                    let res = self.set_mode(r.mode).await;
                    let _ = r.reply.send(res);
                }
                _ = hb.tick() => self.heartbeat().await,
                now = watch.tick() => self.watch(now).await,
                _ = ctl.tick(), if !self.setup.lockstep => self.realtime_tick().await,
            }
        }
        if self.mode != FlightMode::Idle {
            self.say(MavSeverity::MAV_SEVERITY_WARNING, "companion shutting down: commands stop".into()).await;
        }
        self.report
    }

    async fn say(&mut self, sev: MavSeverity, text: String) {
        tracing::debug!(target: "service", "{text}");
        self.gcs.send(&statustext(sev, &text)).await;
        self.report.events.push(text);
    }

    fn publish_status(&self) {
        let t = self.latest.map_or(0.0, |l| l.1.t);
        let _ = self.status.send(ControlStatus {
            mode: self.mode,
            fault: self.stale || self.monitor.fault().is_some(),
            t,
            commands: self.report.commands,
        });
    }

    async fn heartbeat(&mut self) {
        let fault = self.stale || self.monitor.fault().is_some();
        let st = match (self.mode, fault) {
            (_, true) => MavState::MAV_STATE_CRITICAL,
            (FlightMode::Idle, _) => MavState::MAV_STATE_STANDBY,
            _ => MavState::MAV_STATE_ACTIVE,
        };
        let hb = heartbeat(false, self.mode != FlightMode::Idle, st, self.mode as u32);
        self.vehicle.send(&hb).await;
        self.gcs.send(&hb).await;
        self.publish_status();
    }

    async fn watch(&mut self, now: Instant) {
        let tmo = self.tun.borrow().state_timeout;
        let age = self.latest.map(|l| now.duration_since(l.2).as_secs_f64());
        if self.mode != FlightMode::Idle && !self.stale && age.is_some_and(|a| a > tmo) {
            self.stale = true;
            let text = format!("state stale ({tmo:.2}s): not commanding");
            self.say(MavSeverity::MAV_SEVERITY_CRITICAL, text).await;
            self.publish_status();
        }
    }

    async fn on_state(&mut self, s: StateIn) {
        let max_jump = self.tun.borrow().max_time_jump;
        match self.monitor.check(&s.wire, max_jump) {
            Verdict::Invalid { first } => {
                self.report.invalid_states += 1;
                if first {
                    self.say(
                        MavSeverity::MAV_SEVERITY_CRITICAL,
                        "invalid state (NaN/bad attitude): not commanding".into(),
                    )
                    .await;
                    self.publish_status();
                }
                return;
            }
            Verdict::Jumped { from, to } => {
                let text = format!("time jumped {from:.1}->{to:.1}s: not commanding");
                self.say(MavSeverity::MAV_SEVERITY_CRITICAL, text).await;
                self.latest = None;
                self.publish_status();
                return;
            }
            Verdict::Restarted { from, to } => {
                let text = format!("time went back {from:.1}->{to:.1}s: mission stopped");
                self.say(MavSeverity::MAV_SEVERITY_CRITICAL, text).await;
                self.mode = FlightMode::Idle;
                self.active = Active::None;
                self.sent_for = None;
            }
            Verdict::Recovered(what) => {
                self.say(MavSeverity::MAV_SEVERITY_NOTICE, format!("state valid again ({what}): commanding")).await;
            }
            Verdict::Ok => {}
        }
        let Some(m) = wire::decode_state(&s.wire) else { return };
        self.latest = Some((s.wire, m, s.at));
        if self.stale {
            self.stale = false;
            self.say(MavSeverity::MAV_SEVERITY_NOTICE, "vehicle state fresh again: commanding".into()).await;
        }
        self.publish_status();
        if self.setup.autostart
            && self.mode == FlightMode::Idle
            && self.report.commands == 0
            && matches!(self.active, Active::None)
        {
            let _ = self.set_mode(FlightMode::Mission).await;
            return;
        }
        if self.setup.lockstep {
            self.lockstep_tick().await;
        }
    }

    /// Lockstep: one tick per new state time; a repeated state gets the same command again
    /// (the simulator republishes when our command was lost).
    async fn lockstep_tick(&mut self) {
        let Some((w, m, _)) = self.latest else { return };
        if let Some((t, controls, armed)) = self.sent_for {
            if t == w.time_usec {
                self.send_controls(t, &controls, armed).await;
                return;
            }
        }
        self.tick(w, m).await;
    }

    async fn realtime_tick(&mut self) {
        if self.stale {
            return;
        }
        let Some((w, m, at)) = self.latest else { return };
        if at.elapsed().as_secs_f64() > self.tun.borrow().state_timeout {
            return;
        }
        self.tick(w, m).await;
    }

    async fn send_controls(&mut self, t_us: u64, controls: &[f32; 8], armed: bool) {
        let msg = telemetry::actuator_controls(t_us, controls, armed, self.setup.lockstep);
        if self.vehicle.send(&msg).await {
            self.report.commands += 1;
        }
    }

    /// One control interval on measurement `m`.
    async fn tick(&mut self, w: WireState, m: Measurement) {
        if self.mode == FlightMode::Idle || self.stale || self.monitor.fault().is_some() {
            return;
        }
        let p = self.setup.params;
        let tun = *self.tun.borrow();
        let cmd = match &mut self.active {
            Active::None => return,
            Active::Mission { pilot, t0, steps } => {
                let tm = m.t - *t0;
                let k = (tm / p.control_dt).round() as usize;
                if k >= *steps {
                    let (t0, steps) = (*t0, *steps);
                    let text = format!("mission complete at t={:.1}s ({steps} steps)", m.t - t0);
                    self.say(MavSeverity::MAV_SEVERITY_INFO, text).await;
                    if self.setup.lockstep {
                        self.disarm(w.time_usec).await;
                    } else {
                        self.enter_hold(&m).await;
                    }
                    return;
                }
                let reference = self.setup.mission.reference.sample(tm);
                let err = (m.state.p - reference.p).norm();
                if err.is_nan() || err > tun.crash_distance {
                    let text = format!("abort: error {err:.2} m > {:.2} m, PID hover", tun.crash_distance);
                    self.say(MavSeverity::MAV_SEVERITY_CRITICAL, text).await;
                    self.enter_hold(&m).await;
                    return Box::pin(self.tick(w, m)).await;
                }
                let mm = Measurement { t: tm, ..m };
                let tick = pilot.tick(&mm);
                let mut cmd = tick.cmd;
                if tun.arm_rate > 0.0 {
                    if let Some(last) = self.last_sp {
                        let d = tun.arm_rate * p.control_dt;
                        for (sp, l) in cmd.arm_setpoints.iter_mut().zip(last) {
                            *sp = sp.clamp(l - d, l + d);
                        }
                    }
                }
                let s = &m.state;
                self.report.log.push(LogRow {
                    t: tm,
                    p: s.p.into(),
                    v: s.v.into(),
                    euler: euler_zyx(&s.q),
                    w: s.w.into(),
                    p_ref: tick.reference.p.into(),
                    v_ref: tick.reference.v.into(),
                    rotors: cmd.rotors,
                    arms: m.arms,
                    arm_sp: cmd.arm_setpoints,
                    reward: f64::NAN,
                });
                cmd
            }
            Active::Hold { pid, at, arms } => {
                let r = RefPoint { p: *at, v: Vector3::zeros(), a: Vector3::zeros() };
                Command { rotors: pid.update(&m, &r), arm_setpoints: *arms }
            }
            Active::Land { pid, from, t0, arms } => {
                let fall = (m.t - *t0) * LAND_RATE;
                if fall >= LAND_DROP {
                    self.say(MavSeverity::MAV_SEVERITY_INFO, "landed: motors off".into()).await;
                    self.disarm(w.time_usec).await;
                    return;
                }
                let r = RefPoint {
                    p: *from - Vector3::new(0.0, 0.0, fall),
                    v: Vector3::new(0.0, 0.0, -LAND_RATE),
                    a: Vector3::zeros(),
                };
                Command { rotors: pid.update(&m, &r), arm_setpoints: *arms }
            }
        };
        self.arm_events(&cmd.arm_setpoints, m.t).await;
        let controls = wire::encode_command(&cmd, &p);
        if !controls_in_range(&controls) {
            self.report.withheld += 1;
            self.say(MavSeverity::MAV_SEVERITY_CRITICAL, "controller output out of range: command withheld".into())
                .await;
            return;
        }
        self.sent_for = Some((w.time_usec, controls, true));
        self.send_controls(w.time_usec, &controls, true).await;
    }

    async fn arm_events(&mut self, sp: &[f64; 4], t: f64) {
        let prev = self.last_sp.replace(*sp);
        let Some(prev) = prev else { return };
        if prev == *sp {
            self.arm_motion = None;
            return;
        }
        let dir = if sp.iter().sum::<f64>() < prev.iter().sum::<f64>() { "retracting" } else { "extending" };
        if self.arm_motion.replace(dir) == Some(dir) {
            return; // the same movement, one more step of its ramp
        }
        // The arms retract for the channel the reference enters next.
        let next = next_channel(&self.setup.mission, t);
        let text = match next {
            // STATUSTEXT holds 50 characters: the lengths are in ACTUATOR_OUTPUT_STATUS.
            Some(i) if dir == "retracting" => format!("arms retracting for channel {i} at t={t:.1}s"),
            _ => format!("arms {dir}: {:.2} {:.2} {:.2} {:.2} m t={t:.1}s", sp[0], sp[1], sp[2], sp[3]),
        };
        self.say(MavSeverity::MAV_SEVERITY_INFO, text).await;
    }

    async fn disarm(&mut self, t_us: u64) {
        let controls = wire::encode_command(
            &Command { rotors: [0.0; 4], arm_setpoints: self.last_sp.unwrap_or([self.setup.params.l_min; 4]) },
            &self.setup.params,
        );
        self.sent_for = Some((t_us, controls, false));
        self.send_controls(t_us, &controls, false).await;
        self.mode = FlightMode::Idle;
        self.active = Active::None;
        self.publish_status();
    }

    async fn enter_hold(&mut self, m: &Measurement) {
        let arms = self.last_sp.unwrap_or(m.arms);
        let mut pid = GeometricPid::new(self.setup.params, PidGains::default());
        pid.reset();
        self.active = Active::Hold { pid, at: m.state.p, arms };
        self.mode = FlightMode::Hold;
        self.publish_status();
    }

    /// Applies a mode change from the ground station.
    async fn set_mode(&mut self, mode: FlightMode) -> Result<(), String> {
        let latest = self.latest.map(|l| l.1);
        let res = match (mode, latest) {
            (_, None) if mode != FlightMode::Idle => Err("no vehicle state yet".to_string()),
            (FlightMode::Mission, Some(m)) => {
                if self.mode == FlightMode::Mission {
                    return Err("the mission is already running".into());
                }
                let tun = *self.tun.borrow();
                let kind = if tun.force_pid { "pid".to_string() } else { self.setup.controller.clone() };
                let mut opts = self.setup.controller_opts.clone();
                if let Some(b) = tun.blend_method() {
                    opts.blend = b;
                }
                let controller =
                    crate::controllers::build(&kind, &self.setup.params, &opts).map_err(|e| e.to_string())?;
                let name = controller.name();
                let mut pilot =
                    Pilot::new(self.setup.params, self.setup.mission.reference, self.setup.plan.clone(), controller);
                pilot.reset();
                let steps = self.setup.mission.steps(&self.setup.params);
                self.active = Active::Mission { pilot, t0: m.t, steps };
                self.mode = FlightMode::Mission;
                self.last_sp = None;
                self.report.log.clear();
                let text =
                    format!("mission {} started: {name}, {:.1}s", self.setup.mission.name, self.setup.mission.duration);
                self.say(MavSeverity::MAV_SEVERITY_INFO, text).await;
                Ok(())
            }
            (FlightMode::Hold, Some(m)) => {
                if self.mode == FlightMode::Idle {
                    return Err("not flying".into());
                }
                self.enter_hold(&m).await;
                self.say(MavSeverity::MAV_SEVERITY_WARNING, "abort: PID hover at the current position".into()).await;
                Ok(())
            }
            (FlightMode::Land, Some(m)) => {
                if self.mode == FlightMode::Idle {
                    return Err("not flying".into());
                }
                let arms = self.last_sp.unwrap_or(m.arms);
                self.active = Active::Land {
                    pid: GeometricPid::new(self.setup.params, PidGains::default()),
                    from: m.state.p,
                    t0: m.t,
                    arms,
                };
                self.mode = FlightMode::Land;
                self.say(MavSeverity::MAV_SEVERITY_WARNING, "abort: PID descent, then motors off".into()).await;
                Ok(())
            }
            (FlightMode::Idle, _) => {
                if self.mode != FlightMode::Idle {
                    return Err("cannot idle in flight; use NAV_LAND".into());
                }
                Ok(())
            }
            (_, None) => unreachable!("handled above"),
        };
        self.publish_status();
        if res.is_ok() {
            // Lockstep: the vehicle is waiting on the state we hold; answer it now.
            if self.setup.lockstep && self.mode != FlightMode::Idle {
                if let Some((w, m, _)) = self.latest {
                    if self.sent_for.is_none_or(|s| s.0 != w.time_usec || !s.2) {
                        self.tick(w, m).await;
                    }
                }
            }
        }
        res
    }
}

/// Every control is finite, rotors in [0, 1] and arms in [-1, 1] (MAVLINK.md).
pub fn controls_in_range(c: &[f32; 8]) -> bool {
    c[..4].iter().all(|x| x.is_finite() && (0.0..=1.0).contains(x))
        && c[4..].iter().all(|x| x.is_finite() && (-1.0..=1.0).contains(x))
}

/// The 1-based number of the channel whose slot the mission's reference enters first after
/// time `t` (looking 10 s ahead in 0.02 s steps), if any.
fn next_channel(mission: &Mission, t: f64) -> Option<usize> {
    (0..500)
        .map(|k| t + 0.02 * k as f64)
        .find_map(|tk| {
            let p = mission.reference.sample(tk).p;
            mission.channels.iter().position(|c| {
                (p.x - c.center[0]).abs() <= c.length / 2.0 && (p.z - c.center[2]).abs() <= c.height / 2.0
            })
        })
        .map(|i| i + 1)
}
