//! The simulated vehicle on MAVLink (MAVLINK.md): publishes state, applies
//! HIL_ACTUATOR_CONTROLS, reports world events as STATUSTEXT and, in real time, flies its
//! own failsafe (level hover, then descent) when commands stop.
//!
//! Lockstep (default): the vehicle advances one control interval exactly when the command
//! for the current state's timestamp arrives, so a flight is deterministic and runs as fast
//! as the CPU allows. While waiting it republishes the current state every
//! `resend` (recovering from a lost datagram). Real time: physics follows the wall clock
//! with the last command held; a gap longer than `max_gap` (the process was paused) is not
//! integrated.
use std::future::Future;
use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use mavlink::dialects::common::*;
use nalgebra::Vector3;
use tokio::net::UdpSocket;
use tokio::time::Instant;

use crate::link::{Link, PeerMode, RxFrame, StatsSnapshot, MAX_DATAGRAM};
use crate::messages::{self, statustext};
use crate::params::{ParamDef, ParamReply, ParamTable};
use crate::telemetry;
use ccdrl_sitl::controller::{Controller, Measurement};
use ccdrl_sitl::metrics::{FlightReport, MetricsRecorder, WorldEvent};
use ccdrl_sitl::mission::Mission;
use ccdrl_sitl::observation::observe;
use ccdrl_sitl::pid::{GeometricPid, PidGains};
use ccdrl_sitl::reward::RewardParams;
use ccdrl_sitl::trajectory::RefPoint;
use ccdrl_sitl::world::Footprint;
use ccdrl_sitl::{wire, Command, State, Vehicle};

/// MAVLink identity of the vehicle.
pub const VEHICLE_ID: (u8, u8) = (1, 1);
/// The companion's component id.
pub const COMPANION_COMP: u8 = 191;

/// The SITL's parameters (read over the parameter protocol).
pub static SITL_PARAMS: &[ParamDef] = &[
    ParamDef {
        id: "SIM_LOCKSTEP",
        default: 1.0,
        min: 0.0,
        max: 1.0,
        integer: true,
        unit: "",
        doc: "1 = lockstep, 0 = real time (set at start)",
    },
    ParamDef {
        id: "SIM_FS_TMO",
        default: 0.5,
        min: 0.1,
        max: 5.0,
        integer: false,
        unit: "s",
        doc: "real-time failsafe after this long without commands",
    },
    ParamDef {
        id: "SIM_FS_DESC",
        default: 0.5,
        min: 0.1,
        max: 2.0,
        integer: false,
        unit: "m/s",
        doc: "failsafe descent rate",
    },
];

/// How the SITL runs.
#[derive(Debug, Clone)]
pub struct SitlConfig {
    /// The mission whose world (channels) and reference score the flight.
    pub mission: Mission,
    /// The vehicle at the start (see `ccdrl::flight::run::start_vehicle`).
    pub vehicle: Vehicle,
    /// Lockstep (true) or real time.
    pub lockstep: bool,
    /// Real time: failsafe after this long without a command, s (MAVLINK.md: 0.5).
    pub failsafe_timeout: f64,
    /// Failsafe: hover this long before descending, s.
    pub failsafe_hover: f64,
    /// Failsafe: descent rate, m/s.
    pub failsafe_descent: f64,
    /// Failsafe: descend this far, then cut the motors (landed), m.
    pub failsafe_drop: f64,
    /// Lockstep: republish the current state this often while waiting for its command.
    pub resend: Duration,
    /// Real time: physics and state publication period.
    pub rt_period: Duration,
    /// Real time: a wall-clock gap longer than this is treated as a pause and not integrated.
    pub max_gap: Duration,
    /// Where the companion is (None: reply to whoever sends).
    pub companion: Option<SocketAddr>,
    /// Keep the vehicle trajectory in the report.
    pub record: bool,
}

