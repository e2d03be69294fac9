//! Per-flight logs with a policy: which flight is open, when it ends, which stored flights the
//! size caps remove. This module is pure and synchronous (no files, no clock): it decides from
//! the frames' own timestamps and the sizes it is told. [`writer`] is the thin file shell.
//!
//! - A flight opens on MAV_CMD_MISSION_START, on the vehicle's armed HEARTBEAT, on the
//!   companion's HEARTBEAT in a flying mode, or on an armed HIL_ACTUATOR_CONTROLS.
//! - It stays open while the vehicle is armed or the companion flies, and closes `tail` after
//!   the last sign of either ([`Tracker`]).
//! - Traffic outside a flight is dropped, or recorded as an `idle` segment when the policy asks
//!   (`[log] idle = true`).
//! - [`evict`] picks the oldest stored flights to delete so that the total fits the cap; the
//!   flight in progress is never picked, and a file that reaches the per-file cap is continued
//!   in a next part ([`needs_new_part`]) rather than cut.
pub mod writer;

use ccdrl_mav::codec;
use mavlink::dialects::common::{MavCmd, MavMessage, MavModeFlag};
use serde::{Deserialize, Serialize};

/// The logging policy (`[log]` of config/service.toml).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Policy {
    /// Record traffic outside flights as `idle` segments.
    pub idle: bool,
    /// How long a flight stays open after the last sign of flying, µs.
    pub tail_us: u64,
    /// A .tlog or CSV file that would grow past this continues in a next part, bytes.
    pub max_file_bytes: u64,
    /// All stored flights together; the oldest are removed beyond it, bytes.
    pub max_total_bytes: u64,
}

impl Default for Policy {
    fn default() -> Self {
        Policy { idle: false, tail_us: 3_000_000, max_file_bytes: 64 << 20, max_total_bytes: 1 << 30 }
    }
}

/// What one frame says about flying.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cue {
    /// Nothing about flying.
    None,
    /// The vehicle's (component 1) HEARTBEAT: armed or not.
    VehicleArmed(bool),
    /// The companion's (component 191) HEARTBEAT: in a flying mode (custom_mode != 0) or not.
    CompanionFlying(bool),
    /// A MAV_CMD_MISSION_START.
    MissionStart,
    /// The companion's "mission complete" STATUSTEXT: the flight is over even if the vehicle
    /// holds in the air afterwards (real time), until the next start.
    MissionEnd,
    /// An armed HIL_ACTUATOR_CONTROLS (the companion is commanding the rotors).
    Commanding,
}

/// Reads the cue of one raw MAVLink 2 frame (anything undecodable is [`Cue::None`]).
pub fn cue_of(frame: &[u8]) -> Cue {
    let mut cue = Cue::None;
    codec::decode_datagram(frame, None, |f| {
        let Ok(msg) = &f.msg else { return };
        cue = match msg {
            MavMessage::HEARTBEAT(h) if f.header.component_id == 1 => {
                Cue::VehicleArmed(h.base_mode.contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED))
            }
            MavMessage::HEARTBEAT(h) if f.header.component_id == 191 => Cue::CompanionFlying(h.custom_mode != 0),
            MavMessage::COMMAND_LONG(c) if c.command == MavCmd::MAV_CMD_MISSION_START => Cue::MissionStart,
            MavMessage::STATUSTEXT(t) if f.header.component_id == 191 => {
                let b: &[u8] = &t.text[..];
                if b.starts_with(b"mission complete") {
                    Cue::MissionEnd
                } else if b.starts_with(b"mission ") && b.windows(9).any(|w| w == b" started:") {
                    // The companion's own start (autostart, or MISSION_START to the vehicle).
                    Cue::MissionStart
                } else {
                    Cue::None
                }
            }
            MavMessage::HIL_ACTUATOR_CONTROLS(c) if c.mode.contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED) => {
                Cue::Commanding
            }
            _ => Cue::None,
        };
    });
    cue
}

/// The kind of a log segment.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Kind {
    /// From arming or MISSION_START to the end of the flight plus the tail.
    Flight,
    /// Traffic between flights (only with `idle = true`).
    Idle,
}

