//! PPO hyperparameters (the paper's Table III plus the documented changes), parsed from `config/ppo.toml`.

use ccdrl_sitl::config_file::{load, parse_with, ConfigFile};
use ccdrl_sitl::error::ConfigError;
use ccdrl_sitl::observation::ObsVariant;
use ccdrl_sitl::randomise::Randomise;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Errors of the PPO trainer area: its config files, loaded by [`ccdrl_sitl::config_file`].
#[derive(Debug, thiserror::Error)]
pub enum PpoError {
    /// The PPO config (`ppo.toml`): unreadable, bad TOML or an unknown key, or a value out of
    /// range; the error names the file and the key.
    #[error("PPO config {0}")]
    Config(ConfigError),
    /// A training plan (`train_plan.toml`): unreadable, bad TOML, or a stage the plan's checks
    /// ([`crate::ppo::plan::Plan::new`]) refuse, under key `stage`.
    #[error("plan {0}")]
    Plan(ConfigError),
}

/// How the actor head's bias is initialised.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HeadInit {
    /// Zero bias: alpha = beta = 1 + ln 2 (nearly uniform, ~±270 rad/s rotor noise).
    Zero,
    /// Bias so that each rotor's mean is its hover speed / n_max and alpha + beta =
    /// `hover_concentration` (spec/PITFALLS.md, reference PPO study).
    Hover,
}

/// Warm start of a mode from a trained neighbour (Hamming distance 1 in the mode bits).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WarmStart {
    /// Use warm starts in `ccdrl train --all`.
    pub enabled: bool,
    /// Modes trained from scratch by `--all`; every other mode starts from a trained neighbour.
    pub scratch_modes: Vec<usize>,
    /// Env steps of training for a warm-started mode.
    pub steps: u64,
    /// Initial learning rate (actor and critic) for a warm-started mode; it decays linearly to 0
    /// over the warm-started run.
    pub lr: f64,
}

/// How the shipped policy is picked among a run's candidates (`src/ppo/run.rs`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Selection {
    /// No crash in the 20 seeded random starts, then the nominal reward (the paper's set).
    #[default]
    Nominal,
    /// Fewest crashes over the robustness cells and the random starts, then the nominal reward.
    Robust,
    /// ADDED (issue 21): fewest crashes as `robust`, then the candidates whose nominal reward
    /// reaches [`SENSING_FLOOR`] before those that do not, then the mean reward over the
    /// robustness cells (flown as the policy is trained: with `companion`, through the front
    /// end): the sensing the policy will fly with and the nominal reward together.
    Sensing,
}

/// The nominal reward a `sensing` selection asks of a mode on its own figure-8 (issue 9's bar).
pub const SENSING_FLOOR: f64 = 182.0;

/// Domain randomisation during training (issue 9): the world of a share of the environments is
/// drawn per episode from `world`, with ranges widening from the nominal world over the first
/// `curriculum` share of the run.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainRandomise {
    /// Share of the environments (of both the nominal-start and the random-start ones) whose
    /// world is randomised.
    pub fraction: f64,
    /// Share of the run over which the ranges grow from 0 to full (0: full from the start).
    pub curriculum: f64,
    /// The ranges.
    pub world: Randomise,
}

impl TrainRandomise {
    /// The curriculum scale at `progress` (share of the run done, 0..1).
    pub fn scale(&self, progress: f64) -> f64 {
        if self.curriculum <= 0.0 {
            1.0
        } else {
            (progress / self.curriculum).clamp(0.0, 1.0)
        }
    }
}