impl SitlConfig {
    /// Defaults for `mission` flown from `vehicle`.
    pub fn new(mission: Mission, vehicle: Vehicle) -> Self {
        SitlConfig {
            mission,
            vehicle,
            lockstep: true,
            failsafe_timeout: 0.5,
            failsafe_hover: 1.0,
            failsafe_descent: 0.5,
            failsafe_drop: 2.0,
            resend: Duration::from_millis(100),
            rt_period: Duration::from_millis(10),
            max_gap: Duration::from_millis(100),
            companion: None,
            record: true,
        }
    }
}

/// One control interval as the vehicle flew it.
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
    /// The interval's reward (eq. 20b), as the in-process flight scores it.
    pub reward: f64,
}

/// What the SITL saw, returned when it shuts down.
#[derive(Debug, Clone)]
pub struct SitlReport {
    /// Flight metrics over the commanded intervals (same recorder as the in-process flight).
    pub report: FlightReport,
    /// Per-interval trajectory (lockstep) when `record` is on.
    pub trajectory: Vec<Sample>,
    /// The vehicle at the end.
    pub final_state: State,
    /// Link counters.
    pub stats: StatsSnapshot,
    /// Actuator commands refused (NaN, out of range).
    pub rejected_commands: u64,
    /// Failsafe entries.
    pub failsafes: u32,
    /// Control intervals stepped (lockstep).
    pub steps: usize,
    /// Every STATUSTEXT sent.
    pub events: Vec<String>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    /// Not armed: physics frozen (on the stand).
    Idle,
    /// Armed and following commands.
    Flying,
    /// Real time: own failsafe since `since` (wall) from `from` (position).
    Failsafe { since: Instant, from: Vector3<f64> },
    /// Failsafe completed: motors cut.
    Landed,
}

struct Sitl {
    cfg: SitlConfig,
    link: Arc<Link>,
    v: Vehicle,
    rec: MetricsRecorder,
    params: ParamTable,
    phase: Phase,
    k: usize,
    cmd: Command,
    last_cmd: Instant,
    crashed: bool,
    rejected: u64,
    failsafes: u32,
    traj: Vec<Sample>,
    events: Vec<String>,
    pid: GeometricPid,
    stalled_reported: bool,
    fs_next: f64,
    last_pub: Instant,
}

/// Runs the SITL on `sock` until `shutdown` resolves.
pub async fn run_sitl(cfg: SitlConfig, sock: UdpSocket, shutdown: impl Future<Output = ()>) -> SitlReport {
    let mode = cfg.companion.map_or(PeerMode::Learn, PeerMode::Fixed);
    let link = Link::new("sitl", sock, mode, VEHICLE_ID, None, None);
    let p = cfg.vehicle.params;
    let fp = Footprint { r_prop: p.r_prop, hub_radius: p.hub_radius };
    let mut params = ParamTable::new(SITL_PARAMS);
    let _ = params.set("SIM_LOCKSTEP", if cfg.lockstep { 1.0 } else { 0.0 });
    let _ = params.set("SIM_FS_TMO", cfg.failsafe_timeout as f32);
    let _ = params.set("SIM_FS_DESC", cfg.failsafe_descent as f32);
    let v = cfg.vehicle.clone();
    let hover = ccdrl_sitl::hover_speeds(&p, &v.arms);
    let mut s = Sitl {
        rec: MetricsRecorder::new(RewardParams::default(), cfg.mission.world(), fp, v.t),
        cmd: Command { rotors: hover, arm_setpoints: v.arms },
        pid: GeometricPid::new(p, PidGains::default()),
        traj: Vec::new(),
        cfg,
        link,
        v,
        params,
        phase: Phase::Idle,
        k: 0,
        last_cmd: Instant::now(),
        crashed: false,
        rejected: 0,
        failsafes: 0,
        events: Vec::new(),
        stalled_reported: false,
        fs_next: 0.0,
        last_pub: Instant::now() - Duration::from_secs(10),
    };
    s.run(shutdown).await;
    SitlReport {
        report: s.rec.report(),
        trajectory: s.traj,
        final_state: s.v.state,
        stats: s.link.stats.snapshot(),
        rejected_commands: s.rejected,
        failsafes: s.failsafes,
        steps: s.k,
        events: s.events,
    }
}

