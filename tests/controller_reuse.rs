//! A companion that flies mission after mission builds its controller once (issue 12: every
//! mission used to load the 16 policy files again, about 0.8 MB, and the soak's memory crept up).
//! The controller it flies again is reset to exactly the one freshly built, command for command
//! (under motor lag, so that the compensation's estimators carry state across the missions),
//! and it is built again when a policy file changes on disk.
mod common;
use ccdrl::autopilot::Tunables;
use ccdrl::autopilot::{Autopilot, ControlSetup, FlightMode, Out};
use ccdrl::catalog::ControllerOpts;
use ccdrl::controller_cache::{ControllerCache, ControllerChoice};
use ccdrl::mission_setup::{load_mission, plan_arms};
use ccdrl::sitl::mission::Mission;
use ccdrl::sitl::scenario::Scenario;
use ccdrl::sitl::sensor::Sensor;
use ccdrl::sitl::stepper::Stepper;
use ccdrl::sitl::{wire, VehicleParams};
use std::path::Path;

/// Where two command streams first differ, if they do.
fn first_difference(a: &[[f64; 4]], b: &[[f64; 4]]) -> Option<usize> {
    (a.len() != b.len() || a != b).then(|| a.iter().zip(b).take_while(|(x, y)| x == y).count())
}

/// Flies `mission` once on a fresh vehicle (60 ms motor lag), started by a mode request as a
/// ground station would, with the controller the service's shell would hand in from `cache`;
/// returns every rotor command sent.
fn fly_once(
    ap: &mut Autopilot,
    cache: &mut ControllerCache,
    mission: &Mission,
    p: &VehicleParams,
    tun: &Tunables,
) -> Vec<[f64; 4]> {
    let mut sc = Scenario::default();
    sc.plant.motor_tau = Some(0.06);
    let plant = sc.plant_params(p);
    let mut st = Stepper::for_mission(mission, &plant, &sc);
    let mut sensor = Sensor::new(sc.sensor, sc.seed);
    let m = sensor.measure(&st.vehicle, 0.0);
    let _ = ap.on_state(Some(m), wire::time_to_usec(m.t), m.t, tun);
    if let Some(c) = cache.fresh(tun, ap.has_controller()).unwrap() {
        ap.set_controller(c);
    }
    let (res, mut outs) = ap.set_mode(FlightMode::Mission, tun);
    res.unwrap();
    let mut sent = Vec::new();
    loop {
        let cmd = outs.into_iter().rev().find_map(|o| match o {
            Out::Actuate { cmd, armed: true, .. } => Some(cmd),
            _ => None,
        });
        let Some(cmd) = cmd else { break };
        sent.push(cmd.rotors);
        ap.count_command();
        let out = st.step(&cmd);
        let m = sensor.measure(&st.vehicle, st.t());
        outs = ap.on_state(Some(m), wire::time_to_usec(m.t), m.t, tun);
        if out.end.is_over() {
            break;
        }
    }
    sent
}

#[test]
fn the_controller_is_built_once_flown_again_exactly_and_rebuilt_when_a_policy_file_changes() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let p = VehicleParams::paper();
    let mut mission = load_mission(&root.join("config/missions/paper_asym.toml"), &p).unwrap();
    mission.duration = 6.0;
    let plan = plan_arms(&mission, &p).unwrap();
    let dir = common::temp_dir("controller-reuse");
    for k in 1..=16 {
        let f = format!("mode{k:02}.safetensors");
        std::fs::copy(root.join("config/policies").join(&f), dir.join(&f)).unwrap();
    }
    let setup = ControlSetup { params: p, mission: mission.clone(), plan, lockstep: true, autostart: false };
    let choice = ControllerChoice {
        kind: "ccdrl".into(),
        opts: ControllerOpts { policies: dir.clone(), ..ControllerOpts::default() },
    };
    let cache = || ControllerCache::new(choice.clone(), p);
    let tun = Tunables::defaults();
    let mut ap = Autopilot::new(setup.clone());
    let mut shelf = cache();
    let first = fly_once(&mut ap, &mut shelf, &mission, &p, &tun);
    assert_eq!(first.len(), mission.steps(&p), "the whole mission was flown");
    let again = fly_once(&mut ap, &mut shelf, &mission, &p, &tun);
    assert_eq!(shelf.builds(), 1, "{:?}", ap.finish().0.events);
    // A fresh autopilot, its first mission: the controller flown again is that one, exactly.
    let mut fresh = Autopilot::new(setup.clone());
    assert_eq!(first_difference(&fly_once(&mut fresh, &mut cache(), &mission, &p, &tun), &again), None);
    assert_eq!(first_difference(&first, &again), None);

    // A policy file rewritten on disk (as a retrain or a deploy does): the next mission loads it.
    let mut ap = Autopilot::new(setup);
    let mut shelf = cache();
    let _ = fly_once(&mut ap, &mut shelf, &mission, &p, &tun);
    let f = dir.join("mode07.safetensors");
    let bytes = std::fs::read(&f).unwrap();
    std::thread::sleep(std::time::Duration::from_millis(20));
    std::fs::write(&f, &bytes).unwrap();
    let after = fly_once(&mut ap, &mut shelf, &mission, &p, &tun);
    assert_eq!(shelf.builds(), 2, "{:?}", ap.finish().0.events);
    assert_eq!(first_difference(&after, &first), None);
    let _ = std::fs::remove_dir_all(&dir);
}