/// What the file shell must do for one frame or tick, in this order: close the open segment,
/// open a new one, write the frame to the open segment.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Step {
    /// Close the open segment.
    pub close: bool,
    /// Open a segment of this kind.
    pub open: Option<Kind>,
    /// Write the frame into the (then) open segment.
    pub write: bool,
}

/// Which segment is open, from the frames' cues and times.
///
/// A flight is open while the vehicle is armed or the companion is in a flying mode, and for
/// `tail` after. A completed mission ends the flight even while the vehicle keeps holding in
/// the air (real time); then only a new start (MISSION_START, an arming, the companion
/// leaving idle) opens the next flight. A MISSION_START after a completed mission opens a new
/// flight even inside the tail.
#[derive(Debug, Clone)]
pub struct Tracker {
    policy: Policy,
    open: Option<Kind>,
    vehicle_armed: bool,
    companion_flying: bool,
    done: bool,
    last_active_us: u64,
}

impl Tracker {
    /// Nothing open yet.
    pub fn new(policy: Policy) -> Self {
        Tracker { policy, open: None, vehicle_armed: false, companion_flying: false, done: false, last_active_us: 0 }
    }

    /// The open segment, if any.
    pub fn open(&self) -> Option<Kind> {
        self.open
    }

    fn flying(&self) -> bool {
        !self.done && (self.vehicle_armed || self.companion_flying)
    }

    /// One frame seen at `t_us` with cue `cue`.
    pub fn on_frame(&mut self, t_us: u64, cue: Cue) -> Step {
        let was_flying = self.flying();
        let was_done = self.done;
        let starts = match cue {
            Cue::VehicleArmed(a) => {
                let rise = a && !self.vehicle_armed;
                self.vehicle_armed = a;
                rise
            }
            Cue::CompanionFlying(f) => {
                let rise = f && !self.companion_flying;
                self.companion_flying = f;
                rise
            }
            Cue::MissionStart => true,
            Cue::Commanding => !self.done,
            Cue::MissionEnd => {
                self.done = true;
                false
            }
            Cue::None => false,
        };
        if starts {
            self.done = false;
        }
        // The tail counts from the last sign of flying, a disarm or mission end included.
        if starts || was_flying || self.flying() {
            self.last_active_us = self.last_active_us.max(t_us);
        }
        let new_flight = cue == Cue::MissionStart && was_done && self.open == Some(Kind::Flight);
        let mut step = if new_flight {
            self.open = None;
            let mut s = self.advance(t_us, true);
            s.close = true;
            s
        } else {
            self.advance(t_us, starts)
        };
        step.write = self.open.is_some();
        step
    }

    /// Time passes without a frame (closes a flight whose tail is over).
    pub fn on_tick(&mut self, t_us: u64) -> Step {
        self.advance(t_us, false)
    }

    /// The process is ending: close whatever is open.
    pub fn on_end(&mut self) -> Step {
        Step { close: self.open.take().is_some(), open: None, write: false }
    }

    fn advance(&mut self, t_us: u64, starts: bool) -> Step {
        let mut step = Step::default();
        match self.open {
            Some(Kind::Flight) => {
                let over = !self.flying() && t_us.saturating_sub(self.last_active_us) > self.policy.tail_us;
                if over && !starts {
                    step.close = true;
                    self.open = None;
                }
            }
            Some(Kind::Idle) if starts => {
                step.close = true;
                self.open = None;
            }
            _ => {}
        }
        if self.open.is_none() {
            let kind = if starts {
                Some(Kind::Flight)
            } else if self.policy.idle {
                Some(Kind::Idle)
            } else {
                None
            };
            if let Some(k) = kind {
                step.open = Some(k);
                self.open = Some(k);
            }
        }
        step
    }
}

/// One stored segment (a folder under the log directory) and its size on disk.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Stored {
    /// Folder name (begins with its UTC start time, so names sort oldest first).
    pub name: String,
    /// Bytes of its files.
    pub bytes: u64,
}

