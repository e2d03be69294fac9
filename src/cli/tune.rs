//! `ccdrl tune`: CMA-ES on the episode reward for the gains of `cascade`, `geometric` and their
//! `:noff` (`crate::tune`).
use super::common::VehicleArgs;
use anyhow::{Context, Result};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The tuning set: a sweep file whose missions and cells are flown for every candidate
    /// (e.g. config/scenarios/tune.toml).
    pub set: PathBuf,
    /// Controller whose gains are tuned: cascade, cascade:noff, geometric or geometric:noff.
    #[arg(long, default_value = "cascade")]
    pub controller: String,
    /// Randomised worlds per mission (the robust training's ranges) besides the sweep's cells.
    #[arg(long, default_value_t = 4)]
    pub randomised: usize,
    #[arg(long, default_value_t = 19)]
    pub seed: u64,
    #[arg(long, default_value_t = 12)]
    pub generations: usize,
    /// Candidates per generation (0: CMA-ES's default, 4 + 3 ln n: 10 for the cascade's 8 tuned
    /// coordinates and the geometric controller's 10).
    #[arg(long, default_value_t = 0)]
    pub population: usize,
    /// Initial CMA-ES step in the tuned coordinates (logit of each pole, log of the slew).
    #[arg(long, default_value_t = 0.3)]
    pub sigma0: f64,
    /// Threads for the flights (0: one per core); the result does not depend on it.
    #[arg(long, default_value_t = 0)]
    pub jobs: usize,
    /// The gains TOML written at the end.
    #[arg(long, default_value = "out/tune/cascade.toml")]
    pub out: PathBuf,
    /// The progress file: written after every generation, resumed from if present.
    #[arg(long)]
    pub state: Option<PathBuf>,
    #[command(flatten)]
    pub vehicle: VehicleArgs,
}

impl Args {
    /// The command that reproduces this run (what the gains file's header records).
    pub fn command(&self) -> String {
        format!(
            "ccdrl tune {} --controller {} --randomised {} --seed {} --generations {} --population {} --sigma0 {} --out {}",
            self.set.display(),
            self.controller,
            self.randomised,
            self.seed,
            self.generations,
            self.population,
            self.sigma0,
            self.out.display()
        )
    }
}

pub fn run(a: Args) -> Result<()> {
    let params = a.vehicle.load()?;
    let spec = crate::tune::TuneSpec {
        controller: a.controller.clone(),
        set: a.set.clone(),
        randomised: a.randomised,
        seed: a.seed,
        generations: a.generations,
        population: a.population,
        sigma0: a.sigma0,
    };
    let state = a.state.clone().unwrap_or_else(|| a.out.with_extension("state.json"));
    let pool = rayon::ThreadPoolBuilder::new().num_threads(a.jobs).build().context("building the thread pool")?;
    let opts = crate::catalog::ControllerOpts::default();
    let t0 = std::time::Instant::now();
    let tuned = pool.install(|| {
        crate::tune::run(&spec, &params, &opts, Some(&state), |line| {
            eprintln!("[{:7.1} s] {line}", t0.elapsed().as_secs_f64())
        })
    })?;
    let text = crate::tune::gains_file(&a.command(), &tuned)?;
    if let Some(d) = a.out.parent() {
        std::fs::create_dir_all(d).with_context(|| format!("creating {}", d.display()))?;
    }
    std::fs::write(&a.out, text).with_context(|| format!("writing {}", a.out.display()))?;
    println!(
        "{}: mean reward {:.4} (hand-placed {:.4}) over {} flights per candidate; wrote {}",
        a.controller,
        tuned.reward,
        tuned.start_reward,
        tuned.flights_per_candidate,
        a.out.display()
    );
    Ok(())
}
