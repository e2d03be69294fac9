//! Scenario sweeps (issue 8): many flights under the perturbations of MODEL.md "The ground,
//! uncertainty and disturbances", scored by the metrics of "Flight metrics".
//!
//! A sweep file (`config/scenarios/*.toml`, every table `deny_unknown_fields`):
//!
//! ```toml
//! name = "robustness"            # output folder out/scenarios/<name>/ (letters, digits, _ - .)
//! description = "..."
//! missions = ["../missions/paper_asym.toml"]   # relative to this file
//! controllers = ["pid", "ccdrl", "single:1"]   # names of `ccdrl::catalog::build`, or
//!                                # `oracle-gusts:NAME`, `oracle-gusts-now:NAME` ([`oracle`]: told the true gusts)
//! seeds = 5                      # flights of a random cell (noise or gusts); others fly once
//! seed = 1                       # master seed: each (cell, run) derives its own
//!
//! [base]                         # optional partial Scenario under every cell
//! ground.z = -1.5
//!
//! [failsafe]                     # optional: the companion's divergence aborts
//! enabled = true                 # false: none, each controller flies alone
//! max_tilt_deg = 45.0            # the service.toml [failsafe] keys (FS_* ranges): also
//!                                # max_rate, crash_distance, state_timeout, max_time_jump
//!
//! [[cell]]                       # a named partial Scenario laid over [base]
//! name = "mass +10%"
//! plant.mass = 1.1               # plant, sensor, wind, initial, ground as in a scenario file
//! seeds = 10                     # optional, for a random cell: overrides the top-level seeds
//!
//! [monte_carlo]                  # instead of `seeds`: N cases per cell, each its own seed
//! cases = 1000
//! attitude = "uniform"           # uniform on SO(3) (Shoemake), or "fixed" (the cell's)
//! max_rate = 5.0                 # rates uniform in +-5 rad/s per axis (0: the cell's)
//! ```
//!
//! Without `[[cell]]` the sweep has one cell, `nominal` (the base). The flights are numbered
//! mission, cell, run, controller ([`expand`]); a run writes `flights.jsonl` ([`lines`]), the
//! Markdown table `table.md` ([`table`], or [`recovery`] for a Monte Carlo sweep), the README
//! summary `summary.md` and a heat map per controller ([`heatmap`]) as SVG and PNG. A shard
//! ([`shard`]) writes only its `flights.shard-I-of-N.jsonl`; [`merge`] joins them and writes
//! the rest.
pub mod expand;
pub mod heatmap;
pub mod lines;
pub mod oracle;
pub mod recovery;
pub mod run;
pub mod shard;
pub mod spec;
pub mod table;

pub use expand::Flight;
pub use lines::Record;
pub use shard::{Shard, ShardArg, ShardError};
pub use spec::Sweep;

