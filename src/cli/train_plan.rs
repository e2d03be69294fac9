//! `ccdrl train --plan FILE`: runs a training plan ([`crate::ppo::plan`]) end to end.
//!
//! Units run in plan order, `--jobs` at a time (each on its own single-thread rayon pool, so a
//! seed gives bit-identical files), a unit starting once the unit it warm-starts from is done.
//! A finished unit leaves `<out>/stages/<stage>/modeKK.done.json`; a rerun skips it, and an
//! interrupted unit continues from its checkpoint (every 100 updates). With `--shard I/N` this
//! process trains every N-th unit from I; a unit whose source belongs to another shard waits for
//! that shard's done marker in the shared `--out` (a Slurm or Kubernetes array on one file
//! system). When every unit is done, the set is assembled in `<out>`: `modeKK.safetensors`,
//! `curves/`, `summary.md` and `plan.json`.
use crate::policy::file::PolicyFile;
use crate::ppo::plan::{done_marker, unit_dir, Plan, Unit, UnitInit};
use crate::ppo::run::{curve_path, policy_path, train_mode, Init, ModeJob, ModeResult};
use anyhow::{bail, Context};
use ccdrl_sitl::VehicleParams;
use std::path::{Path, PathBuf};
use std::sync::{Condvar, Mutex};
use std::time::{Duration, Instant};

/// What a plan run needs.
pub struct PlanRun<'a> {
    /// The plan.
    pub plan: &'a Plan,
    /// The plan file (recorded in `plan.json`).
    pub plan_file: PathBuf,
    /// Output directory.
    pub out: PathBuf,
    /// Units at once.
    pub jobs: usize,
    /// `(i, n)`: this process trains shard i of n.
    pub shard: (usize, usize),
    /// Vehicle.
    pub params: VehicleParams,
    /// `git describe` of the source.
    pub source_revision: String,
    /// How often to look for another shard's output.
    pub poll: Duration,
    /// Units write straight into `out` (a plan that trains each mode once: `train --all`), not
    /// into `<out>/stages/<stage>/`; their done markers stay there.
    pub flat: bool,
    /// Units continue from their checkpoints (`--plan` always; `--all` with `--resume`).
    pub resume: bool,
    /// A unit keeps the policy file it replaces if that scores better (`--keep-better`).
    pub keep_better: bool,
}

impl PlanRun<'_> {
    /// Where unit `u` writes its policy, curves and checkpoints.
    fn dir(&self, u: &Unit) -> PathBuf {
        if self.flat {
            self.out.clone()
        } else {
            unit_dir(&self.out, u)
        }
    }
}

/// A unit's recorded result (its done marker).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct UnitResult {
    /// Stage name.
    pub stage: String,
    /// Mode.
    pub mode: usize,
    /// Source mode (None: from scratch).
    pub from: Option<usize>,
    /// Nominal reward of the kept policy.
    pub nominal: f64,
    /// Crashes in the 20 random starts.
    pub random_crashes: usize,
    /// Lowest reward of the 20 random starts.
    #[serde(default)]
    pub random_min: f64,
    /// Crashes in the robustness cells, of `robust_cells`.
    pub robust_crashes: usize,
    /// Robustness cells flown.
    pub robust_cells: usize,
    /// Lowest reward of a robustness cell.
    pub robust_min: f64,
    /// Mean reward over the robustness cells.
    pub robust_mean: f64,
    /// Env steps trained.
    pub steps: u64,
    /// Wall time, s.
    pub seconds: f64,
    /// With `select_missions`: the kept policy's mean cc-DRL reward over them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub blend_reward: Option<f64>,
}

impl UnitResult {
    /// The record of `r`, trained in stage `stage`.
    pub fn of(stage: &str, r: &ModeResult) -> Self {
        UnitResult {
            stage: stage.to_string(),
            mode: r.mode,
            from: r.warm_start_from,
            nominal: r.nominal,
            random_crashes: r.random.crashes,
            random_min: r.random.min_reward,
            robust_crashes: r.robust.crashes,
            robust_cells: r.robust.cells,
            robust_min: r.robust.min_reward,
            robust_mean: r.robust.mean_reward,
            steps: r.steps,
            seconds: r.seconds,
            blend_reward: r.rescored,
        }
    }
}

pub(crate) fn read_done(out: &Path, u: &Unit) -> Option<UnitResult> {
    let text = std::fs::read_to_string(done_marker(out, u)).ok()?;
    serde_json::from_str(&text).ok()
}

