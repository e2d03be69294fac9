//! What a mode's training run is given and what it gives back ([`super::run::train_mode`]).
use super::config::PpoConfig;
use super::eval::{RandomStarts, RobustScore};
use crate::policy::file::{PolicyError, PolicyFile};
use ccdrl_sitl::VehicleParams;
use std::path::{Path, PathBuf};

/// Where a mode's training begins.
#[derive(Clone, Debug)]
pub enum Init {
    /// Fresh orthogonal networks (hover head per config).
    Scratch,
    /// Copy of a trained neighbour's networks and observation statistics, fresh Adam.
    WarmStart {
        /// Neighbour mode.
        from: usize,
        /// Its policy file contents.
        file: Box<PolicyFile>,
    },
}

/// One mode's training job.
#[derive(Clone, Debug)]
pub struct ModeJob {
    /// Mode 1..=16.
    pub mode: usize,
    /// Hyperparameters.
    pub cfg: PpoConfig,
    /// Vehicle.
    pub params: VehicleParams,
    /// Env steps to train.
    pub steps: u64,
    /// Seed.
    pub seed: u64,
    /// Output directory (policy files; curves and checkpoints in subfolders).
    pub out_dir: PathBuf,
    /// Initialisation.
    pub init: Init,
    /// Continue from `<out>/checkpoints/modeKK.ckpt.safetensors` if present.
    pub resume: bool,
    /// `git describe` of the source.
    pub source_revision: String,
    /// Keep an existing policy file of this mode in `out_dir` if it scores better than every
    /// candidate of this run (the file is then left untouched).
    pub keep_better: bool,
    /// Ranks the candidates by this score (higher is better) instead of the nominal reward,
    /// crashes still first; snapshots are scored every `ROBUST_EVERY`-th evaluation too.
    pub rescore: Option<Rescore>,
}

/// A candidate's score other than its own figure-8: a plan stage's `select_missions` flies
/// the blended controller with the candidate in its mode's slot ([`crate::cli::train_plan`]).
#[derive(Clone)]
pub struct Rescore(pub std::sync::Arc<dyn Fn(&PolicyFile) -> f64 + Send + Sync>);

impl std::fmt::Debug for Rescore {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Rescore(..)")
    }
}

/// Progress report during training.
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    /// Mode.
    pub mode: usize,
    /// Steps done in this run.
    pub steps: u64,
    /// Steps to do.
    pub total: u64,
    /// Throughput of this run so far.
    pub steps_per_s: f64,
    /// Mean training-episode return.
    pub mean_return: Option<f64>,
    /// Last deterministic nominal reward.
    pub eval: Option<f64>,
}

/// The outcome of a mode's training.
#[derive(Clone, Debug)]
pub struct ModeResult {
    /// Mode.
    pub mode: usize,
    /// The written policy file.
    pub file: PathBuf,
    /// Deterministic nominal reward of the shipped policy.
    pub nominal: f64,
    /// Its seeded random starts.
    pub random: RandomStarts,
    /// Its robustness cells.
    pub robust: RobustScore,
    /// Env steps trained in this run.
    pub steps: u64,
    /// Wall time, s.
    pub seconds: f64,
    /// Warm-start source.
    pub warm_start_from: Option<usize>,
    /// The shipped policy's [`ModeJob::rescore`] score, if ranked by one.
    pub rescored: Option<f64>,
}

/// File names of a mode's outputs.
pub fn policy_path(out: &Path, mode: usize) -> PathBuf {
    out.join(format!("mode{mode:02}.safetensors"))
}
pub(super) fn ckpt_path(out: &Path, mode: usize) -> PathBuf {
    out.join("checkpoints").join(format!("mode{mode:02}.ckpt.safetensors"))
}
/// Reward-curve CSV of a mode.
pub fn curve_path(out: &Path, mode: usize) -> PathBuf {
    out.join("curves").join(format!("mode{mode:02}.csv"))
}

/// Errors of a training run.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// Policy or checkpoint file problem.
    #[error(transparent)]
    Policy(#[from] PolicyError),
    /// Output directory or curve problem.
    #[error("{0}")]
    Output(String),
}