use crate::catalog::CatalogError;
use crate::mission_setup::SetupError;
use crate::plot::PlotError;
use ccdrl_sitl::error::ConfigError;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// What can go wrong loading, flying, merging or reporting a sweep; each names the file, the
/// line, the flight or the variable.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The sweep file (the loader's error names the file and the key).
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A mission the sweep names did not load.
    #[error("{}: key `missions`: {cause}", file.display())]
    Mission {
        /// The sweep file.
        file: PathBuf,
        /// The mission's error (it names the mission file).
        cause: SetupError,
    },
    /// A mission cannot be planned.
    #[error(transparent)]
    Setup(#[from] SetupError),
    /// A flight's controller could not be built.
    #[error(transparent)]
    Controller(#[from] CatalogError),
    /// Reading, writing or creating a file or folder.
    #[error(transparent)]
    Io(#[from] crate::FileError),
    /// A JSON line that is not a flight record (`at`: file:line).
    #[error("{at}: not a flight record of `ccdrl scenarios run`: {cause}")]
    Record {
        /// Where: file:line.
        at: String,
        /// The parser's error.
        cause: serde_json::Error,
    },
    /// A flight's line did not serialise.
    #[error("flight {index}: {cause}")]
    Line {
        /// The flight.
        index: usize,
        /// The serialiser's error.
        cause: serde_json::Error,
    },
    /// Lines that do not make one whole sweep (missing, duplicated or foreign flights), or no
    /// lines at all (the message says which, and where).
    #[error("{0}")]
    Merge(String),
    /// A shard setting that cannot be used.
    #[error(transparent)]
    Shard(#[from] ShardError),
    /// A heat map could not be drawn.
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// The thread pool could not be built.
    #[error("building the thread pool: {0}")]
    Pool(#[from] rayon::ThreadPoolBuildError),
}

impl ScenarioError {
    /// An I/O error `what`-ing `path`.
    pub(crate) fn io<'a>(what: &'static str, path: &'a Path) -> impl FnOnce(std::io::Error) -> Self + 'a {
        move |cause| ScenarioError::Io(crate::FileError::on(what, path)(cause))
    }
}

/// The default output folder of sweep `name`.
pub fn default_out(name: &str) -> PathBuf {
    Path::new("out").join("scenarios").join(name)
}

/// What a run or a merge did.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// Files written, in order.
    pub files: Vec<PathBuf>,
    /// Flights flown (or merged).
    pub flights: usize,
    /// Wall time of the flights (zero for a merge).
    pub elapsed: Duration,
    /// The Markdown table (`None` for a shard).
    pub table: Option<String>,
}

impl Outcome {
    /// Flights per second of wall time.
    pub fn rate(&self) -> f64 {
        self.flights as f64 / self.elapsed.as_secs_f64().max(1e-9)
    }
}

use crate::flight::log::file_stem;

/// Writes the table, the summary and the heat maps of `records` (a whole sweep, in index
/// order) into `out`; returns the files and the table.
///
/// # Errors
/// I/O or drawing failures, naming the file.
pub fn write_reports(out: &Path, records: &[Record]) -> Result<(Vec<PathBuf>, String), ScenarioError> {
    let Some(first) = records.first() else { return Err(ScenarioError::Merge("no flights to report".into())) };
    let name = &first.sweep.name;
    let mc = first.sweep.kind == "monte_carlo";
    let (table, summary, maps) = if mc {
        (
            recovery::recovery_table(name, records),
            recovery::recovery_summary(name, records),
            heatmap::recovery_maps(name, records),
        )
    } else {
        (table::grid_table(name, records), table::grid_summary(name, records), heatmap::grid_maps(name, records))
    };
    let mut files = Vec::new();
    for (file, text) in [("table.md", &table), ("summary.md", &summary)] {
        let p = out.join(file);
        std::fs::write(&p, text).map_err(ScenarioError::io("writing", &p))?;
        files.push(p);
    }
    for (controller, map) in maps {
        for ext in ["svg", "png"] {
            let p = out.join(format!("heatmap_{}.{ext}", file_stem(&controller)));
            crate::plot::write_heatmap(&p, &map)?;
            files.push(p);
        }
    }
    Ok((files, table))
}

/// Flies `sweep` (or its `shard`) on `jobs` threads (0: all cores) into `out`.
///
/// # Errors
/// The folder cannot be written, a flight or a report fails.
pub fn run(sweep: &Sweep, out: &Path, jobs: usize, shard: Option<Shard>) -> Result<Outcome, ScenarioError> {
    std::fs::create_dir_all(out).map_err(ScenarioError::io("creating", out))?;
    let flights = sweep.flights(|i| shard.is_none_or(|s| s.keeps(i)));
    let flown = sweep.fly_all(&flights, jobs)?;
    let jsonl = out.join(shard.map_or_else(|| "flights.jsonl".to_string(), |s| s.file_name()));
    lines::write(&jsonl, &flown.lines)?;
    let mut outcome =
        Outcome { files: vec![jsonl.clone()], flights: flights.len(), elapsed: flown.elapsed, table: None };
    if shard.is_none() {
        let text = flown.lines.join("\n");
        let records: Vec<Record> = lines::parse(&text, &jsonl)?.into_iter().map(|(r, _)| r).collect();
        let (files, table) = write_reports(out, &records)?;
        outcome.files.extend(files);
        outcome.table = Some(table);
    }
    Ok(outcome)
}

/// Merges the shard outputs in `inputs` (folders or files) into `out`: `flights.jsonl` in
/// flight-index order (byte for byte the lines of the shards), the table, the summary and
/// the heat maps.
///
/// # Errors
/// Missing, duplicated or foreign flights (see [`lines::merge`]), or I/O.
pub fn merge(inputs: &[PathBuf], out: &Path) -> Result<Outcome, ScenarioError> {
    let files = lines::inputs(inputs)?;
    let (records, text) = lines::merge(&files)?;
    std::fs::create_dir_all(out).map_err(ScenarioError::io("creating", out))?;
    let jsonl = out.join("flights.jsonl");
    lines::write(&jsonl, &text)?;
    let (written, table) = write_reports(out, &records)?;
    let mut all = vec![jsonl];
    all.extend(written);
    Ok(Outcome { files: all, flights: records.len(), elapsed: Duration::ZERO, table: Some(table) })
}
