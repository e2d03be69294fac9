//! The rotor lag estimate for noisy, quantised rotor telemetry (MODEL.md "Rotor telemetry";
//! issue 20): the same first-order response as [`crate::lag_estimate::LagEstimator`],
//! n_k - c = e (n_{k-1} - c) per rotor with c the command that acted over the hold, fitted by
//! least squares pooled over the flight instead of tick by tick to 0.1 %, so noise on the
//! reported speeds averages out instead of rejecting every tick.
//!
//! - **Fit.** e = S_xy / S_xx over the accepted ticks (x = n_{k-1} - c, y = n_k - c, all four
//!   rotors; holds within 20 % of the nominal one); the residual variance per rotor sample is
//!   s^2 = (S_yy - e S_xy) / N.
//! - **Outliers.** After [`WARMUP`] ticks a tick whose residual exceeds [`OUTLIER_K`]^2 times the
//!   expected 4 s^2 (plus the telemetry's rounding) is not fitted; it enters the score clipped.
//! - **Significance.** A decay within [`SIGNIFICANCE`] standard errors of 0 is no lag (noise alone
//!   gives a small positive or negative slope).
//! - **Latency.** One fit per candidate latency (as in [`crate::compensate`]); the candidate
//!   whose commands explain the rotors best has the smallest mean clipped residual
//!   ([`RobustLag::score`]).
use crate::controller::Measurement;
use crate::lag_estimate::{tau_of_decay, MAX_DECAY};

/// Ticks before outliers are rejected and before the fit is trusted.
pub const WARMUP: usize = 6;
/// A tick's residual beyond this many standard deviations is an outlier.
pub const OUTLIER_K: f64 = 4.0;
/// A decay must be this many standard errors above 0 to count as a lag.
pub const SIGNIFICANCE: f64 = 3.0;

/// The pooled fit of one candidate alignment (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct RobustLag {
    hold: f64,
    /// Rounding variance of one reported speed, (rad/s)^2 (a resolution r gives r^2 / 12).
    rounding: f64,
    sxx: f64,
    sxy: f64,
    syy: f64,
    /// Rotor samples fitted, and every tick's clipped residual summed, with the tick count.
    n: f64,
    clipped: f64,
    ticks: usize,
    last: Option<(f64, [f64; 4], [f64; 4])>,
}

impl RobustLag {
    /// A fit at the hold `hold` (s) for telemetry with resolution `resolution` (rad/s, 0 if
    /// unknown).
    pub fn new(hold: f64, resolution: f64) -> Self {
        RobustLag {
            hold,
            rounding: resolution * resolution / 12.0,
            sxx: 0.0,
            sxy: 0.0,
            syy: 0.0,
            n: 0.0,
            clipped: 0.0,
            ticks: 0,
            last: None,
        }
    }

    /// Forgets the evidence (a new flight).
    pub fn reset(&mut self) {
        *self = RobustLag::new(self.hold, 0.0).with_rounding(self.rounding);
    }

    fn with_rounding(mut self, r: f64) -> Self {
        self.rounding = r;
        self
    }

    /// The raw least-squares slope and its standard error.
    fn slope(&self) -> Option<(f64, f64)> {
        if self.ticks < WARMUP || self.sxx <= 0.0 {
            return None;
        }
        let e = self.sxy / self.sxx;
        let s2 = self.residual_var();
        Some((e, (s2 / self.sxx).sqrt()))
    }

    /// The residual variance per rotor sample of the pooled fit, (rad/s)^2 (infinite before
    /// two samples; at least the rounding variance).
    pub fn residual_var(&self) -> f64 {
        if self.n < 2.0 {
            return f64::INFINITY;
        }
        ((self.syy - self.sxy * self.sxy / self.sxx.max(1e-300)) / (self.n - 1.0)).max(self.rounding)
    }

    /// The decay over one hold (0: no significant lag).
    pub fn decay(&self) -> f64 {
        match self.slope() {
            Some((e, se)) if e > SIGNIFICANCE * se && e > 0.0 => e.min(MAX_DECAY),
            _ => 0.0,
        }
    }

    /// The time constant, s (0: ideal motors).
    pub fn tau(&self) -> f64 {
        tau_of_decay(self.decay(), self.hold)
    }

    /// How badly this alignment explains the ticks: the mean clipped residual per tick
    /// (infinite before [`WARMUP`] ticks).
    pub fn score(&self) -> f64 {
        if self.ticks < WARMUP {
            f64::INFINITY
        } else {
            self.clipped / self.ticks as f64
        }
    }

    /// Ticks seen.
    pub fn ticks(&self) -> usize {
        self.ticks
    }

    /// Learns from the rotor speeds `m.rotors` the last recorded command produced.
    pub fn observe(&mut self, m: &Measurement) {
        let Some((t0, n0, c)) = self.last else { return };
        let dt = m.t - t0;
        // Holds far from the nominal one (real time's jitter beyond 20 %) are not fitted.
        if (dt - self.hold).abs().is_nan() || (dt - self.hold).abs() > 0.2 * self.hold {
            return;
        }
        let (sxx, sxy, syy) = crate::lag_estimate::moments(&n0, &c, &m.rotors);
        // The tick's residual under the flight's fit so far (its own fit before there is one).
        let e = if self.sxx > 0.0 { self.sxy / self.sxx } else { sxy / sxx.max(1e-300) };
        let r = (syy - 2.0 * e * sxy + e * e * sxx).max(0.0);
        let limit = OUTLIER_K * OUTLIER_K * 4.0 * (self.residual_var() + self.rounding) + 1e-6 * sxx;
        self.ticks += 1;
        let outlier = self.ticks > WARMUP && r > limit;
        self.clipped += if self.ticks > WARMUP { r.min(limit) } else { r };
        if outlier {
            return;
        }
        self.sxx += sxx;
        self.sxy += sxy;
        self.syy += syy;
        self.n += 4.0;
    }

