//! `ccdrl scenarios run FILE [--jobs N] [--out DIR] [--shard I/N]` flies a scenario sweep
//! (`config/scenarios/*.toml`, format in `ccdrl::scenarios`) and writes its JSON lines, table,
//! summary and heat maps; `ccdrl scenarios merge DIR... --out DIR` joins shard outputs.
//!
//! Sharding (`--shard`, the Slurm and Kubernetes variables): see `ccdrl::scenarios::shard`.
use super::common::VehicleArgs;
use crate::scenarios::{self, shard, Outcome, ShardArg, Sweep};
use anyhow::Result;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(subcommand)]
    pub cmd: Cmd,
}

#[derive(clap::Subcommand, Debug)]
pub enum Cmd {
    /// Fly a sweep (or one shard of it).
    Run(RunArgs),
    /// Join shard outputs into one sweep's JSON lines, table and heat maps.
    Merge(MergeArgs),
}

#[derive(clap::Args, Debug)]
pub struct RunArgs {
    /// Sweep file (config/scenarios/*.toml).
    pub file: PathBuf,
    /// Flights in parallel (0: one per core). The JSON lines do not depend on it.
    #[arg(long, default_value_t = 0)]
    pub jobs: usize,
    /// Output folder (default: `out/scenarios/NAME/`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Fly one slice: I/N (flights with index % N == I, 0-based), auto or auto/N (index from
    /// SLURM_ARRAY_TASK_ID or JOB_COMPLETION_INDEX, count from SLURM_ARRAY_TASK_COUNT,
    /// CCDRL_SHARDS or N), none (the whole sweep). Default: the environment, else the whole sweep.
    #[arg(long)]
    pub shard: Option<ShardArg>,
    #[command(flatten)]
    pub controllers: super::common::ControllerOptsArgs,
    #[command(flatten)]
    pub vehicle: VehicleArgs,
}

#[derive(clap::Args, Debug)]
pub struct MergeArgs {
    /// Shard output folders (their flights.shard-I-of-N.jsonl) or JSONL files.
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// Output folder of the merged sweep.
    #[arg(long)]
    pub out: PathBuf,
}

fn report(o: &Outcome) {
    if let Some(t) = &o.table {
        println!("{t}");
    }
    for f in &o.files {
        println!("wrote {}", f.display());
    }
}

pub fn run(a: Args) -> Result<()> {
    match a.cmd {
        Cmd::Run(r) => run_sweep(r),
        Cmd::Merge(m) => {
            let o = scenarios::merge(&m.inputs, &m.out)?;
            report(&o);
            println!("merged {} flights", o.flights);
            Ok(())
        }
    }
}

fn run_sweep(a: RunArgs) -> Result<()> {
    let params = a.vehicle.load()?;
    let opts = a.controllers.opts();
    let sweep = Sweep::load(&a.file, &params, &opts)?;
    let shard = shard::resolve(a.shard, |k| std::env::var(k).ok())?;
    if let Some((s, from)) = &shard {
        eprintln!("shard {s} (from {from}) of the {} flights of `{}`", sweep.len(), sweep.name);
    }
    let out = a.out.unwrap_or_else(|| scenarios::default_out(&sweep.name));
    let o = scenarios::run(&sweep, &out, a.jobs, shard.map(|s| s.0))?;
    report(&o);
    println!("{} flights in {:.2} s: {:.1} flights/s", o.flights, o.elapsed.as_secs_f64(), o.rate());
    Ok(())
}
