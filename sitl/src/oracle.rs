//! Oracles (issue 21): a controller given what a cell hides from it, to bound what the cell
//! allows. A cell is out of reach only if the oracle fails it too.
//!
//! [`GustFeedforward`] is told the true gust force: it replays the flight's wind process (the same
//! [`Wind`], seed and physics steps as the [`crate::stepper::Stepper`]'s, so the same draws, kept
//! at the measurement's time whichever ticks the controller is called on) and adds the mean force of the coming control interval, divided by the vehicle's mass, to the
//! reference acceleration with the opposite sign (a = a_ref - F / m). A controller that flies
//! the reference acceleration as a feedforward (the cascade, the geometric controller) then
//! cancels the gust as it acts. An eq.-6 policy, whose input carries no reference acceleration,
//! is told the same [`TrueGusts`] through the companion instead
//! ([`crate::compensate::Compensated::with_true_gusts`]): the true acceleration in place of the
//! estimate the companion shows it as part of gravity ([`crate::gravity_frame`]).
use crate::controller::{Controller, Measurement};
use crate::params::VehicleParams;
use crate::scenario::Scenario;
use crate::trajectory::RefPoint;
use crate::wind::Wind;
use nalgebra::Vector3;

/// The flight's true gust acceleration, replayed: the same [`Wind`], seed and physics steps as
/// the [`crate::stepper::Stepper`]'s, so the same draws.
#[derive(Debug, Clone)]
pub struct TrueGusts {
    wind: Wind,
    start: Wind,
    /// Physics steps the replayed wind has taken.
    k: u64,
    mass: f64,
    h: f64,
    substeps: usize,
    /// Told the force at the measurement's time only, not the coming interval's draws.
    causal: bool,
}

impl TrueGusts {
    /// The gusts of `scenario` acting on `params`' vehicle (its mass as the scenario's plant has it).
    pub fn new(params: &VehicleParams, scenario: &Scenario) -> Self {
        let wind = Wind::new(scenario.wind, scenario.seed);
        TrueGusts {
            start: wind.clone(),
            wind,
            k: 0,
            mass: scenario.plant_params(params).mass,
            h: params.physics_dt,
            substeps: params.substeps(),
            causal: false,
        }
    }

    /// The causal oracle: told the true gust force at the measurement's time, and so the best
    /// prediction of the coming interval any estimate could make ([`Wind::expected_mean_force`]),
    /// not the draws to come.
    pub fn causal(params: &VehicleParams, scenario: &Scenario) -> Self {
        TrueGusts { causal: true, ..Self::new(params, scenario) }
    }

    /// Back to the flight's start.
    pub fn reset(&mut self) {
        self.wind = self.start.clone();
        self.k = 0;
    }

    /// The mean gust acceleration (force / mass, world, m/s^2) over the control interval that
    /// starts at `t` (times never go back within a flight).
    pub fn accel_from(&mut self, t: f64) -> Vector3<f64> {
        let target = (t / self.h).round().max(0.0) as u64;
        while self.k < target {
            self.wind.advance(self.h);
            self.k += 1;
        }
        if self.causal {
            return self.wind.expected_mean_force(self.h * self.substeps as f64) / self.mass;
        }
        let mut ahead = self.wind.clone();
        let mut sum = Vector3::zeros();
        for _ in 0..self.substeps {
            sum += ahead.force();
            ahead.advance(self.h);
        }
        sum / self.substeps as f64 / self.mass
    }
}

/// `inner` told the flight's true gust force (see the module docs).
pub struct GustFeedforward<C> {
    inner: C,
    gusts: TrueGusts,
}

impl<C: Controller> GustFeedforward<C> {
    /// `inner` flying `params`' vehicle in the wind of `scenario`.
    pub fn new(inner: C, params: &VehicleParams, scenario: &Scenario) -> Self {
        Self::told(inner, TrueGusts::new(params, scenario))
    }

    /// `inner` told `gusts`.
    pub fn told(inner: C, gusts: TrueGusts) -> Self {
        GustFeedforward { inner, gusts }
    }

    /// The controller inside.
    pub fn into_inner(self) -> C {
        self.inner
    }
}

impl<C: Controller> Controller for GustFeedforward<C> {
    fn name(&self) -> String {
        format!("oracle-gusts:{}", self.inner.name())
    }

    fn reset(&mut self) {
        self.inner.reset();
        self.gusts.reset();
    }

    fn update(&mut self, m: &Measurement, r: &RefPoint) -> [f64; 4] {
        let r = RefPoint { a: r.a - self.gusts.accel_from(m.t), ..*r };
        self.inner.update(m, &r)
    }

    fn status(&self) -> Option<String> {
        self.inner.status()
    }
}
