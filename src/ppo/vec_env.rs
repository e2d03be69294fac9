//! The batched-environment interface the trainer collects rollouts from.
//!
//! `ccdrl_sitl::batch::BatchEnv` implements it through [`super::sitl_env::SitlVecEnv`]; tests
//! may use small synthetic environments.

use crate::policy::batched_mlp::IN;

/// Number of action dimensions (rotors).
pub const ACT: usize = 4;

/// How a step ended its episode.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Outcome {
    /// The episode goes on.
    #[default]
    Running,
    /// Terminal (crash): nothing follows, bootstrap with 0.
    Terminal,
    /// Truncated (time limit): bootstrap with V(final_obs).
    Truncated,
}

/// One environment's step result; on an episode end the env has already reset itself.
#[derive(Clone, Copy, Debug, Default)]
pub struct EnvStep {
    /// Next observation (the first of the next episode if the episode ended).
    pub obs: [f64; IN],
    /// The last observation of the ended episode (valid when `outcome != Running`).
    pub final_obs: [f64; IN],
    /// Reward of this step (unscaled).
    pub reward: f64,
    /// Episode end.
    pub outcome: Outcome,
    /// Undiscounted return of the episode that ended at this step.
    pub episode_return: Option<f64>,
}

/// A batch of environments stepped together.
pub trait VecEnv {
    /// Number of environments.
    fn num_envs(&self) -> usize;
    /// Resets every env and writes the first observations.
    fn reset_all(&mut self, obs: &mut [[f64; IN]]);
    /// Steps env i with `actions[i]` (a0 in (0,1)^4) and writes `out[i]`.
    fn step_all(&mut self, actions: &[[f64; ACT]], out: &mut [EnvStep]);
    /// The share of the run done (0..1), before each rollout (a curriculum may follow it).
    fn set_progress(&mut self, _progress: f64) {}
}
