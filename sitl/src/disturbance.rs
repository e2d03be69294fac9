//! The exact-sensor disturbance estimate (issue 21): the unmodelled acceleration (gusts, mass
//! and thrust errors) as the velocity the believed vehicle's prediction missed over a control
//! interval ([`crate::companion::Companion`] computes the misses), smoothed by [`DIST_GAIN`].
//!
//! It trusts the sensor to be exact, as the companion is told it is when it is told no noise. A
//! noisy state read as exact (the service's `[controller] sensor_noise` left unset on a noisy
//! vehicle) makes every miss mostly noise, and shown to a policy as gravity that noise tilts it
//! (issue 21's noise cell untold, 3 seeds: aborted at 4.5-7.9 rad/s). The estimate is therefore
//! withheld (zero) unless the misses are smooth: a disturbance changes little in one control
//! interval (a constant one not at all; MODEL.md's gusts, tau_g = 1 s, by about a third of
//! their spread), while measurement noise makes successive misses independent or worse (the
//! velocity noise of one tick enters two misses with opposite signs). Smooth means the mean
//! square of the change between successive misses below [`ROUGHNESS`] times the mean square of
//! the misses, both averaged over about [`WINDOW`] intervals, after [`WARM_UP`] misses. Seen
//! to fail once: at a roughness of 10 the noise is trusted in the unit test below.
use nalgebra::Vector3;

/// The smoothing of the estimate per control step. 1: none, the last step's miss as it is; with
/// an exact sensor the miss is exact, and smoothing only adds lag (issue 21's gust cell, 20
/// seeds, cc-DRL shown the estimate as gravity: 14, 8, 1 and 1 wall contacts at 0.35, 0.5, 0.7
/// and 1; it was 0.5 until then).
pub const DIST_GAIN: f64 = 1.0;

/// The same smoothing when the rotor telemetry is noisy
/// ([`crate::lag_select::LagSelect::noisy`]): with lagging motors the one-step prediction starts
/// from rotor speeds known only to the telemetry's noise (`config/scenarios/outside/
/// noise2_lag60.toml`, cc-DRL: 181.09 unsmoothed, 181.23 at 0.05; before the roughness test
/// below, the unsmoothed estimate shown as gravity had it aborted at 4.3 rad/s).
pub const DIST_GAIN_NOISY: f64 = 0.05;

/// Successive misses this rough (mean square change over mean square) are noise, not a
/// disturbance: white noise gives 2, a tick's velocity noise in two misses 3, a gust of
/// tau_g = 1 s about 0.2 and a constant force 0.
pub const ROUGHNESS: f64 = 1.0;

/// The averaging of the roughness test, control intervals.
pub const WINDOW: f64 = 10.0;

/// Misses seen before the estimate is trusted.
pub const WARM_UP: u32 = 5;

/// The estimate and its roughness test.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DisturbanceEstimate {
    dist: Vector3<f64>,
    last: Option<Vector3<f64>>,
    miss_sq: f64,
    change_sq: f64,
    seen: u32,
}

impl DisturbanceEstimate {
    /// Nothing seen.
    pub fn new() -> Self {
        Self::default()
    }

    /// Takes one interval's miss (m/s^2, world), or `None` when there was none to take (no
    /// measurement one interval before): the estimate and the test start again.
    /// `noisy_telemetry` selects [`DIST_GAIN_NOISY`].
    pub fn take(&mut self, miss: Option<Vector3<f64>>, noisy_telemetry: bool) {
        let Some(a) = miss else {
            *self = Self::default();
            return;
        };
        let gain = if noisy_telemetry { DIST_GAIN_NOISY } else { DIST_GAIN };
        self.dist += (a - self.dist) * gain;
        let k = 1.0 / WINDOW;
        self.miss_sq += (a.norm_squared() - self.miss_sq) * k;
        if let Some(last) = self.last {
            self.change_sq += ((a - last).norm_squared() - self.change_sq) * k;
        }
        self.last = Some(a);
        self.seen = self.seen.saturating_add(1);
    }

    /// True when the misses look like a disturbance, not noise (see the module docs).
    pub fn trusted(&self) -> bool {
        self.seen >= WARM_UP && self.change_sq <= ROUGHNESS * self.miss_sq
    }

    /// The estimate (world, m/s^2): zero unless [`DisturbanceEstimate::trusted`].
    pub fn value(&self) -> Vector3<f64> {
        if self.trusted() {
            self.dist
        } else {
            Vector3::zeros()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_distr::StandardNormal;

    fn gauss(rng: &mut rand::rngs::StdRng) -> Vector3<f64> {
        Vector3::new(rng.sample(StandardNormal), rng.sample(StandardNormal), rng.sample(StandardNormal))
    }

    #[test]
    fn a_constant_or_slow_disturbance_is_trusted_and_noise_is_withheld() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        let mut est = [
            DisturbanceEstimate::new(),
            DisturbanceEstimate::new(),
            DisturbanceEstimate::new(),
            DisturbanceEstimate::new(),
        ];
        let mut trusted = [0usize; 4];
        let c = Vector3::new(0.3, -0.2, 0.1);
        // A Gauss-Markov gust of tau_g = 1 s sampled every 0.1 s, 0.3 m/s^2 spread per axis.
        let rho: f64 = (-0.1f64).exp();
        let mut g = gauss(&mut rng) * 0.3;
        // Velocity noise of 5 cm/s read as exact: each tick's noise enters two misses.
        let mut n_prev = gauss(&mut rng) * 0.05;
        let ticks = 2000;
        for k in 0..ticks {
            g = g * rho + gauss(&mut rng) * (0.3 * (1.0 - rho * rho).sqrt());
            let n = gauss(&mut rng) * 0.05;
            let misses = [c, g, (n - n_prev) / 0.1, g + (n - n_prev) / 0.1];
            n_prev = n;
            for i in 0..4 {
                est[i].take(Some(misses[i]), false);
                trusted[i] += est[i].trusted() as usize;
                if est[i].trusted() {
                    assert!((est[i].value() - misses[i]).norm() < 1e-12, "taken as it is ({DIST_GAIN})");
                } else {
                    assert_eq!(est[i].value(), Vector3::zeros(), "withheld");
                }
            }
            if k + 1 < WARM_UP as usize {
                assert!(!est[0].trusted(), "not before {WARM_UP} misses");
            }
        }
        let share = trusted.map(|n| n as f64 / ticks as f64);
        eprintln!(
            "trusted: constant {:.3}, gust {:.3}, noise {:.3}, gust + noise {:.3}",
            share[0], share[1], share[2], share[3]
        );
        assert!(share[0] > 0.99 && share[1] > 0.9, "{share:?}");
        assert!(share[2] < 0.02 && share[3] < 0.05, "{share:?}");
        // No miss to take: everything starts again.
        est[0].take(None, false);
        assert_eq!(est[0], DisturbanceEstimate::new());
    }
}
