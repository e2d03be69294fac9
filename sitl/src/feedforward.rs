//! A controller that flies the reference acceleration, told to fly the companion's estimate of
//! the unmodelled acceleration as a feedforward too (issue 21 item 3; `ff:cascade`,
//! `ff:geometric` in the library's catalog). [`EstimateFeedforward`] only says so
//! ([`Controller::feeds_forward_acceleration`]); the front end that
//! [`crate::compensate::Compensated`] puts around it then hands it `a_ref - d`, `d` the
//! observer's disturbance estimate ([`crate::companion`], "Disturbance feedforward"). It is what
//! the gust oracle ([`crate::oracle::GustFeedforward`]) does with the true force, from what the
//! companion can know.
use crate::controller::{Controller, Measurement};
use crate::trajectory::RefPoint;

/// `inner`, flagged to take the disturbance estimate as feedforward (see the module docs).
pub struct EstimateFeedforward<C> {
    inner: C,
}

impl<C: Controller> EstimateFeedforward<C> {
    /// `inner` (it must fly the reference acceleration for the estimate to act).
    pub fn new(inner: C) -> Self {
        EstimateFeedforward { inner }
    }
}

impl<C: Controller> Controller for EstimateFeedforward<C> {
    fn name(&self) -> String {
        format!("ff:{}", self.inner.name())
    }

    fn reset(&mut self) {
        self.inner.reset();
    }

    fn update(&mut self, m: &Measurement, r: &RefPoint) -> [f64; 4] {
        self.inner.update(m, r)
    }

    fn status(&self) -> Option<String> {
        self.inner.status()
    }

    fn feeds_forward_acceleration(&self) -> bool {
        true
    }
}
