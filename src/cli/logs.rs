//! `ccdrl logs list | show FLIGHT`: the flight reports, read from the flight-log folders
//! (`[log] dir` of the service config). A flight whose process was killed is reported from its
//! files (`complete = false`).
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};

use crate::flightlog::writer::{is_segment_name, list_stored, read_report};
use crate::flightlog::{utc_human, FlightReport};

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(subcommand)]
    pub cmd: Cmd,
    /// The flight-log folder (default: `[log] dir` of --config).
    #[arg(long, global = true)]
    pub dir: Option<PathBuf>,
    /// The service configuration naming the folder.
    #[arg(long, global = true, default_value = "config/service.toml")]
    pub config: PathBuf,
    /// JSON instead of text.
    #[arg(long, global = true)]
    pub json: bool,
}

#[derive(clap::Subcommand, Debug)]
pub enum Cmd {
    /// One line per stored flight, oldest first.
    List,
    /// One flight's report: times, sizes, files, STATUSTEXTs, message counts.
    Show {
        /// Folder name, a unique prefix of it, a path, or `last`.
        flight: String,
    },
}

fn log_dir(a: &Args) -> Result<PathBuf> {
    if let Some(d) = &a.dir {
        return Ok(d.clone());
    }
    let c = crate::service::ServiceConfig::load(&a.config)?;
    c.log.dir.context(format!("{}: no `[log] dir` (flight logs are off)", a.config.display()))
}

fn mb(b: u64) -> f64 {
    b as f64 / 1048576.0
}

pub fn run(a: Args) -> Result<()> {
    let dir = log_dir(&a)?;
    match &a.cmd {
        Cmd::List => list(&dir, a.json),
        Cmd::Show { flight } => show(&dir, flight, a.json),
    }
}

fn list(dir: &Path, json: bool) -> Result<()> {
    let stored = list_stored(dir).with_context(|| format!("reading {}", dir.display()))?;
    let mut reports = Vec::new();
    for s in &stored {
        match read_report(&dir.join(&s.name)) {
            Ok(r) => reports.push((r, s.bytes)),
            Err(e) => eprintln!("{}: {e}", s.name),
        }
    }
    if json {
        let v: Vec<_> = reports.iter().map(|(r, _)| r).collect();
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    println!("{} ({} flights, {:.2} MB)", dir.display(), reports.len(), mb(stored.iter().map(|s| s.bytes).sum()));
    println!(
        "{:<40} {:<23} {:>8} {:>8} {:>6} {:>9}  state",
        "flight", "start", "length s", "frames", "rows", "size MB"
    );
    for (r, bytes) in &reports {
        println!(
            "{:<40} {:<23} {:>8.1} {:>8} {:>6} {:>9.3}  {}",
            r.name,
            utc_human(r.start_us),
            r.duration_s(),
            r.frames,
            r.csv_rows,
            mb(*bytes),
            if r.complete { "complete" } else { "incomplete (in progress or killed)" }
        );
    }
    Ok(())
}

fn find(dir: &Path, flight: &str) -> Result<PathBuf> {
    let p = Path::new(flight);
    if p.is_dir() {
        return Ok(p.to_path_buf());
    }
    let names: Vec<String> = list_stored(dir)?.into_iter().map(|s| s.name).filter(|n| is_segment_name(n)).collect();
    if flight == "last" {
        return names.last().map(|n| dir.join(n)).context("no flights stored");
    }
    let hits: Vec<&String> = names.iter().filter(|n| n.starts_with(flight)).collect();
    match hits.as_slice() {
        [one] => Ok(dir.join(one)),
        [] => bail!("no flight {flight} in {}", dir.display()),
        many => bail!(
            "{flight} names {} flights: {}",
            many.len(),
            many.iter().map(|s| s.as_str()).collect::<Vec<_>>().join(", ")
        ),
    }
}

fn message_counts(dir: &Path, r: &FlightReport) -> Result<BTreeMap<String, u64>> {
    let mut counts = BTreeMap::new();
    for f in &r.tlog_files {
        for (_, frame) in crate::tlog::read(&dir.join(f))? {
            ccdrl_mav::codec::decode_datagram(&frame, None, |fr| {
                let name = match &fr.msg {
                    Ok(m) => mavlink::Message::message_name(m).to_string(),
                    Err(_) => format!("#{}", fr.msg_id),
                };
                *counts.entry(format!("{} {}/{}", name, fr.header.system_id, fr.header.component_id)).or_insert(0) += 1;
            });
        }
    }
    Ok(counts)
}

fn show(dir: &Path, flight: &str, json: bool) -> Result<()> {
    let d = find(dir, flight)?;
    let r = read_report(&d).with_context(|| format!("reading {}", d.display()))?;
    let counts = message_counts(&d, &r)?;
    if json {
        let v = serde_json::json!({ "report": r, "messages": counts, "folder": d });
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    println!("flight      {}", r.name);
    println!("folder      {}", d.display());
    println!("kind        {:?}", r.kind);
    println!("mission     {}", r.mission);
    println!("start       {}", utc_human(r.start_us));
    println!("end         {}", utc_human(r.end_us));
    println!("length      {:.1} s", r.duration_s());
    println!(
        "state       {}",
        if r.complete { "complete" } else { "incomplete (in progress or killed): counted from the files" }
    );
    println!("frames      {} in {} ({:.3} MB)", r.frames, r.tlog_files.join(", "), mb(r.tlog_bytes));
    println!("csv rows    {} in {} ({:.3} MB)", r.csv_rows, r.csv_files.join(", "), mb(r.csv_bytes));
    println!("statustext  {}", r.statustexts.len());
    for s in &r.statustexts {
        println!("  {s}");
    }
    println!("messages (name sys/comp: count)");
    for (k, v) in &counts {
        println!("  {k:<40} {v}");
    }
    Ok(())
}
