//! Issue 21's gust cell and its oracles (`ccdrl_sitl::oracle`), on paper_asym under 0.5 N gusts
//! (3 seeds, the seeds of `config/scenarios/sensing.toml`).
//! - The tuned cascade told the true gust force of the coming interval (`oracle-gusts:`) flies
//!   4 of 4 passes with no wall contact, where the same controller without it touches the walls;
//!   told only the force now (`oracle-gusts-now:`, the bound of every causal estimate) it scores
//!   between the two. Seen to fail once: with the oracle's force added with the wrong sign
//!   (a_ref + F/m) it touches the walls more than without.
//! - cc-DRL with the paper12 set (`config/policies/paper12`, the default until 2026-12-25): its
//!   estimate scores no more than the causal oracle, which stays below the bar's 180
//!   (docs/training.md: the cell is out of reach of those policies whatever the companion knows
//!   of the gust up to now), while the acausal oracle is above it. With the default set the
//!   estimate itself meets the bar (180.58, 0 contacts) and the causal oracle scores more.
//!   Both tests were seen to fail with the causal oracle told no force (`expected_mean_force`
//!   times 0): the cascade then scores no better than alone, and the estimate beats the oracle.
use ccdrl::catalog::ControllerOpts;
use ccdrl::scenarios::{Record, Sweep};
use ccdrl::sitl::VehicleParams;
use std::collections::BTreeMap;
use std::path::Path;

/// Mean reward, contacts, fewest passes and crashes of each controller over the 3 seeds.
fn fly(tag: &str, controllers: &[&str]) -> BTreeMap<String, (f64, usize, usize, bool)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = std::env::temp_dir().join(format!("ccdrl-oracle-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let list: Vec<String> = controllers.iter().map(|c| format!("{c:?}")).collect();
    let sweep = format!(
        "name = \"sensing\"\nmissions = [{:?}]\ncontrollers = [{}]\nseeds = 3\nseed = 21\n\
         [[cell]]\nname = \"gusts 0.5 N\"\nwind.sigma_g = 0.5\n",
        root.join("config/missions/paper_asym.toml").display().to_string(),
        list.join(", ")
    );
    std::fs::write(dir.join("sweep.toml"), sweep).unwrap();
    let s = Sweep::load(&dir.join("sweep.toml"), &VehicleParams::paper(), &ControllerOpts::default()).unwrap();
    let mut out: BTreeMap<String, (f64, usize, usize, bool)> = BTreeMap::new();
    for f in s.flights(|_| true) {
        let r: Record = serde_json::from_str(&s.fly_line(&f, &s.info()).unwrap()).unwrap();
        let e = out.entry(r.controller.clone()).or_insert((0.0, 0, usize::MAX, false));
        e.0 += r.report.reward.unwrap() / 3.0;
        e.1 += r.report.collisions;
        e.2 = e.2.min(r.report.channel_passes);
        e.3 |= r.report.crashed;
    }
    let _ = std::fs::remove_dir_all(&dir);
    eprintln!("{out:#?}");
    assert_eq!(out.len(), controllers.len());
    out
}

#[test]
fn the_cascade_told_the_true_gusts_flies_the_gust_cell_without_a_contact() {
    let gains = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/gains/cascade.toml").display().to_string();
    let (plain, ahead, now) = (
        format!("cascade@{gains}"),
        format!("oracle-gusts:cascade@{gains}"),
        format!("oracle-gusts-now:cascade@{gains}"),
    );
    let out = fly("cascade", &[&plain, &ahead, &now]);
    let (p, a, n) = (out[&plain], out[&ahead], out[&now]);
    assert!(a.1 == 0 && a.2 == 4 && !a.3, "{a:?}");
    assert!(p.1 > 0, "without the oracle the cascade touches the walls: {p:?}");
    assert!(a.0 > p.0 + 2.0, "told the gusts {a:?} vs {p:?}");
    assert!(n.0 > p.0 + 2.0 && n.0 < a.0, "the force now is worth less than the interval's: {n:?} vs {a:?}");
}

#[test]
fn the_paper12_set_stays_below_the_bar_even_told_the_gust_force_now_and_the_default_set_meets_it() {
    let old = format!("ccdrl@{}", Path::new(env!("CARGO_MANIFEST_DIR")).join("config/policies/paper12").display());
    let names = [old.clone(), format!("oracle-gusts:{old}"), format!("oracle-gusts-now:{old}")];
    let out = fly("ccdrl", &[&names[0], &names[1], &names[2], "ccdrl", "oracle-gusts-now:ccdrl"]);
    let (est, ahead, now) = (out[&names[0]], out[&names[1]], out[&names[2]]);
    assert!(est.0 <= now.0, "the estimate knows no more than the causal oracle: {est:?} vs {now:?}");
    assert!(now.0 < 180.0 && now.1 == 0, "{now:?}");
    assert!(ahead.0 >= 180.0 && ahead.1 == 0, "{ahead:?}");
    let (est, now) = (out["ccdrl"], out["oracle-gusts-now:ccdrl"]);
    assert!(est.0 >= 180.0 && est.1 == 0 && est.2 == 4 && !est.3, "the default set: {est:?}");
    assert!(est.0 <= now.0, "the estimate knows no more than the causal oracle: {est:?} vs {now:?}");
}
