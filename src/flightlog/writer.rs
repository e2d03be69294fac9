//! The file shell of the flight logs: one folder per flight under the log directory, holding
//! `flight.tlog` (8-byte big-endian µs Unix time + raw frame, flushed per record), `flight.csv`
//! (the companion's per-tick rows, flushed per row) and `report.json`. Every decision comes
//! from the pure [`super::Tracker`] and [`super::evict`]; this file only opens, writes, lists and
//! removes. The directory is listed once, when the logger starts: from then on the logger keeps
//! the stored segments and their sizes itself (`FlightLogger::stored`), so a mission start, a
//! close or a cap check opens no directory. (Each open directory costs glibc a 32.8 kB buffer
//! from the heap, two at once while a segment's folder is summed inside the listing, and those
//! transient buffers at every mission start were the likeliest source of the service's RSS
//! steps in the hour-long soak; docs/reliability.md.)
use std::fs::{self, File};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::thread::JoinHandle;

use ccdrl_mav::link::TapFrame;

use super::{
    cue_of, evict, needs_new_part, part_name, segment_name, FlightReport, Kind, Policy, Step, Stored, Tracker,
};
use crate::flight::LogRow;

/// Where and how the service keeps its flight logs.
#[derive(Debug, Clone, PartialEq)]
pub struct FlightLogConfig {
    /// The log directory (one folder per flight in it).
    pub dir: PathBuf,
    /// The policy.
    pub policy: Policy,
    /// Write the per-tick CSV too.
    pub csv: bool,
    /// The mission's name (in the folder names).
    pub mission: String,
}

/// What the log thread is told.
#[derive(Debug, Clone, Copy)]
pub enum Event {
    /// A frame in or out of a link.
    Frame(TapFrame),
    /// A finished row of the companion's per-tick log.
    Row(LogRow),
    /// Wall-clock time passes (µs since the Unix epoch): closes a flight whose tail is over.
    Tick(u64),
}

struct Part {
    out: BufWriter<File>,
    len: u64,
    n: u32,
}

impl Part {
    fn create(dir: &Path, ext: &str, n: u32, header: Option<&str>) -> io::Result<(Self, String)> {
        let name = part_name("flight", ext, n);
        let mut out = BufWriter::new(File::create(dir.join(&name))?);
        let mut len = 0;
        if let Some(h) = header {
            writeln!(out, "{h}")?;
            out.flush()?;
            len = h.len() as u64 + 1;
        }
        Ok((Part { out, len, n }, name))
    }
}

struct Open {
    dir: PathBuf,
    report: FlightReport,
    tlog: Part,
    csv: Option<Part>,
    last_report_us: u64,
    unchecked: u64,
    /// The size of the last report.json written.
    report_bytes: u64,
}

impl Open {
    /// The segment's bytes on disk: its .tlog and .csv parts and its report.json.
    fn bytes(&self) -> u64 {
        self.report.tlog_bytes + self.report.csv_bytes + self.report_bytes
    }

    /// Sets this segment's entry in `stored` to its bytes now.
    fn count_in(&self, stored: &mut [Stored]) {
        if let Some(s) = stored.iter_mut().find(|s| s.name == self.report.name) {
            s.bytes = self.bytes();
        }
    }
}

/// The flight logger: the log thread's state.
pub struct FlightLogger {
    cfg: FlightLogConfig,
    tracker: Tracker,
    open: Option<Open>,
    notices: Box<dyn FnMut(String) + Send>,
    frames: u64,
    warned_current: bool,
    /// The stored segments (the open one included) and their sizes: listed from the directory
    /// at start, kept by the logger from then on (the open one's as of the last cap check). A
    /// folder another process adds later is not counted until the next start.
    stored: Vec<Stored>,
}

/// How often (bytes written) the total cap is checked while a flight grows.
const CHECK_EVERY: u64 = 256 << 10;

impl FlightLogger {
    /// Makes the log directory and applies the total cap to what is stored. `notices` receives
    /// the STATUSTEXT lines (at most 50 characters) the ground station should see.
    ///
    /// # Errors
    /// The directory cannot be created.
    pub fn new(cfg: FlightLogConfig, notices: Box<dyn FnMut(String) + Send>) -> io::Result<Self> {
        fs::create_dir_all(&cfg.dir)?;
        let stored = list_stored(&cfg.dir).unwrap_or_else(|e| {
            tracing::error!("flight log: cannot list {}: {e}", cfg.dir.display());
            Vec::new()
        });
        let mut l = FlightLogger {
            stored,
            tracker: Tracker::new(cfg.policy),
            cfg,
            open: None,
            notices,
            frames: 0,
            warned_current: false,
        };
        l.enforce_cap();
        Ok(l)
    }