/// The stored segments to delete, oldest first, so that the total is at most `max_total`.
/// `current` (the segment being written) is never among them, even when it alone exceeds the
/// cap, and neither is the newest one (a flight that has just closed is not lost at once).
pub fn evict(stored: &[Stored], current: Option<&str>, max_total: u64) -> Vec<String> {
    let mut total: u64 = stored.iter().map(|s| s.bytes).sum();
    let mut by_age: Vec<&Stored> = stored.iter().collect();
    by_age.sort_by(|a, b| a.name.cmp(&b.name));
    let newest = by_age.last().map(|s| s.name.clone());
    let mut out = Vec::new();
    for s in by_age {
        if total <= max_total {
            break;
        }
        if Some(s.name.as_str()) == current || Some(&s.name) == newest.as_ref() {
            continue;
        }
        total -= s.bytes;
        out.push(s.name.clone());
    }
    out
}

/// True when a record of `add` bytes would take a file of `len` bytes past `max`; a file that
/// is still empty always takes it (a record is never split).
pub fn needs_new_part(len: u64, add: u64, max: u64) -> bool {
    len > 0 && len + add > max
}

/// The file name of part `n` (1-based) of a segment's `stem.ext`: `flight.tlog`,
/// `flight.part2.tlog`, ...
pub fn part_name(stem: &str, ext: &str, n: u32) -> String {
    if n <= 1 {
        format!("{stem}.{ext}")
    } else {
        format!("{stem}.part{n}.{ext}")
    }
}

/// `YYYYMMDDTHHMMSSZ` for a Unix time in µs (UTC, proleptic Gregorian).
pub fn utc_stamp(t_us: u64) -> String {
    let secs = t_us / 1_000_000;
    let (days, rem) = (secs / 86_400, secs % 86_400);
    let (y, m, d) = civil_from_days(days as i64);
    format!("{y:04}{m:02}{d:02}T{:02}{:02}{:02}Z", rem / 3600, rem % 3600 / 60, rem % 60)
}

/// `YYYY-MM-DD HH:MM:SS UTC` for a Unix time in µs.
pub fn utc_human(t_us: u64) -> String {
    let s = utc_stamp(t_us);
    format!("{}-{}-{} {}:{}:{} UTC", &s[0..4], &s[4..6], &s[6..8], &s[9..11], &s[11..13], &s[13..15])
}

/// Days since 1970-01-01 to (year, month, day) (H. Hinnant's `civil_from_days`).
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let y = yoe + era * 400 + i64::from(m <= 2);
    (y, m, d)
}

/// The folder name of a segment starting at `t_us`: `20261215T012304Z_paper_asym` (flight) or
/// `20261215T012304Z_idle`; `taken` says whether a name exists already (then `_2`, `_3`, ...).
pub fn segment_name(t_us: u64, kind: Kind, mission: &str, taken: impl Fn(&str) -> bool) -> String {
    let label: String = match kind {
        Kind::Flight => mission
            .chars()
            .map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' })
            .take(40)
            .collect(),
        Kind::Idle => "idle".into(),
    };
    let label = if label.is_empty() { "flight".to_string() } else { label };
    let base = format!("{}_{label}", utc_stamp(t_us));
    if !taken(&base) {
        return base;
    }
    (2..).map(|i| format!("{base}_{i}")).find(|n| !taken(n)).expect("an unused name")
}

/// The STATUSTEXT announcing removed flights (at most 50 characters).
pub fn eviction_text(removed: &[String]) -> String {
    let first = removed.first().map(String::as_str).unwrap_or("");
    let mut t = if removed.len() == 1 {
        format!("log cap: removed {first}")
    } else {
        format!("log cap: removed {} flights", removed.len())
    };
    t.truncate(50);
    t
}

/// The report of one segment, `report.json` in its folder: rewritten when it opens, every
/// few seconds, and when it closes (a killed process leaves `complete = false`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FlightReport {
    /// Folder name.
    pub name: String,
    /// Flight or idle.
    pub kind: Kind,
    /// The service's mission.
    pub mission: String,
    /// First frame, µs since the Unix epoch.
    pub start_us: u64,
    /// Last frame, µs since the Unix epoch.
    pub end_us: u64,
    /// Frames in its .tlog files.
    pub frames: u64,
    /// Bytes of its .tlog files.
    pub tlog_bytes: u64,
    /// Rows of its CSV files.
    pub csv_rows: u64,
    /// Bytes of its CSV files.
    pub csv_bytes: u64,
    /// Its .tlog files, in order.
    pub tlog_files: Vec<String>,
    /// Its CSV files, in order.
    pub csv_files: Vec<String>,
    /// Every STATUSTEXT in it (the first 200).
    pub statustexts: Vec<String>,
    /// Closed normally (false: in progress, or the process was killed).
    pub complete: bool,
    /// The last STATUSTEXT frames seen (a forwarded frame is logged on both links: once).
    #[serde(skip)]
    recent_texts: Vec<Vec<u8>>,
}

