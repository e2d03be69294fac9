//! `ccdrl train`: PPO training of one mode (`--mode K`), all 16 (`--all`: a plan generated from
//! the flags, `train_all`), or a whole training plan (`--plan FILE`); both plans run on the one
//! plan runner ([`super::train_plan`]). Reward curves (CSV + PNG), checkpoints (`--resume`) and
//! neighbour warm starts. It writes to `out/train/` unless `--out`
//! says otherwise; the shipped sets in `config/policies*` change only when `--out` names them.
use super::common::VehicleArgs;
use super::train_plan::{shard_of, PlanRun, UnitResult};
use crate::ppo::config::PpoConfig;
use crate::ppo::curve::{plot_png, read_csv};
use crate::ppo::run::{curve_path, train_mode, Init, ModeJob, Progress};
use crate::sitl::env::EnvConfig;
use crate::sitl::pid::{GeometricPid, PidGains};
use crate::sitl::VehicleParams;
use anyhow::{bail, Context};
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct Args {
    /// Mode to train (1..=16, Table IV).
    #[arg(long, conflicts_with_all = ["all", "plan"], required_unless_present_any = ["all", "plot_only", "plan"])]
    pub mode: Option<usize>,
    /// Run a training plan (every stage, warm start and selection; e.g. config/train_plan.toml).
    #[arg(long, value_name = "FILE")]
    pub plan: Option<PathBuf>,
    /// With `--plan`: train shard I of N (every N-th unit from I), e.g. `--shard 0/4`, `auto`
    /// (Slurm array / Kubernetes Indexed Job variables) or `none`, for machines sharing `--out`.
    #[arg(long, requires = "plan", value_name = "I/N")]
    pub shard: Option<String>,
    /// Train all 16 modes (warm starts per config).
    #[arg(long)]
    pub all: bool,
    /// Env steps per mode (default: config `steps`, or `warm_start.steps` for warm-started modes).
    #[arg(long)]
    pub steps: Option<u64>,
    /// Env steps for warm-started modes with `--all` (default: config `warm_start.steps`).
    #[arg(long)]
    pub warm_steps: Option<u64>,
    /// Training seed (mode k uses seed + k).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// PPO config file (the default is relative to the current directory: the repository root).
    #[arg(long, default_value = "config/ppo.toml")]
    pub config: PathBuf,
    /// Output directory for policy files (curves/ and checkpoints/ inside). The shipped sets
    /// (config/policies, config/policies/robust) change only when named here.
    #[arg(long, default_value = "out/train")]
    pub out: PathBuf,
    /// Continue from the checkpoints in `<out>/checkpoints/`.
    #[arg(long)]
    pub resume: bool,
    /// Modes trained at once with `--all` (each on its own single-thread pool).
    #[arg(long, default_value_t = 2)]
    pub jobs: usize,
    /// With `--all`: continue every selected mode from its own policy file in `--out` (fresh Adam,
    /// `warm_start` schedule, `--warm-steps`); the better of the old and new policy is kept.
    #[arg(long, requires = "all")]
    pub refine: bool,
    /// With `--all`: warm-start every selected mode from mode K's policy file in `--out`.
    #[arg(long, requires = "all", conflicts_with = "refine", value_name = "K")]
    pub from: Option<usize>,
    /// Only redraw `<out>/curves/all_modes.png` (the Fig. 5 analogue) from the curve CSVs.
    #[arg(long, conflicts_with_all = ["mode", "all"])]
    pub plot_only: bool,
    /// Keep an existing policy file in `--out` when it scores better than this run's result.
    #[arg(long)]
    pub keep_better: bool,
    /// Initial learning rate of warm-started and refined modes (default: config `warm_start.lr`).
    #[arg(long)]
    pub warm_lr: Option<f64>,
    /// Only these modes with `--all` (comma separated), e.g. to finish a partial run.
    #[arg(long, value_delimiter = ',')]
    pub only: Vec<usize>,
    #[command(flatten)]
    pub vehicle: VehicleArgs,
}

