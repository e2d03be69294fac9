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