impl FlightReport {
    /// A new report for a segment opening at `t_us`.
    pub fn new(name: String, kind: Kind, mission: String, t_us: u64) -> Self {
        FlightReport {
            name,
            kind,
            mission,
            start_us: t_us,
            end_us: t_us,
            frames: 0,
            tlog_bytes: 0,
            csv_rows: 0,
            csv_bytes: 0,
            tlog_files: Vec::new(),
            csv_files: Vec::new(),
            statustexts: Vec::new(),
            complete: false,
            recent_texts: Vec::new(),
        }
    }

    /// Length, s.
    pub fn duration_s(&self) -> f64 {
        self.end_us.saturating_sub(self.start_us) as f64 * 1e-6
    }

    /// Notes one frame written at `t_us` (its STATUSTEXT, if it is one).
    pub fn note_frame(&mut self, t_us: u64, frame: &[u8]) {
        self.frames += 1;
        self.tlog_bytes += 8 + frame.len() as u64;
        self.end_us = self.end_us.max(t_us);
        if self.statustexts.len() < 200 {
            if self.recent_texts.iter().any(|r| r.as_slice() == frame) {
                return;
            }
            let mut seen = false;
            codec::decode_datagram(frame, None, |f| {
                if let Ok(MavMessage::STATUSTEXT(s)) = &f.msg {
                    seen = true;
                    let b: &[u8] = &s.text[..];
                    let n = b.iter().position(|&c| c == 0).unwrap_or(b.len());
                    let text = String::from_utf8_lossy(&b[..n]).into_owned();
                    self.statustexts.push(format!("{}/{}: {text}", f.header.system_id, f.header.component_id));
                }
            });
            if seen {
                if self.recent_texts.len() >= 8 {
                    self.recent_texts.remove(0);
                }
                self.recent_texts.push(frame.to_vec());
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const S: u64 = 1_000_000;

    fn pol(idle: bool) -> Policy {
        Policy { idle, tail_us: 3 * S, ..Policy::default() }
    }

    #[test]
    fn idle_traffic_opens_nothing_and_is_not_written() {
        let mut t = Tracker::new(pol(false));
        for i in 0..100 {
            let s = t.on_frame(i * S / 10, if i % 10 == 0 { Cue::VehicleArmed(false) } else { Cue::None });
            assert_eq!(s, Step::default(), "frame {i}");
        }
        assert_eq!(t.on_tick(20 * S), Step::default());
        assert_eq!(t.open(), None);
    }

    #[test]
    fn a_flight_runs_from_mission_start_to_disarm_plus_the_tail() {
        let mut t = Tracker::new(pol(false));
        assert!(!t.on_frame(S, Cue::None).write);
        let s = t.on_frame(2 * S, Cue::MissionStart);
        assert_eq!(s, Step { close: false, open: Some(Kind::Flight), write: true });
        assert!(t.on_frame(3 * S, Cue::VehicleArmed(true)).write);
        // Armed for 30 s with no further cue: the flight stays open however long.
        assert!(t.on_frame(30 * S, Cue::None).write);
        assert_eq!(t.on_tick(32 * S), Step::default());
        assert!(t.on_frame(33 * S, Cue::VehicleArmed(false)).write);
        // The tail: 3 s from the disarm.
        let s = t.on_frame(35 * S + 9 * S / 10, Cue::None);
        assert!(s.write && !s.close, "{s:?}");
        let s = t.on_tick(36 * S + S / 2);
        assert!(s.close, "{s:?}");
        assert!(!t.on_frame(37 * S, Cue::None).write);
        assert_eq!(t.open(), None);
    }

    #[test]
    fn companion_commands_alone_keep_a_flight_open_and_a_new_start_in_the_tail_continues_it() {
        let mut t = Tracker::new(pol(false));
        assert_eq!(t.on_frame(S, Cue::Commanding).open, Some(Kind::Flight));
        for i in 1..50 {
            let s = t.on_frame(S + i * S / 10, Cue::Commanding);
            assert!(s.write && !s.close && s.open.is_none());
        }
        // Commands stop; 2 s later (in the tail) a new MISSION_START: same flight.
        let s = t.on_frame(8 * S, Cue::MissionStart);
        assert!(s.write && !s.close && s.open.is_none(), "{s:?}");
        assert!(t.on_tick(12 * S).close);
    }

    #[test]
    fn with_idle_logging_idle_segments_alternate_with_flights() {
        let mut t = Tracker::new(pol(true));
        assert_eq!(t.on_frame(S, Cue::None), Step { close: false, open: Some(Kind::Idle), write: true });
        assert_eq!(t.on_frame(2 * S, Cue::MissionStart), Step { close: true, open: Some(Kind::Flight), write: true });
        assert!(t.on_frame(3 * S, Cue::CompanionFlying(true)).write);
        assert!(t.on_frame(9 * S, Cue::CompanionFlying(false)).write);
        assert_eq!(t.on_frame(13 * S, Cue::None), Step { close: true, open: Some(Kind::Idle), write: true });
        assert_eq!(t.on_end(), Step { close: true, open: None, write: false });
    }

    #[test]
    fn a_completed_mission_ends_the_flight_while_the_vehicle_holds_and_the_next_start_opens_another() {
        let mut t = Tracker::new(pol(false));
        assert_eq!(t.on_frame(S, Cue::MissionStart).open, Some(Kind::Flight));
        assert!(t.on_frame(S + S / 10, Cue::Commanding).write);
        assert!(t.on_frame(2 * S, Cue::VehicleArmed(true)).write);
        assert!(t.on_frame(2 * S, Cue::CompanionFlying(true)).write);
        assert!(t.on_frame(21 * S, Cue::MissionEnd).write);
        // Holding in the air after the mission: armed heartbeats and commands, but no flight.
        let s = t.on_frame(22 * S, Cue::VehicleArmed(true));
        assert!(s.write && !s.close);
        assert!(t.on_frame(23 * S, Cue::Commanding).write, "in the tail");
        let s = t.on_frame(24 * S + 1, Cue::Commanding);
        assert!(s.close && !s.write && s.open.is_none(), "{s:?}");
        assert!(!t.on_frame(25 * S, Cue::CompanionFlying(true)).write);
        // The next mission: a new flight.
        assert_eq!(t.on_frame(26 * S, Cue::MissionStart), Step { close: false, open: Some(Kind::Flight), write: true });
        assert!(t.on_frame(47 * S, Cue::MissionEnd).write);
        // A start inside the tail of a completed mission: close that flight, open the next.
        assert_eq!(t.on_frame(48 * S, Cue::MissionStart), Step { close: true, open: Some(Kind::Flight), write: true });
        // An abort to Hold (no mission end): the flight stays open while the vehicle holds.
        assert!(t.on_frame(60 * S, Cue::None).write);
        assert!(!t.on_tick(100 * S).close);
    }

    fn st(name: &str, bytes: u64) -> Stored {
        Stored { name: name.into(), bytes }
    }

    #[test]
    fn the_cap_removes_the_oldest_flights_first_and_never_the_current_one() {
        let stored = [st("20260102T000000Z_b", 40), st("20260101T000000Z_a", 40), st("20260103T000000Z_c", 40)];
        assert!(evict(&stored, Some("20260103T000000Z_c"), 120).is_empty());
        assert_eq!(evict(&stored, Some("20260103T000000Z_c"), 100), vec!["20260101T000000Z_a"]);
        assert_eq!(evict(&stored, None, 40), vec!["20260101T000000Z_a", "20260102T000000Z_b"]);
        // The current flight alone is over the cap: the others go, it stays.
        let big = [st("20260101T000000Z_a", 10), st("20260102T000000Z_b", 500)];
        assert_eq!(evict(&big, Some("20260102T000000Z_b"), 100), vec!["20260101T000000Z_a"]);
        assert!(evict(&big[1..], Some("20260102T000000Z_b"), 100).is_empty());
        // Nothing open: the newest (just closed) flight is kept too, even alone over the cap.
        assert_eq!(evict(&big, None, 100), vec!["20260101T000000Z_a"]);
        assert!(evict(&big[1..], None, 1).is_empty());
        // A current flight that is not the newest (clock stepped back): both are kept.
        assert!(evict(&[st("20260103T000000Z_c", 50), st("20260101T000000Z_a", 500)], Some("20260101T000000Z_a"), 100)
            .is_empty());
    }

    #[test]
    fn files_continue_in_parts_and_a_record_is_never_split() {
        assert!(!needs_new_part(0, 500, 100));
        assert!(!needs_new_part(50, 50, 100));
        assert!(needs_new_part(51, 50, 100));
        assert_eq!(part_name("flight", "tlog", 1), "flight.tlog");
        assert_eq!(part_name("flight", "csv", 3), "flight.part3.csv");
    }

    #[test]
    fn names_are_utc_time_and_mission_and_sort_by_age() {
        // 2026-12-15 01:23:04 UTC.
        let t = 1_797_297_784 * S;
        assert_eq!(utc_stamp(t), "20261215T012304Z");
        assert_eq!(utc_human(t), "2026-12-15 01:23:04 UTC");
        assert_eq!(utc_stamp(0), "19700101T000000Z");
        assert_eq!(utc_stamp(951_782_400 * S), "20000229T000000Z");
        assert_eq!(segment_name(t, Kind::Flight, "paper asym/1", |_| false), "20261215T012304Z_paper_asym_1");
        assert_eq!(segment_name(t, Kind::Idle, "x", |n| n == "20261215T012304Z_idle"), "20261215T012304Z_idle_2");
        assert!(utc_stamp(t) < utc_stamp(t + S));
    }

    #[test]
    fn the_eviction_statustext_fits_in_50_characters() {
        let one = eviction_text(&["20261215T012304Z_a_very_long_mission_name_indeed_yes".into()]);
        assert!(one.len() <= 50 && one.starts_with("log cap: removed 2026"), "{one}");
        assert_eq!(eviction_text(&["a".into(), "b".into()]), "log cap: removed 2 flights");
    }

    #[test]
    fn cues_come_from_real_frames() {
        use ccdrl_mav::messages::heartbeat;
        use mavlink::dialects::common::{MavSeverity, MavState};
        use mavlink::MavHeader;
        let h = |comp| MavHeader { system_id: 1, component_id: comp, sequence: 0 };
        let f = codec::encode(h(1), &heartbeat(true, true, MavState::MAV_STATE_ACTIVE, 0), None);
        assert_eq!(cue_of(f.as_slice()), Cue::VehicleArmed(true));
        let f = codec::encode(h(191), &heartbeat(false, false, MavState::MAV_STATE_ACTIVE, 1), None);
        assert_eq!(cue_of(f.as_slice()), Cue::CompanionFlying(true));
        let f = codec::encode(h(191), &ccdrl_mav::telemetry::actuator_controls(1, &[0.5; 8], true, true), None);
        assert_eq!(cue_of(f.as_slice()), Cue::Commanding);
        let f = codec::encode(h(191), &ccdrl_mav::telemetry::actuator_controls(1, &[0.0; 8], false, true), None);
        assert_eq!(cue_of(f.as_slice()), Cue::None);
        let say = |comp, t: &str| {
            codec::encode(h(comp), &ccdrl_mav::messages::statustext(MavSeverity::MAV_SEVERITY_INFO, t), None)
        };
        assert_eq!(cue_of(say(191, "mission hover started: pid, 5.0s").as_slice()), Cue::MissionStart);
        assert_eq!(cue_of(say(191, "mission complete at t=5.0s (50 steps)").as_slice()), Cue::MissionEnd);
        assert_eq!(cue_of(say(1, "mission complete at t=5.0s").as_slice()), Cue::None);
        assert_eq!(cue_of(say(191, "arms extending").as_slice()), Cue::None);
        assert_eq!(cue_of(&[0xFD, 3, 0]), Cue::None);
    }
}
