//! THE flight stepper: one control interval of the world (wind, physics, the ground), then the
//! observation (eq. 6) and the score (eq. 20b, the flight metrics). The training environment
//! ([`crate::env::Env`]), the in-process flight (`ccdrl::flight::fly`), the mode evaluation
//! (`ccdrl::ppo::eval::fly`) and the SITL vehicle ([`crate::node::VehicleNode`]) all step
//! through [`Stepper`]; nothing else integrates the vehicle over a flight.
//!
//! The ground (MODEL.md "The ground"): a touchdown with sink rate <= 0.5 m/s and tilt <= 15 deg is
//! a landing (the vehicle then rests on the plane until its thrust lifts it); anything harder is
//! a crash. Either way nothing goes below the plane, and the flight ends there.
use crate::frames::{euler_zyx, quat_from_euler};
use crate::metrics::{tilt, FlightEnd, FlightReport, MetricsRecorder, WorldEvent};
use crate::mission::Mission;
use crate::observation::{observe, OBS_DIM};
use crate::params::VehicleParams;
use crate::reward::RewardParams;
use crate::scenario::{GroundSpec, InitialSpec, Scenario};
use crate::state::State;
use crate::trajectory::Reference;
use crate::vehicle::{Command, Vehicle};
use crate::wind::Wind;
use crate::world::{Footprint, World};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use std::collections::VecDeque;

/// What a flight is scored against.
#[derive(Debug, Clone, PartialEq)]
pub struct Course {
    /// The reference the error is measured from.
    pub reference: Reference,
    /// Channels (empty for training).
    pub world: World,
    /// Reward coefficients (Table II).
    pub reward: RewardParams,
    /// The ground plane.
    pub ground: GroundSpec,
    /// Control steps in the flight; the last gets the terminal term.
    pub steps: usize,
}

impl Course {
    /// An open course: `reference` for `steps` control steps with no channels, the default
    /// reward coefficients and the default ground plane.
    pub fn open(reference: Reference, steps: usize) -> Self {
        Course {
            reference,
            world: World { channels: vec![] },
            reward: RewardParams::default(),
            ground: GroundSpec::default(),
            steps,
        }
    }

    /// The course of `mission` under `scenario` for a vehicle with control interval of `p`.
    pub fn of_mission(mission: &Mission, p: &VehicleParams, scenario: &Scenario) -> Self {
        Course {
            reference: mission.reference,
            world: mission.world(),
            reward: RewardParams::default(),
            ground: scenario.ground,
            steps: mission.steps(p),
        }
    }
}

/// Something that happened during a step, for STATUSTEXT and logs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Event {
    /// A channel-wall contact began, or a channel pass completed.
    World(WorldEvent),
    /// The vehicle touched the ground at this sink rate (m/s); `landed` if within the limits.
    Touchdown { speed: f64, landed: bool },
}

/// The outcome of one control interval.
#[derive(Debug, Clone, PartialEq)]
pub struct StepOut {
    /// The observation after the step (eq. 6), of the true state.
    pub obs: [f64; OBS_DIM],
    /// The step's reward (eq. 20b).
    pub reward: f64,
    /// How the flight stands after the step.
    pub end: FlightEnd,
    /// Events of the step, in order.
    pub events: Vec<Event>,
}

/// The start rule every entry point uses: the mission's reference at t = 0 plus the scenario's
/// offsets, arms at the mission's take-off lengths (a scheduled mission takes off at
/// `arms.takeoff`, 0.15 m), rotors at the hold-still speeds of the plant.
pub fn start_vehicle(mission: &Mission, plant: &VehicleParams, init: &InitialSpec) -> Vehicle {
    Vehicle::new(*plant, start_state(mission.reference.sample(0.0).p, init), mission.arms.initial(plant.l_min))
}

/// The state at `p0` with the initial condition's offsets.
pub fn start_state(p0: Vector3<f64>, init: &InitialSpec) -> State {
    let q = match init.quaternion {
        Some([w, x, y, z]) => UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)),
        None => quat_from_euler(init.attitude[0], init.attitude[1], init.attitude[2]),
    };
    State { p: p0 + Vector3::from(init.position), v: Vector3::from(init.velocity), q, w: Vector3::from(init.rates) }
}

/// The true vehicle after one physics step, kept for a sensor whose signals arrive late.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Snapshot {
    /// Vehicle time, s.
    pub t: f64,
    /// The true state.
    pub state: State,
    /// Actual arm lengths, m.
    pub arms: [f64; 4],
    /// Actual rotor speeds, rad/s.
    pub rotors: [f64; 4],
}

