//! The simulated vehicle on MAVLink (MAVLINK.md): the thin async shell around the pure
//! `ccdrl_sitl::node::VehicleNode`. It owns the socket and the wall clock: it publishes the
//! node's measured state (the controller's stream, every control step), decodes
//! HIL_ACTUATOR_CONTROLS for it, serves the SITL parameters, and sends the node's STATUSTEXTs
//! and the HEARTBEAT. What a ground station needs besides (its stream set at PX4 rates, the
//! mission protocol with the channels as a geofence, commands, the FTP NAK) is
//! [`crate::vehicle_gcs`].
//!
//! Lockstep (default): the node steps exactly when the command for the current state's time
//! stamp arrives; while waiting the shell republishes the current state every `resend`
//! (recovering from a lost datagram). Real time: the shell advances the node on a
//! `rt_period` timer; a wall-clock gap longer than `max_gap` (the process was paused) is not
//! integrated.
//!
//! The vehicle's clock (MAVLINK.md "Time"): the vehicle node's time (simulated in lockstep; in
//! real time it runs with the wall clock while the vehicle flies), plus `clock_offset_us`. Every stamp it sends is on
//! that clock: ODOMETRY (and LOCAL_POSITION_NED, ATTITUDE_QUATERNION) the time the state estimate
//! was taken, ACTUATOR_OUTPUT_STATUS the time the feedback was, and a TIMESYNC request (tc1 = 0,
//! ts1 = now) just before each ODOMETRY. It answers TIMESYNC requests as PX4 does (tc1 = its
//! clock, ts1 echoed).
use std::future::Future;
use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use ccdrl_sitl::metrics::FlightReport;
use ccdrl_sitl::mission::Mission;
use ccdrl_sitl::node::{NodeConfig, NodeOut, Phase, Sample, VehicleNode};
use ccdrl_sitl::scenario::Scenario;
use ccdrl_sitl::sensor::Sensor;
use ccdrl_sitl::stepper::Stepper;
use ccdrl_sitl::{command_wire, wire, State, VehicleParams};
use mavlink::dialects::common::*;
use tokio::net::UdpSocket;
use tokio::time::Instant;

use crate::link::{Link, PeerMode, RxFrame, StatsSnapshot, MAX_DATAGRAM};
use crate::messages::{self, statustext, FLIGHT_OVER};
use crate::param_protocol::{ParamDef, ParamId, ParamReply, ParamTable};
use crate::telemetry;
pub use crate::vehicle_gcs::FenceCheck;
use crate::vehicle_gcs::{Act, GcsSide};

/// MAVLink identity of the vehicle.
pub const VEHICLE_ID: (u8, u8) = (1, 1);
/// The companion's component id.
pub const COMPANION_COMP: u8 = 191;

/// The SITL's parameters, indexing [`SITL_PARAMS`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SitlParam {
    /// SIM_LOCKSTEP.
    Lockstep,
    /// SIM_FS_TMO.
    FsTimeout,
    /// SIM_FS_DESC.
    FsDescent,
}

impl ParamId for SitlParam {
    fn defs() -> &'static [ParamDef] {
        SITL_PARAMS
    }
    fn index(self) -> usize {
        self as usize
    }
}

/// The SITL's parameters (read over the parameter protocol), in [`SitlParam`] order.
pub static SITL_PARAMS: &[ParamDef] = &[
    ParamDef {
        id: "SIM_LOCKSTEP",
        default: 1.0,
        min: 0.0,
        max: 1.0,
        integer: true,
        unit: "",
        doc: "1 = lockstep, 0 = real time (set at start)",
        key: None,
    },
    ParamDef {
        id: "SIM_FS_TMO",
        default: 0.5,
        min: 0.1,
        max: 5.0,
        integer: false,
        unit: "s",
        doc: "real-time failsafe after this long without commands",
        key: None,
    },
    ParamDef {
        id: "SIM_FS_DESC",
        default: ccdrl_sitl::recovery::LAND_RATE as f32,
        min: 0.1,
        max: 0.5,
        integer: false,
        unit: "m/s",
        doc: "failsafe descent rate (at most the 0.5 m/s landing limit)",
        key: None,
    },
];

/// How the SITL runs.
#[derive(Debug, Clone)]
pub struct SitlConfig {
    /// The flight: plant, course (mission reference, channels, ground) and wind.
    pub stepper: Stepper,
    /// What the companion measures (noise, latency) of the plant.
    pub sensor: Sensor,
    /// The node's settings (lockstep, failsafe timings, recording).
    pub node: NodeConfig,
    /// Lockstep: republish the current state this often while waiting for its command.
    pub resend: Duration,
    /// Real time: physics and state publication period.
    pub rt_period: Duration,
    /// Real time: a wall-clock gap longer than this is treated as a pause and not integrated.
    pub max_gap: Duration,
    /// Where the companion is (None: reply to whoever sends).
    pub companion: Option<SocketAddr>,
    /// The local frame's geodetic origin (the mission's `home`).
    pub home: ccdrl_sitl::mission::Home,
    /// A check of uploaded fences beyond the vehicle's own (the companion's scheduler).
    pub fence_check: Option<FenceCheck>,
    /// The vehicle's clock runs this far ahead of its time base, µs (for TIMESYNC tests).
    pub clock_offset_us: u64,
}