/// All trainer hyperparameters. Units: steps are environment steps (0.1 s of flight each).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PpoConfig {
    /// Parallel environments in a rollout.
    pub n_envs: usize,
    /// Steps per environment per rollout; N = n_envs * n_steps (Table III: 2048).
    pub n_steps: usize,
    /// Epochs per update K (Table III: 10).
    pub epochs: usize,
    /// Minibatch size.
    pub minibatch: usize,
    /// PPO clip epsilon (Table III: 0.2).
    pub clip: f64,
    /// Entropy coefficient c (Table III: 0.01).
    pub ent_coef: f64,
    /// Discount gamma (Table III: 0.99).
    pub gamma: f64,
    /// GAE lambda (Table III: 0.95).
    pub lambda: f64,
    /// Initial actor learning rate eta_a (Table III: 3e-5); both rates decay linearly to 0 over
    /// the run (the paper's "linear decay learning rate").
    pub lr_actor: f64,
    /// Initial critic learning rate eta_c (Table III: 3e-5).
    pub lr_critic: f64,
    /// Adam eps (Table III: 1e-5).
    pub adam_eps: f64,
    /// Gradient-norm clip per network.
    pub max_grad_norm: f64,
    /// Normalise advantages over each rollout.
    pub adv_norm: bool,
    /// Divide rewards by the running std of the discounted return.
    pub reward_scaling: bool,
    /// Normalise observations by running mean/variance (frozen into the policy file).
    pub obs_norm: bool,
    /// Clip of normalised observations.
    pub obs_clip: f64,
    /// Orthogonal-init gain of the hidden layers.
    pub hidden_gain: f64,
    /// Orthogonal-init gain of the actor head.
    pub actor_head_gain: f64,
    /// Orthogonal-init gain of the critic head.
    pub critic_head_gain: f64,
    /// Actor head bias initialisation.
    pub head_init: HeadInit,
    /// alpha + beta of the hover head.
    pub hover_concentration: f64,
    /// Fraction of the environments whose episodes start at `StartDist::default_random()`
    /// instead of the nominal start.
    pub random_start_fraction: f64,
    /// Env steps of training per mode from scratch (CLI `--steps` overrides).
    pub steps: u64,
    /// Deterministic nominal evaluation every this many updates (for the curve and best-policy pick).
    pub eval_every: usize,
    /// Warm starting from a neighbour mode.
    pub warm_start: WarmStart,
    /// What the policy observes (`paper12`, eq. 6, unless set).
    #[serde(default)]
    pub obs_variant: ObsVariant,
    /// Domain randomisation; absent: the nominal world (the paper's training).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub randomise: Option<TrainRandomise>,
    /// The rule that picks the shipped policy.
    #[serde(default)]
    pub selection: Selection,
    /// ADDED (issue 21): train inside the companion's front end (`ccdrl_sitl::companion`: the
    /// observer told the episode's sensor sigmas, the latency predictor, the motor-lag
    /// compensation), so the policy's inputs are distributed as in flight.
    #[serde(default, skip_serializing_if = "is_false")]
    pub companion: bool,
    /// ADDED (issue 21): a training-only command-rate penalty, c * sum_i ((u_i - u_i,prev) /
    /// n_max)^2 per step, taken from the reward the learner sees (`sitl_env`); the evaluation
    /// and the selection score eq. 20b alone.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub smooth_coef: f64,
}