impl Snapshot {
    fn of(v: &Vehicle) -> Self {
        Snapshot { t: v.t, state: v.state, arms: v.arms, rotors: v.rotors }
    }
}

/// The world around one flight.
#[derive(Debug, Clone)]
pub struct Stepper {
    /// The simulated vehicle (the plant: its parameters may differ from the controller's).
    pub vehicle: Vehicle,
    course: Course,
    rec: MetricsRecorder,
    wind: Wind,
    k: usize,
    resting: bool,
    /// The last physics steps, oldest first ([`Stepper::keep_history`]); empty unless asked for.
    history: VecDeque<Snapshot>,
    history_len: usize,
}

impl Stepper {
    /// A flight of `vehicle` along `course` in `wind`.
    pub fn new(vehicle: Vehicle, course: Course, wind: Wind) -> Self {
        let fp = Footprint::of(&vehicle.params);
        let mut rec = MetricsRecorder::new(course.reward, course.world.clone(), fp, vehicle.t);
        rec.start_at(&vehicle);
        Stepper { vehicle, course, rec, wind, k: 0, resting: false, history: VecDeque::new(), history_len: 0 }
    }

    /// Keeps the true vehicle of the last `span` seconds (and a physics step more) at every
    /// physics step, for [`Stepper::at`]. A span of 0 keeps nothing (the default).
    pub fn keep_history(&mut self, span: f64) {
        let h = self.vehicle.params.physics_dt;
        self.history_len = if span > 0.0 { (span / h).ceil() as usize + 2 } else { 0 };
        self.history = VecDeque::with_capacity(self.history_len + 1);
        if self.history_len > 0 {
            self.history.push_back(Snapshot::of(&self.vehicle));
        }
    }

    /// The true vehicle at the last physics step at or before time `t` (the oldest kept if `t`
    /// is before it, the current vehicle without a history).
    pub fn at(&self, t: f64) -> Snapshot {
        // 1e-7 s absorbs the rounding of the accumulated physics steps (0.002 s each).
        match self.history.iter().rev().find(|s| s.t <= t + 1e-7) {
            Some(s) => *s,
            None => self.history.front().copied().unwrap_or_else(|| Snapshot::of(&self.vehicle)),
        }
    }

    /// A flight of `mission` under `scenario` with the plant `plant` (the start rule applied).
    pub fn for_mission(mission: &Mission, plant: &VehicleParams, scenario: &Scenario) -> Self {
        let v = start_vehicle(mission, plant, &scenario.initial);
        Self::new(v, Course::of_mission(mission, plant, scenario), Wind::new(scenario.wind, scenario.seed))
    }

    /// Control steps taken.
    pub fn steps(&self) -> usize {
        self.k
    }

    /// Time of the next control step, s (k dT).
    pub fn t(&self) -> f64 {
        self.k as f64 * self.vehicle.params.control_dt
    }

    /// What it is scored against.
    pub fn course(&self) -> &Course {
        &self.course
    }

    /// Replaces the channels before the first step (a geofence upload to the vehicle): the same
    /// stepper as built with `world` from the start. False (and nothing changed) once it stepped.
    pub fn set_world(&mut self, world: World) -> bool {
        if self.k > 0 {
            return false;
        }
        let mut course = self.course.clone();
        course.world = world;
        let span = self.history_len;
        *self = Stepper::new(self.vehicle.clone(), course, self.wind.clone());
        if span > 0 {
            self.history_len = span;
            self.history.push_back(Snapshot::of(&self.vehicle));
        }
        true
    }

    /// How the flight stands.
    pub fn end(&self) -> FlightEnd {
        self.rec.ending()
    }

    /// Ends the flight from outside (for example the mission's end as the companion sees it).
    pub fn finish(&mut self, end: FlightEnd) {
        self.rec.end(end);
    }

    /// The flight metrics so far.
    pub fn report(&self) -> FlightReport {
        self.rec.report()
    }

    /// True while the vehicle rests on the ground.
    pub fn resting(&self) -> bool {
        self.resting
    }

    /// One control interval (`control_dt`) with `cmd` held, then the observation and score.
    pub fn step(&mut self, cmd: &Command) -> StepOut {
        let mut events = Vec::new();
        let h = self.vehicle.params.physics_dt;
        for _ in 0..self.vehicle.params.substeps() {
            self.physics(cmd, h, &mut events);
        }
        self.score(cmd, events)
    }

