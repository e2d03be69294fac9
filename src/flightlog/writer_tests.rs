//! Tests of the flight-log file shell ([`super`]).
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
        state_age: 0.0,
        clock_offset: f64::NAN,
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

/// The logger lists the directory only at start; the sizes it keeps must be what is on disk.
/// Seen to fail: leaving report.json out of `Open::bytes` (every entry short by its report),
/// and not dropping evicted folders from the list (the oldest names stayed).
#[test]
fn the_kept_sizes_are_the_directory_listing_after_every_event() {
    let dir = std::env::temp_dir().join(format!("ccdrl-fl-ledger-{}", std::process::id()));
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(dir.join("20261215T000000Z_before")).unwrap();
    fs::write(dir.join("20261215T000000Z_before/flight.tlog"), [0u8; 700]).unwrap();
    let policy = Policy { max_total_bytes: 9_000, max_file_bytes: 1_000, ..Policy::default() };
    let cfg = FlightLogConfig { dir: dir.clone(), policy, csv: true, mission: "m".into() };
    let mut l = FlightLogger::new(cfg, Box::new(|_| {})).unwrap();
    let armed = frame(1, &heartbeat(true, true, MavState::MAV_STATE_ACTIVE, 0));
    let disarmed = frame(1, &heartbeat(true, false, MavState::MAV_STATE_STANDBY, 0));
    let on_disk = |l: &FlightLogger| {
        let mut kept = l.stored();
        kept.sort_by(|a, b| a.name.cmp(&b.name));
        assert_eq!(kept, list_stored(&dir).unwrap());
    };
    on_disk(&l);
    let mut evicted = false;
    for k in 0..6u64 {
        let t0 = 1_797_297_784_000_000 + k * 100_000_000;
        for i in 0..80 {
            l.on_event(at(armed, t0 + i * 100_000));
            if i % 4 == 0 {
                l.on_event(Event::Row(row(i as f64)));
            }
            on_disk(&l);
        }
        l.on_event(at(disarmed, t0 + 8_000_000));
        l.on_event(Event::Tick(t0 + 13_000_000));
        on_disk(&l);
        evicted |= !dir.join("20261215T000000Z_before").exists();
    }
    assert!(evicted, "the cap removed the folder that was there before the start");
    l.finish();
    on_disk(&l);
    let _ = fs::remove_dir_all(dir);
}
