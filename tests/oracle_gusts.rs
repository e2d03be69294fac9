//! Issue 21's gust cell is within reach: the tuned cascade told the true gust force
//! (`oracle-gusts:`, `ccdrl_sitl::oracle`) flies paper_asym under 0.5 N gusts (3 seeds, the
//! seeds of `config/scenarios/sensing.toml`) with 4 of 4 passes and no wall contact, where the
//! same controller without it touches the walls. Seen to fail once: with the oracle's force
//! added with the wrong sign (a_ref + F/m) it touches the walls more than without.
use ccdrl::catalog::ControllerOpts;
use ccdrl::scenarios::{Record, Sweep};
use ccdrl::sitl::VehicleParams;
use std::path::Path;

#[test]
fn the_cascade_told_the_true_gusts_flies_the_gust_cell_without_a_contact() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = std::env::temp_dir().join(format!("ccdrl-oracle-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let gains = root.join("config/gains/cascade.toml").display().to_string();
    let sweep = format!(
        r#"
name = "sensing"
missions = ["{}"]
controllers = ["cascade@{gains}", "oracle-gusts:cascade@{gains}"]
seeds = 3
seed = 21
[[cell]]
name = "gusts 0.5 N"
wind.sigma_g = 0.5
"#,
        root.join("config/missions/paper_asym.toml").display()
    );
    std::fs::write(dir.join("sweep.toml"), sweep).unwrap();
    let s = Sweep::load(&dir.join("sweep.toml"), &VehicleParams::paper(), &ControllerOpts::default()).unwrap();
    let (mut plain, mut oracle) = (Vec::new(), Vec::new());
    for f in s.flights(|_| true) {
        let r: Record = serde_json::from_str(&s.fly_line(&f, &s.info()).unwrap()).unwrap();
        let v = if r.controller.starts_with("oracle-gusts:") { &mut oracle } else { &mut plain };
        v.push((r.report.reward.unwrap(), r.report.collisions, r.report.channel_passes, r.report.crashed));
    }
    assert_eq!((plain.len(), oracle.len()), (3, 3));
    let sum = |v: &[(f64, usize, usize, bool)]| {
        (v.iter().map(|x| x.0).sum::<f64>() / 3.0, v.iter().map(|x| x.1).sum::<usize>())
    };
    let ((rp, cp), (ro, co)) = (sum(&plain), sum(&oracle));
    eprintln!("gusts 0.5 N, tuned cascade: {rp:.2}, {cp} contacts; told the true gusts: {ro:.2}, {co} contacts");
    assert!(oracle.iter().all(|x| x.1 == 0 && x.2 == 4 && !x.3), "{oracle:?}");
    assert!(cp > 0, "without the oracle the cascade touches the walls: {plain:?}");
    assert!(ro > rp + 2.0, "told the gusts {ro} vs {rp}");
}