    /// Real time: advances by `dt` (any length) with `cmd` held, scoring a control step each
    /// time the clock passes a multiple of `control_dt` while the flight is on. Returns the
    /// events and the control steps scored.
    pub fn advance(&mut self, cmd: &Command, dt: f64) -> (Vec<Event>, Vec<StepOut>) {
        let mut events = Vec::new();
        let mut scored = Vec::new();
        if dt.is_nan() || dt <= 0.0 {
            return (events, scored);
        }
        let p = self.vehicle.params;
        let n = (dt / p.physics_dt).ceil().max(1.0) as usize;
        for _ in 0..n {
            self.physics(cmd, dt / n as f64, &mut events);
            let due = (self.k + 1) as f64 * p.control_dt;
            if !self.end().is_over() && self.vehicle.t >= due - 1e-9 {
                scored.push(self.score(cmd, std::mem::take(&mut events)));
            }
        }
        (events, scored)
    }

    fn score(&mut self, cmd: &Command, events: Vec<Event>) -> StepOut {
        self.k += 1;
        let t1 = self.t();
        let obs = observe(&self.vehicle.state, &self.course.reference.sample(t1));
        let n_max = self.vehicle.params.n_max;
        let u = cmd.rotors.map(|n| if n.is_finite() { n.clamp(0.0, n_max) } else { 0.0 });
        let ground = self.rec.ending() == FlightEnd::CrashGround;
        let (reward, end) = self.rec.control_step(&obs, &u, self.k == self.course.steps, ground);
        StepOut { obs, reward, end, events }
    }

    /// One physics step of length `h`: wind, rigid body, ground contact, metrics.
    fn physics(&mut self, cmd: &Command, h: f64, events: &mut Vec<Event>) {
        self.vehicle.f_ext = self.wind.force();
        self.wind.advance(h);
        let before = self.vehicle.state;
        self.vehicle.substep(cmd, h);
        if !self.vehicle.state.is_finite() {
            self.vehicle.state = before;
            self.rec.end(FlightEnd::CrashNonFinite);
        }
        self.ground_contact(&before, events);
        if let Some(e) = self.rec.physics_step(&self.vehicle) {
            events.push(Event::World(e));
        }
        if self.history_len > 0 {
            if self.history.len() == self.history_len {
                self.history.pop_front();
            }
            self.history.push_back(Snapshot::of(&self.vehicle));
        }
    }

    /// The lowest point of the airframe above the plane (hub sphere, rotor disks), m.
    fn clearance_to_ground(&self) -> f64 {
        let v = &self.vehicle;
        let z_g = self.course.ground.z;
        // Cheap test first: no part is farther than 0.4 m from the CoM.
        if v.state.p.z - 0.4 > z_g {
            return f64::INFINITY;
        }
        let (rotors, hub) = v.geometry_world();
        let disk = v.params.r_prop * tilt(&v.state.q).sin().abs();
        let low = rotors.iter().map(|r| r.z - disk).fold(hub.z - v.params.hub_radius, f64::min);
        low - z_g
    }

    fn ground_contact(&mut self, before: &State, events: &mut Vec<Event>) {
        let gap = self.clearance_to_ground();
        if self.resting {
            if self.vehicle.state.p.z < before.p.z || gap < 0.0 {
                // Resting: the plane holds the vehicle until its thrust lifts it.
                self.vehicle.state = *before;
            } else {
                self.resting = false;
            }
            return;
        }
        if gap >= 0.0 {
            return;
        }
        let s = &mut self.vehicle.state;
        let speed = (-s.v.z).max(0.0);
        let g = self.course.ground;
        let landed = speed <= g.max_landing_speed && tilt(&s.q) <= g.max_landing_tilt;
        s.p.z -= gap;
        s.v = Vector3::zeros();
        s.w = Vector3::zeros();
        if landed {
            let yaw = euler_zyx(&s.q)[2];
            s.q = quat_from_euler(0.0, 0.0, yaw);
            let gap = self.clearance_to_ground();
            self.vehicle.state.p.z -= gap.min(0.0);
        }
        self.resting = true;
        self.rec.touchdown(speed);
        self.rec.end(if landed { FlightEnd::Landed } else { FlightEnd::CrashGround });
        events.push(Event::Touchdown { speed, landed });
    }
}