impl Sitl {
    async fn run(&mut self, shutdown: impl Future<Output = ()>) {
        tokio::pin!(shutdown);
        let mut buf = Box::new([0u8; MAX_DATAGRAM]);
        let mut frames = Vec::with_capacity(8);
        let tick = if self.cfg.lockstep { Duration::from_millis(20) } else { self.cfg.rt_period };
        let mut timer = tokio::time::interval(tick);
        timer.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        let mut last_hb = Instant::now() - Duration::from_secs(10);
        let mut last_phys = Instant::now();
        loop {
            let link = self.link.clone();
            tokio::select! {
                _ = &mut shutdown => break,
                _ = link.recv(&mut buf, &mut frames) => {
                    for f in frames.drain(..) {
                        self.on_frame(f).await;
                    }
                }
                now = timer.tick() => {
                    if now.duration_since(last_hb) >= Duration::from_secs(1) {
                        last_hb = now;
                        self.housekeeping().await;
                    }
                    if self.cfg.lockstep {
                        self.lockstep_watch(now).await;
                        if now.duration_since(self.last_pub) >= self.cfg.resend {
                            self.publish().await;
                        }
                    } else {
                        let gap = now.duration_since(last_phys);
                        last_phys = now;
                        self.realtime_step(now, gap).await;
                        self.publish().await;
                    }
                }
            }
        }
    }

    fn status(&self) -> MavState {
        match self.phase {
            Phase::Idle | Phase::Landed => MavState::MAV_STATE_STANDBY,
            Phase::Flying if self.crashed => MavState::MAV_STATE_CRITICAL,
            Phase::Flying => MavState::MAV_STATE_ACTIVE,
            Phase::Failsafe { .. } => MavState::MAV_STATE_CRITICAL,
        }
    }

    async fn housekeeping(&mut self) {
        let armed = matches!(self.phase, Phase::Flying | Phase::Failsafe { .. });
        let custom = match self.phase {
            Phase::Failsafe { .. } => 2,
            _ => u32::from(!self.cfg.lockstep),
        };
        self.link.send(&messages::heartbeat(true, armed, self.status(), custom)).await;
        let st = self.link.stats.snapshot();
        self.link.send(&messages::sys_status(st.bad_datagrams + self.rejected, 0, !self.crashed)).await;
    }

    async fn say(&mut self, severity: MavSeverity, text: String) {
        tracing::debug!(target: "sitl", "{text}");
        self.link.send(&statustext(severity, &text)).await;
        self.events.push(text);
    }

    fn measurement(&self) -> Measurement {
        let t = if self.cfg.lockstep { self.k as f64 * self.v.params.control_dt } else { self.v.t };
        Measurement { t, state: self.v.state, arms: self.v.arms, rotors: self.v.rotors }
    }

    async fn publish(&mut self) {
        self.last_pub = Instant::now();
        let w = wire::encode_state(&self.measurement());
        // ODOMETRY last: it completes the state for the companion.
        self.link.send(&telemetry::actuator_status(&w)).await;
        self.link.send(&telemetry::local_position(&w)).await;
        self.link.send(&telemetry::attitude(&w)).await;
        self.link.send(&telemetry::odometry(&w)).await;
    }

