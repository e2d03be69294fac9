//! The training environment of the paper's Section III as MODEL.md states it: the policy input of
//! its [`ObsVariant`] (the paper's 12-dim error state by default), Beta-space actions scaled to
//! rotor speeds, the reward of eq. 20b on the true state, crash versus time-limit endings, seeded
//! nominal or randomised starts, and optionally a randomised world per episode ([`Randomise`]:
//! plant, sensor noise and latency, gusts; the policy's input then goes through the [`Sensor`]).
//!
//! With [`EnvConfig::companion`] the policy is trained in the loop it flies in (issue 21): each
//! measurement passes through the companion's front end ([`Companion`], told the episode's
//! sensor sigmas as the service is told them) before the one observation builder, and the
//! policy's rotor speeds through its lag compensation before the rotors, exactly as
//! [`crate::compensate::Compensated`] flies a policy in the service and in process.
use crate::companion::Companion;
use crate::controller::Measurement;
use crate::frames::quat_from_euler;
use crate::metrics::FlightEnd;
use crate::observation::{ObsVariant, PolicyInput, OBS_MAX};
use crate::params::VehicleParams;
use crate::randomise::Randomise;
use crate::reward::RewardParams;
use crate::scenario::GroundSpec;
use crate::scenario::Scenario;
use crate::sensor::Sensor;
use crate::state::State;
use crate::stepper::{Course, Stepper};
use crate::trajectory::Reference;
use crate::vehicle::{Command, Vehicle};
use crate::wind::Wind;
use crate::world::World;
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// How an episode stands after a step. `Crashed` is terminal (no bootstrap); `TimeLimit` is a
/// truncation (bootstrap from the final observation).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Done {
    Running,
    Crashed,
    TimeLimit,
}

impl Done {
    /// True for either ending.
    pub fn is_done(self) -> bool {
        self != Done::Running
    }
}

/// The result of one environment step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    pub obs: [f64; OBS_MAX],
    pub reward: f64,
    pub done: Done,
}

/// Where episodes start. `Nominal` is p_ref(0), level, at rest (MODEL.md); `Random` adds uniform
/// offsets of at most the given half-widths to position (m), velocity (m/s), Euler angles (rad)
/// and body rates (rad/s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum StartDist {
    Nominal,
    Random { pos: f64, vel: f64, att: f64, rate: f64 },
}

impl StartDist {
    /// The randomised start used for training and for seeded evaluation starts.
    pub const fn default_random() -> Self {
        StartDist::Random { pos: 0.2, vel: 0.2, att: 0.1, rate: 0.1 }
    }
}

/// Everything that defines an environment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnvConfig {
    pub params: VehicleParams,
    /// Fixed arm lengths of the mode being trained, m.
    pub arms: [f64; 4],
    pub reference: Reference,
    pub reward: RewardParams,
    pub start: StartDist,
    /// T_e, steps per episode (Table II: 200, i.e. 20 s).
    pub max_steps: usize,
    /// What the policy observes.
    pub variant: ObsVariant,
    /// A randomised world per episode (training); `None` is the nominal world.
    pub randomise: Option<Randomise>,
    /// The policy flies inside the companion's front end (see the module docs); in the nominal
    /// world the front end changes nothing.
    pub companion: bool,
}

impl EnvConfig {
    /// The paper's training setup for mode `k` (1..=16): figure-8, Table II, nominal start, 200 steps.
    pub fn for_mode(params: VehicleParams, k: usize) -> Self {
        EnvConfig {
            arms: params.mode_arms(k),
            params,
            reference: Reference::figure8(),
            reward: RewardParams::default(),
            start: StartDist::Nominal,
            max_steps: 200,
            variant: ObsVariant::Paper12,
            randomise: None,
            companion: false,
        }
    }
}

/// One environment. Deterministic for a given seed. It steps through the one
/// [`Stepper`], so training sees the same world as every flight.
#[derive(Debug, Clone)]
pub struct Env {
    pub cfg: EnvConfig,
    pub stepper: Stepper,
    rng: ChaCha8Rng,
    sensor: Sensor,
    /// The companion's front end of this episode ([`EnvConfig::companion`]).
    front: Option<Companion>,
    input: PolicyInput,
    /// Curriculum scale of the randomised world, in [0, 1] (see [`Randomise::draw`]).
    pub scale: f64,
    /// The scenario of the current episode.
    pub scenario: Scenario,
    /// A scenario every episode flies instead of a drawn one (evaluation).
    pub fixed: Option<Scenario>,
}

impl Env {
    /// A new environment whose random starts come from `seed`; call [`Env::reset`] before stepping.
    pub fn new(cfg: EnvConfig, seed: u64) -> Self {
        Self::with_rng(cfg, ChaCha8Rng::seed_from_u64(seed))
    }

