//! The Beta action distribution of eq. 8: parameters from the actor head, sampling, log-density,
//! entropy and their score-function gradients, all in f64.
//!
//! Numerics follow `spec/PITFALLS.md` ("Beta-policy PPO numerics"): samples are clamped to
//! `[SAMPLE_EPS, 1 - SAMPLE_EPS]`, alpha and beta are capped at `PARAM_MAX`, and only the
//! score-function gradients d log f / d(alpha, beta) are used (no reparameterised gradients).

use rand::Rng;
use rand_distr::Distribution;
use statrs::function::gamma::{digamma, ln_gamma};

/// Samples are clamped to `[SAMPLE_EPS, 1 - SAMPLE_EPS]` so that the log-density stays finite.
pub const SAMPLE_EPS: f64 = 1e-6;
/// Upper cap of alpha and beta (keeps lgamma sums accurate; a std of about 0.3 % of n_max at the cap).
pub const PARAM_MAX: f64 = 1.0e4;

/// softplus(z) + 1 (eq. 10 plus one, Section III-B), capped at `PARAM_MAX`, and its derivative.
#[inline]
pub fn param_from_raw(z: f64) -> (f64, f64) {
    let e = (-z.abs()).exp();
    let v = z.max(0.0) + e.ln_1p() + 1.0;
    if v >= PARAM_MAX {
        (PARAM_MAX, 0.0)
    } else {
        // sigmoid(z) from e = exp(-|z|)
        let sig = if z >= 0.0 { 1.0 / (1.0 + e) } else { e / (1.0 + e) };
        (v, sig)
    }
}

/// The raw head output z with softplus(z) + 1 = `v` (for `v > 1`), to set a head bias.
pub fn raw_from_param(v: f64) -> f64 {
    let s = v - 1.0;
    // softplus^-1(s) = ln(e^s - 1) = s + ln(1 - e^-s)
    s + (-(-s).exp()).ln_1p()
}

/// ln B(a, b).
#[inline]
pub fn ln_beta(a: f64, b: f64) -> f64 {
    ln_gamma(a) + ln_gamma(b) - ln_gamma(a + b)
}

/// Log-density ln f(x; a, b) of eq. 8 (x is clamped first).
#[inline]
pub fn log_prob(x: f64, a: f64, b: f64) -> f64 {
    let x = clamp_sample(x);
    (a - 1.0) * x.ln() + (b - 1.0) * (-x).ln_1p() - ln_beta(a, b)
}

/// Differential entropy of Beta(a, b).
#[inline]
pub fn entropy(a: f64, b: f64) -> f64 {
    ln_beta(a, b) - (a - 1.0) * digamma(a) - (b - 1.0) * digamma(b) + (a + b - 2.0) * digamma(a + b)
}

/// Score-function gradient (d/da, d/db) of ln f(x; a, b).
#[inline]
pub fn d_log_prob(x: f64, a: f64, b: f64) -> (f64, f64) {
    let x = clamp_sample(x);
    let dab = digamma(a + b);
    (x.ln() - digamma(a) + dab, (-x).ln_1p() - digamma(b) + dab)
}

/// Gradient (d/da, d/db) of the entropy.
#[inline]
pub fn d_entropy(a: f64, b: f64) -> (f64, f64) {
    let t = (a + b - 2.0) * trigamma(a + b);
    (t - (a - 1.0) * trigamma(a), t - (b - 1.0) * trigamma(b))
}

/// Everything PPO needs of one Beta(a, b) at one sample, sharing the special-function calls.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Terms {
    /// ln f(x; a, b).
    pub log_prob: f64,
    /// Entropy.
    pub entropy: f64,
    /// d ln f / d(a, b) (score function).
    pub d_log_prob: (f64, f64),
    /// d entropy / d(a, b).
    pub d_entropy: (f64, f64),
}

impl Terms {
    /// Terms at a sample with precomputed `ln_x` = ln x and `ln_1mx` = ln(1 - x) (x clamped).
    #[inline]
    pub fn new(ln_x: f64, ln_1mx: f64, a: f64, b: f64) -> Self {
        let ab = a + b;
        let lnb = ln_gamma(a) + ln_gamma(b) - ln_gamma(ab);
        let (da, db, dab) = (digamma(a), digamma(b), digamma(ab));
        let t = (ab - 2.0) * trigamma(ab);
        Self {
            log_prob: (a - 1.0) * ln_x + (b - 1.0) * ln_1mx - lnb,
            entropy: lnb - (a - 1.0) * da - (b - 1.0) * db + (ab - 2.0) * dab,
            d_log_prob: (ln_x - da + dab, ln_1mx - db + dab),
            d_entropy: (t - (a - 1.0) * trigamma(a), t - (b - 1.0) * trigamma(b)),
        }
    }
}

/// (ln x, ln(1 - x)) of a sample, clamped first.
#[inline]
pub fn log_pair(x: f64) -> (f64, f64) {
    let x = clamp_sample(x);
    (x.ln(), (-x).ln_1p())
}

/// Mean a / (a + b): the deterministic action of Section III-A.
#[inline]
pub fn mean(a: f64, b: f64) -> f64 {
    a / (a + b)
}

/// Clamp to `[SAMPLE_EPS, 1 - SAMPLE_EPS]`.
#[inline]
pub fn clamp_sample(x: f64) -> f64 {
    x.clamp(SAMPLE_EPS, 1.0 - SAMPLE_EPS)
}

/// One clamped sample of Beta(a, b).
#[inline]
pub fn sample<R: Rng>(rng: &mut R, a: f64, b: f64) -> f64 {
    match rand_distr::Beta::new(a, b) {
        Ok(d) => clamp_sample(d.sample(rng)),
        Err(_) => clamp_sample(mean(a, b)),
    }
}

/// Trigamma psi'(x) for x > 0: recurrence up to x >= 10, then the asymptotic series (error < 1e-13).
pub fn trigamma(mut x: f64) -> f64 {
    let mut acc = 0.0;
    while x < 10.0 {
        acc += 1.0 / (x * x);
        x += 1.0;
    }
    let z = 1.0 / (x * x);
    // psi'(x) ~ 1/x + 1/(2x^2) + 1/(6x^3) - 1/(30x^5) + 1/(42x^7) - 1/(30x^9) + 5/(66x^11)
    let series = z * (1.0 / 6.0 - z * (1.0 / 30.0 - z * (1.0 / 42.0 - z * (1.0 / 30.0 - z * 5.0 / 66.0))));
    acc + 1.0 / x + z / 2.0 + series / x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trigamma_matches_known_values() {
        // psi'(1) = pi^2/6, psi'(1/2) = pi^2/2 (closed forms).
        let pi2 = std::f64::consts::PI.powi(2);
        assert!((trigamma(1.0) - pi2 / 6.0).abs() < 1e-12);
        assert!((trigamma(0.5) - pi2 / 2.0).abs() < 1e-12);
        // psi'(x) - psi'(x+1) = 1/x^2.
        assert!((trigamma(3.3) - trigamma(4.3) - 1.0 / (3.3f64 * 3.3)).abs() < 1e-13);
    }

    #[test]
    fn param_and_raw_are_inverse() {
        for v in [1.01, 1.7, 7.48, 12.5, 300.0] {
            let (back, _) = param_from_raw(raw_from_param(v));
            assert!((back - v).abs() < 1e-9 * v, "{v} -> {back}");
        }
    }

    #[test]
    fn param_is_capped_with_zero_gradient() {
        assert_eq!(param_from_raw(1e6), (PARAM_MAX, 0.0));
    }
}
