//! `ccdrl weights`: prints the 16 convex-combination weights of given arm lengths (eq. 25a/25b).
use anyhow::Context;
use serde::Serialize;

use crate::weights::{mode_bits, nonzero_count, objective, reconstruct, vertex_lengths, BlendMethod};

/// Arguments of `ccdrl weights`.
#[derive(clap::Args)]
pub struct Args {
    /// Arm lengths L1,L2,L3,L4 (m), each in [l_min, l_max].
    #[arg(long, value_delimiter = ',', required_unless_present = "bench", value_name = "L1,L2,L3,L4")]
    pub lengths: Vec<f64>,
    /// Blend method: maxnorm, simplex, multilinear, nearest or slsqp.
    #[arg(long, default_value = "maxnorm")]
    pub method: BlendMethod,
    /// Shortest arm length (m); Table IV's 0.15.
    #[arg(long, default_value_t = 0.15)]
    pub l_min: f64,
    /// Longest arm length (m); Table IV's 0.25.
    #[arg(long, default_value_t = 0.25)]
    pub l_max: f64,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Instead: time every method on N seeded random lengths and print µs per solve.
    #[arg(long, value_name = "N", conflicts_with = "lengths")]
    pub bench: Option<usize>,
}

fn run_bench(n: usize, json: bool) -> anyhow::Result<()> {
    anyhow::ensure!(n > 0, "--bench needs at least 1 point");
    let figs = crate::weights::bench::run(n);
    if json {
        println!("{}", serde_json::to_string_pretty(&figs)?);
        return Ok(());
    }
    println!(
        "{:<12} {:>12} {:>12} {:>12} {:>7}  ({n} seeded points)",
        "method", "median µs", "p90 µs", "max µs", "batch"
    );
    for f in figs {
        println!("{:<12} {:>12.3} {:>12.3} {:>12.3} {:>7}", f.method.name(), f.median_us, f.p90_us, f.max_us, f.batch);
    }
    println!("{}", super::bench::batch_note());
    Ok(())
}

#[derive(Serialize)]
struct Report {
    method: BlendMethod,
    lengths: [f64; 4],
    l_min: f64,
    l_max: f64,
    /// Weights of modes 1..16 in order.
    weights: [f64; 16],
    /// sum chi^2 (the objective of eq. 25b).
    objective: f64,
    nonzero: usize,
    /// sum chi_k l_k.
    reconstructed: [f64; 4],
}

/// Runs `ccdrl weights`.
///
/// # Errors
/// Lengths outside `[l_min, l_max]`, a bad range, or the SLSQP reference failing.
pub fn run(a: Args) -> anyhow::Result<()> {
    if let Some(n) = a.bench {
        return run_bench(n, a.json);
    }
    let lengths: [f64; 4] = a
        .lengths
        .as_slice()
        .try_into()
        .map_err(|_| anyhow::anyhow!("--lengths needs exactly 4 values, got {}", a.lengths.len()))?;
    let w = a
        .method
        .weights(&lengths, a.l_min, a.l_max)
        .with_context(|| format!("computing {} weights for --lengths {lengths:?}", a.method))?;
    let r = Report {
        method: a.method,
        lengths,
        l_min: a.l_min,
        l_max: a.l_max,
        weights: w,
        objective: objective(&w),
        nonzero: nonzero_count(&w),
        reconstructed: reconstruct(&w, a.l_min, a.l_max),
    };
    if a.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
        return Ok(());
    }
    println!("method {}  lengths {:?} m  range [{}, {}] m", r.method, lengths, a.l_min, a.l_max);
    println!("{:>4}  {:>4}  {:<27}  {:>14}", "mode", "bits", "lengths (m)", "weight");
    for (k, wk) in w.iter().enumerate() {
        let b = mode_bits(k);
        let l = vertex_lengths(k, a.l_min, a.l_max);
        println!(
            "{:>4}  {}{}{}{}  {:<27}  {:>14.10}",
            k + 1,
            b[0],
            b[1],
            b[2],
            b[3],
            format!("{:.3} {:.3} {:.3} {:.3}", l[0], l[1], l[2], l[3]),
            wk
        );
    }
    println!("objective sum chi^2 = {:.12}  nonzero = {}", r.objective, r.nonzero);
    println!("reconstructed lengths = {:?} m", r.reconstructed);
    Ok(())
}
