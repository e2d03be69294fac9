//! Training one mode end to end: build the environments, run PPO updates, evaluate the
//! deterministic policy on the nominal episode every `eval_every` updates, keep the best
//! snapshot, checkpoint for `--resume`, and write the policy file and the reward curve.
//!
//! The shipped policy is, among the final policy and the 3 best snapshots by nominal reward,
//! the one with the highest nominal reward that has no crash in 20 seeded random starts (the
//! fewest crashes if all crash); with `selection = "robust"`, the one with the fewest crashes
//! over the robustness cells ([`super::eval::robust_score`]) and the random starts, then the
//! highest nominal reward; with `selection = "sensing"`, the fewest crashes, then a nominal reward
//! of at least 182.0, then the highest mean reward over the robustness cells. Every candidate is
//! scored by the same deterministic episodes ([`super::select`]).
//! A refinement (a warm start of a mode from its own earlier policy, `ccdrl train --refine`) also
//! counts the starting policy as a candidate, so refining never ships a worse policy.

use super::config::PpoConfig;
use super::curve::{plot_png, read_csv, write_csv, CurvePoint};
use super::sitl_env::SitlVecEnv;
use super::trainer::{LrSchedule, Real, Trainer, UpdateStats};
use crate::policy::actor_net::ActorCritic;
use crate::policy::file::{OptState, PolicyFile, PolicyMeta};
use ccdrl_sitl::env::EnvConfig;
use ccdrl_sitl::hover_speeds;
use ccdrl_sitl::VehicleParams;
use std::path::{Path, PathBuf};
use std::time::Instant;

use super::job::ckpt_path;
pub use super::job::{curve_path, policy_path, Init, ModeJob, ModeResult, Progress, Rescore, RunError};
use super::select::{pick, Candidates, Snapshots};
pub use super::select::{EVAL_SEED, EVAL_STARTS, ROBUST_SEEDS};

/// The networks as a policy file stores them (without observation normalisation, unit
/// statistics).
fn as_shipped(ac: &ActorCritic<Real>, cfg: &PpoConfig) -> ActorCritic<Real> {
    let mut out = ac.clone();
    if !cfg.obs_norm {
        out.obs_rms = Default::default();
        out.obs_rms.var = [1.0 - 1e-8; crate::policy::batched_mlp::IN];
    }
    out
}

/// The output folders exist, and a warm start does not widen the policy's input.
fn check_outputs(job: &ModeJob) -> Result<(), RunError> {
    let out = &job.out_dir;
    for d in [out.clone(), out.join("curves"), out.join("checkpoints")] {
        std::fs::create_dir_all(&d).map_err(|e| RunError::Output(format!("cannot create {}: {e}", d.display())))?;
    }
    if let Init::WarmStart { from, file } = &job.init {
        if file.meta.variant.dim() > job.cfg.obs_variant.dim() {
            return Err(RunError::Output(format!(
                "mode {}: cannot warm-start a `{}` policy from mode {from}'s `{}` policy (wider input)",
                job.mode,
                job.cfg.obs_variant.name(),
                file.meta.variant.name()
            )));
        }
    }
    Ok(())
}

/// The trainer, resumed from the mode's checkpoint with the curve so far (`--resume`), or new:
/// fresh (biased to `hover`) or warm-started.
fn start(
    job: &ModeJob,
    venv: SitlVecEnv,
    schedule: LrSchedule,
    hover: [f64; 4],
) -> Result<(Trainer<SitlVecEnv>, Vec<CurvePoint>), RunError> {
    let cfg = &job.cfg;
    let ckpt = ckpt_path(&job.out_dir, job.mode);
    if !(job.resume && ckpt.exists()) {
        let tr = match &job.init {
            Init::Scratch => {
                let mut t = Trainer::new(cfg.clone(), venv, job.seed, hover);
                t.schedule = schedule;
                t
            }
            Init::WarmStart { file, .. } => Trainer::from_agent(cfg.clone(), venv, job.seed, file.ac.clone(), schedule),
        };
        return Ok((tr, Vec::new()));
    }
    let f = PolicyFile::load(&ckpt)?;
    if f.meta.variant != cfg.obs_variant {
        return Err(RunError::Output(format!(
            "{}: checkpoint observes `{}`, the config `{}`",
            ckpt.display(),
            f.meta.variant.name(),
            cfg.obs_variant.name()
        )));
    }
    let mut tr = Trainer::from_agent(cfg.clone(), venv, job.seed ^ f.meta.steps_trained, f.ac.clone(), schedule);
    tr.steps_done = f.meta.steps_trained;
    if let Some(o) = f.opt {
        tr.adam_actor.m = o.actor_m;
        tr.adam_actor.v = o.actor_v;
        tr.adam_critic.m = o.critic_m;
        tr.adam_critic.v = o.critic_v;
        tr.adam_actor.t = o.adam_t;
        tr.adam_critic.t = o.adam_t;
        tr.ret_rms.mean[0] = o.ret_rms[0];
        tr.ret_rms.var[0] = o.ret_rms[1];
        tr.ret_rms.count = o.ret_rms[2];
    }
    let mut curve = read_csv(&curve_path(&job.out_dir, job.mode));
    curve.retain(|p| p.steps <= tr.steps_done);
    Ok((tr, curve))
}

