//! Issue 21's bar flown as a user flies it: `ccdrl-sitl` beside `ccdrl serve` as two processes
//! (`scripts/outside.py`, the shipped service config, a pymavlink ground station), the default
//! set, paper_asym, on the bar's 3 seeds of the noise (1 cm, the companion told the sigmas,
//! `--tell-noise`) and gust (0.5 N) cells of `config/scenarios/sensing.toml`. Each flight must
//! score what the in-process sweep scores for it (to the 2 decimals the script prints) and hold
//! the bar: 4 of 4 passes, 0 contacts, no crash, reward >= 180.0. The noise cell untold scores
//! lower, so the telling reached the service. Seen to fail with `--tell-noise` left out (the
//! told flights then score 175.95-176.67, two with a contact).
mod gcs_support;
use ccdrl::catalog::ControllerOpts;
use ccdrl::scenarios::{Record, Sweep};
use ccdrl::sitl::VehicleParams;
use std::path::Path;
use std::process::Command;

/// One flight of `scripts/outside.py`: its JSON line.
fn outside(scenario: &Path, tell: bool) -> serde_json::Value {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let bin = gcs_support::bin_dir_with_sitl();
    let mut cmd = Command::new(gcs_support::python());
    cmd.arg(root.join("scripts/outside.py"))
        .arg(root.join("config/missions/paper_asym.toml"))
        .arg(scenario)
        .arg("ccdrl")
        .arg("--bin")
        .arg(&bin);
    if tell {
        cmd.arg("--tell-noise");
    }
    let o = cmd.output().expect("python runs");
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{text}{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_str(text.lines().last().unwrap_or("")).unwrap_or_else(|e| panic!("{e}: {text}"))
}

#[test]
fn the_bar_noise_and_gust_cells_over_mavlink_as_two_processes_hold_the_bar() {
    gcs_support::require("pymavlink");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let p = VehicleParams::paper();
    let s = Sweep::load(&root.join("config/scenarios/sensing.toml"), &p, &ControllerOpts::default()).unwrap();
    let dir = std::env::temp_dir().join(format!("ccdrl-bar-outside-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut flown = 0;
    let mut untold_done = false;
    let wanted = |f: &ccdrl::scenarios::Flight| {
        s.controllers[f.controller] == "ccdrl" && ["noise 1 cm", "gusts 0.5 N"].contains(&s.cells[f.cell].name.as_str())
    };
    for f in s.flights(|_| true).into_iter().filter(wanted) {
        let r: Record = serde_json::from_str(&s.fly_line(&f, &s.info()).unwrap()).unwrap();
        let noise = r.cell == "noise 1 cm";
        let (sc, se, w) = (&r.scenario, &r.scenario.sensor, &r.scenario.wind);
        let text = format!(
            "seed = {}\n[sensor]\nsigma_p = {}\nsigma_v = {}\nsigma_att = {}\nsigma_w = {}\n[wind]\nsigma_g = {}\ntau_g = {}\n",
            sc.seed, se.sigma_p, se.sigma_v, se.sigma_att, se.sigma_w, w.sigma_g, w.tau_g
        );
        let file = dir.join(format!("flight{}.toml", r.index));
        std::fs::write(&file, text).unwrap();
        let out = outside(&file, noise);
        let reward = out["reward"].as_f64().unwrap();
        let local = r.report.reward.unwrap();
        eprintln!("{} run {}: over MAVLink {out}, in process {local:.2}", r.cell, r.run);
        assert!((reward - local).abs() <= 0.006, "{} run {}: {reward} over MAVLink, {local} in process", r.cell, r.run);
        assert!(reward >= 180.0 && out["passes"] == 4 && out["contacts"] == 0 && out["crash"] == false, "{out}");
        if noise && !untold_done {
            let untold = outside(&file, false);
            assert!(untold["reward"].as_f64().unwrap() < reward - 1.0, "untold {untold} against told {out}");
            untold_done = true;
        }
        flown += 1;
    }
    assert_eq!(flown, 6, "3 seeds of each cell");
    std::fs::remove_dir_all(&dir).ok();
}