fn is_false(b: &bool) -> bool {
    !*b
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

impl Default for PpoConfig {
    /// The values shipped in `config/ppo.toml`.
    fn default() -> Self {
        Self {
            n_envs: 64,
            n_steps: 32,
            epochs: 10,
            minibatch: 256,
            clip: 0.2,
            ent_coef: 0.01,
            gamma: 0.99,
            lambda: 0.95,
            lr_actor: 3e-4,
            lr_critic: 3e-4,
            adam_eps: 1e-5,
            max_grad_norm: 0.5,
            adv_norm: true,
            reward_scaling: true,
            obs_norm: true,
            obs_clip: 10.0,
            hidden_gain: std::f64::consts::SQRT_2,
            actor_head_gain: 0.01,
            critic_head_gain: 1.0,
            head_init: HeadInit::Hover,
            hover_concentration: 20.0,
            random_start_fraction: 0.25,
            steps: 10_000_000,
            eval_every: 2,
            warm_start: WarmStart { enabled: true, scratch_modes: vec![1, 16], steps: 3_000_000, lr: 1.5e-4 },
            obs_variant: ObsVariant::Paper12,
            randomise: None,
            selection: Selection::Nominal,
            companion: false,
            smooth_coef: 0.0,
        }
    }
}

impl PpoConfig {
    /// Rollout size N.
    pub fn batch(&self) -> usize {
        self.n_envs * self.n_steps
    }

    /// Number of environments with random starts.
    pub fn n_random_envs(&self) -> usize {
        (self.random_start_fraction * self.n_envs as f64).round() as usize
    }

    /// Reads and validates a TOML file.
    ///
    /// # Errors
    /// [`PpoError::Config`] naming the file and the key.
    pub fn load(path: &Path) -> Result<Self, PpoError> {
        load(path).map_err(PpoError::Config)
    }

    /// Parses and validates TOML text; `path` is used in messages.
    ///
    /// # Errors
    /// [`PpoError::Config`].
    pub fn from_toml(text: &str, path: &Path) -> Result<Self, PpoError> {
        parse_with(text, path, &()).map_err(PpoError::Config)
    }
}

/// `ppo.toml` loads through the one loader.
impl ConfigFile for PpoConfig {
    type Context = ();

    /// Checks every range.
    ///
    /// # Errors
    /// [`ConfigError::Invalid`] for the first bad key.
    fn validate(&self, file: &Path, _: &()) -> Result<(), ConfigError> {
        let bad = |key: &str, reason: String| Err(ConfigError::invalid(file, key, reason));
        let pos = |x: f64| x.is_finite() && x > 0.0;
        if self.n_envs == 0 {
            return bad("n_envs", "must be >= 1".into());
        }
        if self.n_steps == 0 {
            return bad("n_steps", "must be >= 1".into());
        }
        if self.epochs == 0 {
            return bad("epochs", "must be >= 1".into());
        }
        if self.minibatch == 0 || !self.batch().is_multiple_of(self.minibatch) {
            return bad(
                "minibatch",
                format!("must divide n_envs * n_steps = {}, got {}", self.batch(), self.minibatch),
            );
        }
        if !(self.clip > 0.0 && self.clip < 1.0) {
            return bad("clip", format!("must be in (0, 1), got {}", self.clip));
        }
        if !(self.smooth_coef >= 0.0 && self.smooth_coef.is_finite()) {
            return bad("smooth_coef", format!("must be >= 0, got {}", self.smooth_coef));
        }
        if !(self.ent_coef >= 0.0 && self.ent_coef.is_finite()) {
            return bad("ent_coef", format!("must be >= 0, got {}", self.ent_coef));
        }
        if !(self.gamma > 0.0 && self.gamma <= 1.0) {
            return bad("gamma", format!("must be in (0, 1], got {}", self.gamma));
        }
        if !(0.0..=1.0).contains(&self.lambda) {
            return bad("lambda", format!("must be in [0, 1], got {}", self.lambda));
        }
        for (key, v) in [
            ("lr_actor", self.lr_actor),
            ("lr_critic", self.lr_critic),
            ("adam_eps", self.adam_eps),
            ("max_grad_norm", self.max_grad_norm),
            ("obs_clip", self.obs_clip),
            ("hidden_gain", self.hidden_gain),
            ("actor_head_gain", self.actor_head_gain),
            ("critic_head_gain", self.critic_head_gain),
            ("warm_start.lr", self.warm_start.lr),
        ] {
            if !pos(v) {
                return bad(key, format!("must be a positive number, got {v}"));
            }
        }
        if !(self.hover_concentration > 2.0 && self.hover_concentration.is_finite()) {
            return bad("hover_concentration", "must be > 2 (alpha, beta > 1)".into());
        }
        if self.steps == 0 || self.warm_start.steps == 0 {
            return bad("steps", "must be >= 1".into());
        }
        if self.warm_start.scratch_modes.is_empty()
            || self.warm_start.scratch_modes.iter().any(|k| !(1..=16).contains(k))
        {
            return bad("warm_start.scratch_modes", "must be a non-empty list of modes in 1..=16".into());
        }
        if !(0.0..=1.0).contains(&self.random_start_fraction) {
            return bad("random_start_fraction", "must be in [0, 1]".into());
        }
        if self.eval_every == 0 {
            return bad("eval_every", "must be >= 1".into());
        }
        if let Some(r) = &self.randomise {
            if !(0.0..=1.0).contains(&r.fraction) {
                return bad("randomise.fraction", format!("must be in [0, 1], got {}", r.fraction));
            }
            if !(0.0..=1.0).contains(&r.curriculum) {
                return bad("randomise.curriculum", format!("must be in [0, 1], got {}", r.curriculum));
            }
            r.world.validate().map_err(|reason| ConfigError::invalid(file, "randomise.world", reason))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_config_parses_and_equals_the_default() {
        let text = include_str!("../../config/ppo.toml");
        assert_eq!(PpoConfig::from_toml(text, Path::new("config/ppo.toml")).unwrap(), PpoConfig::default());
    }

    #[test]
    fn unknown_key_is_rejected_with_its_name() {
        let text = format!("{}\nlearning_rate = 1.0\n", include_str!("../../config/ppo.toml"));
        let e = PpoConfig::from_toml(&text, Path::new("x.toml")).unwrap_err().to_string();
        assert!(e.contains("x.toml") && e.contains("learning_rate"), "{e}");
    }

    #[test]
    fn minibatch_that_does_not_divide_the_batch_is_rejected() {
        let c = PpoConfig { minibatch: 300, ..PpoConfig::default() };
        let e = c.validate(Path::new("y.toml"), &()).unwrap_err().to_string();
        assert!(e.contains("minibatch") && e.contains("2048"), "{e}");
    }
}