/// One curve point after an evaluation.
fn point(steps: u64, wall_s: f64, last: &UpdateStats, eval_nominal: f64) -> CurvePoint {
    CurvePoint {
        steps,
        wall_s,
        mean_return: last.mean_return.unwrap_or(f64::NAN),
        eval_nominal,
        lr: last.lr_actor,
        entropy: last.actor.entropy,
        approx_kl: last.actor.approx_kl,
        clip_frac: last.actor.clip_frac,
        value_loss: last.value_loss,
    }
}

/// The environments a run of `cfg` trains mode `mode` of vehicle `params` in (observation
/// variant, companion, randomised world, command-rate penalty), and their one task; `ccdrl bench
/// train` times the same.
pub fn training_env(cfg: &PpoConfig, params: &VehicleParams, mode: usize, seed: u64) -> (EnvConfig, SitlVecEnv) {
    let env_cfg =
        EnvConfig { variant: cfg.obs_variant, companion: cfg.companion, ..EnvConfig::for_mode(*params, mode) };
    let venv = SitlVecEnv::randomised(env_cfg, cfg.n_envs, cfg.n_random_envs(), cfg.randomise, seed)
        .with_smoothing(cfg.smooth_coef);
    (env_cfg, venv)
}

/// The learning-rate schedule of `job`: the config's from scratch, `warm_start.lr` when warm
/// started; decaying to 0 over the job's steps.
fn schedule(job: &ModeJob, warm: bool) -> LrSchedule {
    let cfg = &job.cfg;
    let (lr_actor, lr_critic) =
        if warm { (cfg.warm_start.lr, cfg.warm_start.lr) } else { (cfg.lr_actor, cfg.lr_critic) };
    LrSchedule { lr_actor, lr_critic, decay_steps: job.steps }
}

/// The metadata a policy file of `job` carries after `steps` steps, scored `reward`.
fn policy_meta(job: &ModeJob, env_cfg: &EnvConfig, warm_from: Option<usize>, steps: u64, reward: f64) -> PolicyMeta {
    let cfg = &job.cfg;
    PolicyMeta {
        mode: job.mode,
        arms: env_cfg.arms,
        n_max: job.params.n_max,
        obs_clip: if cfg.obs_norm { cfg.obs_clip } else { f64::INFINITY },
        steps_trained: steps,
        eval_reward: reward,
        source_revision: job.source_revision.clone(),
        seed: job.seed,
        warm_start_from: warm_from,
        hyperparameters: serde_json::to_string(cfg).unwrap_or_default(),
        variant: cfg.obs_variant,
    }
}

/// The final pick's candidates: the snapshots and the final networks `last`, a refinement's
/// starting policy, and with `keep_better` the existing `file` (returned too).
fn final_candidates(
    job: &ModeJob,
    snaps: Snapshots,
    last: &ActorCritic<Real>,
    file: &Path,
) -> Result<(Candidates, Option<PolicyFile>), RunError> {
    let mut cands = snaps.candidates(last);
    if let Init::WarmStart { from, file } = &job.init {
        if *from == job.mode {
            cands.push((file.ac.clone(), false));
        }
    }
    let existing = if job.keep_better && file.exists() { Some(PolicyFile::load(file)?) } else { None };
    if let Some(f) = &existing {
        cands.push((f.ac.clone(), true));
    }
    Ok((cands, existing))
}

