//! Flight metrics (MODEL.md "Flight metrics"); every flight report carries all of them.
use crate::observation::OBS_DIM;
use crate::reward::{RewardParams, StepKind};
use crate::vehicle::Vehicle;
use crate::world::{Footprint, PassCounter, World};
use serde::{Deserialize, Serialize};

/// The metrics of one flight.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FlightReport {
    /// Accumulated (undiscounted) reward of eq. 20b.
    pub reward: f64,
    /// Position RMSE over the control steps, m.
    pub rmse: f64,
    /// Largest position error at a control step, m.
    pub max_error: f64,
    /// Per-motor relative power P_i = (1/T) integral (n_i / 100)^2 dt (the paper's Fig. 11).
    pub power: [f64; 4],
    /// The position error exceeded the crash distance (the flight ended there).
    pub crashed: bool,
    /// Completed channel passes, all channels.
    pub channel_passes: usize,
    /// Collision events (entries into contact with a wall).
    pub collisions: usize,
    /// Minimum clearance to any wall over the flight, m (`None` with no channels).
    pub min_clearance: Option<f64>,
    /// Flown time, s.
    pub duration: f64,
    /// Control steps flown.
    pub steps: usize,
}

/// Accumulates a [`FlightReport`] from control steps and physics steps.
#[derive(Debug, Clone)]
pub struct MetricsRecorder {
    reward_params: RewardParams,
    world: World,
    footprint: Footprint,
    passes: PassCounter,
    reward: f64,
    sq_err: f64,
    max_error: f64,
    energy: [f64; 4],
    time: f64,
    last_t: f64,
    steps: usize,
    crashed: bool,
    colliding: bool,
    collisions: usize,
    min_clearance: f64,
}

/// What happened at a physics step, for event reporting (STATUSTEXT, logs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WorldEvent {
    /// A wall contact began at channel index.
    Collision,
    /// A pass through channel `i` completed.
    Passed(usize),
}

impl MetricsRecorder {
    /// A recorder for a flight in `world` scored with `reward_params`.
    pub fn new(reward_params: RewardParams, world: World, footprint: Footprint, t0: f64) -> Self {
        MetricsRecorder {
            passes: PassCounter::new(world.channels.len()),
            reward_params,
            world,
            footprint,
            reward: 0.0,
            sq_err: 0.0,
            max_error: 0.0,
            energy: [0.0; 4],
            time: 0.0,
            last_t: t0,
            steps: 0,
            crashed: false,
            colliding: false,
            collisions: 0,
            min_clearance: f64::INFINITY,
        }
    }

    /// Feeds the vehicle after a physics step: power integral, clearance, collisions and passes.
    pub fn physics_step(&mut self, v: &Vehicle) -> Option<WorldEvent> {
        let dt = v.t - self.last_t;
        self.last_t = v.t;
        self.time += dt;
        for i in 0..4 {
            let n = v.rotors[i] / 100.0;
            self.energy[i] += n * n * dt;
        }
        if self.world.channels.is_empty() {
            return None;
        }
        let (rotors, hub) = v.geometry_world();
        let c = self.world.clearance(&rotors, &hub, &self.footprint);
        self.min_clearance = self.min_clearance.min(c);
        let mut ev = None;
        let now = c < 0.0;
        if now && !self.colliding {
            self.collisions += 1;
            ev = Some(WorldEvent::Collision);
        }
        self.colliding = now;
        if let Some(i) = self.passes.update(&self.world, &v.state.p) {
            ev = ev.or(Some(WorldEvent::Passed(i)));
        }
        ev
    }

    /// Scores a control step: `obs` after the step, `u` the applied rotor speeds (rad/s), `last`
    /// true on the final step. Returns the step's reward and whether the flight crashed.
    pub fn control_step(&mut self, obs: &[f64; OBS_DIM], u: &[f64; 4], last: bool) -> (f64, bool) {
        self.steps += 1;
        let e = (obs[0] * obs[0] + obs[1] * obs[1] + obs[2] * obs[2]).sqrt();
        let crash = self.reward_params.is_crash(obs);
        let kind = if crash {
            StepKind::Crash
        } else if last {
            StepKind::Final
        } else {
            StepKind::Running
        };
        let r = if obs.iter().all(|x| x.is_finite()) {
            self.reward_params.reward(obs, u, kind)
        } else {
            self.reward_params.survival + self.reward_params.crash_penalty
        };
        self.reward += r;
        self.sq_err += if e.is_finite() { e * e } else { 0.0 };
        self.max_error = self.max_error.max(if e.is_finite() { e } else { f64::INFINITY });
        self.crashed |= crash;
        (r, crash)
    }

    /// The report so far.
    pub fn report(&self) -> FlightReport {
        let t = self.time.max(1e-12);
        FlightReport {
            reward: self.reward,
            rmse: (self.sq_err / self.steps.max(1) as f64).sqrt(),
            max_error: self.max_error,
            power: self.energy.map(|e| e / t),
            crashed: self.crashed,
            channel_passes: self.passes.total(),
            collisions: self.collisions,
            min_clearance: self.min_clearance.is_finite().then_some(self.min_clearance),
            duration: self.time,
            steps: self.steps,
        }
    }
}
