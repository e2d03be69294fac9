//! The stored flights on disk: which folders are flights, their sizes, and their reports
//! (recomputed from the files for a flight whose process was killed).
use std::fs;
use std::io;
use std::path::Path;

use super::{FlightReport, Kind, Stored};

/// True for a folder name the logger made (`YYYYMMDDTHHMMSSZ_...`).
pub fn is_segment_name(n: &str) -> bool {
    let b = n.as_bytes();
    b.len() > 17
        && b[..8].iter().all(u8::is_ascii_digit)
        && b[8] == b'T'
        && b[9..15].iter().all(u8::is_ascii_digit)
        && b[15] == b'Z'
        && b[16] == b'_'
}

/// The stored segments under `dir` with their sizes.
///
/// # Errors
/// `dir` cannot be read.
pub fn list_stored(dir: &Path) -> io::Result<Vec<Stored>> {
    let mut out = Vec::new();
    for e in fs::read_dir(dir)? {
        let e = e?;
        let name = e.file_name().to_string_lossy().into_owned();
        if !e.file_type()?.is_dir() || !is_segment_name(&name) {
            continue;
        }
        let mut bytes = 0;
        for f in fs::read_dir(e.path())?.flatten() {
            bytes += f.metadata().map(|m| m.len()).unwrap_or(0);
        }
        out.push(Stored { name, bytes });
    }
    out.sort_by(|a, b| a.name.cmp(&b.name));
    Ok(out)
}

/// Writes `report.json` atomically (a temporary file, then a rename); returns its size.
pub(super) fn write_report(dir: &Path, r: &FlightReport) -> io::Result<u64> {
    let tmp = dir.join("report.json.tmp");
    let json = serde_json::to_vec_pretty(r).map_err(io::Error::other)?;
    fs::write(&tmp, &json)?;
    fs::rename(tmp, dir.join("report.json"))?;
    Ok(json.len() as u64)
}

/// Reads a segment's report; for a segment whose process was killed (`complete = false`), the
/// frame and row counts, sizes and STATUSTEXTs are recomputed from its files.
///
/// # Errors
/// Neither a report nor a .tlog can be read.
pub fn read_report(dir: &Path) -> io::Result<FlightReport> {
    let name = dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let stored: Option<FlightReport> =
        fs::read(dir.join("report.json")).ok().and_then(|b| serde_json::from_slice(&b).ok());
    if let Some(r) = &stored {
        if r.complete {
            return Ok(r.clone());
        }
    }
    let mut r = stored.unwrap_or_else(|| {
        let kind = if name.ends_with("_idle") || name.contains("_idle_") { Kind::Idle } else { Kind::Flight };
        FlightReport::new(name.clone(), kind, String::new(), 0)
    });
    let mut tlogs: Vec<String> = Vec::new();
    let mut csvs: Vec<String> = Vec::new();
    for f in fs::read_dir(dir)?.flatten() {
        let n = f.file_name().to_string_lossy().into_owned();
        if n.ends_with(".tlog") {
            tlogs.push(n);
        } else if n.ends_with(".csv") {
            csvs.push(n);
        }
    }
    let order =
        |n: &String| n.split(".part").nth(1).and_then(|s| s.split('.').next()?.parse::<u32>().ok()).unwrap_or(1);
    tlogs.sort_by_key(order);
    csvs.sort_by_key(order);
    let mut rec = FlightReport::new(r.name.clone(), r.kind, r.mission.clone(), r.start_us);
    let mut first = None;
    for t in &tlogs {
        for (ts, frame) in crate::tlog::read(&dir.join(t))? {
            first.get_or_insert(ts);
            rec.note_frame(ts, &frame);
        }
    }
    if let Some(f) = first {
        rec.start_us = f;
    }
    for c in &csvs {
        let text = fs::read_to_string(dir.join(c)).unwrap_or_default();
        rec.csv_bytes += text.len() as u64;
        rec.csv_rows += text.lines().count().saturating_sub(1) as u64;
    }
    rec.tlog_files = tlogs;
    rec.csv_files = csvs;
    rec.complete = false;
    r = rec;
    Ok(r)
}
