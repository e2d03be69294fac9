//! The control task: the async shell around the pure [`Autopilot`]. It feeds the autopilot the
//! vehicle's states (on every new state in lockstep, on a 0.1 s timer in real time), mode
//! requests and the vehicle's end-of-flight report, and carries out what it says: STATUSTEXT to
//! the ground station, HIL_ACTUATOR_CONTROLS to the vehicle. It also sends the companion's 1 Hz
//! HEARTBEAT, so a heartbeat means the control loop is alive (MAVLINK.md).
use std::sync::Arc;
use std::time::Duration;

use ccdrl_mav::command_msg;
use ccdrl_mav::link::Link;
use ccdrl_mav::messages::{mav_severity, statustext};
use ccdrl_sitl::timesync::ClockMap;
use ccdrl_sitl::wire::{self, WireState};
use mavlink::dialects::common::MavState;
use tokio::sync::{broadcast, mpsc, oneshot, watch};
use tokio::time::Instant;

use crate::autopilot::{Autopilot, FlightMode, Out, Status, Tunables};
pub use crate::autopilot::{ControlReport, ControlSetup, ControlStatus};
use crate::controller_cache::{ControllerCache, ControllerChoice};

/// A new vehicle state from the vehicle link.
#[derive(Debug, Clone, Copy)]
pub struct StateIn {
    /// The state as on the wire.
    pub wire: WireState,
    /// When it arrived.
    pub at: Instant,
}

/// What the vehicle link tells the control task besides states.
#[derive(Debug)]
pub enum VehicleReport {
    /// The vehicle's HEARTBEAT says its flight is over (touchdown, crash or end of its run).
    FlightOver(String),
    /// The vehicle's geofence changed: its channels, for the next MISSION_START; the answer is
    /// Ok or why the arms cannot be planned through them.
    Channels(Vec<ccdrl_sitl::world::Channel>, oneshot::Sender<Result<(), String>>),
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

/// The inputs of the control task.
pub struct ControlInputs {
    /// States from the vehicle link.
    pub states: mpsc::Receiver<StateIn>,
    /// Vehicle reports from the vehicle link.
    pub reports: mpsc::Receiver<VehicleReport>,
    /// Mode requests from the ops task.
    pub modes: mpsc::Receiver<ModeRequest>,
    /// Shutdown.
    pub shutdown: broadcast::Receiver<()>,
}

/// Where the control task hands each finished log row (the per-flight CSV).
pub type RowSink = Box<dyn FnMut(&crate::flight::LogRow) + Send>;

/// The task's state (one owner: this task).
pub struct Control {
    ap: Autopilot,
    /// The build cache; `None` only while a build runs on the blocking pool.
    cache: Option<ControllerCache>,
    choice: ControllerChoice,
    vehicle: Arc<Link>,
    gcs: Arc<Link>,
    tun: watch::Receiver<Tunables>,
    status: watch::Sender<ControlStatus>,
    epoch: Instant,
    rows: Option<(RowSink, usize)>,
    /// The converged TIMESYNC map from the vehicle link (real time), for the time `epoch` starts.
    clock: Option<watch::Receiver<Option<ClockMap>>>,
}

impl Control {
    /// A control task for `setup`, sending on the two links.
    pub fn new(
        setup: ControlSetup,
        choice: ControllerChoice,
        vehicle: Arc<Link>,
        gcs: Arc<Link>,
        tun: watch::Receiver<Tunables>,
        status: watch::Sender<ControlStatus>,
    ) -> Self {
        let cache = Some(ControllerCache::new(choice.clone(), setup.params));
        let ap = Autopilot::new(setup);
        Control { ap, cache, choice, vehicle, gcs, tun, status, epoch: Instant::now(), rows: None, clock: None }
    }

    /// Flies on the vehicle clock `clock` gives (the companion's TIMESYNC; MAVLINK.md "Time").
    pub fn with_clock(mut self, clock: watch::Receiver<Option<ClockMap>>) -> Self {
        self.clock = Some(clock);
        self
    }

    /// The companion clock's zero (TIMESYNC's local time counts from it).
    pub fn epoch(&self) -> Instant {
        self.epoch
    }

    /// Hands the autopilot the controller a mission start under `tun` flies, built on the
    /// blocking pool when it is not the one it holds (a start with an unchanged configuration
    /// loads nothing). The control task waits for it; states queue meanwhile.
    ///
    /// # Errors
    /// Why the controller cannot be built.
    async fn prepare(&mut self, tun: Tunables) -> Result<(), String> {
        let params = self.ap.setup().params;
        let mut cache = self.cache.take().unwrap_or_else(|| ControllerCache::new(self.choice.clone(), params));
        let held = self.ap.has_controller();
        let job = tokio::task::spawn_blocking(move || {
            let r = cache.fresh(&tun, held);
            (cache, r)
        });
        let (cache, built) = job.await.map_err(|e| format!("controller build failed: {e}"))?;
        self.cache = Some(cache);
        if let Some(c) = built? {
            self.ap.set_controller(c);
        }
        Ok(())
    }

    /// Hands every log row, once its reward is known (or the mission is over), to `sink`.
    pub fn with_rows(mut self, sink: RowSink) -> Self {
        self.rows = Some((sink, 0));
        self
    }

