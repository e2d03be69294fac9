//! N environments stepped across the cores with rayon. Each copy owns its own random stream
//! (seed, index), so a seed gives the same result whatever the thread count.
use crate::env::{Done, Env, EnvConfig};
use crate::observation::OBS_MAX;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

/// The result of stepping one copy. On an episode end `final_obs` holds the terminal
/// observation (for bootstrapping a truncation), `obs` the first observation of the next
/// episode, and `episode_return` the finished episode's undiscounted return.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BatchStep {
    pub obs: [f64; OBS_MAX],
    pub final_obs: [f64; OBS_MAX],
    pub reward: f64,
    pub done: Done,
    pub episode_return: Option<f64>,
}

impl Default for BatchStep {
    fn default() -> Self {
        BatchStep {
            obs: [0.0; OBS_MAX],
            final_obs: [0.0; OBS_MAX],
            reward: 0.0,
            done: Done::Running,
            episode_return: None,
        }
    }
}

/// A batch of auto-resetting environments.
#[derive(Debug, Clone)]
pub struct BatchEnv {
    envs: Vec<(Env, f64)>,
}

impl BatchEnv {
    /// `n` copies of `cfg`; copy i draws its starts from ChaCha8(seed) stream i.
    pub fn new(cfg: EnvConfig, n: usize, seed: u64) -> Self {
        let envs = (0..n)
            .map(|i| {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                rng.set_stream(i as u64);
                (Env::with_rng(cfg, rng), 0.0)
            })
            .collect();
        BatchEnv { envs }
    }

    /// Number of copies.
    pub fn len(&self) -> usize {
        self.envs.len()
    }

    /// True if there are no copies.
    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    /// The copies, for inspection.
    pub fn envs(&self) -> impl Iterator<Item = &Env> {
        self.envs.iter().map(|(e, _)| e)
    }

    /// Sets the curriculum scale of every copy's randomised world (from the next episode on).
    pub fn set_scale(&mut self, scale: f64) {
        self.envs.iter_mut().for_each(|(e, _)| e.scale = scale);
    }

    /// Resets every copy, writing first observations into `obs` (length `len()`).
    pub fn reset_all(&mut self, obs: &mut [[f64; OBS_MAX]]) {
        assert_eq!(obs.len(), self.envs.len(), "obs buffer length must equal the batch size");
        self.envs.par_iter_mut().zip(obs.par_iter_mut()).for_each(|((e, ret), o)| {
            *o = e.reset();
            *ret = 0.0;
        });
    }

    /// Steps every copy with its action (length `len()`), auto-resetting finished episodes.
    pub fn step_all(&mut self, actions: &[[f64; 4]], out: &mut [BatchStep]) {
        assert_eq!(actions.len(), self.envs.len(), "one action per environment");
        assert_eq!(out.len(), self.envs.len(), "one output per environment");
        self.envs.par_iter_mut().zip(actions.par_iter()).zip(out.par_iter_mut()).with_min_len(4).for_each(
            |(((e, ret), a), o)| {
                let s = e.step(a);
                *ret += s.reward;
                o.reward = s.reward;
                o.done = s.done;
                if s.done.is_done() {
                    o.final_obs = s.obs;
                    o.episode_return = Some(*ret);
                    *ret = 0.0;
                    o.obs = e.reset();
                } else {
                    o.final_obs = s.obs;
                    o.obs = s.obs;
                    o.episode_return = None;
                }
            },
        );
    }
}
