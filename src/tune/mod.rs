//! `ccdrl tune`: a classical controller's gains tuned by CMA-ES ([`cmaes`]) on the episode
//! reward (eq. 20b) over a named set of flights ([`objective::TuneSet`]). Each generation's
//! candidates are scored one after another, each over its flights in parallel (rayon);
//! everything is a function of the seed, so a run, and a run stopped and resumed from its state
//! file, ends with the same gains bit for bit. Writes a gains TOML `--gains` and
//! `[controller] gains` read, with the command that made it in its header.
pub mod cmaes;
pub mod objective;

use crate::catalog::{CatalogError, Gains};
use crate::scenarios::ScenarioError;
use cmaes::{CmaEs, CmaState};
use nalgebra::DVector;
use objective::{decode, encode, TuneSet};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// What can go wrong tuning; each names the controller, the set or the state file.
#[derive(Debug, thiserror::Error)]
pub enum TuneError {
    /// The controller has no tunable gains.
    #[error("ccdrl tune: controller `{0}`: only cascade, geometric and their :noff have tunable gains")]
    NotTunable(String),
    /// The tuning set did not load.
    #[error("tuning set {}: {cause}", file.display())]
    Set {
        /// The sweep file of the set.
        file: PathBuf,
        /// Its error.
        cause: Box<ScenarioError>,
    },
    /// A candidate's controller did not build.
    #[error(transparent)]
    Controller(#[from] CatalogError),
    /// Reading, writing or creating the state file (or its folder).
    #[error(transparent)]
    Io(#[from] crate::FileError),
    /// The state file does not parse, or does not serialise.
    #[error("{what} {}: {cause}", path.display())]
    State {
        /// "parsing" or "serialising".
        what: &'static str,
        /// The state file.
        path: PathBuf,
        /// The JSON error.
        cause: serde_json::Error,
    },
    /// The state file is another run's, or its CMA-ES state is inconsistent.
    #[error("{}: {why}", path.display())]
    Foreign {
        /// The state file.
        path: PathBuf,
        /// What does not fit.
        why: String,
    },
}

fn io<'a>(what: &'static str, path: &'a Path) -> impl FnOnce(std::io::Error) -> TuneError + 'a {
    move |cause| TuneError::Io(crate::FileError::on(what, path)(cause))
}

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
) -> Result<Tuned, TuneError> {
    let Some(base) = Gains::built_in(&spec.controller) else {
        return Err(TuneError::NotTunable(spec.controller.clone()));
    };
    let set = TuneSet::load(&spec.set, params, spec.randomised, opts)?;
    let mut st = match state_file.filter(|f| f.exists()) {
        Some(f) => {
            let text = std::fs::read_to_string(f).map_err(io("reading", f))?;
            let st: TuneState = serde_json::from_str(&text).map_err(|cause| TuneError::State {
                what: "parsing",
                path: f.to_path_buf(),
                cause,
            })?;
            if st.spec != *spec {
                let why = format!("saved by another tuning run ({:?}); remove it or pass its arguments", st.spec);
                return Err(TuneError::Foreign { path: f.to_path_buf(), why });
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
    let mut es = CmaEs::resume(&st.cma).ok_or_else(|| TuneError::Foreign {
        path: state_file.map(Path::to_path_buf).unwrap_or_default(),
        why: "inconsistent CMA-ES state".into(),
    })?;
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

fn save(f: &Path, st: &TuneState) -> Result<(), TuneError> {
    if let Some(d) = f.parent() {
        std::fs::create_dir_all(d).map_err(io("creating", d))?;
    }
    let tmp = f.with_extension("tmp");
    let text = serde_json::to_string(st).map_err(|cause| TuneError::State {
        what: "serialising",
        path: f.to_path_buf(),
        cause,
    })?;
    std::fs::write(&tmp, text).map_err(io("writing", &tmp))?;
    std::fs::rename(&tmp, f).map_err(io("writing", f))
}

/// The gains file: a header with `command` and the objective, then the gains' TOML.
///
/// # Errors
/// The gains do not serialise (never for finite values).
pub fn gains_file(command: &str, t: &Tuned) -> Result<String, TuneError> {
    let body = t.gains.to_toml()?;
    Ok(format!(
        "# Written by `ccdrl tune` (eq. 20b mean episode reward over {} flights per candidate):\n#   {command}\n# tuned {:.4}, hand-placed (built-in) {:.4}\n{body}",
        t.flights_per_candidate, t.reward, t.start_reward
    ))
}
