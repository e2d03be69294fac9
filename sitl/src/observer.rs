//! The companion's observer for a noisy state (issue 21): two coupled filters
//! ([`crate::state_filter`]) that differ only in how fast the horizontal unmodelled acceleration
//! may change ([`ProcessNoise::calm`], [`ProcessNoise::gusty`]), and the one whose surprises the
//! recent measurements make more likely flies (multiple-model adaptive estimation, with a hard
//! switch). A calm world's best filter trusts the model (its acceleration barely moves, so the
//! estimate's jitter is small); in gusts that filter lags the wind and its surprises outgrow
//! what its steady state expects, while the gusty one keeps up. One filter is run on the believed
//! vehicle's prediction; the other is carried as its offset from that one in the horizontal error
//! state, moved by the linear model of [`crate::tilt_gain`] (both see the same measurement, so
//! its surprise is this one's less the predicted offset). On a switch the estimate takes the
//! offset. Vertical, yaw and yaw-rate gains are the same in both.
use crate::scenario::SensorSpec;
use crate::state::State;
use crate::state_filter::{shift, ProcessNoise, StateFilter};
use crate::tilt_gain::{measured, transition, N};
use nalgebra::{SMatrix, SVector, Vector3};

/// The averaging of each filter's log-likelihood, control intervals (2 s at the paper's 10 Hz).
pub const WINDOW: f64 = 20.0;

/// Ticks before the first switch (at 0.5 N gusts with 1 cm noise the gusty filter takes over at
/// the 10th).
pub const WARM_UP: u32 = 5;

/// How much more likely (mean log-likelihood per control step, both horizontal axes) each filter
/// must be to take over from the other, [calm, gusty]: a hysteresis against switching on noise.
/// Measured on paper_asym (one seed each): with 1 cm noise alone the calm filter is the likelier
/// by 0.15-0.2, under 0.5 N gusts with that noise the gusty one by 4-9.
pub const MARGIN: [f64; 2] = [0.05, 0.5];

#[derive(Debug, Clone, PartialEq)]
struct Level {
    filter: StateFilter,
    s_inv: SMatrix<f64, 4, 4>,
    ln_det: f64,
}

impl Level {
    fn new(noise: &SensorSpec, process: &ProcessNoise, dt: f64, g: f64) -> Self {
        let filter = StateFilter::new(noise, process, dt, g);
        let s = filter.s_tilt();
        let s_inv = s.try_inverse().unwrap_or_else(SMatrix::zeros);
        let ln_det = s.determinant().max(f64::MIN_POSITIVE).ln();
        Level { filter, s_inv, ln_det }
    }

    /// The log-likelihood of one axis's surprise `y` (up to a constant).
    fn ll(&self, y: &SVector<f64, 4>) -> f64 {
        -0.5 * ((y.transpose() * self.s_inv * y)[(0, 0)] + self.ln_det)
    }
}

/// The two-filter observer (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Observer {
    levels: [Level; 2],
    f: SMatrix<f64, N, N>,
    /// The filter in use: 0 calm, 1 gusty.
    level: usize,
    /// The other filter's estimate less this one's, per horizontal axis (error state).
    shadow: [SVector<f64, N>; 2],
    /// Each filter's mean log-likelihood per control step, recent.
    lik: [f64; 2],
    seen: u32,
}

/// The filter an observer starts with: the calm one (the gusty one takes over within
/// [`WARM_UP`] ticks of a gust; starting gusty cost the noise cell 0.2 on its 3 seeds).
const START: usize = 0;

impl Observer {
    /// The observer for a sensor with `noise`, at control interval `dt` and gravity `g`.
    pub fn new(noise: &SensorSpec, dt: f64, g: f64) -> Self {
        let levels =
            [Level::new(noise, &ProcessNoise::calm(), dt, g), Level::new(noise, &ProcessNoise::gusty(), dt, g)];
        Observer { levels, f: transition(dt, g), level: START, shadow: [SVector::zeros(); 2], lik: [0.0; 2], seen: 0 }
    }

    /// True for an exact sensor: the estimate is the measurement.
    pub fn is_identity(&self) -> bool {
        self.levels.iter().all(|l| l.filter.is_identity())
    }

    /// A new flight.
    pub fn reset(&mut self) {
        self.level = START;
        self.shadow = [SVector::zeros(); 2];
        self.lik = [0.0; 2];
        self.seen = 0;
    }

    /// The filter in use (0 calm, 1 gusty).
    pub fn level(&self) -> usize {
        self.level
    }

