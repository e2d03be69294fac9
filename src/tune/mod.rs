//! `ccdrl tune`: a classical controller's gains tuned by CMA-ES ([`cmaes`]) on the episode
//! reward (eq. 20b) over a named set of flights ([`objective::TuneSet`]). Each generation's
//! candidates are scored one after another, each over its flights in parallel (rayon);
//! everything is a function of the seed, so a run, and a run stopped and resumed from its state
//! file, ends with the same gains bit for bit. Writes a gains TOML `--gains` and
//! `[controller] gains` read, with the command that made it in its header.
pub mod cmaes;
pub mod objective;

use crate::catalog::Gains;
use anyhow::{bail, Context, Result};
use cmaes::{CmaEs, CmaState};
use nalgebra::DVector;
use objective::{decode, encode, TuneSet};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// What to tune and with what budget (the state file records it; a resume must match).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TuneSpec {
    /// `cascade`, `geometric` or their `:noff`.
    pub controller: String,
    /// The tuning set's sweep file.
    pub set: PathBuf,
    /// Randomised worlds per mission besides the sweep's cells.
    pub randomised: usize,
    pub seed: u64,
    pub generations: usize,
    /// Candidates per generation (0: CMA-ES's default, 4 + 3 ln n).
    pub population: usize,
    /// Initial step in the tuned coordinates (logit of the poles, log of the slew).
    pub sigma0: f64,
}

/// The saved progress.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct TuneState {
    spec: TuneSpec,
    cma: CmaState,
    /// Best candidate so far: coordinates and mean reward (bit patterns).
    best_x: Vec<u64>,
    best_reward: u64,
    /// Mean reward of the starting (hand-placed) gains.
    start_reward: u64,
}

/// The result of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Tuned {
    pub gains: Gains,
    /// Mean reward of the tuned and of the starting gains on the set.
    pub reward: f64,
    pub start_reward: f64,
    pub flights_per_candidate: usize,
}

fn floats(v: &[u64]) -> Vec<f64> {
    v.iter().map(|&b| f64::from_bits(b)).collect()
}

/// Runs (or resumes from `state_file`) the tuning of `spec`; `progress` gets one line per
/// generation.
///
/// # Errors
/// The set does not load, a flight's controller does not build, or the state file is unreadable
/// or from another spec.
pub fn run(
    spec: &TuneSpec,
    params: &ccdrl_sitl::VehicleParams,
    opts: &crate::catalog::ControllerOpts,
    state_file: Option<&Path>,
    mut progress: impl FnMut(&str),
) -> Result<Tuned> {
    let Some(base) = Gains::built_in(&spec.controller) else {
        bail!(
            "ccdrl tune: controller `{}`: only cascade, geometric and their :noff have tunable gains",
            spec.controller
        );
    };
    let set = TuneSet::load(&spec.set, params, spec.randomised, opts)?;
    let mut st = match state_file.filter(|f| f.exists()) {
        Some(f) => {
            let text = std::fs::read_to_string(f).with_context(|| format!("reading {}", f.display()))?;
            let st: TuneState = serde_json::from_str(&text).with_context(|| format!("parsing {}", f.display()))?;
            if st.spec != *spec {
                bail!("{}: saved by another tuning run ({:?}); remove it or pass its arguments", f.display(), st.spec);
            }
            progress(&format!("resuming at generation {} of {}", st.cma.generation, spec.generations));
            st
        }
        None => {
            let x0 = encode(&base);
            let r0 = set.score(&spec.controller, base)?;
            progress(&format!("hand-placed gains: mean reward {r0:.4} over {} flights", set.flights.len()));
            let cma = CmaEs::new(&x0, spec.sigma0, spec.population, spec.seed).state();
            TuneState {
                spec: spec.clone(),
                cma,
                best_x: x0.iter().map(|v| v.to_bits()).collect(),
                best_reward: r0.to_bits(),
                start_reward: r0.to_bits(),
            }
        }
    };
    let mut es = CmaEs::resume(&st.cma).context("inconsistent CMA-ES state")?;
    while es.generation < spec.generations {
        let xs = es.ask();
        let mut costs = Vec::with_capacity(xs.len());
        for x in &xs {
            let r = set.score(&spec.controller, decode(x.as_slice(), &base))?;
            if r > f64::from_bits(st.best_reward) {
                st.best_reward = r.to_bits();
                st.best_x = x.iter().map(|v| v.to_bits()).collect();
            }
            costs.push(-r);
        }
        es.tell(&xs, &costs);
        let gen_best = costs.iter().cloned().fold(f64::INFINITY, f64::min);
        progress(&format!(
            "generation {}/{}: best {:.4}, overall best {:.4}, sigma {:.4}",
            es.generation,
            spec.generations,
            -gen_best,
            f64::from_bits(st.best_reward),
            es.sigma
        ));
        st.cma = es.state();
        if let Some(f) = state_file {
            save(f, &st)?;
        }
    }
    let x = DVector::from_vec(floats(&st.best_x));
    Ok(Tuned {
        gains: decode(x.as_slice(), &base),
        reward: f64::from_bits(st.best_reward),
        start_reward: f64::from_bits(st.start_reward),
        flights_per_candidate: set.flights.len(),
    })
}

fn save(f: &Path, st: &TuneState) -> Result<()> {
    if let Some(d) = f.parent() {
        std::fs::create_dir_all(d).with_context(|| format!("creating {}", d.display()))?;
    }
    let tmp = f.with_extension("tmp");
    std::fs::write(&tmp, serde_json::to_string(st)?).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, f).with_context(|| format!("writing {}", f.display()))
}

/// The gains file: a header with `command` and the objective, then the gains' TOML.
///
/// # Errors
/// The gains do not serialise (never for finite values).
pub fn gains_file(command: &str, t: &Tuned) -> Result<String> {
    let body = t.gains.to_toml()?;
    Ok(format!(
        "# Written by `ccdrl tune` (eq. 20b mean episode reward over {} flights per candidate):\n#   {command}\n# tuned {:.4}, hand-placed (built-in) {:.4}\n{body}",
        t.flights_per_candidate, t.reward, t.start_reward
    ))
}
