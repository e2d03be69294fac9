//! The simulator's `BatchEnv` as a [`VecEnv`]: `Crashed` is terminal, `TimeLimit` a truncation.
//!
//! The first `n - n_random` copies start every episode at the nominal start, the last
//! `n_random` copies at `StartDist::default_random()` starts (see `random_start_fraction` in
//! `config/ppo.toml`). With domain randomisation, the last `fraction` of each of the two groups
//! fly a randomised world, its ranges following the curriculum.
//!
//! With a command-rate penalty ([`SitlVecEnv::with_smoothing`], `smooth_coef` in the PPO
//! config) the reward the learner sees is eq. 20b less c * sum_i (a_i - a_i,prev)^2 (a = u /
//! n_max, the clipped action), from an episode's second step on; episode returns stay eq. 20b.

use super::config::TrainRandomise;
use super::vec_env::{EnvStep, Outcome, VecEnv, ACT};
use crate::policy::batched_mlp::IN;
use ccdrl_sitl::batch::{BatchEnv, BatchStep};
use ccdrl_sitl::env::{Done, EnvConfig, StartDist};

/// Nominal-start and random-start `BatchEnv`s (each split into nominal and randomised worlds)
/// with their output buffers.
pub struct SitlVecEnv {
    parts: Vec<(BatchEnv, Vec<BatchStep>)>,
    n: usize,
    randomise: Option<TrainRandomise>,
    /// The command-rate penalty c, and each copy's previous clipped action (None at a start).
    smooth: f64,
    prev: Vec<Option<[f64; ACT]>>,
}

impl SitlVecEnv {
    /// `n` environments of `cfg`, the last `n_random` of them with random starts; seeded by `seed`.
    pub fn new(cfg: EnvConfig, n: usize, n_random: usize, seed: u64) -> Self {
        Self::randomised(cfg, n, n_random, None, seed)
    }

    /// As [`SitlVecEnv::new`], with a randomised world for `randomise.fraction` of each group.
    pub fn randomised(cfg: EnvConfig, n: usize, n_random: usize, randomise: Option<TrainRandomise>, seed: u64) -> Self {
        let n_random = n_random.min(n);
        let mut parts = Vec::new();
        let nominal = EnvConfig { start: StartDist::Nominal, randomise: None, ..cfg };
        let random = EnvConfig { start: StartDist::default_random(), randomise: None, ..cfg };
        for (c, k, s) in [(nominal, n - n_random, seed), (random, n_random, seed ^ 0x5eed)] {
            let k_dr = randomise.map(|r| (r.fraction * k as f64).round() as usize).unwrap_or(0).min(k);
            if k - k_dr > 0 {
                parts.push((BatchEnv::new(c, k - k_dr, s), vec![BatchStep::default(); k - k_dr]));
            }
            if let (Some(r), true) = (randomise, k_dr > 0) {
                let c = EnvConfig { randomise: Some(r.world), ..c };
                parts.push((BatchEnv::new(c, k_dr, s ^ 0xd0a1), vec![BatchStep::default(); k_dr]));
            }
        }
        let mut v = Self { parts, n, randomise, smooth: 0.0, prev: vec![None; n] };
        v.set_progress(0.0);
        v
    }

    /// With the command-rate penalty `c` (see the module docs).
    pub fn with_smoothing(mut self, c: f64) -> Self {
        self.smooth = c;
        self
    }
}

impl VecEnv for SitlVecEnv {
    fn num_envs(&self) -> usize {
        self.n
    }

    fn set_progress(&mut self, progress: f64) {
        if let Some(r) = self.randomise {
            let s = r.scale(progress);
            self.parts.iter_mut().for_each(|(b, _)| b.set_scale(s));
        }
    }

    fn reset_all(&mut self, obs: &mut [[f64; IN]]) {
        self.prev.iter_mut().for_each(|p| *p = None);
        let mut off = 0;
        for (b, _) in &mut self.parts {
            let k = b.len();
            b.reset_all(&mut obs[off..off + k]);
            off += k;
        }
    }

    fn step_all(&mut self, actions: &[[f64; ACT]], out: &mut [EnvStep]) {
        let mut off = 0;
        for (b, scratch) in &mut self.parts {
            let k = b.len();
            b.step_all(&actions[off..off + k], scratch);
            for (o, s) in out[off..off + k].iter_mut().zip(scratch.iter()) {
                *o = EnvStep {
                    obs: s.obs,
                    final_obs: s.final_obs,
                    reward: s.reward,
                    outcome: match s.done {
                        Done::Running => Outcome::Running,
                        Done::Crashed => Outcome::Terminal,
                        Done::TimeLimit => Outcome::Truncated,
                    },
                    episode_return: s.episode_return,
                };
            }
            off += k;
        }
        if self.smooth > 0.0 {
            for ((o, a), prev) in out.iter_mut().zip(actions).zip(self.prev.iter_mut()) {
                let a = a.map(|x| if x.is_finite() { x.clamp(0.0, 1.0) } else { 0.0 });
                if let Some(p) = prev {
                    o.reward -= self.smooth * (0..ACT).map(|i| (a[i] - p[i]).powi(2)).sum::<f64>();
                }
                *prev = (o.outcome == Outcome::Running).then_some(a);
            }
        }
    }
}
