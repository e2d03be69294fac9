//! Continuity in `l` of the blend weights along a smooth interior path (issue 4, "weight
//! switching"): the Kuhn simplex and multilinear weights change in proportion to the step, while
//! the global max-norm weights of eq. 25b jump when the optimal basis switches (up to about 0.5
//! between nearby points). The test measures and reports the largest jump of each method.
use ccdrl::weights::{objective, reconstruct, BlendMethod, Weights};

const L_MIN: f64 = 0.15;
const L_MAX: f64 = 0.25;

/// A smooth closed path through the interior: each arm on its own sinusoid (as in the
/// `morph_sweep` mission), staying 5% clear of the faces.
fn path(t: f64) -> [f64; 4] {
    let tau = std::f64::consts::TAU;
    let f = [1.0, 2.0, 3.0, 5.0];
    let ph = [0.0, 1.3, 2.1, 0.4];
    std::array::from_fn(|i| 0.2 + 0.045 * (f[i] * tau * t + ph[i]).sin())
}

fn max_abs_diff(a: &Weights, b: &Weights) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

/// Largest weight change between consecutive points and the largest path step (m).
fn largest_jump(m: BlendMethod, n: usize) -> (f64, f64) {
    let mut prev = m.weights(&path(0.0), L_MIN, L_MAX).unwrap();
    let mut pl = path(0.0);
    let (mut jump, mut step) = (0.0f64, 0.0f64);
    for k in 1..=n {
        let l = path(k as f64 / n as f64);
        let w = m.weights(&l, L_MIN, L_MAX).unwrap();
        jump = jump.max(max_abs_diff(&w, &prev));
        step = step.max(l.iter().zip(&pl).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max));
        prev = w;
        pl = l;
    }
    (jump, step)
}

#[test]
fn simplex_and_multilinear_weights_change_in_proportion_to_the_step() {
    let n = 20_000;
    for m in [BlendMethod::Simplex, BlendMethod::Multilinear] {
        let (jump, step) = largest_jump(m, n);
        // Lipschitz: a weight moves by at most 2 * (step / (l_max - l_min)) (simplex: a
        // difference of two coordinates; multilinear: sum of partials of a product <= 1 each).
        let du = step / (L_MAX - L_MIN);
        eprintln!("{m}: largest weight change {jump:.2e} for a step of {du:.2e} (normalised)");
        assert!(jump <= 4.0 * du + 1e-12, "{m}: jump {jump} for step {du}");
    }
}

#[test]
fn maxnorm_weights_jump_along_a_smooth_path_while_the_objective_stays_continuous() {
    let n = 20_000;
    let (jump, step) = largest_jump(BlendMethod::Maxnorm, n);
    let du = step / (L_MAX - L_MIN);
    eprintln!("maxnorm: largest weight change {jump:.3} for a step of {du:.2e} (normalised)");
    // The optimal basis switches somewhere along the path, so the weights jump by far more than
    // the step: by 0.5 on this path (issue 4 reports up to 0.5).
    assert!(jump > 100.0 * du, "no switching seen: {jump}");
    assert!(jump >= 0.25, "the largest switch is only {jump}");
    // Each point's weights are still a valid blend and the global maximiser: a convex
    // combination that reproduces the arm lengths, with an objective no smaller than that of
    // the continuous blends (which are feasible too) at the same point.
    let mut beat = 0;
    for k in 0..=n {
        let l = path(k as f64 / n as f64);
        let w = BlendMethod::Maxnorm.weights(&l, L_MIN, L_MAX).unwrap();
        let sum: f64 = w.iter().sum();
        assert!((sum - 1.0).abs() < 1e-9 && w.iter().all(|&x| (-1e-12..=1.0 + 1e-12).contains(&x)), "{l:?}: {w:?}");
        let back = reconstruct(&w, L_MIN, L_MAX);
        assert!(back.iter().zip(&l).all(|(a, b)| (a - b).abs() < 1e-9), "{l:?} reconstructed as {back:?}");
        let f = objective(&w);
        for m in [BlendMethod::Simplex, BlendMethod::Multilinear] {
            let g = objective(&m.weights(&l, L_MIN, L_MAX).unwrap());
            assert!(f >= g - 1e-12, "{l:?}: maxnorm {f} < {m} {g}");
            beat += usize::from(f > g + 1e-6);
        }
    }
    assert!(beat > n, "maxnorm is strictly better than the continuous blends at only {beat} points");
    // The optimal value itself is continuous (a maximum of continuous functions over a
    // continuously moving polytope): consecutive objectives differ in proportion to the step.
    let mut prev = objective(&BlendMethod::Maxnorm.weights(&path(0.0), L_MIN, L_MAX).unwrap());
    let mut worst = 0.0f64;
    for k in 1..=n {
        let f = objective(&BlendMethod::Maxnorm.weights(&path(k as f64 / n as f64), L_MIN, L_MAX).unwrap());
        worst = worst.max((f - prev).abs());
        prev = f;
    }
    eprintln!("maxnorm: largest objective change {worst:.2e}");
    assert!(worst <= 10.0 * du);
}
