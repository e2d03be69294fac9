//! Running mean and variance (parallel Welford), used for observation normalisation and reward scaling.
//!
//! Observation normalisation is one of the "documented improvements" allowed by issue 3; the
//! statistics are frozen into each policy file, so inference normalises exactly as training did.

use super::batched_mlp::IN;

/// Running mean/variance of a vector of `N` values (as Stable-Baselines3's `RunningMeanStd`).
#[derive(Clone, Debug, PartialEq)]
pub struct RunningMeanStd<const N: usize> {
    /// Mean of everything seen.
    pub mean: [f64; N],
    /// Population variance of everything seen.
    pub var: [f64; N],
    /// Number of samples (starts at 1e-4 so the first update dominates).
    pub count: f64,
}

impl<const N: usize> Default for RunningMeanStd<N> {
    fn default() -> Self {
        Self { mean: [0.0; N], var: [1.0; N], count: 1e-4 }
    }
}

impl<const N: usize> RunningMeanStd<N> {
    /// Adds a batch of samples.
    pub fn update(&mut self, batch: &[[f64; N]]) {
        let n = batch.len() as f64;
        if batch.is_empty() {
            return;
        }
        let mut bm = [0.0; N];
        for x in batch {
            for k in 0..N {
                bm[k] += x[k];
            }
        }
        for m in &mut bm {
            *m /= n;
        }
        let mut bv = [0.0; N];
        for x in batch {
            for k in 0..N {
                bv[k] += (x[k] - bm[k]).powi(2);
            }
        }
        for v in &mut bv {
            *v /= n;
        }
        let tot = self.count + n;
        for k in 0..N {
            let delta = bm[k] - self.mean[k];
            let m2 = self.var[k] * self.count + bv[k] * n + delta * delta * self.count * n / tot;
            self.mean[k] += delta * n / tot;
            self.var[k] = m2 / tot;
        }
        self.count = tot;
    }
}

/// Frozen observation normaliser: `clip((s - mean) / sqrt(var + 1e-8), -clip, clip)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObsNorm {
    /// Mean of each observation component.
    pub mean: [f64; IN],
    /// Variance of each observation component.
    pub var: [f64; IN],
    /// Clip of the normalised value.
    pub clip: f64,
}

impl ObsNorm {
    /// The identity normaliser (mean 0, variance 1, no clip).
    pub fn identity() -> Self {
        Self { mean: [0.0; IN], var: [1.0 - 1e-8; IN], clip: f64::INFINITY }
    }

    /// Freezes running statistics.
    pub fn from_running(r: &RunningMeanStd<IN>, clip: f64) -> Self {
        Self { mean: r.mean, var: r.var, clip }
    }

    /// Normalises one observation.
    #[inline]
    pub fn apply(&self, s: &[f64; IN]) -> [f64; IN] {
        let mut o = [0.0; IN];
        for k in 0..IN {
            o[k] = ((s[k] - self.mean[k]) / (self.var[k] + 1e-8).sqrt()).clamp(-self.clip, self.clip);
        }
        o
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn batched_updates_equal_one_big_update() {
        let data: Vec<[f64; 2]> = (0..100).map(|i| [i as f64, (i as f64).sin()]).collect();
        let mut a = RunningMeanStd::<2>::default();
        a.update(&data);
        let mut b = RunningMeanStd::<2>::default();
        for c in data.chunks(7) {
            b.update(c);
        }
        for k in 0..2 {
            assert!((a.mean[k] - b.mean[k]).abs() < 1e-9);
            assert!((a.var[k] - b.var[k]).abs() < 1e-9);
        }
        assert!((a.mean[0] - 49.5).abs() < 1e-3);
        assert!((a.var[0] - 833.25).abs() < 0.1);
    }
}
