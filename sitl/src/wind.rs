//! Wind (MODEL.md "Wind"): F = F_const + F_gust(t), each gust axis a first-order Gauss-Markov
//! process dF = -F / tau_g dt + sigma_g sqrt(2 / tau_g) dW.
//!
//! It is advanced with its exact discretisation over a step h: F' = a F + sigma_g sqrt(1 - a^2) xi,
//! a = exp(-h / tau_g), xi ~ N(0, 1), so the stationary standard deviation is exactly sigma_g and
//! the autocorrelation at lag s is exp(-s / tau_g), whatever the step. The first value is drawn
//! from the stationary law.
use crate::scenario::WindSpec;
use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// The wind process of one flight. Deterministic for its seed.
#[derive(Debug, Clone)]
pub struct Wind {
    spec: WindSpec,
    gust: Vector3<f64>,
    rng: ChaCha8Rng,
    /// (h, a, sigma_g sqrt(1 - a^2)) of the last step length, cached.
    coeffs: (f64, f64, f64),
}

impl Wind {
    /// The wind for `spec`, gusts drawn from `seed` (its own stream).
    pub fn new(spec: WindSpec, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(2);
        let mut w = Wind { spec, gust: Vector3::zeros(), rng, coeffs: (f64::NAN, 0.0, 0.0) };
        if spec.sigma_g > 0.0 {
            w.gust = w.normal3() * spec.sigma_g;
        }
        w
    }

    /// No wind at all.
    pub fn calm() -> Self {
        Self::new(WindSpec::default(), 0)
    }

    fn normal3(&mut self) -> Vector3<f64> {
        let mut n = || -> f64 { StandardNormal.sample(&mut self.rng) };
        Vector3::new(n(), n(), n())
    }

    /// The force now, N (world ENU).
    pub fn force(&self) -> Vector3<f64> {
        Vector3::from(self.spec.force) + self.gust
    }

    /// The expected mean force over the next `span` seconds given the force now (the best
    /// prediction from anything observed up to now, the process being Markov): F_const plus the
    /// gust times (tau_g / span) (1 - exp(-span / tau_g)).
    pub fn expected_mean_force(&self, span: f64) -> Vector3<f64> {
        let decay = if self.spec.sigma_g > 0.0 && span > 0.0 {
            let x = span / self.spec.tau_g;
            (1.0 - (-x).exp()) / x
        } else {
            1.0
        };
        Vector3::from(self.spec.force) + self.gust * decay
    }

    /// Advances the gusts by `h` seconds.
    pub fn advance(&mut self, h: f64) {
        if self.spec.sigma_g <= 0.0 || h <= 0.0 {
            return;
        }
        if self.coeffs.0 != h {
            let a = (-h / self.spec.tau_g).exp();
            self.coeffs = (h, a, self.spec.sigma_g * (1.0 - a * a).sqrt());
        }
        let (_, a, b) = self.coeffs;
        self.gust = self.gust * a + self.normal3() * b;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The causal oracle's prediction ([`Wind::expected_mean_force`]) is the conditional mean of
    /// the coming interval's force: from one gust state, the mean over 4,000 independent futures
    /// of the force averaged over 0.1 s (50 steps of 2 ms) is within 4 standard errors of it, on
    /// each axis, and the force now (no decay, 1.0 N, 0.05 N above) is not. Seen to fail with
    /// the decay left out.
    #[test]
    fn the_expected_mean_force_is_the_conditional_mean_of_the_coming_interval() {
        let spec = WindSpec { force: [0.2, 0.0, -0.1], sigma_g: 0.5, tau_g: 1.0 };
        let g0 = Vector3::new(1.0, -0.6, 0.3);
        let (h, n, runs) = (0.002, 50, 4000);
        let mut sum = Vector3::zeros();
        let mut sq = Vector3::zeros();
        for seed in 0..runs {
            let mut w = Wind::new(spec, seed);
            w.gust = g0;
            let mut mean = Vector3::zeros();
            for _ in 0..n {
                mean += w.force();
                w.advance(h);
            }
            mean /= n as f64;
            sum += mean;
            sq += mean.component_mul(&mean);
        }
        let avg = sum / runs as f64;
        let var = sq / runs as f64 - avg.component_mul(&avg);
        let mut w = Wind::new(spec, 0);
        w.gust = g0;
        let want = w.expected_mean_force(h * n as f64);
        for i in 0..3 {
            let se = (var[i] / runs as f64).sqrt();
            assert!((avg[i] - want[i]).abs() < 4.0 * se, "axis {i}: {} vs {} (se {se})", avg[i], want[i]);
        }
        let now = w.force();
        let se0 = (var[0] / runs as f64).sqrt();
        assert!((avg[0] - now[0]).abs() > 8.0 * se0, "the force now is no prediction: {} vs {}", avg[0], now[0]);
        // No gusts: the constant force.
        let calm = Wind::new(WindSpec { force: [0.3, 0.0, 0.0], ..WindSpec::default() }, 0);
        assert_eq!(calm.expected_mean_force(0.1), Vector3::new(0.3, 0.0, 0.0));
    }
}
