//! The online estimate of the rotors' first-order time constant (MODEL.md "The ground,
//! uncertainty and disturbances"), used by the recovery controller ([`crate::rotor_lag`]
//! has the derivation, "Estimate") and by the compensation ([`crate::compensate`], one per
//! candidate latency).
use crate::controller::Measurement;

/// The online estimate of the rotors' decay over one hold (see `rotor_lag`, "Estimate").
#[derive(Debug, Clone, PartialEq)]
pub struct LagEstimator {
    /// Decay assumed before any evidence (from the nominal profile).
    prior: f64,
    /// Nominal hold (the control interval), s.
    hold: f64,
    /// Sum of the weights and of the weighted decays (each converted to a hold of `hold`).
    weight: f64,
    weighted: f64,
    /// Sum of the movements of the ticks a first-order response did not explain.
    rejected: f64,
    /// Time, measured rotor speeds and the command of the last tick.
    last: Option<(f64, [f64; 4], [f64; 4])>,
}

/// Largest decay the estimates report (tau = 0.4 s at the 0.1 s hold), this one and
/// [`crate::lag_robust::RobustLag`].
pub(crate) const MAX_DECAY: f64 = 0.78;
/// The first-order time constant, s, whose response decays by `e` over one `hold` (s):
/// tau = -hold / ln e, and 0 for `e = 0` (ideal motors).
pub(crate) fn tau_of_decay(e: f64, hold: f64) -> f64 {
    if e > 0.0 {
        -hold / e.ln()
    } else {
        0.0
    }
}

/// Smallest decay that counts as a lag (tau = T/10).
const MIN_DECAY: f64 = 4.54e-5;
/// Smallest rotor movement (rad/s, root of the sum of squares over the rotors) a tick must show
/// to count, and the share of it a first-order response must explain.
const MIN_MOVE: f64 = 5.0;

/// The first-order fit's sums over the four rotors, x = n0 - c (the speed before the hold
/// against the command), y = n1 - c (after): (sum x^2, sum x y, sum y^2). The hold's factor
/// exp(-T/tau) is sum x y / sum x^2.
pub(crate) fn moments(n0: &[f64; 4], c: &[f64; 4], n1: &[f64; 4]) -> (f64, f64, f64) {
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for i in 0..4 {
        let (x, y) = (n0[i] - c[i], n1[i] - c[i]);
        sxx += x * x;
        sxy += x * y;
        syy += y * y;
    }
    (sxx, sxy, syy)
}
const MIN_FIT: f64 = 0.999;

impl LagEstimator {
    /// An estimator for motors believed to have time constant `tau` (s), at the hold `hold` (s).
    pub fn new(tau: f64, hold: f64) -> Self {
        let prior = if tau > 0.0 { (-hold / tau).exp().min(MAX_DECAY) } else { 0.0 };
        LagEstimator { prior, hold, weight: 0.0, weighted: 0.0, rejected: 0.0, last: None }
    }

    /// Forgets the evidence (a new flight).
    pub fn reset(&mut self) {
        *self = LagEstimator { last: None, weight: 0.0, weighted: 0.0, rejected: 0.0, ..*self };
    }

    /// The decay over one hold (0 for ideal motors).
    pub fn decay(&self) -> f64 {
        let e = if self.weight > 0.0 { self.weighted / self.weight } else { self.prior };
        if e < MIN_DECAY {
            0.0
        } else {
            e.min(MAX_DECAY)
        }
    }

    /// The estimated time constant, s (0 for ideal motors).
    pub fn tau(&self) -> f64 {
        tau_of_decay(self.decay(), self.hold)
    }

    /// Learns from the rotor speeds `m.rotors` that the last command produced.
    pub fn observe(&mut self, m: &Measurement) {
        let Some((t0, n0, c)) = self.last else { return };
        let dt = m.t - t0;
        if !(dt > 0.0 && dt < 4.0 * self.hold) {
            return;
        }
        let (sxx, sxy, syy) = moments(&n0, &c, &m.rotors);
        if sxx < MIN_MOVE * MIN_MOVE {
            return;
        }
        let slope = sxy / sxx;
        // The least-squares residual, against the movement the response has to explain.
        let residual = (syy - slope * sxy).max(0.0);
        if residual > (1.0 - MIN_FIT) * sxx || !(-0.05..1.0).contains(&slope) {
            self.rejected += sxx;
            return;
        }
        self.weight += sxx;
        self.weighted += sxx * slope.max(0.0).powf(self.hold / dt);
    }

    /// Remembers this tick's measured speeds and the command sent for the coming hold.
    pub fn record(&mut self, m: &Measurement, command: &[f64; 4]) {
        self.last = Some((m.t, m.rotors, *command));
    }

    /// Forgets the last tick (its command is not known): the next tick is not fitted.
    pub fn skip(&mut self) {
        self.last = None;
    }

    /// The rotor movement (rad^2/s^2, summed over the fitted ticks) a first-order response to the
    /// recorded commands explained, less the movement it did not explain: how well the
    /// commands recorded are the ones these rotors follow.
    pub fn evidence(&self) -> f64 {
        self.weight - self.rejected
    }
}
