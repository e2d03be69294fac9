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
    /// Slowest sample, per solve (µs): the slowest single solve when `batch` is 1, else the
    /// slowest batch's mean.
    pub max_us: f64,
    /// Solves timed.
    pub n: usize,
    /// Consecutive solves per timing sample (1 for methods slower than [`MIN_SAMPLE_US`]).
    pub batch: usize,
}

/// Shortest timing sample, µs. A solve of the fast methods takes well under 0.1 µs, not much
/// more than reading the clock (tens of ns), so those are timed [`Figure::batch`] solves at a
/// time.
pub const MIN_SAMPLE_US: f64 = 2.0;

/// Largest batch.
const MAX_BATCH: usize = 1024;

/// The fixed benchmark inputs: `n` normalised points, uniform in `[0, 1]^4`, seed 7.
pub fn points(n: usize) -> Vec<[f64; 4]> {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    (0..n).map(|_| std::array::from_fn(|_| rng.gen::<f64>())).collect()
}

/// Times every method on [`points`]`(n)`: one sample per solve for the slow methods, and for
/// those faster than [`MIN_SAMPLE_US`] per solve one sample per batch of consecutive solves (the
/// batch sized from a calibration run, so that a sample lasts at least that long), each sample
/// divided by its batch. Lookup tables are built first, outside the timings.
pub fn run(n: usize) -> Vec<Figure> {
    let _ = maxnorm::table();
    let pts = points(n);
    BlendMethod::ALL
        .into_iter()
        .map(|m| {
            let solve = |u: &[f64; 4]| black_box(m.weights_normalised(black_box(u)).ok());
            // Calibration: the mean time of up to 256 solves.
            let k = pts.len().min(256);
            let s = Instant::now();
            for u in &pts[..k] {
                solve(u);
            }
            let per_us = s.elapsed().as_secs_f64() * 1e6 / k as f64;
            let batch = ((MIN_SAMPLE_US / per_us.max(1e-6)).ceil() as usize).clamp(1, MAX_BATCH).min(pts.len());
            let mut t: Vec<f64> = pts
                .chunks(batch)
                .filter(|c| c.len() == batch)
                .map(|c| {
                    let s = Instant::now();
                    for u in c {
                        solve(u);
                    }
                    s.elapsed().as_secs_f64() * 1e6 / batch as f64
                })
                .collect();
            t.sort_by(f64::total_cmp);
            let q = |p: f64| crate::stats::quantile(&t, p);
            Figure { method: m, median_us: q(0.5), p90_us: q(0.9), max_us: q(1.0), n: t.len() * batch, batch }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_methods_are_timed_in_batches_and_slow_ones_one_solve_at_a_time() {
        let figs = run(4000);
        for f in &figs {
            assert!(f.batch >= 1 && f.n >= 4000 / 2 && f.n <= 4000, "{f:?}");
            assert!(f.median_us > 0.0 && f.median_us <= f.p90_us && f.p90_us <= f.max_us, "{f:?}");
            // A sample lasts at least about MIN_SAMPLE_US (the calibration may be off by a few).
            assert!(f.batch == 1 || f.median_us * f.batch as f64 >= MIN_SAMPLE_US / 4.0, "{f:?}");
        }
        let by = |m: BlendMethod| figs.iter().find(|f| f.method == m).unwrap();
        // nearest is a rounding: far below the clock's cost, so batched; SLSQP is tens of µs.
        assert!(by(BlendMethod::Nearest).batch > 1, "{:?}", by(BlendMethod::Nearest));
        assert_eq!(by(BlendMethod::Slsqp).batch, 1, "{:?}", by(BlendMethod::Slsqp));
    }
}