impl SitlConfig {
    /// `mission` under `scenario` with the nominal profile `nominal` (the plant is perturbed
    /// from it as the scenario says), by the one start rule.
    pub fn new(mission: &Mission, nominal: &VehicleParams, scenario: &Scenario) -> Self {
        let plant = scenario.plant_params(nominal);
        SitlConfig {
            stepper: Stepper::for_mission(mission, &plant, scenario),
            sensor: Sensor::new(scenario.sensor, scenario.seed),
            node: NodeConfig::default(),
            resend: Duration::from_millis(100),
            rt_period: Duration::from_millis(10),
            max_gap: Duration::from_millis(100),
            companion: None,
            home: mission.home,
            fence_check: None,
            clock_offset_us: 0,
        }
    }
}

/// What the SITL saw, returned when it shuts down.
#[derive(Debug, Clone)]
pub struct SitlReport {
    /// Flight metrics (the same stepper and recorder as the in-process flight).
    pub report: FlightReport,
    /// Per-interval trajectory (lockstep) when recording.
    pub trajectory: Vec<Sample>,
    /// The vehicle at the end.
    pub final_state: State,
    /// Link counters.
    pub stats: StatsSnapshot,
    /// Actuator commands refused (NaN, out of range).
    pub rejected_commands: u64,
    /// Failsafe entries.
    pub failsafes: u32,
    /// Control intervals stepped.
    pub steps: usize,
    /// Every STATUSTEXT sent.
    pub events: Vec<String>,
}

struct Shell {
    cfg: SitlConfig,
    link: Arc<Link>,
    node: VehicleNode,
    gcs: GcsSide,
    params: ParamTable<SitlParam>,
    epoch: Instant,
    last_pub: Instant,
}

/// Runs the SITL on `sock` until `shutdown` resolves.
pub async fn run_sitl(cfg: SitlConfig, sock: UdpSocket, shutdown: impl Future<Output = ()>) -> SitlReport {
    let mode = cfg.companion.map_or(PeerMode::Learn, PeerMode::Fixed);
    let link = Link::new("sitl", sock, mode, VEHICLE_ID, None, None);
    let mut params = ParamTable::<SitlParam>::new();
    let _ = params.set(SitlParam::Lockstep, if cfg.node.lockstep { 1.0 } else { 0.0 });
    let _ = params.set(SitlParam::FsTimeout, cfg.node.failsafe_timeout as f32);
    let _ = params.set(SitlParam::FsDescent, cfg.node.failsafe_descent as f32);
    let mut sensor = cfg.sensor.clone();
    if !cfg.node.lockstep {
        let dt = cfg.stepper.vehicle.params.control_dt;
        sensor = sensor.sampled((dt / cfg.rt_period.as_secs_f64()).round() as usize);
    }
    let node = VehicleNode::new(cfg.node, cfg.stepper.clone(), sensor);
    let now = Instant::now();
    let gcs = GcsSide::new(cfg.home, cfg.fence_check.clone(), &node, 0.0);
    let mut s = Shell { cfg, link, node, gcs, params, epoch: now, last_pub: now - Duration::from_secs(10) };
    s.run(shutdown).await;
    let (rejected_commands, failsafes) = s.node.counters();
    let (report, final_state, steps) = (s.node.report(), s.node.vehicle().state, s.node.steps());
    let stats = s.link.stats.snapshot();
    let (trajectory, events) = s.node.into_records();
    SitlReport { report, trajectory, final_state, stats, rejected_commands, failsafes, steps, events }
}

impl Shell {
    fn secs(&self, at: Instant) -> f64 {
        at.saturating_duration_since(self.epoch).as_secs_f64()
    }