    fn forward_rows(&mut self) {
        let Some((sink, sent)) = &mut self.rows else { return };
        let log = self.ap.log();
        if log.len() < *sent {
            *sent = 0; // a new mission cleared the log
        }
        let last_done = self.ap.mode() == FlightMode::Idle || log.last().is_some_and(|r| !r.reward.is_nan());
        let ready = if last_done { log.len() } else { log.len().saturating_sub(1) };
        for r in &log[(*sent).min(ready)..ready] {
            sink(r);
        }
        *sent = (*sent).max(ready);
    }

    fn secs(&self, at: Instant) -> f64 {
        at.saturating_duration_since(self.epoch).as_secs_f64()
    }

    /// Runs until shutdown; returns the report.
    pub async fn run(mut self, mut inp: ControlInputs) -> ControlReport {
        let lockstep = self.ap.setup().lockstep;
        let mut hb = tokio::time::interval(Duration::from_secs(1));
        let mut ctl = tokio::time::interval(Duration::from_secs_f64(self.ap.setup().params.control_dt));
        ctl.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
        let mut watch = tokio::time::interval(Duration::from_millis(50));
        if self.ap.setup().autostart {
            // The mission starts on the first state: its controller must be there before it.
            let tun0 = *self.tun.borrow();
            if let Err(e) = self.prepare(tun0).await {
                tracing::warn!(target: "service", "controller: {e}");
            }
        }
        loop {
            let tun = *self.tun.borrow();
            let outs = tokio::select! {
                biased;
                _ = inp.shutdown.recv() => break,
                Some(s) = inp.states.recv() => {
                    let m = wire::decode_state(&s.wire);
                    let now = self.secs(s.at);
                    self.ap.on_state(m, s.wire.time_usec, now, &tun)
                }
                Some(r) = inp.modes.recv() => {
                    let ready = match r.mode {
                        FlightMode::Mission if self.ap.can_start() => self.prepare(tun).await,
                        _ => Ok(()),
                    };
                    let res = match ready {
                        Ok(()) => {
                            let (res, outs) = self.ap.set_mode(r.mode, &tun);
                            self.carry_out(outs).await;
                            res
                        }
                        Err(e) => Err(e),
                    };
                    let _ = r.reply.send(res);
                    Vec::new()
                }
                Some(r) = inp.reports.recv() => match r {
                    VehicleReport::FlightOver(what) => self.ap.on_vehicle_ended(&what),
                    VehicleReport::Channels(c, answer) => {
                        let res = self.ap.set_channels(c);
                        if let Err(e) = &res {
                            tracing::info!(target: "service", "fence not plannable: {e}");
                        }
                        let _ = answer.send(res);
                        Vec::new()
                    }
                },
                _ = hb.tick() => {
                    self.heartbeat().await;
                    Vec::new()
                }
                now = watch.tick() => self.ap.on_watch(self.secs(now), &tun),
                now = ctl.tick(), if !lockstep => {
                    if let Some(c) = self.clock.as_mut().filter(|c| c.has_changed().unwrap_or(false)) {
                        self.ap.set_clock(*c.borrow_and_update());
                    }
                    self.ap.on_timer(self.secs(now), &tun)
                }
            };
            self.carry_out(outs).await;
            self.forward_rows();
        }
        self.forward_rows();
        let (mut report, outs) = self.ap.finish();
        for o in outs {
            if let Out::Say(sev, text) = o {
                self.gcs.send(&statustext(mav_severity(sev), &text)).await;
            }
        }
        report.controller_builds = self.cache.as_ref().map_or(0, ControllerCache::builds);
        report
    }

    async fn carry_out(&mut self, outs: Vec<Out>) {
        if outs.is_empty() {
            return;
        }
        let lockstep = self.ap.setup().lockstep;
        for o in outs {
            match o {
                Out::Say(sev, text) => {
                    tracing::debug!(target: "service", "{text}");
                    self.gcs.send(&statustext(mav_severity(sev), &text)).await;
                }
                Out::Note(text) => tracing::info!(target: "service", "{text}"),
                Out::Actuate { t_us, controls, armed, .. } => {
                    let msg = command_msg::actuator_controls(t_us, &controls, armed, lockstep);
                    if self.vehicle.send(&msg).await {
                        self.ap.count_command();
                    }
                }
            }
        }
        let _ = self.status.send(self.ap.status());
    }

    async fn heartbeat(&mut self) {
        let hb = companion_heartbeat(&self.ap.status());
        self.vehicle.send(&hb).await;
        self.gcs.send(&hb).await;
        let _ = self.status.send(self.ap.status());
    }
}

/// The companion's HEARTBEAT for a control status: the periodic one (this task's) and the one
/// REQUEST_MESSAGE asks for (`super::commands`) are this one function of the same status.
pub fn companion_heartbeat(s: &crate::autopilot::ControlStatus) -> mavlink::dialects::common::MavMessage {
    let (armed, status, custom_mode) = s.heartbeat();
    ccdrl_mav::messages::heartbeat(false, armed, mav_state(status), custom_mode)
}

/// The MAV_STATE of the autopilot's [`Status`].
pub fn mav_state(s: Status) -> MavState {
    match s {
        Status::Standby => MavState::MAV_STATE_STANDBY,
        Status::Active => MavState::MAV_STATE_ACTIVE,
        Status::Critical => MavState::MAV_STATE_CRITICAL,
    }
}
