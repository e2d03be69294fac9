//! The JSON lines: one flight per line, in flight-index order. A line carries the flight's
//! place (index, mission, controller, cell, run, seed), the full scenario, the flight report
//! (MODEL.md "Flight metrics" plus the scenario metrics) and the companion's abort and fault
//! STATUSTEXTs, and the sweep's name, kind and size so that shards can be merged and checked
//! without the sweep file.
use super::shard::Shard;
use super::ScenarioError;
use ccdrl_sitl::metrics::{FlightEnd, FlightReport};
use ccdrl_sitl::scenario::Scenario;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The sweep a line belongs to.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct SweepInfo {
    pub name: String,
    /// "grid" or "monte_carlo".
    pub kind: String,
    /// Flights in the whole sweep (all shards).
    pub flights: usize,
}

/// One line as written.
#[derive(Serialize)]
pub struct LineOut<'a> {
    pub index: usize,
    pub mission: &'a str,
    pub controller: &'a str,
    pub cell: &'a str,
    pub run: usize,
    pub seed: u64,
    pub sweep: &'a SweepInfo,
    pub scenario: &'a Scenario,
    pub report: &'a FlightReport,
    pub events: Vec<String>,
}

/// What the tables read of a report. Non-finite numbers were written as `null`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct ReportSummary {
    pub reward: Option<f64>,
    pub crashed: bool,
    pub channel_passes: usize,
    pub collisions: usize,
    pub end: FlightEnd,
    pub touchdown_speed: Option<f64>,
    pub time_to_level: Option<f64>,
    pub height_lost: Option<f64>,
}

/// One line as read back.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct Record {
    pub index: usize,
    pub mission: String,
    pub controller: String,
    pub cell: String,
    pub run: usize,
    pub seed: u64,
    pub sweep: SweepInfo,
    pub scenario: Scenario,
    pub report: ReportSummary,
    pub events: Vec<String>,
}

/// Words that mark a companion STATUSTEXT as an abort or a fault (the autopilot's CRITICAL
/// and WARNING texts, `src/autopilot`); the mission and arm notices are left out.
const FAULT_WORDS: [&str; 7] = ["abort", "withheld", "not commanding", "stopped", "invalid", "stale", "landing"];

/// The abort and fault texts among the companion's STATUSTEXTs.
pub fn faults(events: &[String]) -> Vec<String> {
    let notice = |e: &str| e.starts_with("mission ") || e.starts_with("arms ");
    events.iter().filter(|e| !notice(e) && FAULT_WORDS.iter().any(|w| e.contains(w))).cloned().collect()
}

/// Parses the lines of `text` (from `file`, for errors).
///
/// # Errors
/// A line that is not a flight record, naming the file and line.
pub fn parse(text: &str, file: &Path) -> Result<Vec<(Record, String)>, ScenarioError> {
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(n, l)| {
            let r: Record = serde_json::from_str(l)
                .map_err(|cause| ScenarioError::Record { at: format!("{}:{}", file.display(), n + 1), cause })?;
            Ok((r, l.to_string()))
        })
        .collect()
}

/// The JSONL files to merge: each argument is a file, or a folder whose
/// `flights.shard-I-of-N.jsonl` files are taken (its `flights.jsonl` when it has none).
///
/// # Errors
/// A folder with neither, or an unreadable folder.
pub fn inputs(args: &[PathBuf]) -> Result<Vec<PathBuf>, ScenarioError> {
    let mut files = Vec::new();
    for a in args {
        if !a.is_dir() {
            files.push(a.clone());
            continue;
        }
        let mut shards: Vec<(Shard, PathBuf)> = std::fs::read_dir(a)
            .map_err(ScenarioError::io("reading", a))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter_map(|p| Shard::from_file_name(p.file_name()?.to_str()?).map(|s| (s, p)))
            .collect();
        shards.sort_by_key(|(s, _)| (s.count, s.index));
        if shards.is_empty() {
            let whole = a.join("flights.jsonl");
            if !whole.is_file() {
                return Err(ScenarioError::Merge(format!(
                    "{}: no flights.shard-I-of-N.jsonl (and no flights.jsonl) to merge",
                    a.display()
                )));
            }
            files.push(whole);
        }
        files.extend(shards.into_iter().map(|(_, p)| p));
    }
    Ok(files)
}

/// Joins the lines of `files` into one sweep, sorted by flight index.
///
/// # Errors
/// Unreadable files or lines, lines of different sweeps, or an index that is duplicated,
/// missing or beyond the sweep's size (all named).
pub fn merge(files: &[PathBuf]) -> Result<(Vec<Record>, Vec<String>), ScenarioError> {
    let mut all: Vec<(Record, String, String)> = Vec::new();
    for f in files {
        let text = std::fs::read_to_string(f).map_err(ScenarioError::io("reading", f))?;
        let lines = parse(&text, f)?;
        all.extend(lines.into_iter().enumerate().map(|(n, (r, l))| (r, l, format!("{}:{}", f.display(), n + 1))));
    }
    let Some(first) = all.first().map(|a| a.0.sweep.clone()) else {
        return Err(ScenarioError::Merge("no flight records to merge".into()));
    };
    if let Some((r, _, at)) = all.iter().find(|(r, _, _)| r.sweep != first) {
        return Err(ScenarioError::Merge(format!(
            "{at}: flight of sweep `{}` ({} flights), the others are of `{}` ({} flights)",
            r.sweep.name, r.sweep.flights, first.name, first.flights
        )));
    }
    all.sort_by_key(|(r, _, _)| r.index);
    for w in all.windows(2) {
        if w[0].0.index == w[1].0.index {
            return Err(ScenarioError::Merge(format!(
                "flight index {} is duplicated: {} and {}",
                w[0].0.index, w[0].2, w[1].2
            )));
        }
    }
    if let Some((r, _, at)) = all.iter().find(|(r, _, _)| r.index >= first.flights) {
        return Err(ScenarioError::Merge(format!(
            "{at}: flight index {} is beyond the sweep's {} flights",
            r.index, first.flights
        )));
    }
    if all.len() != first.flights {
        let have: std::collections::HashSet<usize> = all.iter().map(|a| a.0.index).collect();
        let missing: Vec<String> =
            (0..first.flights).filter(|i| !have.contains(i)).take(10).map(|i| i.to_string()).collect();
        return Err(ScenarioError::Merge(format!(
            "{} of the {} flights of `{}` are missing (a shard not run or not merged?): indices {}{}",
            first.flights - all.len(),
            first.flights,
            first.name,
            missing.join(", "),
            if first.flights - all.len() > missing.len() { ", ..." } else { "" }
        )));
    }
    Ok(all.into_iter().map(|(r, l, _)| (r, l)).unzip())
}

/// Writes `lines` (each without its newline) to `path`.
///
/// # Errors
/// I/O, naming the file.
pub fn write(path: &Path, lines: &[String]) -> Result<(), ScenarioError> {
    let mut text = String::with_capacity(lines.iter().map(|l| l.len() + 1).sum());
    for l in lines {
        text.push_str(l);
        text.push('\n');
    }
    std::fs::write(path, text).map_err(ScenarioError::io("writing", path))
}