/// The shard to train, as `ccdrl scenarios` takes it (`src/scenarios/shard.rs`): `I/N`, `auto`
/// or `auto/N` from a Slurm array or a Kubernetes Indexed Job's variables, `none`, or (no
/// `--shard`) the environment if it names an array task, else the whole plan.
///
/// # Errors
/// A malformed `--shard` or environment.
pub fn shard_of(arg: Option<&str>) -> anyhow::Result<(usize, usize)> {
    let arg = arg
        .map(|s| s.parse::<crate::scenarios::shard::ShardArg>().map_err(|e| anyhow::anyhow!("--shard {s}: {e}")))
        .transpose()?;
    Ok(crate::scenarios::shard::resolve(arg, |k| std::env::var(k).ok())?
        .map(|(s, _)| (s.index, s.count))
        .unwrap_or((0, 1)))
}

struct Board {
    /// Units of this shard not yet started, in plan order.
    pending: Vec<usize>,
    running: usize,
    failed: Option<String>,
}

/// Runs this shard's units, then assembles the set if every unit of the plan is done.
/// Returns whether the set was assembled.
///
/// # Errors
/// The first unit that failed, or unwritable outputs.
pub fn run(r: &PlanRun<'_>, log: &(dyn Fn(String) + Sync)) -> anyhow::Result<bool> {
    let plan = r.plan;
    let mine = plan.shard(r.shard.0, r.shard.1);
    let pending: Vec<usize> = mine.into_iter().filter(|&i| read_done(&r.out, &plan.units[i]).is_none()).collect();
    let skipped = plan.shard(r.shard.0, r.shard.1).len() - pending.len();
    if skipped > 0 {
        log(format!("{skipped} unit(s) already done (their done markers are in {}), skipped", r.out.display()));
    }
    let board = Mutex::new(Board { pending, running: 0, failed: None });
    let cv = Condvar::new();
    let t0 = Instant::now();
    std::thread::scope(|s| {
        for _ in 0..r.jobs.max(1) {
            s.spawn(|| worker(r, &board, &cv, log, t0));
        }
    });
    let b = board.into_inner().map_err(|_| anyhow::anyhow!("a training worker panicked"))?;
    if let Some(e) = b.failed {
        bail!("training plan failed: {e}");
    }
    let results: Option<Vec<UnitResult>> = plan.units.iter().map(|u| read_done(&r.out, u)).collect();
    match results {
        Some(res) => {
            assemble(r, &res)?;
            Ok(true)
        }
        None => {
            log("this shard is done; the set is assembled by the run that finishes the last unit".into());
            Ok(false)
        }
    }
}

fn worker(r: &PlanRun<'_>, board: &Mutex<Board>, cv: &Condvar, log: &(dyn Fn(String) + Sync), t0: Instant) {
    let plan = r.plan;
    let fail = |b: &mut Board, e: String| {
        b.failed = Some(e);
        cv.notify_all();
    };
    let pool = match rayon::ThreadPoolBuilder::new().num_threads(1).build() {
        Ok(p) => p,
        Err(e) => {
            if let Ok(mut b) = board.lock() {
                fail(&mut b, e.to_string());
            }
            return;
        }
    };
    loop {
        let ui = {
            let Ok(mut b) = board.lock() else { return };
            loop {
                if b.failed.is_some() || b.pending.is_empty() {
                    return;
                }
                let done = |unit: usize| read_done(&r.out, &plan.units[unit]).is_some();
                let ready = b.pending.iter().position(|&i| {
                    let u = &plan.units[i];
                    let source = match u.init {
                        UnitInit::Scratch | UnitInit::File { .. } => true,
                        UnitInit::From { unit, .. } => done(unit),
                    };
                    source && u.blend_set.is_none_or(|set| set.iter().all(|&j| done(j)))
                });
                if let Some(p) = ready {
                    b.running += 1;
                    break b.pending.remove(p);
                }
                if b.running == 0 && r.shard.1 == 1 {
                    let e = "no unit can start: a source unit is neither done nor pending".to_string();
                    fail(&mut b, e);
                    return;
                }
                // Waiting for a unit of this process (woken when it ends) or of another shard.
                b = match cv.wait_timeout(b, r.poll) {
                    Ok((g, _)) => g,
                    Err(_) => return,
                };
            }
        };
        let u = &plan.units[ui];
        let res = pool.install(|| train_unit(r, u));
        let Ok(mut b) = board.lock() else { return };
        b.running -= 1;
        match res {
            Ok(done) => log(format!(
                "[{:>5.0} s] {} mode {:2} ({}): nominal {:.2}{}, robustness cells {}/{} crashed (min {:.2}), {} of 20 random starts crashed, {:.0} s",
                t0.elapsed().as_secs_f64(),
                u.stage_name,
                u.mode,
                done.from.map(|f| format!("from {f}")).unwrap_or_else(|| "scratch".into()),
                done.nominal,
                done.blend_reward.map(|b| format!(", cc-DRL on the selection missions {b:.2}")).unwrap_or_default(),
                done.robust_crashes,
                done.robust_cells,
                done.robust_min,
                done.random_crashes,
                done.seconds
            )),
            Err(e) => fail(&mut b, format!("{} mode {}: {e:#}", u.stage_name, u.mode)),
        }
        cv.notify_all();
    }
}

