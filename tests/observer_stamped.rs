//! The observer runs on a stamped late state too (issue 21's noise cell as a real-time link
//! delivers it: every state carries its age). paper_asym, cc-DRL with the shipped set, the
//! noise cell's 3 seeds (`config/scenarios/sensing.toml`), the companion told the sigmas: with
//! the state 30 ms late the flight scores within 0.5 of the on-time one. Until 2026-12-25 a
//! stamped state skipped the observer and the late cell scored 174.64 against 179.68; seen to
//! fail that way (`estimate_aged` returning the raw measurement).
use ccdrl::catalog::ControllerOpts;
use ccdrl::scenarios::{Record, Sweep};
use ccdrl::sitl::VehicleParams;
use std::collections::BTreeMap;
use std::path::Path;

#[test]
fn a_stamped_late_noisy_state_is_estimated_by_the_observer() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = std::env::temp_dir().join(format!("ccdrl-observer-stamped-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let noise = "sigma_p = 0.01, sigma_v = 0.05, sigma_att = 0.01, sigma_w = 0.02";
    let sweep = format!(
        "name = \"stamped\"\nmissions = [{:?}]\ncontrollers = [\"ccdrl\"]\nseeds = 3\nseed = 21\n\
         [[cell]]\nname = \"noise 1 cm\"\nsensor = {{ {noise} }}\n\
         [[cell]]\nname = \"noise 1 cm, state 30 ms late\"\nsensor = {{ {noise}, state_latency = 0.03 }}\n",
        root.join("config/missions/paper_asym.toml").display().to_string()
    );
    std::fs::write(dir.join("sweep.toml"), sweep).unwrap();
    let s = Sweep::load(&dir.join("sweep.toml"), &VehicleParams::paper(), &ControllerOpts::default()).unwrap();
    let mut mean: BTreeMap<String, f64> = BTreeMap::new();
    for f in s.flights(|_| true) {
        let r: Record = serde_json::from_str(&s.fly_line(&f, &s.info()).unwrap()).unwrap();
        assert!(!r.report.crashed && r.report.channel_passes == 4, "{}: {:?}", r.cell, r.report);
        *mean.entry(r.cell.clone()).or_default() += r.report.reward.unwrap() / 3.0;
    }
    let _ = std::fs::remove_dir_all(&dir);
    let (on_time, late) = (mean["noise 1 cm"], mean["noise 1 cm, state 30 ms late"]);
    eprintln!("noise 1 cm: {on_time:.2}; 30 ms late: {late:.2}");
    assert!(late > on_time - 0.5, "{late} vs {on_time}");
}
