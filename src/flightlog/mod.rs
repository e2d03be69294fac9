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
mod disk;
mod store;
mod tracker;
pub mod writer;

use ccdrl_mav::codec;
use mavlink::dialects::common::MavMessage;
use serde::{Deserialize, Serialize};
pub use store::{evict, eviction_text, needs_new_part, part_name, segment_name, utc_human, utc_stamp, Stored};
pub use tracker::{cue_of, Cue, Kind, Step, Tracker};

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