    async fn run(&mut self, shutdown: impl Future<Output = ()>) {
        tokio::pin!(shutdown);
        let mut buf = Box::new([0u8; MAX_DATAGRAM]);
        let mut frames = Vec::with_capacity(8);
        let lockstep = self.cfg.node.lockstep;
        let tick = if lockstep { Duration::from_millis(20) } else { self.cfg.rt_period };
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
                    let acts = self.gcs.tick(self.secs(now));
                    self.act(acts).await;
                    if lockstep {
                        let outs = self.node.on_lockstep_watch(self.secs(now));
                        self.carry_out(outs).await;
                        if now.duration_since(self.last_pub) >= self.cfg.resend {
                            self.publish().await;
                        } else {
                            self.emit_gcs().await;
                        }
                    } else {
                        let gap = now.duration_since(last_phys);
                        last_phys = now;
                        let stalled = gap > self.cfg.max_gap;
                        let dt = if stalled { self.cfg.rt_period } else { gap };
                        let outs = self.node.on_realtime(self.secs(now), dt.as_secs_f64(), stalled);
                        self.carry_out(outs).await;
                        self.publish().await;
                    }
                }
            }
        }
    }

    async fn carry_out(&mut self, outs: Vec<NodeOut>) {
        for o in outs {
            match o {
                NodeOut::Say(sev, text) => {
                    tracing::debug!(target: "sitl", "{text}");
                    self.link.send(&statustext(crate::messages::mav_severity(sev), &text)).await;
                }
                NodeOut::Publish => self.publish().await,
                NodeOut::Heartbeat => self.heartbeat().await,
            }
        }
    }

    fn status(&self) -> MavState {
        match self.node.phase() {
            Phase::Idle => MavState::MAV_STATE_STANDBY,
            Phase::Over if self.node.report().end.is_crash() => MavState::MAV_STATE_CRITICAL,
            Phase::Over => MavState::MAV_STATE_STANDBY,
            Phase::Flying => MavState::MAV_STATE_ACTIVE,
            Phase::Failsafe { .. } => MavState::MAV_STATE_CRITICAL,
        }
    }

    async fn heartbeat(&mut self) {
        let mut custom = match self.node.phase() {
            Phase::Failsafe { .. } => 2,
            _ => u32::from(!self.cfg.node.lockstep),
        };
        if self.node.over() {
            custom |= FLIGHT_OVER;
        }
        self.link.send(&messages::heartbeat(true, self.node.armed(), self.status(), custom)).await;
    }

    async fn housekeeping(&mut self) {
        self.heartbeat().await;
    }

    /// The vehicle's clock now, µs (see the module docs): the node's time in both modes. (A wall
    /// clock that runs on while the vehicle is idle put the companion's mission time up to a
    /// control tick behind the vehicle's in real time, and cost cc-DRL 4 reward on paper_asym
    /// in `ccdrl demo --realtime`, 181.88 -> 177.76, until the companion uses TIMESYNC.)
    fn clock_us(&self) -> u64 {
        wire::time_to_usec(self.node.measurement().t).saturating_add(self.cfg.clock_offset_us)
    }

    async fn publish(&mut self) {
        self.last_pub = Instant::now();
        let w = wire::encode_state(&self.node.measurement()).rebased(self.clock_us());
        // ODOMETRY last: it completes the state for the companion, after the clock it was sent at.
        self.link.send(&telemetry::actuator_status(&w)).await;
        self.link.send(&telemetry::local_position(&w)).await;
        self.link.send(&telemetry::attitude(&w)).await;
        self.link.send(&telemetry::timesync_request(w.time_usec)).await;
        self.link.send(&telemetry::odometry(&w)).await;
        // Then the ground station's messages that fell due (after the controller's state).
        self.emit_gcs().await;
    }

    async fn emit_gcs(&mut self) {
        let errors = self.link.stats.snapshot().bad_datagrams + self.node.counters().0;
        let now = self.secs(Instant::now());
        for m in self.gcs.emit(&self.node, now, errors) {
            self.link.send(&m).await;
        }
    }

    async fn act(&mut self, acts: Vec<Act>) {
        for a in acts {
            match a {
                Act::Msg(m) => {
                    self.link.send(&m).await;
                }
                Act::Raw(id, crc, p) => {
                    self.link.send_payload(id, crc, &p).await;
                }
                Act::Say(sev, text) => {
                    tracing::info!(target: "sitl", "{text}");
                    self.link.send(&statustext(sev, &text)).await;
                }
            }
        }
    }

    async fn on_frame(&mut self, f: RxFrame) {
        let Ok(msg) = &f.msg else { return };
        match msg {
            MavMessage::HIL_ACTUATOR_CONTROLS(c) => {
                let armed = c.mode.contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED);
                let cmd = command_wire::decode_command(&c.controls[..8], &self.node.vehicle().params);
                let now = self.secs(Instant::now());
                let t_us = c.time_usec.saturating_sub(self.cfg.clock_offset_us);
                let outs = self.node.on_controls(armed, t_us, cmd, now);
                self.carry_out(outs).await;
            }
            MavMessage::TIMESYNC(t) => {
                let now_ns = (self.clock_us() as i64).saturating_mul(1000);
                if let Some(reply) = telemetry::timesync_reply(t, now_ns) {
                    self.link.send(&reply).await;
                }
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
                        let c = self.node.config_mut();
                        c.failsafe_timeout = self.params.get(SitlParam::FsTimeout) as f64;
                        c.failsafe_descent = self.params.get(SitlParam::FsDescent) as f64;
                        self.link.send(&self.params.value_msg(i)).await;
                    }
                    ParamReply::Refused { index, error } => {
                        if let Some(i) = index {
                            self.link.send(&self.params.value_msg(i)).await;
                        }
                        self.link.send(&statustext(MavSeverity::MAV_SEVERITY_WARNING, &error.to_string())).await;
                    }
                }
            }
            _ => {
                let now = self.secs(Instant::now());
                let acts = self.gcs.on_frame(&f, &mut self.node, now);
                self.act(acts).await;
            }
        }
    }
}
