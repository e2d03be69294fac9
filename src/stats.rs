//! Small statistics shared by the benchmarks.

/// The `p`-quantile (0..=1, nearest rank) of `sorted`, which must be sorted ascending and non-empty.
pub fn quantile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}