    /// [`StateFilter::correct`] by the filter in use, the other carried along; the estimate
    /// switches to the other when it has been the likelier by [`MARGIN`] over the last
    /// [`WINDOW`] ticks.
    pub fn correct(&mut self, measured_state: &State, predicted: &State, accel: &mut Vector3<f64>) -> State {
        let (a, b) = (self.level, 1 - self.level);
        let s = self.levels[a].filter.surprise(measured_state, predicted, accel);
        let h = measured();
        let mut lik = [0.0; 2];
        for (axis, shadow) in self.shadow.iter_mut().enumerate() {
            let y = s.horizontal[axis];
            let prior = self.f * *shadow;
            let y_other = y - h * prior;
            lik[a] += self.levels[a].ll(&y);
            lik[b] += self.levels[b].ll(&y_other);
            *shadow = prior + self.levels[b].filter.k_tilt() * y_other - self.levels[a].filter.k_tilt() * y;
        }
        for (mean, now) in self.lik.iter_mut().zip(lik) {
            *mean += (now - *mean) / WINDOW;
        }
        self.seen = self.seen.saturating_add(1);
        let est = self.levels[a].filter.apply(&s, predicted, accel);
        if self.seen < WARM_UP || self.lik[b] <= self.lik[a] + MARGIN[b] {
            return est;
        }
        let est = shift(&est, accel, &self.shadow[0], &self.shadow[1]);
        self.shadow = self.shadow.map(|d| -d);
        self.level = b;
        est
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::UnitQuaternion;
    use rand::{Rng, SeedableRng};
    use rand_distr::StandardNormal;

    /// A vehicle at rest, pushed for the middle third of 300 s by a horizontal Gauss-Markov
    /// acceleration of spread 0.4 m/s^2 (0.5 N on the paper's vehicle, tau 1 s), measured with
    /// issue 21's 1 cm noise at 10 Hz; the prediction is the estimate carried one step on. Per
    /// third (its first 5 s left out): the share of ticks the observer flies the gusty filter,
    /// and the RMS horizontal position errors of the observer, the calm and the gusty filter.
    fn fly(seed: u64) -> [(f64, [f64; 3]); 3] {
        let (dt, g) = (0.1, 9.81);
        let noise = SensorSpec::gaussian(0.01, 0.05, 0.01, 0.02);
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let mut n = || -> f64 { rng.sample(StandardNormal) };
        let mut obs = Observer::new(&noise, dt, g);
        let alone = [
            StateFilter::new(&noise, &ProcessNoise::calm(), dt, g),
            StateFilter::new(&noise, &ProcessNoise::gusty(), dt, g),
        ];
        let rest = State::at_rest(Vector3::zeros());
        let (mut truth, mut a) = (rest, Vector3::zeros());
        let (mut est, mut acc) = ([rest; 3], [Vector3::zeros(); 3]);
        let mut out = [(0.0, [0.0; 3]); 3];
        let (third, settle) = (1000, 50);
        let rho: f64 = (-dt).exp();
        for k in 0..3 * third {
            let gust = if k / third == 1 { 0.4 } else { 0.0 };
            let a_next = if gust > 0.0 {
                a * rho + Vector3::new(n(), n(), 0.0) * (gust * (1.0 - rho * rho).sqrt())
            } else {
                a * 0.0
            };
            truth.p += truth.v * dt + (a + a_next) * (0.25 * dt * dt);
            truth.v += (a + a_next) * (0.5 * dt);
            a = a_next;
            let measured = State {
                p: truth.p + Vector3::new(n(), n(), n()) * 0.01,
                v: truth.v + Vector3::new(n(), n(), n()) * 0.05,
                q: UnitQuaternion::from_scaled_axis(Vector3::new(n(), n(), n()) * 0.01),
                w: Vector3::new(n(), n(), n()) * 0.02,
            };
            let phase = &mut out[k / third];
            for i in 0..3 {
                let predicted = State { p: est[i].p + est[i].v * dt, ..est[i] };
                est[i] = match i {
                    0 | 1 => alone[i].correct(&measured, &predicted, &mut acc[i]),
                    _ => obs.correct(&measured, &predicted, &mut acc[i]),
                };
                if k % third >= settle {
                    phase.1[(i + 1) % 3] += (est[i].p - truth.p).xy().norm_squared();
                }
            }
            if k % third >= settle {
                phase.0 += (obs.level() == 1) as usize as f64;
            }
        }
        let m = (third - settle) as f64;
        out.map(|(share, sq)| (share / m, sq.map(|x| (x / m).sqrt())))
    }

    /// In calm air the calm filter flies (its estimate the better), in gusts the gusty one, and
    /// back again when the gusts stop (most of the time: the calm filter's acceleration estimate
    /// forgets the gust slowly, seed 2 took 8 s); the observer's position error is within 5 % of
    /// the better filter's in each third. Seen to fail with the shadow's surprise taken as this filter's own
    /// (`y_other = y`: in gusts it then keeps switching back to the calm filter).
    #[test]
    fn the_observer_flies_the_calm_filter_in_calm_air_and_the_gusty_one_in_gusts() {
        for seed in [1, 2] {
            let [before, gusts, after] = fly(seed);
            eprintln!("seed {seed}: (gusty share, [obs, calm, gusty] m) {before:.4?} {gusts:.4?} {after:.4?}");
            for (calm_air, (share, [obs, calm, gusty])) in [(true, before), (false, gusts), (true, after)] {
                if calm_air {
                    assert!(share < 0.15 && calm < gusty && obs < 1.05 * calm, "{share} {obs} {calm} {gusty}");
                } else {
                    assert!(share > 0.95 && gusty < calm && obs < 1.05 * gusty, "{share} {obs} {calm} {gusty}");
                }
            }
        }
    }
}
