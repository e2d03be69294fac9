//! The Beta distribution of eq. 8: log-density and entropy equal reference values, the
//! score-function gradients equal finite differences, and sampling is seeded and in (0, 1).
//!
//! Golden numbers: `scipy.stats.beta.logpdf(x, a, b)` and `scipy.stats.beta.entropy(a, b)`,
//! scipy 1.17.1 (printed with `repr`), plus the closed form H(Beta(1, 1)) = 0.
use ccdrl::policy::beta;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const GOLDEN: [(f64, f64, f64, f64, f64); 6] = [
    (0.3, 2.0, 3.0, 0.5675839575845993, -0.2349066497880008),
    (0.374, 7.48, 12.52, 1.2912572977036625, -0.8360325926149983),
    (0.9, 1.5, 1.2, 0.12777960486594342, -0.04366567067071725),
    (0.01, 50.0, 400.0, -71.71248833049964, -2.798870331535909),
    (0.5, 1000.0, 1200.0, -5.485421916596806, -3.1266967984556686),
    (1e-06, 1.0001, 3.0, 1.0974120641394784, -0.43188886501545953),
];

#[test]
fn log_density_and_entropy_equal_scipy() {
    for (x, a, b, lp, h) in GOLDEN {
        let (lx, l1x) = beta::log_pair(x);
        let t = beta::Terms::new(lx, l1x, a, b);
        assert!((beta::log_prob(x, a, b) - lp).abs() < 1e-9 * lp.abs().max(1.0), "logpdf({x},{a},{b})");
        assert!((t.log_prob - lp).abs() < 1e-9 * lp.abs().max(1.0));
        assert!((beta::entropy(a, b) - h).abs() < 1e-9, "entropy({a},{b})");
        assert!((t.entropy - h).abs() < 1e-9);
    }
    assert!(beta::entropy(1.0, 1.0).abs() < 1e-12);
}

#[test]
fn score_and_entropy_gradients_equal_finite_differences() {
    let h = 1e-6;
    for (x, a, b, _, _) in GOLDEN {
        let (lx, l1x) = beta::log_pair(x);
        let t = beta::Terms::new(lx, l1x, a, b);
        let fa = (beta::log_prob(x, a + h, b) - beta::log_prob(x, a - h, b)) / (2.0 * h);
        let fb = (beta::log_prob(x, a, b + h) - beta::log_prob(x, a, b - h)) / (2.0 * h);
        let ea = (beta::entropy(a + h, b) - beta::entropy(a - h, b)) / (2.0 * h);
        let eb = (beta::entropy(a, b + h) - beta::entropy(a, b - h)) / (2.0 * h);
        let tol = |v: f64| 1e-5 * v.abs().max(1.0);
        assert!((t.d_log_prob.0 - fa).abs() < tol(fa), "dlogp/da at ({x},{a},{b})");
        assert!((t.d_log_prob.1 - fb).abs() < tol(fb), "dlogp/db at ({x},{a},{b})");
        assert!((t.d_entropy.0 - ea).abs() < tol(ea), "dH/da at ({a},{b})");
        assert!((t.d_entropy.1 - eb).abs() < tol(eb), "dH/db at ({a},{b})");
    }
}

#[test]
fn log_density_is_finite_at_the_boundaries_because_samples_are_clamped() {
    for x in [0.0, 1.0, -0.5, 1.5] {
        assert!(beta::log_prob(x, 3.0, 2.0).is_finite());
    }
}

#[test]
fn seeded_samples_are_reproducible_bit_for_bit_and_inside_the_unit_interval() {
    let draw = || {
        let mut r = ChaCha8Rng::seed_from_u64(9);
        (0..1000).map(|_| beta::sample(&mut r, 7.48, 12.52)).collect::<Vec<f64>>()
    };
    let (s1, s2) = (draw(), draw());
    assert!(s1.iter().zip(&s2).all(|(a, b)| a.to_bits() == b.to_bits()));
    assert!(s1.iter().all(|&x| x > 0.0 && x < 1.0));
    let mean = s1.iter().sum::<f64>() / 1000.0;
    assert!((mean - 0.374).abs() < 0.01, "sample mean {mean}");
}

#[test]
fn deterministic_action_is_the_mean() {
    assert!((beta::mean(7.48, 12.52) - 0.374).abs() < 1e-12);
}
