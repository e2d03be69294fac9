//! The sensor (MODEL.md "Sensor noise", "Latency", "Rotor telemetry"): what the controller
//! measures of the true state. The measured state is the true state plus independent zero-mean
//! Gaussian noise, drawn per sample (position, velocity, a rotation of the attitude by a random
//! body vector, body rates). With the whole-step latency d the controller gets the sample taken d
//! control steps earlier, stamped with the current time (it does not know the delay).
//!
//! With `state_latency` / `feedback_latency` ([`Sensor::read`]) the state estimate and the rotor
//! and arm feedback are separate signals, each the true vehicle at the last physics step at least
//! its latency ago ([`Stepper::at`]), stamped with the time it was taken ([`Ages`]); the reported
//! rotor speeds carry relative noise n (1 + sigma_n xi) and are rounded to `rotor_resolution`.
//! The metrics always score the true state.
use crate::controller::{Ages, Measurement};
use crate::scenario::SensorSpec;
use crate::stepper::{Snapshot, Stepper};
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

    /// What it measures.
    pub fn spec(&self) -> &SensorSpec {
        &self.spec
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

    /// Measures the flight `st` at time `t`: [`Sensor::measure`] of its vehicle for the sensor
    /// of issue 8 ([`SensorSpec::is_whole_step`]), else each signal from the vehicle's past
    /// (`st` must keep [`SensorSpec::history_span`] of it, [`Stepper::keep_history`]) with its
    /// noise and its age.
    pub fn read(&mut self, st: &Stepper, t: f64) -> Measurement {
        if self.spec.is_whole_step() {
            return self.measure(&st.vehicle, t);
        }
        let s = self.spec;
        let at = |l: f64| {
            let h = st.vehicle.params.physics_dt;
            st.at(t - (l / h).round() * h)
        };
        let (state, fb): (Snapshot, Snapshot) = (at(s.state_latency), at(s.feedback_latency));
        let ages = Ages { state: (t - state.t).max(0.0), feedback: (t - fb.t).max(0.0) };
        let truth = Measurement { t, state: state.state, arms: fb.arms, rotors: fb.rotors, ages };
        let mut m = self.corrupt(&truth);
        m.rotors = self.rotor_telemetry(&fb.rotors);
        m
    }

    /// The reported rotor speeds: relative noise, then the resolution (never below 0).
    fn rotor_telemetry(&mut self, n: &[f64; 4]) -> [f64; 4] {
        let s = self.spec;
        n.map(|x| {
            let noisy = if s.sigma_n > 0.0 {
                let xi: f64 = StandardNormal.sample(&mut self.rng);
                x * (1.0 + s.sigma_n * xi)
            } else {
                x
            };
            let q = if s.rotor_resolution > 0.0 {
                (noisy / s.rotor_resolution).round() * s.rotor_resolution
            } else {
                noisy
            };
            q.max(0.0)
        })
    }

    /// Measures vehicle `v` at time `t` (one call per control step, or per sample with
    /// [`Sensor::sampled`]): noise, then the whole-step latency.
    pub fn measure(&mut self, v: &Vehicle, t: f64) -> Measurement {
        let truth = Measurement { t, state: v.state, arms: v.arms, rotors: v.rotors, ages: Default::default() };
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