fn train_unit(r: &PlanRun<'_>, u: &Unit) -> anyhow::Result<UnitResult> {
    let plan = r.plan;
    let mut cfg = plan.unit_ppo(u).clone();
    let init = match u.init {
        UnitInit::Scratch => {
            cfg.lr_actor = u.lr;
            cfg.lr_critic = u.lr;
            Init::Scratch
        }
        UnitInit::From { mode, .. } | UnitInit::File { mode } => {
            cfg.warm_start.lr = u.lr;
            // A warm start already flies: the randomised world is at full range from its start.
            if let Some(rz) = cfg.randomise.as_mut() {
                rz.curriculum = 0.0;
            }
            let src = match u.init {
                UnitInit::From { unit, .. } => policy_path(&r.dir(&plan.units[unit]), mode),
                _ => policy_path(&r.out, mode),
            };
            let file = PolicyFile::load(&src).with_context(|| format!("warm start of mode {}", u.mode))?;
            Init::WarmStart { from: mode, file: Box::new(file) }
        }
    };
    if !u.randomise {
        cfg.randomise = None;
    }
    if let (Some(c), Some(rz)) = (u.curriculum, cfg.randomise.as_mut()) {
        rz.curriculum = c;
    }
    let job = ModeJob {
        mode: u.mode,
        cfg,
        params: r.params,
        steps: u.steps,
        seed: u.seed,
        out_dir: r.dir(u),
        init,
        resume: r.resume,
        source_revision: r.source_revision.clone(),
        keep_better: r.keep_better,
        rescore: crate::ppo::blend_select::rescore_of(&r.out, r.plan, u, &r.params)?,
    };
    let res = train_mode(&job, &|_| {})?;
    let done = UnitResult::of(&u.stage_name, &res);
    let marker = done_marker(&r.out, u);
    std::fs::create_dir_all(unit_dir(&r.out, u))?;
    let tmp = marker.with_extension("json.tmp");
    std::fs::write(&tmp, serde_json::to_string_pretty(&done)?).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, &marker).with_context(|| format!("writing {}", marker.display()))?;
    Ok(done)
}

/// Copies each mode's final policy and curve into `<out>` and writes `summary.md` and `plan.json`.
fn assemble(r: &PlanRun<'_>, res: &[UnitResult]) -> anyhow::Result<()> {
    let plan = r.plan;
    std::fs::create_dir_all(r.out.join("curves"))?;
    let mut lines = vec![
        format!("# Training plan `{}`\n\n{}\n", plan.spec.name, plan.spec.description),
        "| mode | stage | from | nominal reward | robustness cells crashed | min cell reward | random starts crashed |"
            .into(),
        "|---|---|---|---|---|---|---|".into(),
    ];
    for k in 1..=16 {
        let Some(ui) = plan.final_unit[k - 1] else {
            lines.push(format!("| {k} | - | - | not trained by this plan | | | |"));
            continue;
        };
        let d = r.dir(&plan.units[ui]);
        if !r.flat {
            std::fs::copy(policy_path(&d, k), policy_path(&r.out, k))
                .with_context(|| format!("copying mode {k}'s policy from {}", d.display()))?;
            for ext in ["csv", "png"] {
                let src = curve_path(&d, k).with_extension(ext);
                if src.exists() {
                    std::fs::copy(&src, curve_path(&r.out, k).with_extension(ext))?;
                }
            }
        }
        let x = &res[ui];
        lines.push(format!(
            "| {k} | {} | {} | {:.2} | {}/{} | {:.2} | {}/20 |",
            x.stage,
            x.from.map(|f| f.to_string()).unwrap_or_else(|| "scratch".into()),
            x.nominal,
            x.robust_crashes,
            x.robust_cells,
            x.robust_min,
            x.random_crashes
        ));
    }
    let steps: u64 = res.iter().map(|x| x.steps).sum();
    let unit_s: f64 = res.iter().map(|x| x.seconds).sum();
    lines.push(format!("\n{} units, {:.1}M env steps, {:.0} s of unit time", res.len(), steps as f64 / 1e6, unit_s));
    std::fs::write(r.out.join("summary.md"), lines.join("\n") + "\n")?;
    let json = serde_json::json!({
        "plan": r.plan_file.display().to_string(),
        "name": plan.spec.name,
        "seed": plan.spec.seed,
        "source_revision": r.source_revision,
        "units": res,
    });
    std::fs::write(r.out.join("plan.json"), serde_json::to_string_pretty(&json)?)?;
    Ok(())
}
