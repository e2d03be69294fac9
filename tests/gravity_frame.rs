//! Issue 21 item 3 for the shipped eq.-6 policies: the companion shows cc-DRL its disturbance
//! estimate as part of gravity (`ccdrl_sitl::gravity_frame`), and under MODEL.md's 0.5 N
//! Gauss-Markov gusts (20 seeds) it touches paper_asym's slot walls at least 10x less often than
//! the same policies without it; told the true gusts instead of the estimate (the oracle of item
//! 4) it clears them in every flight, with a higher reward. Seen to fail once with the frame's rotation inverted
//! (`self.q.inverse()` in `GravityFrame::state`): the contacts outnumber those without it.
use ccdrl::catalog::{self, ControllerOpts};
use ccdrl::flight::{fly, FlyOptions};
use ccdrl::mission_setup::{load_mission, plan_arms};
use ccdrl::sitl::compensate::Compensated;
use ccdrl::sitl::oracle::TrueGusts;
use ccdrl::sitl::scenario::{Scenario, SensorSpec};
use ccdrl::sitl::VehicleParams;
use std::path::Path;

#[derive(Clone, Copy, PartialEq)]
enum Told {
    Nothing,
    Estimate,
    TrueGusts,
}

/// cc-DRL's reward and wall contacts on paper_asym under 0.5 N gusts, seed `seed`.
fn flight(seed: u64, told: Told) -> (f64, usize, usize) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let p = VehicleParams::paper();
    let mission = load_mission(&root.join("config/missions/paper_asym.toml"), &p).unwrap();
    let plan = plan_arms(&mission, &p).unwrap();
    let mut sc = Scenario { seed, ..Scenario::default() };
    sc.wind.sigma_g = 0.5;
    let opts = ControllerOpts { policies: root.join("config/policies"), ..ControllerOpts::default() };
    let c = match told {
        Told::Estimate => catalog::build("ccdrl", &p, &opts).unwrap(),
        Told::TrueGusts => catalog::build_told_gusts("ccdrl", &p, &opts, TrueGusts::new(&p, &sc)).unwrap(),
        Told::Nothing => {
            let law = catalog::build("ccdrl", &p, &ControllerOpts { compensation: false, ..opts }).unwrap();
            Box::new(Compensated::new(law, p).with_gravity_frame(false))
        }
    };
    let r = fly(&mission, &p, &plan, c, &FlyOptions { scenario: sc, ..FlyOptions::default() }).report;
    assert!(!r.crashed && r.channel_passes == 4, "seed {seed}: {r:?}");
    (r.reward, r.collisions, r.channel_passes)
}

#[test]
fn cc_drl_shown_the_gusts_as_gravity_clears_the_slot_walls() {
    let seeds: Vec<u64> = (1..=20).collect();
    let total = |told: Told| {
        let v: Vec<_> = seeds.iter().map(|&s| flight(s, told)).collect();
        (v.iter().map(|x| x.0).sum::<f64>() / seeds.len() as f64, v.iter().map(|x| x.1).sum::<usize>())
    };
    let ((r0, c0), (r1, c1), (r2, c2)) = (total(Told::Nothing), total(Told::Estimate), total(Told::TrueGusts));
    eprintln!(
        "gusts 0.5 N, cc-DRL: without the frame {r0:.2}, {c0} contacts; shown the estimate {r1:.2}, {c1}; the true gusts {r2:.2}, {c2}"
    );
    // Measured (docs/training.md): 48 contacts in 20 flights without the frame, 1 with it, 0 told
    // the true gusts.
    assert!(c0 >= 20, "without the frame the shipped set touches the walls: {c0}");
    assert!(c1 * 10 <= c0, "shown the estimate as gravity it touches them at least 10x less: {c1} vs {c0}");
    assert_eq!(c2, 0, "told the true gusts it clears them");
    assert!(r2 > r1 && r1 > r0, "rewards {r0} / {r1} / {r2}");
}

#[test]
fn a_noisy_state_read_as_exact_is_not_shown_as_gravity() {
    // The service's `[controller] sensor_noise` left unset on a noisy vehicle: the companion
    // takes the state as exact, its one-step misses are mostly noise, and the estimate is withheld
    // (`ccdrl_sitl::disturbance`). Seen to fail once at a roughness of 10 (every flight aborted
    // at 4.5-7.9 rad/s).
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let p = VehicleParams::paper();
    let mission = load_mission(&root.join("config/missions/paper_asym.toml"), &p).unwrap();
    let plan = plan_arms(&mission, &p).unwrap();
    let opts = ControllerOpts { policies: root.join("config/policies"), ..ControllerOpts::default() };
    for seed in 1..=3u64 {
        let sc = Scenario { seed, sensor: SensorSpec::gaussian(0.01, 0.05, 0.01, 0.02), ..Scenario::default() };
        let r = fly(
            &mission,
            &p,
            &plan,
            catalog::build("ccdrl", &p, &opts).unwrap(),
            &FlyOptions { scenario: sc, ..FlyOptions::default() },
        );
        let aborts: Vec<_> = r.companion.events.iter().filter(|e| e.starts_with("abort")).collect();
        assert!(aborts.is_empty() && r.report.channel_passes == 4, "seed {seed}: {aborts:?} {:?}", r.report);
        assert!(r.report.reward > 170.0, "seed {seed}: {:?}", r.report);
    }
}
