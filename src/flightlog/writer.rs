//! The file shell of the flight logs: one folder per flight under the log directory, holding
//! `flight.tlog` (8-byte big-endian µs Unix time + raw frame, flushed per record), `flight.csv`
//! (the companion's per-tick rows, flushed per row) and `report.json`. Every decision comes
//! from the pure [`super::Tracker`] and [`super::evict`]; this file only opens, writes, lists and
//! removes.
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
}

/// The flight logger: the log thread's state.
pub struct FlightLogger {
    cfg: FlightLogConfig,
    tracker: Tracker,
    open: Option<Open>,
    notices: Box<dyn FnMut(String) + Send>,
    frames: u64,
    warned_current: bool,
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
        let mut l = FlightLogger {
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
        self.open = Some(Open { dir, report, tlog, csv, last_report_us: t_us, unchecked: 0 });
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
        write_report(&o.dir, &o.report)?;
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
        match &self.open {
            Some(o) => write_report(&o.dir, &o.report),
            None => Ok(()),
        }
    }

    /// Removes the oldest stored segments beyond the total cap (never the open one), and says
    /// so in the log and to the ground station.
    fn enforce_cap(&mut self) {
        let stored = match list_stored(&self.cfg.dir) {
            Ok(s) => s,
            Err(e) => {
                tracing::error!("flight log: cannot list {}: {e}", self.cfg.dir.display());
                return;
            }
        };
        let current = self.open.as_ref().map(|o| o.report.name.clone());
        let max = self.cfg.policy.max_total_bytes;
        let gone = evict(&stored, current.as_deref(), max);
        let mut removed = Vec::new();
        for name in gone {
            match fs::remove_dir_all(self.cfg.dir.join(&name)) {
                Ok(()) => {
                    tracing::warn!(target: "flightlog", "log cap ({max} bytes in total): removed the oldest flight {name}");
                    removed.push(name);
                }
                Err(e) => tracing::error!("flight log: cannot remove {name}: {e}"),
            }
        }
        if !removed.is_empty() {
            (self.notices)(super::eviction_text(&removed));
        }
        let total: u64 = stored.iter().filter(|s| !removed.contains(&s.name)).map(|s| s.bytes).sum();
        if total > max && current.is_some() && !self.warned_current {
            self.warned_current = true;
            tracing::warn!(target: "flightlog", "the flight in progress alone exceeds the log cap ({total} > {max} bytes); it is kept whole");
        }
    }
}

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

