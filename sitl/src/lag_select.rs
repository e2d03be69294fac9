//! Which latency and motor lag the rotor feedback shows ([`crate::companion`]'s "Estimate" and
//! "Noisy rotor telemetry"): one exact first-order fit ([`LagEstimator`]) and one pooled robust
//! fit ([`RobustLag`]) per candidate latency d = 0..=[`MAX_LATENCY`], each pairing a measurement
//! with its own alignment of the commands sent, and the choice among them.
use crate::controller::Measurement;
use crate::lag_robust::RobustLag;
use crate::params::VehicleParams;
use crate::rotor_lag::LagEstimator;
use crate::state_filter::steady_gain;

/// Largest latency considered, control steps (MODEL.md: d = 0, 1, 2).
pub const MAX_LATENCY: usize = 2;

/// How far (1 sigma, rad/s) the rotor model's one-hold prediction may be off.
pub const ROTOR_MODEL_SIGMA: f64 = 2.0;

/// A first-order fit's residual (rad/s, per rotor sample) above this means noisy telemetry.
pub const NOISE_FLOOR: f64 = 0.05;

/// With noisy telemetry, a longer latency must halve the shorter one's residual score.
pub const ROBUST_MARGIN: f64 = 0.5;

/// The candidates' fits and the noisy-telemetry rotor estimate.
#[derive(Debug, Clone)]
pub struct LagSelect {
    /// One estimator per candidate latency d = 0..=MAX_LATENCY.
    fits: [LagEstimator; MAX_LATENCY + 1],
    /// The same candidates fitted for noisy telemetry.
    robust: [RobustLag; MAX_LATENCY + 1],
    /// The profile's lag (tau, decay per hold), assumed while nothing is known.
    prior: (f64, f64),
    /// Noisy telemetry: the rotor speeds as the first-order model and the reports estimate them.
    rotor_est: Option<[f64; 4]>,
}

impl LagSelect {
    /// The fits for the vehicle `params` (its motor_tau is the prior).
    pub fn new(params: &VehicleParams) -> Self {
        let fit = LagEstimator::new(params.motor_tau, params.control_dt);
        LagSelect {
            fits: std::array::from_fn(|_| fit.clone()),
            robust: std::array::from_fn(|_| RobustLag::new(params.control_dt, 0.0)),
            prior: (fit.tau(), fit.decay()),
            rotor_est: None,
        }
    }

    /// Forgets the flight.
    pub fn reset(&mut self) {
        self.fits.iter_mut().for_each(LagEstimator::reset);
        self.robust.iter_mut().for_each(RobustLag::reset);
        self.rotor_est = None;
    }

    /// Every candidate sees the measurement `m`.
    pub fn observe(&mut self, m: &Measurement) {
        self.fits.iter_mut().for_each(|f| f.observe(m));
        self.robust.iter_mut().for_each(|f| f.observe(m));
    }

    /// Candidate d pairs the measurement `raw` with `sent[d]` (the commands sent, newest first),
    /// the command that moves its rotors next, c_{k-d}.
    pub fn record(&mut self, raw: &Measurement, sent: &[[f64; 4]]) {
        for (d, (f, r)) in self.fits.iter_mut().zip(self.robust.iter_mut()).enumerate() {
            match sent.get(d) {
                Some(c) => {
                    f.record(raw, c);
                    r.record(raw, c);
                }
                None => {
                    f.skip();
                    r.skip();
                }
            }
        }
    }

    /// True when the rotor telemetry is noisy ([`crate::companion`]'s module docs): every exact candidate has
    /// rejected more rotor movement than it explained, or even the best pooled first-order fit
    /// of the candidates fitted so far leaves a residual above [`NOISE_FLOOR`] (the right one
    /// on exact telemetry leaves only f32 rounding, from its first tick).
    pub fn noisy(&self) -> bool {
        if self.fits.iter().all(|f| f.evidence() < 0.0) {
            return true;
        }
        // Candidates not fitted yet have an infinite residual; none fitted: not known yet.
        let best = self.robust.iter().map(RobustLag::residual_var).fold(f64::INFINITY, f64::min);
        best.is_finite() && best > NOISE_FLOOR * NOISE_FLOOR
    }

    /// The latency (control steps), tau (s) and decay per hold estimated so far.
    pub fn lag(&self) -> (usize, f64, f64) {
        let mut best = 0;
        for d in 1..=MAX_LATENCY {
            if self.fits[d].evidence() > self.fits[best].evidence() {
                best = d;
            }
        }
        if !self.noisy() {
            let f = &self.fits[best];
            return (best, f.tau(), f.decay());
        }
        if !self.robust.iter().all(|f| f.score().is_finite()) {
            return (0, self.prior.0, self.prior.1); // not enough ticks yet: the profile's lag
        }
        // A longer latency only when it explains the rotors clearly better (noise alone makes
        // the scores of a steady flight nearly equal).
        let mut d = 0;
        for k in 1..=MAX_LATENCY {
            if self.robust[k].score() < ROBUST_MARGIN * self.robust[d].score() {
                d = k;
            }
        }
        (d, self.robust[d].tau(), self.robust[d].decay())
    }

    /// Noisy telemetry: the reported rotor speeds `m.rotors` (decay `decay` per hold) corrected
    /// from the first-order model's prediction, n = c + (n_prev - c) e with `c` the command that
    /// moved them (none yet: the reports as they are), by the steady-state gain ([`steady_gain`]) for the noise the
    /// robust fit measured and a model error of [`ROTOR_MODEL_SIGMA`] per hold.
    pub fn filter_rotors(&mut self, m: &Measurement, c: Option<&[f64; 4]>, decay: f64) -> Measurement {
        let noise = self.robust.iter().map(RobustLag::residual_var).fold(f64::INFINITY, f64::min).sqrt();
        let est = match (self.rotor_est, c) {
            (Some(prev), Some(c)) if noise.is_finite() => {
                let k = steady_gain(ROTOR_MODEL_SIGMA, noise);
                std::array::from_fn(|i| {
                    let pred = c[i] + (prev[i] - c[i]) * decay;
                    pred + k * (m.rotors[i] - pred)
                })
            }
            _ => m.rotors,
        };
        self.rotor_est = Some(est);
        Measurement { rotors: est, ..*m }
    }
}
