//! `ccdrl eval --policy FILE [--vehicle FILE] [--profile NAME]`: deterministic nominal reward,
//! seeded random starts (crashes, mean/min reward) and the flight metrics of the nominal flight,
//! with the PID baseline, on the vehicle profile the policy was trained for; and the robustness
//! cells twice: the bare policy on the training environment (what a plan's selection scores),
//! and as the companion flies it, inside the latency and motor-lag compensation.
use crate::policy::single::Policy;
use crate::ppo::eval::{fly, nominal_reward, random_starts, robust_cells, robustness_cells, RandomStarts};
use crate::ppo::run::{EVAL_SEED, ROBUST_SEEDS};
use crate::sitl::env::EnvConfig;
use crate::sitl::metrics::FlightReport;
use anyhow::Context;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Policy file (safetensors) written by `ccdrl train`.
    #[arg(long)]
    pub policy: PathBuf,
    /// Number of seeded random starts.
    #[arg(long, default_value_t = 20)]
    pub episodes: usize,
    /// Seed of the random starts.
    #[arg(long, default_value_t = EVAL_SEED)]
    pub seed: u64,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub vehicle: super::common::VehicleArgs,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let mut pol =
        Policy::load(&a.policy).with_context(|| format!("loading policy {} (--policy)", a.policy.display()))?;
    let params = a.vehicle.load()?;
    let mode = pol.meta.mode;
    anyhow::ensure!(
        (pol.meta.n_max - params.n_max).abs() <= 1e-9 * params.n_max
            && pol.meta.arms.iter().all(|l| (params.l_min - 1e-9..=params.l_max + 1e-9).contains(l)),
        "policy {} (n_max {} rad/s, arms {:?} m) does not fit the vehicle of {} (n_max {} rad/s, arms {}..{} m)",
        a.policy.display(),
        pol.meta.n_max,
        pol.meta.arms,
        a.vehicle.vehicle.display(),
        params.n_max,
        params.l_min,
        params.l_max
    );
    let mut cfg = EnvConfig::for_mode(params, mode);
    cfg.arms = pol.meta.arms;
    cfg.variant = pol.variant();
    let cells = robust_cells(&cfg, ROBUST_SEEDS, |o| pol.mean_action(o));
    let served = served_cells(&pol, &params);
    let nominal = nominal_reward(&cfg, |o| pol.mean_action(o));
    let random = random_starts(&cfg, a.episodes, a.seed, |o| pol.mean_action(o));
    let flight = fly(&cfg, &mut pol);
    let pid = super::train::pid_reward(params, mode);
    let e = Evaluation { nominal, random, flight, pid, cells, served };
    if a.json {
        println!("{}", serde_json::to_string_pretty(&e.json(&a, &pol))?);
    } else {
        e.print(&a, &pol);
    }
    Ok(())
}

/// What `ccdrl eval` measured of one policy.
struct Evaluation {
    nominal: f64,
    random: RandomStarts,
    flight: FlightReport,
    pid: f64,
    /// (cell, reward, crashed) of the bare policy.
    cells: Vec<(String, f64, bool)>,
    /// (cell, reward, crashed) as the companion flies it.
    served: Vec<(String, f64, bool)>,
}

impl Evaluation {
    /// The `--json` report.
    fn json(&self, a: &Args, pol: &Policy) -> serde_json::Value {
        let cells = |v: &[(String, f64, bool)]| {
            v.iter().map(|(n, r, c)| serde_json::json!({"cell": n, "reward": r, "crashed": c})).collect::<Vec<_>>()
        };
        serde_json::json!({
            "policy": a.policy.display().to_string(),
            "mode": pol.meta.mode,
            "arms": pol.meta.arms,
            "steps_trained": pol.meta.steps_trained,
            "source_revision": pol.meta.source_revision,
            "nominal_reward": self.nominal,
            "random_starts": self.random,
            "random_start_seed": a.seed,
            "flight": self.flight,
            "pid_nominal_reward": self.pid,
            "obs_variant": pol.variant().name(),
            "robustness_cells": cells(&self.cells),
            "robustness_cells_compensated": cells(&self.served),
        })
    }

    /// The text report.
    fn print(&self, a: &Args, pol: &Policy) {
        let Evaluation { nominal, random, flight, pid, cells, served } = self;
        println!("policy {} (mode {}, arms {:?} m)", a.policy.display(), pol.meta.mode, pol.meta.arms);
        println!(
            "  trained {} steps, source {}, observes {}",
            pol.meta.steps_trained,
            pol.meta.source_revision,
            pol.variant().name()
        );
        println!("  nominal reward (deterministic): {nominal:.3}   PID on this mode: {pid:.3}");
        println!(
            "  {} random starts (seed {}): {} crashes, mean reward {:.3}, min {:.3}",
            random.episodes, a.seed, random.crashes, random.mean_reward, random.min_reward
        );
        println!(
            "  flight: reward {:.3}, RMSE {:.4} m, max error {:.4} m, power {:?}, crashed {}",
            flight.reward,
            flight.rmse,
            flight.max_error,
            flight.power.map(|p| (p * 100.0).round() / 100.0),
            flight.crashed
        );
        println!("  robustness cells (figure-8 of this mode, nominal start; each perturbation alone):");
        println!("    {:<18} {:>17} {:>26}", "", "bare policy", "compensated, told the noise");
        let mark = |c: bool| if c { " CRASH" } else { "      " };
        for ((name, r, crashed), (_, rs, cs)) in cells.iter().zip(served) {
            println!("    {name:<18} reward {r:8.3}{}   reward {rs:8.3}{}", mark(*crashed), mark(*cs));
        }
        let n = |v: &[(String, f64, bool)]| v.iter().filter(|c| c.2).count();
        println!(
            "    crashed: {} of {} bare (a plan's selection scores these), {} of {} as the companion flies it",
            n(cells),
            cells.len(),
            n(served),
            served.len()
        );
    }
}

/// The robustness cells flown as the companion flies the policy: the in-process flight of this
/// mode's figure-8 (arms fixed, 20 s) with the policy inside the latency and motor-lag
/// compensation (`ccdrl_sitl::compensate`); (cell, reward, crashed or aborted) per cell.
fn served_cells(pol: &Policy, params: &crate::sitl::VehicleParams) -> Vec<(String, f64, bool)> {
    use crate::sitl::mission::{ArmPlan, Mission};
    let arms = ArmPlan::Fixed { lengths: pol.meta.arms };
    let mission = Mission::figure8(format!("figure8 mode {}", pol.meta.mode), pol.meta.arms);
    robustness_cells(ROBUST_SEEDS)
        .into_iter()
        .map(|(name, scenario)| {
            // As the companion flies it: told the cell's sensor noise (catalog::build does the same).
            let c = crate::sitl::compensate::Compensated::new(pol.clone(), *params).with_sensor_noise(&scenario.sensor);
            let opts = crate::flight::FlyOptions { scenario, ..Default::default() };
            let r = crate::flight::fly(&mission, params, &arms, Box::new(c), &opts);
            let aborted = !crate::scenarios::lines::faults(&r.companion.events).is_empty();
            (name, r.report.reward, r.report.crashed || aborted)
        })
        .collect()
}