    /// The stored segments and their sizes as the logger counts them, the open one's as of now
    /// (the cap checks see it as of their own time).
    pub fn stored(&self) -> Vec<Stored> {
        let mut s = self.stored.clone();
        if let Some(o) = &self.open {
            o.count_in(&mut s);
        }
        s
    }

    /// Frames written so far.
    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// The folder of the segment being written.
    pub fn current(&self) -> Option<&Path> {
        self.open.as_ref().map(|o| o.dir.as_path())
    }

    /// Handles one event; IO errors are logged once per segment and do not stop the service.
    pub fn on_event(&mut self, ev: Event) {
        let r = match ev {
            Event::Frame(f) => {
                let step = self.tracker.on_frame(f.t_us, cue_of(f.frame.as_slice()));
                self.apply(step, f.t_us).and_then(|()| match step.write {
                    true => self.write_frame(f.t_us, f.frame.as_slice()),
                    false => Ok(()),
                })
            }
            Event::Row(r) => self.write_row(&r),
            Event::Tick(t) => {
                let step = self.tracker.on_tick(t);
                self.apply(step, t)
            }
        };
        if let Err(e) = r {
            tracing::error!("flight log: {e}");
        }
    }

    /// Closes the open segment (the process is ending).
    pub fn finish(&mut self) {
        let step = self.tracker.on_end();
        if let Err(e) = self.apply(step, 0) {
            tracing::error!("flight log: {e}");
        }
    }

    fn apply(&mut self, step: Step, t_us: u64) -> io::Result<()> {
        if step.close {
            self.close()?;
        }
        if let Some(kind) = step.open {
            self.open_segment(kind, t_us)?;
        }
        Ok(())
    }

    fn open_segment(&mut self, kind: Kind, t_us: u64) -> io::Result<()> {
        let root = self.cfg.dir.clone();
        let name = segment_name(t_us, kind, &self.cfg.mission, |n| root.join(n).exists());
        let dir = root.join(&name);
        fs::create_dir_all(&dir)?;
        let (tlog, tname) = Part::create(&dir, "tlog", 1, None)?;
        let mut report = FlightReport::new(name.clone(), kind, self.cfg.mission.clone(), t_us);
        report.tlog_files.push(tname);
        let csv = if self.cfg.csv && kind == Kind::Flight {
            let (p, cname) = Part::create(&dir, "csv", 1, Some(crate::flight::log::CSV_HEADER))?;
            report.csv_files.push(cname);
            report.csv_bytes = p.len;
            Some(p)
        } else {
            None
        };
        tracing::info!(target: "flightlog", "log {} opened: {}", if kind == Kind::Flight { "flight" } else { "idle segment" }, dir.display());
        self.stored.push(Stored { name, bytes: 0 });
        self.open = Some(Open { dir, report, tlog, csv, last_report_us: t_us, unchecked: 0, report_bytes: 0 });
        self.warned_current = false;
        self.write_report()?;
        self.enforce_cap();
        Ok(())
    }

    fn close(&mut self) -> io::Result<()> {
        let Some(mut o) = self.open.take() else { return Ok(()) };
        o.tlog.out.flush()?;
        if let Some(c) = &mut o.csv {
            c.out.flush()?;
        }
        o.report.complete = true;
        o.report_bytes = write_report(&o.dir, &o.report)?;
        o.count_in(&mut self.stored);
        tracing::info!(
            target: "flightlog",
            "log {} closed: {:.1} s, {} frames, {} bytes",
            o.report.name,
            o.report.duration_s(),
            o.report.frames,
            o.report.tlog_bytes + o.report.csv_bytes
        );
        drop(o);
        self.enforce_cap();
        Ok(())
    }

    fn write_frame(&mut self, t_us: u64, frame: &[u8]) -> io::Result<()> {
        let max = self.cfg.policy.max_file_bytes;
        let Some(o) = &mut self.open else { return Ok(()) };
        let add = 8 + frame.len() as u64;
        if needs_new_part(o.tlog.len, add, max) {
            let (p, name) = Part::create(&o.dir, "tlog", o.tlog.n + 1, None)?;
            o.tlog = p;
            o.report.tlog_files.push(name);
        }
        o.tlog.out.write_all(&t_us.to_be_bytes())?;
        o.tlog.out.write_all(frame)?;
        o.tlog.out.flush()?;
        o.tlog.len += add;
        o.report.note_frame(t_us, frame);
        o.unchecked += add;
        self.frames += 1;
        let report_due = t_us.saturating_sub(o.last_report_us) >= 5_000_000;
        if report_due {
            o.last_report_us = t_us;
        }
        let check = o.unchecked >= CHECK_EVERY.min(self.cfg.policy.max_total_bytes / 8).max(1);
        if check {
            o.unchecked = 0;
        }
        if report_due {
            self.write_report()?;
        }
        if check {
            self.enforce_cap();
        }
        Ok(())
    }