/// Trains one mode; `progress` is called after every update.
///
/// # Errors
/// [`RunError`] for unwritable outputs or unreadable checkpoints.
pub fn train_mode(job: &ModeJob, progress: &(dyn Fn(Progress) + Sync)) -> Result<ModeResult, RunError> {
    let cfg = &job.cfg;
    let out = &job.out_dir;
    check_outputs(job)?;
    let (env_cfg, venv) = training_env(cfg, &job.params, job.mode, job.seed);
    let hover = hover_speeds(&job.params, &env_cfg.arms).map(|n| n / job.params.n_max);
    let warm_from = if let Init::WarmStart { from, .. } = &job.init { Some(*from) } else { None };
    let ckpt = ckpt_path(out, job.mode);
    let (mut tr, mut curve) = start(job, venv, schedule(job, warm_from.is_some()), hover)?;
    let meta = |steps: u64, reward: f64| policy_meta(job, &env_cfg, warm_from, steps, reward);
    // With `keep_better` the existing policy's curve stays in place until this run replaces it.
    let run_curve =
        if job.keep_better { curve_path(out, job.mode).with_extension("run.csv") } else { curve_path(out, job.mode) };
    let t0 = Instant::now();
    let wall0 = curve.last().map(|p| p.wall_s).unwrap_or(0.0);
    let start_steps = tr.steps_done;
    let rescore = |ac: &ActorCritic<Real>, nominal: f64| {
        job.rescore.as_ref().map(|f| {
            let file = PolicyFile { meta: meta(0, nominal), ac: as_shipped(ac, cfg), opt: None };
            (f.0)(&file)
        })
    };
    let mut snaps = Snapshots::new();
    let mut last_eval = None;
    let mut updates = 0usize;
    while tr.steps_done < job.steps {
        let last = tr.update();
        updates += 1;
        if updates.is_multiple_of(cfg.eval_every) || tr.steps_done >= job.steps {
            let r = snaps.evaluate(&tr.ac, cfg, &env_cfg, &rescore);
            last_eval = Some(r);
            curve.push(point(tr.steps_done, wall0 + t0.elapsed().as_secs_f64(), &last, r));
        }
        if updates.is_multiple_of(100) {
            save_checkpoint(&tr, &ckpt, meta(tr.steps_done, last_eval.unwrap_or(f64::NAN)))?;
            write_csv(&run_curve, &curve).map_err(|e| RunError::Output(format!("curve of mode {}: {e}", job.mode)))?;
        }
        let el = t0.elapsed().as_secs_f64().max(1e-9);
        progress(Progress {
            mode: job.mode,
            steps: tr.steps_done,
            total: job.steps,
            steps_per_s: (tr.steps_done - start_steps) as f64 / el,
            mean_return: last.mean_return,
            eval: last_eval,
        });
    }
    save_checkpoint(&tr, &ckpt, meta(tr.steps_done, last_eval.unwrap_or(f64::NAN)))?;
    // Pick the shipped policy.
    let file = policy_path(out, job.mode);
    let (cands, existing) = final_candidates(job, snaps, &tr.ac, &file)?;
    let (_, nominal, random, robust, (ac, kept), rescored, _) = pick(cands, cfg, &env_cfg, &rescore)?;
    let curve_err = |e| RunError::Output(format!("curve of mode {}: {e}", job.mode));
    write_csv(&run_curve, &curve).map_err(curve_err)?;
    let result = |file: PathBuf, warm_start_from| ModeResult {
        mode: job.mode,
        file,
        nominal,
        random,
        robust,
        steps: tr.steps_done - start_steps,
        seconds: t0.elapsed().as_secs_f64(),
        warm_start_from,
        rescored,
    };
    if kept {
        // The existing file stays, with its own curve; this run's curve is kept beside it.
        return Ok(result(file, existing.and_then(|f| f.meta.warm_start_from)));
    }
    PolicyFile { meta: meta(tr.steps_done, nominal), ac: as_shipped(&ac, cfg), opt: None }.save(&file)?;
    if run_curve != curve_path(out, job.mode) {
        write_csv(&curve_path(out, job.mode), &curve).map_err(curve_err)?;
    }
    let png = curve_path(out, job.mode).with_extension("png");
    plot_png(&png, &format!("mode {} reward curve", job.mode), &[(format!("mode {}", job.mode), &curve)])
        .map_err(RunError::Output)?;
    Ok(result(file, warm_from))
}

fn save_checkpoint<E: super::vec_env::VecEnv>(tr: &Trainer<E>, path: &Path, meta: PolicyMeta) -> Result<(), RunError> {
    let opt = OptState {
        actor_m: tr.adam_actor.m.clone(),
        actor_v: tr.adam_actor.v.clone(),
        critic_m: tr.adam_critic.m.clone(),
        critic_v: tr.adam_critic.v.clone(),
        adam_t: tr.adam_actor.t,
        ret_rms: [tr.ret_rms.mean[0], tr.ret_rms.var[0], tr.ret_rms.count],
    };
    Ok(PolicyFile { meta, ac: tr.ac.clone(), opt: Some(opt) }.save(path)?)
}
