//! The sensor (MODEL.md "Sensor noise", "Latency"): what the controller measures of the true
//! state. The measured state is the true state plus independent zero-mean Gaussian noise, drawn
//! per sample (position, velocity, a rotation of the attitude by a random body vector, body
//! rates); rotor speeds and arm lengths are measured exactly. With latency d the controller gets
//! the sample taken d control steps earlier, stamped with the current time (it does not know the
//! delay). The metrics always score the true state.
use crate::controller::Measurement;
use crate::scenario::SensorSpec;
use crate::vehicle::Vehicle;
use nalgebra::{UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use std::collections::VecDeque;

/// The sensor of one flight. Deterministic for its seed.
#[derive(Debug, Clone)]
pub struct Sensor {
    spec: SensorSpec,
    rng: ChaCha8Rng,
    delayed: VecDeque<Measurement>,
    per_step: usize,
}

impl Sensor {
    /// A sensor for `spec`, noise drawn from `seed` (its own stream).
    pub fn new(spec: SensorSpec, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(1);
        Sensor { spec, rng, delayed: VecDeque::with_capacity(spec.latency + 1), per_step: 1 }
    }

    /// The same sensor sampled `n` times per control step (real time), so the latency stays
    /// `latency` control steps.
    pub fn sampled(mut self, n: usize) -> Self {
        self.per_step = n.max(1);
        self
    }

    /// An exact, immediate sensor.
    pub fn ideal() -> Self {
        Self::new(SensorSpec::default(), 0)
    }

    fn normal3(&mut self, sigma: f64) -> Vector3<f64> {
        if sigma == 0.0 {
            return Vector3::zeros();
        }
        let mut n = || -> f64 { StandardNormal.sample(&mut self.rng) };
        Vector3::new(n(), n(), n()) * sigma
    }

    /// Adds this sample's noise to the true measurement `m`.
    pub fn corrupt(&mut self, m: &Measurement) -> Measurement {
        let s = self.spec;
        let mut out = *m;
        out.state.p += self.normal3(s.sigma_p);
        out.state.v += self.normal3(s.sigma_v);
        let d = self.normal3(s.sigma_att);
        if s.sigma_att > 0.0 {
            out.state.q = m.state.q * UnitQuaternion::from_scaled_axis(d);
        }
        out.state.w += self.normal3(s.sigma_w);
        out
    }

    /// Measures vehicle `v` at time `t` (one call per control step, or per sample with
    /// [`Sensor::sampled`]): noise, then latency.
    pub fn measure(&mut self, v: &Vehicle, t: f64) -> Measurement {
        let truth = Measurement { t, state: v.state, arms: v.arms, rotors: v.rotors };
        if self.spec.is_ideal() {
            return truth;
        }
        let m = self.corrupt(&truth);
        self.delayed.push_back(m);
        while self.delayed.len() > self.spec.latency * self.per_step + 1 {
            self.delayed.pop_front();
        }
        let old = self.delayed.front().copied().unwrap_or(m);
        Measurement { t, ..old }
    }
}