    async fn on_frame(&mut self, f: RxFrame) {
        let Ok(msg) = &f.msg else { return };
        match msg {
            MavMessage::HIL_ACTUATOR_CONTROLS(c) => self.on_controls(c).await,
            MavMessage::COMMAND_LONG(c) if c.target_component == VEHICLE_ID.1 && c.target_system == VEHICLE_ID.0 => {
                let ok = c.command == MavCmd::MAV_CMD_REQUEST_MESSAGE && c.param1 == 148.0;
                if ok {
                    self.link.send(&messages::autopilot_version(0x5349_544c)).await;
                }
                let r = if ok { MavResult::MAV_RESULT_ACCEPTED } else { MavResult::MAV_RESULT_UNSUPPORTED };
                self.link.send(&messages::command_ack(c.command, r)).await;
            }
            m @ (MavMessage::PARAM_REQUEST_LIST(_) | MavMessage::PARAM_REQUEST_READ(_) | MavMessage::PARAM_SET(_)) => {
                match self.params.handle(m, VEHICLE_ID) {
                    ParamReply::None => {}
                    ParamReply::All => {
                        for i in 0..self.params.len() {
                            self.link.send(&self.params.value_msg(i)).await;
                        }
                    }
                    ParamReply::One(i) | ParamReply::Changed(i) => {
                        self.apply_params();
                        self.link.send(&self.params.value_msg(i)).await;
                    }
                    ParamReply::Refused { index, error } => {
                        if let Some(i) = index {
                            self.link.send(&self.params.value_msg(i)).await;
                        }
                        self.say(MavSeverity::MAV_SEVERITY_WARNING, error.to_string()).await;
                    }
                }
            }
            _ => {}
        }
    }

    fn apply_params(&mut self) {
        self.cfg.failsafe_timeout = self.params.get("SIM_FS_TMO") as f64;
        self.cfg.failsafe_descent = self.params.get("SIM_FS_DESC") as f64;
    }

