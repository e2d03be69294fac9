//! Flying a sweep: the flights in parallel on a rayon pool of `jobs` threads, each a
//! deterministic function of its scenario, collected in flight-index order, so the JSON lines
//! are the same whatever `jobs` is.
use super::expand::Flight;
use super::lines::{faults, LineOut, SweepInfo};
use super::spec::Sweep;
use super::ScenarioError;
use crate::flight::{fly, FlyOptions};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use std::time::{Duration, Instant};

/// The outcome of flying a set of flights.
#[derive(Debug, Clone)]
pub struct Flown {
    /// The JSON lines, in flight-index order, without newlines.
    pub lines: Vec<String>,
    /// Wall time of the flights.
    pub elapsed: Duration,
}

impl Flown {
    /// Flights per second of wall time.
    pub fn rate(&self) -> f64 {
        self.lines.len() as f64 / self.elapsed.as_secs_f64().max(1e-9)
    }
}

impl Sweep {
    /// The sweep's line header.
    pub fn info(&self) -> SweepInfo {
        SweepInfo { name: self.name.clone(), kind: self.kind().to_string(), flights: self.len() }
    }

    /// Flies one flight and returns its JSON line.
    ///
    /// # Errors
    /// The controller cannot be built (checked at load, so only if its files changed since).
    pub fn fly_line(&self, f: &Flight, info: &SweepInfo) -> Result<String, ScenarioError> {
        let m = &self.missions[f.mission];
        let name = &self.controllers[f.controller];
        // The companion is told the cell's sensor noise (as an EKF is told its sensors'), not its plant errors.
        let (inner, oracle) = super::oracle::split(name);
        let opts = self.controller_opts.told(&f.scenario.sensor);
        let c = super::oracle::build(inner, oracle, &self.params, &opts, &f.scenario)?;
        let opts = FlyOptions { quantise: false, scenario: f.scenario, tunables: self.tunables };
        let r = fly(&m.mission, &self.params, &m.plan, c, &opts);
        let line = LineOut {
            index: f.index,
            mission: &m.mission.name,
            controller: name,
            cell: &self.cells[f.cell].name,
            run: f.run,
            seed: f.scenario.seed,
            sweep: info,
            scenario: &f.scenario,
            report: &r.report,
            events: faults(&r.companion.events),
        };
        serde_json::to_string(&line).map_err(|cause| ScenarioError::Line { index: f.index, cause })
    }

    /// Flies `flights` on `jobs` threads (0: one per core) with a progress bar on stderr
    /// (drawn only on a terminal).
    ///
    /// # Errors
    /// The thread pool cannot be built, or a flight fails (the first error by index).
    pub fn fly_all(&self, flights: &[Flight], jobs: usize) -> Result<Flown, ScenarioError> {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(jobs).build()?;
        let bar = ProgressBar::new(flights.len() as u64);
        bar.set_style(
            ProgressStyle::with_template("{prefix} [{bar:30}] {human_pos}/{human_len} flights {per_sec} eta {eta}")
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> "),
        );
        bar.set_prefix(self.name.clone());
        let info = self.info();
        let t0 = Instant::now();
        let lines: Vec<Result<String, ScenarioError>> = pool.install(|| {
            flights
                .par_iter()
                .map(|f| {
                    let l = self.fly_line(f, &info);
                    bar.inc(1);
                    l
                })
                .collect()
        });
        let elapsed = t0.elapsed();
        bar.finish_and_clear();
        Ok(Flown { lines: lines.into_iter().collect::<Result<_, _>>()?, elapsed })
    }
}
