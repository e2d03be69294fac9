//! Oracles (issue 21): a controller given what a cell hides from it, to bound what the cell
//! allows. A cell is out of reach only if the oracle fails it too.
//!
//! [`GustFeedforward`] is told the true gust force: it replays the flight's wind process (the same
//! [`Wind`], seed and physics steps as the [`crate::stepper::Stepper`]'s, so the same draws, kept
//! at the measurement's time whichever ticks the controller is called on) and adds the mean force of the coming control interval, divided by the vehicle's mass, to the
//! reference acceleration with the opposite sign (a = a_ref - F / m). A controller that flies
//! the reference acceleration as a feedforward (the cascade, the geometric controller) then
//! cancels the gust as it acts; a learned policy, whose input carries no reference acceleration,
//! does not see it.
use crate::controller::{Controller, Measurement};
use crate::params::VehicleParams;
use crate::scenario::Scenario;
use crate::trajectory::RefPoint;
use crate::wind::Wind;
use nalgebra::Vector3;

/// `inner` told the flight's true gust force (see the module docs).
pub struct GustFeedforward<C> {
    inner: C,
    wind: Wind,
    start: Wind,
    /// Physics steps the replayed wind has taken.
    k: u64,
    mass: f64,
    h: f64,
    substeps: usize,
}

impl<C: Controller> GustFeedforward<C> {
    /// `inner` flying `params`' vehicle in the wind of `scenario`.
    pub fn new(inner: C, params: &VehicleParams, scenario: &Scenario) -> Self {
        let wind = Wind::new(scenario.wind, scenario.seed);
        let mass = scenario.plant_params(params).mass;
        GustFeedforward {
            inner,
            start: wind.clone(),
            wind,
            k: 0,
            mass,
            h: params.physics_dt,
            substeps: params.substeps(),
        }
    }

    /// The controller inside.
    pub fn into_inner(self) -> C {
        self.inner
    }

    /// The mean force over the control interval that starts at `t`.
    fn force_from(&mut self, t: f64) -> Vector3<f64> {
        let target = (t / self.h).round().max(0.0) as u64;
        while self.k < target {
            self.wind.advance(self.h);
            self.k += 1;
        }
        let mut ahead = self.wind.clone();
        let mut sum = Vector3::zeros();
        for _ in 0..self.substeps {
            sum += ahead.force();
            ahead.advance(self.h);
        }
        sum / self.substeps as f64
    }
}

impl<C: Controller> Controller for GustFeedforward<C> {
    fn name(&self) -> String {
        format!("oracle-gusts:{}", self.inner.name())
    }

    fn reset(&mut self) {
        self.inner.reset();
        self.wind = self.start.clone();
        self.k = 0;
    }

    fn update(&mut self, m: &Measurement, r: &RefPoint) -> [f64; 4] {
        let f = self.force_from(m.t);
        let r = RefPoint { a: r.a - f / self.mass, ..*r };
        self.inner.update(m, &r)
    }

    fn status(&self) -> Option<String> {
        self.inner.status()
    }
}
