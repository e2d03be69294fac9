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
    /// How the flight ended.
    pub end: FlightEnd,
    /// Speed (m/s) at the first ground contact, if the vehicle touched the ground.
    pub touchdown_speed: Option<f64>,
    /// First time (s) the vehicle was level (tilt < 10 deg, every body rate < 0.5 rad/s), if ever.
    pub time_to_level: Option<f64>,
    /// Height lost: start height minus the lowest CoM height of the flight, m (>= 0).
    pub height_lost: f64,
}

/// How a flight ended (MODEL.md "The ground"): a crash (the tracking error passed the crash
/// distance, a hard touchdown, or a non-finite state), a landing, the end of the mission, or
/// it was stopped before any of these (a process shut down, a new flight began).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FlightEnd {
    /// Still flying (or stopped from outside).
    Running,
    /// All mission steps flown.
    Completed,
    /// Touched down within the landing limits; the vehicle rests.
    Landed,
    /// The tracking error passed the crash distance.
    CrashDistance,
    /// Touched the ground too fast or too tilted.
    CrashGround,
    /// The state became non-finite.
    CrashNonFinite,
}

impl FlightEnd {
    /// True for the three crash endings.
    pub fn is_crash(self) -> bool {
        matches!(self, FlightEnd::CrashDistance | FlightEnd::CrashGround | FlightEnd::CrashNonFinite)
    }

    /// The flight is over.
    pub fn is_over(self) -> bool {
        self != FlightEnd::Running
    }

    /// A short word for tables and STATUSTEXT.
    pub fn word(self) -> &'static str {
        match self {
            FlightEnd::Running => "running",
            FlightEnd::Completed => "completed",
            FlightEnd::Landed => "landed",
            FlightEnd::CrashDistance => "crash (tracking error)",
            FlightEnd::CrashGround => "crash (ground)",
            FlightEnd::CrashNonFinite => "crash (non-finite state)",
        }
    }
}

/// Tilt below which, with every body rate below [`LEVEL_RATE`], the vehicle counts as level (rad).
pub const LEVEL_TILT: f64 = 10.0 * std::f64::consts::PI / 180.0;
/// See [`LEVEL_TILT`], rad/s.
pub const LEVEL_RATE: f64 = 0.5;

/// Tilt of the body z axis from the world vertical, rad.
pub fn tilt(q: &nalgebra::UnitQuaternion<f64>) -> f64 {
    let z = q * nalgebra::Vector3::z();
    z.z.clamp(-1.0, 1.0).acos()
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
    end: FlightEnd,
    touchdown_speed: Option<f64>,
    time_to_level: Option<f64>,
    z0: Option<f64>,
    z_min: f64,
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
            end: FlightEnd::Running,
            touchdown_speed: None,
            time_to_level: None,
            z0: None,
            z_min: f64::INFINITY,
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
        let z = v.state.p.z;
        self.z0.get_or_insert(z);
        self.z_min = self.z_min.min(z);
        if self.time_to_level.is_none()
            && tilt(&v.state.q) < LEVEL_TILT
            && v.state.w.iter().all(|w| w.abs() < LEVEL_RATE)
        {
            self.time_to_level = Some(self.time);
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

    /// Scores a control step (eq. 20b): `obs` after the step, `u` the applied rotor speeds
    /// (rad/s), `last` true on the mission's final step, `ground_crash` true if the vehicle hit
    /// the ground during the step. Returns the step's reward and how the flight stands after it.
    pub fn control_step(
        &mut self,
        obs: &[f64; OBS_DIM],
        u: &[f64; 4],
        last: bool,
        ground_crash: bool,
    ) -> (f64, FlightEnd) {
        self.steps += 1;
        let e = (obs[0] * obs[0] + obs[1] * obs[1] + obs[2] * obs[2]).sqrt();
        let rw = &self.reward_params;
        let (r, end) = if !obs.iter().all(|x| x.is_finite()) {
            (rw.survival + rw.crash_penalty - rw.c_pos * rw.crash_distance, FlightEnd::CrashNonFinite)
        } else {
            let far = rw.is_crash(obs);
            let end = match (far, ground_crash, last) {
                (true, _, _) => FlightEnd::CrashDistance,
                (_, true, _) => FlightEnd::CrashGround,
                (_, _, true) => FlightEnd::Completed,
                _ => FlightEnd::Running,
            };
            (rw.reward(obs, u, StepKind::of(far || ground_crash, last)), end)
        };
        self.reward += r;
        self.sq_err += if e.is_finite() { e * e } else { 0.0 };
        self.max_error = self.max_error.max(if e.is_finite() { e } else { f64::INFINITY });
        if end.is_over() {
            self.end(end);
        }
        (r, self.end)
    }

    /// Records how the flight ended (the first ending sticks).
    pub fn end(&mut self, end: FlightEnd) {
        if !self.end.is_over() {
            self.end = end;
            self.crashed |= end.is_crash();
        }
    }

    /// How the flight stands.
    pub fn ending(&self) -> FlightEnd {
        self.end
    }

    /// Records the first ground contact's speed.
    pub fn touchdown(&mut self, speed: f64) {
        self.touchdown_speed.get_or_insert(speed);
    }

    /// Records the start height before the first physics step (for the height lost).
    pub fn start_at(&mut self, v: &Vehicle) {
        self.z0 = Some(v.state.p.z);
        self.z_min = v.state.p.z;
        if tilt(&v.state.q) < LEVEL_TILT && v.state.w.iter().all(|w| w.abs() < LEVEL_RATE) {
            self.time_to_level = Some(0.0);
        }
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
            end: self.end,
            touchdown_speed: self.touchdown_speed,
            time_to_level: self.time_to_level,
            height_lost: self.z0.map_or(0.0, |z0| (z0 - self.z_min).max(0.0)),
        }
    }
}