fn write_report(dir: &Path, r: &FlightReport) -> io::Result<()> {
    let tmp = dir.join("report.json.tmp");
    fs::write(&tmp, serde_json::to_vec_pretty(r).map_err(io::Error::other)?)?;
    fs::rename(tmp, dir.join("report.json"))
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

pub use crate::flight::log::csv_line;

/// Runs the log thread: an optional whole-session .tlog (`[log] tlog`, idle included) and
/// optional per-flight logs, fed by the returned channel. It ends, flushed and closed, when
/// every sender is dropped, and returns the frames written to the session .tlog and to the
/// flights' .tlogs.
pub fn spawn(
    mut session: Option<crate::tlog::TlogWriter>,
    mut flights: Option<FlightLogger>,
) -> (std::sync::mpsc::Sender<Event>, JoinHandle<(u64, u64)>) {
    let (tx, rx) = std::sync::mpsc::channel::<Event>();
    let h = std::thread::Builder::new()
        .name("flightlog".into())
        .spawn(move || {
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
        })
        .expect("spawning the flight-log thread");
    (tx, h)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::flight::LogRow;
    use ccdrl_mav::codec;
    use ccdrl_mav::messages::{heartbeat, statustext};
    use mavlink::dialects::common::{MavSeverity, MavState};
    use mavlink::MavHeader;

    fn row(t: f64) -> LogRow {
        LogRow {
            t,
            p: [1.0, 2.0, 3.0],
            v: [0.1; 3],
            euler: [0.0; 3],
            w: [0.0; 3],
            p_ref: [1.0; 3],
            v_ref: [0.0; 3],
            rotors: [400.0; 4],
            arms: [0.15; 4],
            arm_sp: [0.2; 4],
            reward: 1.5,
        }
    }

    #[test]
    fn csv_lines_match_the_flight_csv() {
        let dir = std::env::temp_dir().join(format!("ccdrl-fl-csv-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let p = dir.join("a.csv");
        crate::flight::write_csv(&p, &[row(0.1), row(0.2)]).unwrap();
        let text = fs::read_to_string(&p).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[1], csv_line(&row(0.1)));
        assert_eq!(lines[2], csv_line(&row(0.2)));
        let _ = fs::remove_dir_all(dir);
    }

    fn frame(comp: u8, msg: &mavlink::dialects::common::MavMessage) -> TapFrame {
        let h = MavHeader { system_id: 1, component_id: comp, sequence: 0 };
        TapFrame { t_us: 0, frame: codec::encode(h, msg, None) }
    }

    fn at(mut f: TapFrame, t_us: u64) -> Event {
        f.t_us = t_us;
        Event::Frame(f)
    }

    #[test]
    fn a_flight_gets_its_folder_tlog_csv_and_report_and_idle_time_gets_nothing() {
        let dir = std::env::temp_dir().join(format!("ccdrl-fl-io-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        let cfg = FlightLogConfig { dir: dir.clone(), policy: Policy::default(), csv: true, mission: "m".into() };
        let mut l = FlightLogger::new(cfg, Box::new(|_| {})).unwrap();
        let t0 = 1_797_297_784_000_000u64;
        let idle = frame(1, &heartbeat(true, false, MavState::MAV_STATE_STANDBY, 0));
        let armed = frame(1, &heartbeat(true, true, MavState::MAV_STATE_ACTIVE, 0));
        let say = frame(191, &statustext(MavSeverity::MAV_SEVERITY_INFO, "mission m started"));
        for i in 0..10 {
            l.on_event(at(idle, t0 + i * 100_000));
        }
        assert!(l.current().is_none() && list_stored(&dir).unwrap().is_empty(), "idle is not logged");
        l.on_event(at(armed, t0 + 1_000_000));
        l.on_event(at(say, t0 + 1_100_000));
        l.on_event(Event::Row(row(0.0)));
        l.on_event(at(idle, t0 + 2_000_000));
        l.on_event(at(idle, t0 + 4_000_000));
        let cur = l.current().unwrap().to_path_buf();
        l.on_event(Event::Tick(t0 + 5_500_000));
        assert!(l.current().is_none(), "closed after the tail");
        l.on_event(at(idle, t0 + 6_000_000));
        let r = read_report(&cur).unwrap();
        assert!(r.complete);
        assert_eq!(r.name, "20261215T012305Z_m");
        assert_eq!((r.frames, r.csv_rows), (4, 1));
        assert_eq!(r.statustexts, vec!["1/191: mission m started".to_string()]);
        assert_eq!(crate::tlog::read(&cur.join("flight.tlog")).unwrap().len(), 4);
        assert_eq!(list_stored(&dir).unwrap().len(), 1);
        let _ = fs::remove_dir_all(dir);
    }

    #[test]
    fn the_total_cap_removes_the_oldest_flight_says_so_and_keeps_the_current_one() {
        let dir = std::env::temp_dir().join(format!("ccdrl-fl-cap-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        let policy = Policy { max_total_bytes: 6_000, max_file_bytes: 1_000, ..Policy::default() };
        let cfg = FlightLogConfig { dir: dir.clone(), policy, csv: false, mission: "m".into() };
        let said = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
        let s2 = said.clone();
        let mut l = FlightLogger::new(cfg, Box::new(move |t| s2.lock().unwrap().push(t))).unwrap();
        let armed = frame(1, &heartbeat(true, true, MavState::MAV_STATE_ACTIVE, 0));
        let disarmed = frame(1, &heartbeat(true, false, MavState::MAV_STATE_STANDBY, 0));
        let mut names = Vec::new();
        for k in 0..4u64 {
            let t0 = 1_797_297_784_000_000 + k * 100_000_000;
            for i in 0..60 {
                l.on_event(at(armed, t0 + i * 10_000));
            }
            names.push(l.current().unwrap().file_name().unwrap().to_string_lossy().into_owned());
            l.on_event(at(disarmed, t0 + 1_000_000));
            l.on_event(Event::Tick(t0 + 5_000_000));
        }
        // Each flight: 61 records of 8 + 21 bytes = 1769 bytes in 2 parts + the report.
        let r = read_report(&dir.join(&names[3])).unwrap();
        assert_eq!(r.tlog_files, vec!["flight.tlog".to_string(), "flight.part2.tlog".into()]);
        let left: Vec<String> = list_stored(&dir).unwrap().into_iter().map(|s| s.name).collect();
        assert_eq!(left, names[2..].to_vec(), "the oldest went first");
        assert!(said.lock().unwrap().iter().all(|t| t.starts_with("log cap: removed") && t.len() <= 50));
        // One flight far bigger than the cap while in progress: kept whole, the rest removed.
        let t0 = 1_797_297_784_000_000 + 10 * 100_000_000;
        for i in 0..400 {
            l.on_event(at(armed, t0 + i * 10_000));
        }
        let cur = l.current().unwrap().to_path_buf();
        let left: Vec<String> = list_stored(&dir).unwrap().into_iter().map(|s| s.name).collect();
        assert_eq!(left, vec![cur.file_name().unwrap().to_string_lossy().into_owned()]);
        l.finish();
        assert_eq!(read_report(&cur).unwrap().frames, 400, "closed, newest: still kept");
        let _ = fs::remove_dir_all(dir);
    }
}