    /// Remembers this tick's reported speeds and the command sent for the coming hold.
    pub fn record(&mut self, m: &Measurement, command: &[f64; 4]) {
        self.last = Some((m.t, m.rotors, *command));
    }

    /// Forgets the last tick (its command is not known).
    pub fn skip(&mut self) {
        self.last = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lag_estimate::LagEstimator;
    use crate::state::State;
    use nalgebra::Vector3;
    use rand::{Rng, SeedableRng};
    use rand_distr::{Distribution, StandardNormal};

    fn meas(t: f64, rotors: [f64; 4]) -> Measurement {
        Measurement { t, state: State::at_rest(Vector3::zeros()), arms: [0.2; 4], rotors, ages: Default::default() }
    }

    /// Rotors with decay `e` per 0.1 s hold driven by random commands about hover, reported
    /// `d` holds late with relative noise `sigma` and rounded to `res`; each candidate latency
    /// 0..=2 fitted by a [`RobustLag`] and a [`LagEstimator`]. Returns (robust, exact) fits.
    fn fly(e: f64, d: usize, sigma: f64, res: f64, ticks: usize) -> (Vec<RobustLag>, Vec<LagEstimator>) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut robust = vec![RobustLag::new(0.1, res); 3];
        let mut exact = vec![LagEstimator::new(0.0, 0.1); 3];
        let mut truth = vec![[400.0; 4]; d + 1];
        let mut sent: Vec<[f64; 4]> = Vec::new(); // newest first
        for k in 0..ticks {
            let n = truth[truth.len() - 1 - d];
            let noisy = n.map(|x| {
                let xi: f64 = StandardNormal.sample(&mut rng);
                let y = x * (1.0 + sigma * xi);
                if res > 0.0 {
                    (y / res).round() * res
                } else {
                    y
                }
            });
            let m = meas(k as f64 * 0.1, noisy);
            robust.iter_mut().for_each(|f| f.observe(&m));
            exact.iter_mut().for_each(|f| f.observe(&m));
            let c: [f64; 4] = std::array::from_fn(|_| 400.0 + rng.gen_range(-60.0..60.0));
            sent.insert(0, c);
            for j in 0..3 {
                match sent.get(j) {
                    Some(c) => {
                        robust[j].record(&m, c);
                        exact[j].record(&m, c);
                    }
                    None => {
                        robust[j].skip();
                        exact[j].skip();
                    }
                }
            }
            let now = truth[truth.len() - 1];
            truth.push(std::array::from_fn(|i| c[i] + (now[i] - c[i]) * e));
        }
        (robust, exact)
    }

    fn best_robust(f: &[RobustLag]) -> usize {
        (0..f.len()).min_by(|a, b| f[*a].score().total_cmp(&f[*b].score())).unwrap()
    }

    fn best_exact(f: &[LagEstimator]) -> usize {
        (0..f.len()).max_by(|a, b| f[*a].evidence().total_cmp(&f[*b].evidence()).then(b.cmp(a))).unwrap()
    }

    /// Broken by fitting tick by tick (clearing the sums at each observe): the 2 % noise then
    /// scatters the estimate and the 10 % bound fails; with the latency score replaced by the
    /// raw residual of the latest tick, the latency check fails.
    #[test]
    fn the_robust_estimate_holds_under_two_percent_noise_and_quantisation_where_the_exact_one_does_not() {
        for (tau, d) in [(0.06, 0usize), (0.06, 1), (0.03, 0), (0.08, 2)] {
            let e = (-0.1f64 / tau).exp();
            let (robust, exact) = fly(e, d, 0.02, 1.0, 60);
            let k = best_robust(&robust);
            assert_eq!(k, d, "tau {tau}: the robust fit found latency {k}");
            let got = robust[k].tau();
            assert!((got - tau).abs() < 0.1 * tau, "tau {tau}, d {d}: robust {got}");
            // The tick-by-tick fit rejects nearly every noisy tick: it keeps the prior (no lag).
            let j = best_exact(&exact);
            let old = exact[j].tau();
            assert!((old - tau).abs() > 0.5 * tau, "tau {tau}, d {d}: the exact fit held ({old} at {j})");
        }
        // Ideal motors under the noise: no lag found.
        let (robust, _) = fly(0.0, 0, 0.02, 1.0, 60);
        assert_eq!(robust[best_robust(&robust)].tau(), 0.0);
    }

    #[test]
    fn on_exact_telemetry_it_agrees_with_the_exact_estimate() {
        let e = (-0.1f64 / 0.06).exp();
        let (robust, exact) = fly(e, 1, 0.0, 0.0, 30);
        assert_eq!(best_robust(&robust), 1);
        assert!((robust[1].tau() - exact[1].tau()).abs() < 1e-9, "{} vs {}", robust[1].tau(), exact[1].tau());
    }
}
