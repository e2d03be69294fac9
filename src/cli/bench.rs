//! `ccdrl bench <what>`: prints measured figures.
//! - `sim`: environment steps per second (0.1 s control steps, 2 ms physics), one thread and batched.
//! - `weights`: time per solve of every blend method side by side (exact max-norm vs SLSQP, ...).
//! - `tick`: one cc-DRL controller tick (weights, the nonzero-weight policies, blend) per method.
//! - `train`: end-to-end PPO throughput (environment + learner), env steps per second.
//! - `mavlink`: the companion service's state-in -> actuator-out latency on loopback and the
//!   lockstep mission's real-time factor over MAVLink ([`super::bench_mavlink`]).
use anyhow::{bail, Result};
use ccdrl_sitl::batch::{BatchEnv, BatchStep};
use ccdrl_sitl::env::{Env, EnvConfig, StartDist};
use ccdrl_sitl::{hover_speeds, VehicleParams};
use std::time::Instant;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// What to measure: sim, weights, tick, train, mavlink.
    pub what: String,
    /// Directory of the 16 mode policies (`tick`, `mavlink`).
    #[arg(long, default_value = crate::catalog::DEFAULT_POLICIES)]
    pub policies: std::path::PathBuf,
    /// Samples for `weights` and `tick`; PPO updates (of 2048 steps) for `train`.
    #[arg(long)]
    pub n: Option<usize>,
    /// Environment steps per measurement.
    #[arg(long, default_value_t = 200_000)]
    pub steps: usize,
    /// Batch size for the batched measurement.
    #[arg(long, default_value_t = 64)]
    pub batch: usize,
    /// mavlink: the mission flown.
    #[arg(long, default_value = super::demo::DEFAULT_MISSION)]
    pub mission: std::path::PathBuf,
    /// mavlink: latency runs (each the whole mission, one sample per control step).
    #[arg(long, default_value_t = 10)]
    pub runs: usize,
    /// mavlink: the controller (see `ccdrl fly --controller`).
    #[arg(long, default_value = "ccdrl")]
    pub controller: String,
    /// mavlink: blend method of `ccdrl`.
    #[arg(long)]
    pub blend: Option<crate::weights::BlendMethod>,
    /// train: the PPO config (relative to the current directory by default).
    #[arg(long, default_value = "config/ppo.toml")]
    pub config: std::path::PathBuf,
    /// The vehicle of `sim`, `tick`, `train` and `mavlink` (`weights` works on normalised lengths).
    #[command(flatten)]
    pub vehicle: super::common::VehicleArgs,
}

pub fn run(a: Args) -> Result<()> {
    match a.what.as_str() {
        "sim" => bench_sim(&a.vehicle.load()?, a.steps, a.batch),
        "mavlink" => {
            let params = a.vehicle.load()?;
            let mission = crate::mission_setup::load_mission(&a.mission, &params)?;
            let plan = crate::mission_setup::plan_arms(&mission, &params)?;
            let opts = crate::catalog::ControllerOpts {
                policies: a.policies.clone(),
                blend: a.blend.unwrap_or(crate::catalog::DEFAULT_BLEND),
                ..Default::default()
            };
            crate::catalog::build(&a.controller, &params, &opts)?;
            let s = super::bench_mavlink::Setup { params, mission, plan, controller: a.controller.clone(), opts };
            super::bench_mavlink::run(&s, a.runs)
        }
        "weights" => bench_weights(a.n.unwrap_or(20_000)),
        "tick" => super::bench_tick::run(&a.policies, &a.vehicle.load()?, a.n.unwrap_or(20_000)),
        "train" => super::bench_tick::train(&a.config, &a.vehicle.load()?, a.n.unwrap_or(60)),
        other => bail!("unknown benchmark `{other}`; known: sim, weights, tick, train, mavlink"),
    }
}

/// Steps/s of one environment on this thread and of a batch on all rayon threads.
pub fn bench_sim(p: &VehicleParams, steps: usize, batch: usize) -> Result<()> {
    let p = *p;
    let cfg = EnvConfig { start: StartDist::default_random(), ..EnvConfig::for_mode(p, 6) };
    // Hover speeds with a small deterministic wobble: episodes run to the time limit.
    let hover = hover_speeds(&p, &cfg.arms).map(|n| n / p.n_max);
    let act = |k: usize| -> [f64; 4] {
        std::array::from_fn(|i| hover[i] + 0.002 * (((k * 7 + i * 3) % 11) as f64 - 5.0) / 5.0)
    };
    let mut env = Env::new(cfg, 1);
    env.reset();
    let t0 = Instant::now();
    let mut sink = 0.0;
    for k in 0..steps {
        let s = env.step(&act(k));
        sink += s.reward;
        if s.done.is_done() {
            env.reset();
        }
    }
    let single = steps as f64 / t0.elapsed().as_secs_f64();
    let mut b = BatchEnv::new(cfg, batch, 1);
    let mut obs = vec![[0.0; ccdrl_sitl::observation::OBS_MAX]; batch];
    b.reset_all(&mut obs);
    let mut out = vec![BatchStep::default(); batch];
    let rounds = (steps / batch).max(1);
    let t0 = Instant::now();
    for k in 0..rounds {
        let acts: Vec<[f64; 4]> = (0..batch).map(|i| act(k + i)).collect();
        b.step_all(&acts, &mut out);
        sink += out[0].reward;
    }
    let batched = (rounds * batch) as f64 / t0.elapsed().as_secs_f64();
    let threads = rayon::current_num_threads();
    println!("env steps/s, one thread:           {single:>12.0}  (real-time factor {:.0})", single * p.control_dt);
    println!("env steps/s, batch of {batch} on {threads} threads: {batched:>10.0}  ({:.0} per thread, real-time factor {:.0})", batched / threads as f64, batched * p.control_dt);
    println!(
        "physics: RK4 at {} ms, {} substeps per 0.1 s step (checksum {sink:.3})",
        p.physics_dt * 1e3,
        p.substeps()
    );
    Ok(())
}

/// Every blend method's time per solve on the same seeded points, in one run.
pub fn bench_weights(n: usize) -> Result<()> {
    anyhow::ensure!(n > 0, "--n must be at least 1");
    println!("time per weights solve, {n} seeded random l in [l_min, l_max]^4");
    println!("{:<12} {:>12} {:>12} {:>12} {:>7}", "method", "median (us)", "p90 (us)", "max (us)", "batch");
    for f in crate::weights::bench::run(n) {
        println!("{:<12} {:>12.3} {:>12.3} {:>12.3} {:>7}", f.method.name(), f.median_us, f.p90_us, f.max_us, f.batch);
    }
    println!("{}", batch_note());
    Ok(())
}

/// How to read the `batch` column of the weights timings.
pub fn batch_note() -> String {
    format!(
        "batch: solves per timing sample. A method faster than {} us per solve is timed that many consecutive \
         solves per sample, each sample divided by it, so that reading the clock (tens of ns) does not dominate \
         sub-0.1 us solves; its max is then the slowest batch's mean, not the slowest single solve. Batch 1 = \
         one solve per sample. Per-call figures: `cargo bench --bench weights` (criterion).",
        crate::weights::bench::MIN_SAMPLE_US
    )
}
