//! Stored flights: folder and file names, and which flights the size cap removes (pure).
use super::Kind;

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

#[cfg(test)]
mod tests {
    use super::*;

    const S: u64 = 1_000_000;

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
}
