//! Sweep flights through the library: a perturbation cell measurably changes the flight
//! against nominal, a seed reproduces its flight exactly (also from the scenario stored in the
//! JSON line), different seeds differ, and a Monte Carlo sweep draws unit attitudes and bounded
//! rates, one seed per case shared by every controller.
use ccdrl::catalog::ControllerOpts;
use ccdrl::flight::{fly, FlyOptions};
use ccdrl::scenarios::{self, Record, Sweep};
use ccdrl::sitl::VehicleParams;
use std::path::PathBuf;

const MISSION: &str = include_str!("missions/short.toml");

const HOVER: &str = r#"
name = "hover2"
duration = 2.0
[reference]
kind = "hover"
position = [0.0, 0.0, 1.5]
[arms]
kind = "fixed"
lengths = [0.15, 0.15, 0.15, 0.15]
"#;

fn setup(tag: &str, sweep: &str) -> (PathBuf, Sweep) {
    let dir = std::env::temp_dir().join(format!("ccdrl-scnf-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("short.toml"), MISSION).unwrap();
    std::fs::write(dir.join("hover2.toml"), HOVER).unwrap();
    std::fs::write(dir.join("sweep.toml"), sweep).unwrap();
    let s = Sweep::load(&dir.join("sweep.toml"), &VehicleParams::paper(), &ControllerOpts::default()).unwrap();
    (dir, s)
}

fn record(sweep: &Sweep, f: &scenarios::Flight) -> (Record, String) {
    let line = sweep.fly_line(f, &sweep.info()).unwrap();
    (serde_json::from_str(&line).unwrap(), line)
}

#[test]
fn a_cell_changes_the_flight_and_its_seed_reproduces_it() {
    let (dir, sweep) = setup(
        "cells",
        r#"
name = "cells"
missions = ["short.toml"]
controllers = ["pid"]
seeds = 2
[[cell]]
name = "nominal"
[[cell]]
name = "mass +20%"
plant.mass = 1.2
[[cell]]
name = "noise"
sensor = { sigma_p = 0.01, sigma_v = 0.05, sigma_att = 0.01, sigma_w = 0.02 }
"#,
    );
    let flights = sweep.flights(|_| true);
    assert_eq!(flights.len(), 4);
    assert_eq!(sweep.cells.iter().map(|c| c.runs).collect::<Vec<_>>(), [1, 1, 2]);
    let (nominal, _) = record(&sweep, &flights[0]);
    let (heavy, _) = record(&sweep, &flights[1]);
    assert_eq!((nominal.cell.as_str(), heavy.cell.as_str()), ("nominal", "mass +20%"));
    assert_eq!(heavy.scenario.plant.mass, 1.2);
    // The PID believes the nominal mass: 20 % more body mass sags it well below its track.
    let (rn, rh) = (nominal.report.reward.unwrap(), heavy.report.reward.unwrap());
    assert!(rn - rh > 0.5, "nominal {rn} vs mass +20% {rh}");
    assert!(!heavy.report.crashed && !nominal.report.crashed);

    let (a, line_a) = record(&sweep, &flights[2]);
    let (_, again) = record(&sweep, &flights[2]);
    assert_eq!(line_a, again, "the same seed must reproduce the flight exactly");
    let (b, _) = record(&sweep, &flights[3]);
    assert_ne!(a.seed, b.seed);
    assert_ne!(a.report.reward, b.report.reward, "two seeds of a noisy cell gave the same flight");
    assert_ne!(a.report.reward, nominal.report.reward);

    // The scenario in the line alone reproduces the flight (the companion is told its sensor noise).
    let m = &sweep.missions[0];
    let c = ccdrl::catalog::build("pid", &sweep.params, &ControllerOpts::default().told(&a.scenario.sensor)).unwrap();
    let opts = FlyOptions { scenario: a.scenario, ..FlyOptions::default() };
    let r = fly(&m.mission, &sweep.params, &m.plan, c, &opts).report;
    assert_eq!(r.reward.to_bits(), a.report.reward.unwrap().to_bits());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn monte_carlo_cases_draw_unit_attitudes_and_bounded_rates_shared_by_the_controllers() {
    let (dir, sweep) = setup(
        "mc",
        r#"
name = "tumble"
missions = ["hover2.toml"]
controllers = ["recovery", "pid"]
seed = 11
[failsafe]
enabled = false
[monte_carlo]
cases = 6
max_rate = 5.0
"#,
    );
    let flights = sweep.flights(|_| true);
    assert_eq!(flights.len(), 12);
    let mut seeds = std::collections::HashSet::new();
    for pair in flights.chunks(2) {
        assert_eq!(pair[0].scenario, pair[1].scenario, "both controllers fly the same case");
        assert_eq!((pair[0].controller, pair[1].controller), (0, 1));
        let i = pair[0].scenario.initial;
        let q = i.quaternion.expect("a drawn attitude");
        assert!((q.iter().map(|x| x * x).sum::<f64>() - 1.0).abs() < 1e-12);
        assert!(i.rates.iter().all(|w| w.abs() <= 5.0) && i.rates.iter().any(|w| w.abs() > 0.0));
        assert!(seeds.insert(pair[0].scenario.seed));
        assert_eq!(sweep.scenario(0, pair[0].run), pair[0].scenario, "a case is a function of its seed");
    }
    let out = dir.join("out");
    let o = scenarios::run(&sweep, &out, 2, None).unwrap();
    let table = o.table.unwrap();
    assert!(
        table.contains("| hover2 | nominal | recovery | 6 |") && table.contains("| hover2 | nominal | pid | 6 |"),
        "{table}"
    );
    assert!(out.join("heatmap_recovery.svg").is_file() && out.join("summary.md").is_file());
    let text = std::fs::read_to_string(out.join("flights.jsonl")).unwrap();
    let first: serde_json::Value = serde_json::from_str(text.lines().next().unwrap()).unwrap();
    assert_eq!(first["sweep"]["kind"], "monte_carlo");
    // Every line carries time_to_level: a number where the flight levelled, null where it never
    // did; the recovery controller levels in every one of its cases here (README), so its lines
    // all carry a number (a missing key fails here, where `is_null` alone passed it).
    for line in text.lines() {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        let ttl = v["report"].get("time_to_level").unwrap_or_else(|| panic!("no time_to_level: {line}"));
        assert!(ttl.is_f64() || ttl.is_null(), "{line}");
        if v["controller"] == "recovery" {
            assert!(ttl.is_f64(), "recovery did not level: {line}");
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