    /// A new environment drawing its starts from `rng`.
    pub fn with_rng(cfg: EnvConfig, rng: ChaCha8Rng) -> Self {
        let start = cfg.reference.sample(0.0).p;
        let sc = Scenario::default();
        Env {
            stepper: Self::stepper(&cfg, State::at_rest(start), &sc),
            input: PolicyInput::new(cfg.variant, cfg.params.n_max),
            cfg,
            rng,
            sensor: Sensor::ideal(),
            front: None,
            scale: 1.0,
            scenario: sc,
            fixed: None,
        }
    }

    fn stepper(cfg: &EnvConfig, s: State, sc: &Scenario) -> Stepper {
        let course = Course {
            reference: cfg.reference,
            world: World { channels: Vec::new() },
            reward: cfg.reward,
            ground: GroundSpec::default(),
            steps: cfg.max_steps,
        };
        let wind = if sc.wind.sigma_g > 0.0 { Wind::new(sc.wind, sc.seed) } else { Wind::calm() };
        let mut st = Stepper::new(Vehicle::new(sc.plant_params(&cfg.params), s, cfg.arms), course, wind);
        st.keep_history(sc.sensor.history_span());
        st
    }

    /// The policy's input now: the sensor's measurement, through the front end if there is one.
    fn measure(&mut self) -> [f64; OBS_MAX] {
        let t = self.stepper.t();
        let m: Measurement = self.sensor.read(&self.stepper, t);
        let r = self.cfg.reference.sample(t);
        match &mut self.front {
            Some(f) => {
                let (m, r) = f.front(&m, &r);
                self.input.build(&m, &r)
            }
            None => self.input.build(&m, &r),
        }
    }

    /// The simulated vehicle.
    pub fn vehicle(&self) -> &Vehicle {
        &self.stepper.vehicle
    }

    /// Steps taken in the current episode.
    pub fn steps(&self) -> usize {
        self.stepper.steps()
    }

    /// Starts a new episode and returns its first observation.
    pub fn reset(&mut self) -> [f64; OBS_MAX] {
        let r0 = self.cfg.reference.sample(0.0);
        let mut s = State::at_rest(r0.p);
        if let StartDist::Random { pos, vel, att, rate } = self.cfg.start {
            let rng = &mut self.rng;
            let mut u = |a: f64| if a > 0.0 { rng.gen_range(-a..=a) } else { 0.0 };
            s.p += Vector3::new(u(pos), u(pos), u(pos));
            s.v = Vector3::new(u(vel), u(vel), u(vel));
            s.q = quat_from_euler(u(att), u(att), u(att));
            s.w = Vector3::new(u(rate), u(rate), u(rate));
        }
        // Drawn after the start, so a nominal world leaves the start draws as they were.
        self.scenario = match (&self.fixed, &self.cfg.randomise) {
            (Some(sc), _) => *sc,
            (None, Some(r)) => r.draw(&mut self.rng, self.scale),
            (None, None) => Scenario::default(),
        };
        self.sensor = Sensor::new(self.scenario.sensor, self.scenario.seed);
        self.front = self.cfg.companion.then(|| {
            // As `Compensated` sets the front end up for a policy (any variant).
            Companion::new(self.cfg.params).with_sensor_noise(&self.scenario.sensor).with_gravity_frame(true)
        });
        self.input.reset();
        self.stepper = Self::stepper(&self.cfg, s, &self.scenario);
        self.measure()
    }

    /// Applies a0 in (0,1)^4 (u = a0 n_max, clipped to [0, n_max]) for one control interval.
    pub fn step(&mut self, a0: &[f64; 4]) -> Step {
        let n_max = self.cfg.params.n_max;
        let u = a0.map(|a| if a.is_finite() { (a * n_max).clamp(0.0, n_max) } else { 0.0 });
        self.input.sent(&u);
        let rotors = match &mut self.front {
            Some(f) => f.back(u),
            None => u,
        };
        let out = self.stepper.step(&Command { rotors, arm_setpoints: self.cfg.arms });
        let done = match out.end {
            FlightEnd::Running => Done::Running,
            FlightEnd::Completed => Done::TimeLimit,
            // A landing cannot happen on the figure-8; if it does, the episode ends without bootstrap.
            _ => Done::Crashed,
        };
        let obs = self.measure();
        let obs = if obs.iter().all(|x| x.is_finite()) { obs } else { [0.0; OBS_MAX] };
        Step { obs, reward: out.reward, done }
    }
}

/// Runs one episode with `policy` (observation -> a0) from the env's next start; returns the
/// undiscounted return and whether it crashed.
pub fn run_episode(env: &mut Env, mut policy: impl FnMut(&[f64; OBS_MAX]) -> [f64; 4]) -> (f64, bool) {
    let mut obs = env.reset();
    let mut total = 0.0;
    loop {
        let s = env.step(&policy(&obs));
        total += s.reward;
        obs = s.obs;
        match s.done {
            Done::Running => {}
            Done::Crashed => return (total, true),
            Done::TimeLimit => return (total, false),
        }
    }
}