#[path = "train_all.rs"]
mod train_all;

/// `git describe --always --dirty` of the working directory, or the package version.
pub fn source_revision() -> String {
    std::process::Command::new("git")
        .args(["describe", "--always", "--dirty", "--tags"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| format!("ccdrl-{}", env!("CARGO_PKG_VERSION")))
}

pub(super) fn bar(mp: &MultiProgress, total: u64) -> ProgressBar {
    let b = mp.add(ProgressBar::new(total));
    b.set_style(
        ProgressStyle::with_template("{prefix:>8} [{bar:30}] {human_pos}/{human_len} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    b
}

pub(super) fn report(b: &ProgressBar, p: &Progress) {
    b.set_length(p.total);
    b.set_position(p.steps);
    b.set_prefix(format!("mode {:2}", p.mode));
    b.set_message(format!(
        "{:6.0} steps/s  ep reward {}  eval {}",
        p.steps_per_s,
        p.mean_return.map(|r| format!("{r:7.2}")).unwrap_or_else(|| "   n/a".into()),
        p.eval.map(|r| format!("{r:7.2}")).unwrap_or_else(|| "   n/a".into()),
    ));
}

/// Geometry-aware PID nominal reward on mode k (the baseline of issue 3).
pub fn pid_reward(params: VehicleParams, k: usize) -> f64 {
    let cfg = EnvConfig::for_mode(params, k);
    let mut pid = GeometricPid::new(params, PidGains::default());
    crate::ppo::eval::fly(&cfg, &mut pid).reward
}

fn summary_line(r: &UnitResult, params: VehicleParams) -> String {
    let arms = params.mode_arms(r.mode);
    format!(
        "| {} | {} | {:.2} | {}/20 | {:.2} | {}/{} | {:.2} | {:.2} | {} | {:.1}M | {:.0} |",
        r.mode,
        arms.map(|l| format!("{l:.2}")).join(" "),
        r.nominal,
        r.random_crashes,
        r.random_min,
        r.robust_crashes,
        r.robust_cells,
        r.robust_min,
        pid_reward(params, r.mode),
        r.from.map(|k| k.to_string()).unwrap_or_else(|| "scratch".into()),
        r.steps as f64 / 1e6,
        r.seconds,
    )
}

const HEADER: &str = "| mode | arms L1 L2 L3 L4 (m) | nominal reward | crashes (20 random starts) | min random-start reward | crashes (robustness cells) | min cell reward | PID reward | init | steps | seconds |\n|---|---|---|---|---|---|---|---|---|---|---|";

pub fn run(a: Args) -> anyhow::Result<()> {
    if a.plot_only {
        return plot_all(&a.out);
    }
    if let Some(plan_file) = &a.plan {
        anyhow::ensure!(
            a.mode.is_none() && !a.refine && a.from.is_none() && a.only.is_empty() && a.steps.is_none(),
            "--plan runs the plan's own stages; --mode, --refine, --from, --only and --steps do not apply"
        );
        return run_plan(&a, plan_file);
    }
    let mut cfg =
        PpoConfig::load(&a.config).with_context(|| format!("loading PPO config {} (--config)", a.config.display()))?;
    if let Some(lr) = a.warm_lr {
        anyhow::ensure!(lr.is_finite() && lr > 0.0, "--warm-lr must be a positive number, got {lr}");
        cfg.warm_start.lr = lr;
    }
    let params = a.vehicle.load()?;
    let rev = source_revision();
    let t0 = std::time::Instant::now();
    if let Some(k) = a.mode {
        if !(1..=16).contains(&k) {
            bail!("--mode must be in 1..=16, got {k}");
        }
        let job = ModeJob {
            mode: k,
            steps: a.steps.unwrap_or(cfg.steps),
            cfg,
            params,
            seed: a.seed + k as u64,
            out_dir: a.out.clone(),
            init: Init::Scratch,
            resume: a.resume,
            source_revision: rev,
            keep_better: a.keep_better,
            rescore: None,
        };
        let b = bar(&MultiProgress::new(), job.steps);
        let r = train_mode(&job, &|p| report(&b, &p)).with_context(|| format!("training mode {k}"))?;
        b.finish();
        println!("{HEADER}\n{}", summary_line(&UnitResult::of("mode", &r), params));
        println!("wrote {} in {:.0} s", r.file.display(), t0.elapsed().as_secs_f64());
        return Ok(());
    }
    let modes: Vec<usize> = if a.only.is_empty() { (1..=16).collect() } else { a.only.clone() };
    if let Some(f) = a.from.filter(|f| !(1..=16).contains(f)) {
        bail!("--from: mode {f} is not in 1..=16");
    }
    if let Some(k) = modes.iter().find(|k| !(1..=16).contains(*k)) {
        bail!("--only: mode {k} is not in 1..=16");
    }
    let results = train_all::train_all(&a, &cfg, params, &rev, &modes)?;
    let mut lines = vec![HEADER.to_string()];
    let mut sorted = results.clone();
    sorted.sort_by_key(|r| r.mode);
    for r in &sorted {
        lines.push(summary_line(r, params));
    }
    let table = lines.join("\n");
    println!("{table}");
    let wall = t0.elapsed().as_secs_f64();
    println!("all {} modes in {:.0} s wall", sorted.len(), wall);
    let summary = a.out.join("curves").join("summary.md");
    std::fs::write(&summary, format!("{table}\n\nwall time {wall:.0} s\n"))
        .with_context(|| format!("writing {}", summary.display()))?;
    plot_all(&a.out)
}

/// `ccdrl train --plan FILE`: the plan (or this process's `--shard`) on the plan runner; the
/// curves of a complete plan are drawn.
fn run_plan(a: &Args, plan_file: &Path) -> anyhow::Result<()> {
    let plan = crate::ppo::plan::Plan::load(plan_file)?;
    let shard = shard_of(a.shard.as_deref())?;
    let plan_run = PlanRun {
        plan: &plan,
        plan_file: plan_file.to_path_buf(),
        out: a.out.clone(),
        jobs: a.jobs,
        shard,
        params: a.vehicle.load()?,
        source_revision: source_revision(),
        poll: std::time::Duration::from_secs(5),
        flat: false,
        resume: true,
        keep_better: false,
    };
    println!(
        "plan `{}`: {} units, {:.1}M env steps, {} at a time, shard {}/{}, into {}",
        plan.spec.name,
        plan.units.len(),
        plan.total_steps() as f64 / 1e6,
        a.jobs,
        shard.0,
        shard.1,
        a.out.display()
    );
    let t0 = std::time::Instant::now();
    let assembled = super::train_plan::run(&plan_run, &|line| println!("{line}"))?;
    let wall = t0.elapsed().as_secs_f64();
    if assembled {
        print!("{}", std::fs::read_to_string(a.out.join("summary.md")).unwrap_or_default());
        if plan.complete() {
            plot_all(&a.out)?;
        }
        println!("wrote {}/mode01..16.safetensors, summary.md, plan.json in {wall:.0} s wall", a.out.display());
    }
    Ok(())
}

/// Fig. 5 analogue: every mode's curve in one plot, `<out>/curves/all_modes.png`.
pub(super) fn plot_all(out: &Path) -> anyhow::Result<()> {
    let curves: Vec<(String, Vec<_>)> =
        (1..=16).map(|k| (format!("mode {k}"), read_csv(&curve_path(out, k)))).collect();
    let refs: Vec<(String, &[_])> = curves.iter().map(|(n, c)| (n.clone(), c.as_slice())).collect();
    plot_png(&out.join("curves").join("all_modes.png"), "reward curves of the 16 modes", &refs)
        .map_err(anyhow::Error::msg)?;
    Ok(())
}
