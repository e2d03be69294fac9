//! Side-by-side timing of the blend methods on a fixed set of seeded random arm lengths (for a
//! `ccdrl bench weights` subcommand; the criterion bench `benches/weights.rs` is the fine-grained one).
use std::hint::black_box;
use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{maxnorm, BlendMethod};

/// Timing of one method.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Figure {
    /// The method.
    pub method: BlendMethod,
    /// Median time per solve (µs).
    pub median_us: f64,
    /// 90th-percentile time per solve (µs).
    pub p90_us: f64,
    /// Slowest solve (µs).
    pub max_us: f64,
    /// Points timed.
    pub n: usize,
}

/// The fixed benchmark inputs: `n` normalised points, uniform in `[0, 1]^4`, seed 7.
pub fn points(n: usize) -> Vec<[f64; 4]> {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    (0..n).map(|_| std::array::from_fn(|_| rng.gen::<f64>())).collect()
}

/// Times every method on [`points`]`(n)` (one solve per timing; lookup tables are built first,
/// outside the timings).
pub fn run(n: usize) -> Vec<Figure> {
    let _ = maxnorm::table();
    let pts = points(n);
    BlendMethod::ALL
        .into_iter()
        .map(|m| {
            let mut t: Vec<f64> = pts
                .iter()
                .map(|u| {
                    let s = Instant::now();
                    let w = m.weights_normalised(black_box(u));
                    let dt = s.elapsed().as_secs_f64() * 1e6;
                    black_box(w.ok());
                    dt
                })
                .collect();
            t.sort_by(f64::total_cmp);
            let q = |p: f64| crate::stats::quantile(&t, p);
            Figure { method: m, median_us: q(0.5), p90_us: q(0.9), max_us: q(1.0), n }
        })
        .collect()
}