    async fn on_controls(&mut self, c: &HIL_ACTUATOR_CONTROLS_DATA) {
        let armed = c.mode.contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED);
        if !armed {
            if matches!(self.phase, Phase::Flying) {
                self.phase = Phase::Idle;
                self.say(MavSeverity::MAV_SEVERITY_INFO, "disarmed by the companion".into()).await;
                self.publish().await;
            }
            return;
        }
        let Some(cmd) = wire::decode_command(&c.controls[..8], &self.v.params) else {
            self.rejected += 1;
            if self.rejected.is_power_of_two() {
                let text = format!("refused bad actuator command ({} so far)", self.rejected);
                self.say(MavSeverity::MAV_SEVERITY_WARNING, text).await;
            }
            return;
        };
        self.last_cmd = Instant::now();
        match self.phase {
            Phase::Idle | Phase::Landed => {
                self.phase = Phase::Flying;
                self.say(MavSeverity::MAV_SEVERITY_INFO, "armed: following actuator commands".into()).await;
            }
            Phase::Failsafe { .. } => {
                self.phase = Phase::Flying;
                self.say(MavSeverity::MAV_SEVERITY_NOTICE, "failsafe cleared: actuator commands resumed".into()).await;
            }
            Phase::Flying => {}
        }
        if self.stalled_reported {
            self.stalled_reported = false;
        }
        self.cmd = cmd;
        if self.cfg.lockstep {
            let now = wire::encode_state(&self.measurement()).time_usec;
            if c.time_usec != now {
                return; // a late duplicate of an earlier step
            }
            self.step_interval().await;
            self.publish().await;
        }
    }

    /// One control interval with the current command, scored like the in-process flight.
    async fn step_interval(&mut self) {
        let m = self.measurement();
        if self.cfg.record {
            self.traj.push(Sample { t: m.t, state: m.state, arms: m.arms, cmd: self.cmd, reward: f64::NAN });
        }
        let mut evs: [Option<WorldEvent>; 8] = [None; 8];
        let mut n = 0;
        let rec = &mut self.rec;
        self.v.step_with(&self.cmd, |veh| {
            if let Some(e) = rec.physics_step(veh) {
                if n < evs.len() {
                    evs[n] = Some(e);
                    n += 1;
                }
            }
        });
        self.k += 1;
        let p = self.v.params;
        let steps = self.cfg.mission.steps(&p);
        let t1 = self.k as f64 * p.control_dt;
        let obs = observe(&self.v.state, &self.cfg.mission.reference.sample(t1));
        let (reward, crash) = self.rec.control_step(&obs, &self.cmd.rotors, self.k == steps);
        if let Some(s) = self.traj.last_mut().filter(|_| self.cfg.record) {
            s.reward = reward;
        }
        for e in evs.into_iter().flatten() {
            self.world_event(e).await;
        }
        if crash && !self.crashed {
            self.crashed = true;
            let e = (obs[0] * obs[0] + obs[1] * obs[1] + obs[2] * obs[2]).sqrt();
            self.say(MavSeverity::MAV_SEVERITY_CRITICAL, format!("crash: {e:.2} m off the reference at t={t1:.1}s"))
                .await;
        }
    }

    async fn lockstep_watch(&mut self, now: Instant) {
        if matches!(self.phase, Phase::Flying)
            && !self.stalled_reported
            && now.duration_since(self.last_cmd).as_secs_f64() > self.cfg.failsafe_timeout
        {
            self.stalled_reported = true;
            let text = format!(
                "lockstep: no command for {:.1}s, holding t={:.1}s",
                self.cfg.failsafe_timeout,
                self.measurement().t
            );
            self.say(MavSeverity::MAV_SEVERITY_WARNING, text).await;
        }
    }

    async fn realtime_step(&mut self, now: Instant, gap: Duration) {
        let mut dt = gap.as_secs_f64();
        if gap > self.cfg.max_gap {
            if !matches!(self.phase, Phase::Idle | Phase::Landed) {
                let text = format!("sim stalled {dt:.2}s: the gap is not simulated");
                self.say(MavSeverity::MAV_SEVERITY_WARNING, text).await;
            }
            dt = self.cfg.rt_period.as_secs_f64();
        }
        match self.phase {
            Phase::Idle | Phase::Landed => return,
            Phase::Flying => {
                if now.duration_since(self.last_cmd).as_secs_f64() > self.cfg.failsafe_timeout {
                    self.failsafes += 1;
                    self.phase = Phase::Failsafe { since: now, from: self.v.state.p };
                    self.pid.reset();
                    self.fs_next = self.v.t;
                    let text = format!("failsafe: no command for {:.1}s, hover+descend", self.cfg.failsafe_timeout);
                    self.say(MavSeverity::MAV_SEVERITY_CRITICAL, text).await;
                }
            }
            Phase::Failsafe { since, from } => {
                let t = now.duration_since(since).as_secs_f64();
                let fall =
                    ((t - self.cfg.failsafe_hover).max(0.0) * self.cfg.failsafe_descent).min(self.cfg.failsafe_drop);
                if fall >= self.cfg.failsafe_drop {
                    self.phase = Phase::Landed;
                    self.say(MavSeverity::MAV_SEVERITY_CRITICAL, "failsafe: descent complete, motors off".into()).await;
                    return;
                }
                let descending = t > self.cfg.failsafe_hover;
                let r = RefPoint {
                    p: from - Vector3::new(0.0, 0.0, fall),
                    v: Vector3::new(0.0, 0.0, if descending { -self.cfg.failsafe_descent } else { 0.0 }),
                    a: Vector3::zeros(),
                };
                // The PID is tuned for the 0.1 s control interval: tick it at that rate.
                if self.v.t >= self.fs_next {
                    self.fs_next = self.v.t + self.v.params.control_dt;
                    let m = self.measurement();
                    self.cmd = Command { rotors: self.pid.update(&m, &r), arm_setpoints: self.v.arms };
                }
            }
        }
        self.v.advance(&self.cmd, dt);
        if let Some(e) = self.rec.physics_step(&self.v) {
            self.world_event(e).await;
        }
    }

    async fn world_event(&mut self, e: WorldEvent) {
        let t = self.v.t;
        let (sev, text) = match e {
            WorldEvent::Collision => {
                (MavSeverity::MAV_SEVERITY_CRITICAL, format!("collision with a channel wall at t={t:.1}s"))
            }
            WorldEvent::Passed(i) => (MavSeverity::MAV_SEVERITY_INFO, format!("passed channel {} at t={t:.1}s", i + 1)),
        };
        self.say(sev, text).await;
    }
}