    fn write_row(&mut self, r: &LogRow) -> io::Result<()> {
        let max = self.cfg.policy.max_file_bytes;
        let Some(o) = &mut self.open else { return Ok(()) };
        let Some(c) = &mut o.csv else { return Ok(()) };
        let line = csv_line(r);
        let add = line.len() as u64 + 1;
        if needs_new_part(c.len, add, max) {
            let (p, name) = Part::create(&o.dir, "csv", c.n + 1, Some(crate::flight::log::CSV_HEADER))?;
            o.report.csv_bytes += p.len;
            *c = p;
            o.report.csv_files.push(name);
        }
        writeln!(c.out, "{line}")?;
        c.out.flush()?;
        c.len += add;
        o.report.csv_rows += 1;
        o.report.csv_bytes += add;
        o.unchecked += add;
        Ok(())
    }

    fn write_report(&mut self) -> io::Result<()> {
        if let Some(o) = &mut self.open {
            o.report_bytes = write_report(&o.dir, &o.report)?;
        }
        Ok(())
    }

    /// Removes the oldest stored segments beyond the total cap (never the open one), and says
    /// so in the log and to the ground station.
    fn enforce_cap(&mut self) {
        if let Some(o) = &self.open {
            o.count_in(&mut self.stored);
        }
        let current = self.open.as_ref().map(|o| o.report.name.as_str());
        let max = self.cfg.policy.max_total_bytes;
        let gone = evict(&self.stored, current, max);
        let mut removed = Vec::new();
        for name in gone {
            match fs::remove_dir_all(self.cfg.dir.join(&name)) {
                Ok(()) => {
                    tracing::warn!(target: "flightlog", "log cap ({max} bytes in total): removed the oldest flight {name}");
                    self.stored.retain(|s| s.name != name);
                    removed.push(name);
                }
                Err(e) if e.kind() == io::ErrorKind::NotFound => {
                    tracing::warn!(target: "flightlog", "flight log: {name} was already gone");
                    self.stored.retain(|s| s.name != name);
                }
                Err(e) => tracing::error!("flight log: cannot remove {name}: {e}"),
            }
        }
        if !removed.is_empty() {
            (self.notices)(super::eviction_text(&removed));
        }
        let total: u64 = self.stored.iter().map(|s| s.bytes).sum();
        if total > max && self.open.is_some() && !self.warned_current {
            self.warned_current = true;
            tracing::warn!(target: "flightlog", "the flight in progress alone exceeds the log cap ({total} > {max} bytes); it is kept whole");
        }
    }
}

use super::disk::write_report;
pub use super::disk::{is_segment_name, list_stored, read_report};

pub use crate::flight::log::csv_line;

/// The log thread's input and its handle (it returns the session's and the flights' frames).
pub type LogThread = (std::sync::mpsc::Sender<Event>, JoinHandle<(u64, u64)>);

/// Runs the log thread: an optional whole-session .tlog (`[log] tlog`, idle included) and
/// optional per-flight logs, fed by the returned channel. It ends, flushed and closed, when
/// every sender is dropped, and returns the frames written to the session .tlog and to the
/// flights' .tlogs.
///
/// # Errors
/// The thread cannot be started.
pub fn spawn(
    mut session: Option<crate::tlog::TlogWriter>,
    mut flights: Option<FlightLogger>,
) -> std::io::Result<LogThread> {
    let (tx, rx) = std::sync::mpsc::channel::<Event>();
    let h = std::thread::Builder::new().name("flightlog".into()).spawn(move || {
        let mut failed = false;
        while let Ok(ev) = rx.recv() {
            if let (Event::Frame(f), Some(w)) = (&ev, &mut session) {
                if let Err(e) = w.write(f.t_us, f.frame.as_slice()) {
                    if !failed {
                        tracing::error!("tlog write failed: {e}");
                        failed = true;
                    }
                }
            }
            if let Some(l) = &mut flights {
                l.on_event(ev);
            }
        }
        if let Some(l) = &mut flights {
            l.finish();
        }
        (session.map_or(0, |w| w.frames()), flights.map_or(0, |l| l.frames()))
    })?;
    Ok((tx, h))
}

#[cfg(test)]
#[path = "writer_tests.rs"]
mod tests;
