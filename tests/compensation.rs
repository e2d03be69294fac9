//! The companion's latency and motor-lag compensation (`ccdrl_sitl::compensate`, issue 9): the
//! shipped nominal cc-DRL flies the channel mission through 60 ms of motor lag and one control
//! step of latency as in the nominal world, which without the compensation it cannot (it is
//! aborted or crashes). Both are estimated online; the controller is told neither, and the
//! companion says what it found in a STATUSTEXT.
use ccdrl::catalog::{self, ControllerOpts};
use ccdrl::flight::{fly, FlyOptions};
use ccdrl::mission_setup::{load_mission, plan_arms};
use ccdrl::sitl::scenario::{Scenario, SensorSpec};
use ccdrl::sitl::VehicleParams;
use std::path::Path;

fn flight(sc: &Scenario, compensation: bool) -> (ccdrl::sitl::metrics::FlightReport, Vec<String>) {
    flight_told(sc, compensation, &SensorSpec::default())
}

/// cc-DRL on paper_asym in `sc`, its observer told the sensor noise `told`.
fn flight_told(
    sc: &Scenario,
    compensation: bool,
    told: &SensorSpec,
) -> (ccdrl::sitl::metrics::FlightReport, Vec<String>) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let p = VehicleParams::paper();
    let mission = load_mission(&root.join("config/missions/paper_asym.toml"), &p).unwrap();
    let plan = plan_arms(&mission, &p).unwrap();
    let opts =
        ControllerOpts { policies: root.join("config/policies"), compensation, ..ControllerOpts::default() }.told(told);
    let c = catalog::build("ccdrl", &p, &opts).unwrap();
    let r = fly(&mission, &p, &plan, c, &FlyOptions { scenario: *sc, ..FlyOptions::default() });
    (r.report, r.companion.events)
}

fn lag(tau: f64) -> Scenario {
    let mut sc = Scenario::default();
    sc.plant.motor_tau = Some(tau);
    sc
}

fn latency(d: usize) -> Scenario {
    let mut sc = Scenario::default();
    sc.sensor.latency = d;
    sc
}

#[test]
fn ccdrl_flies_the_channel_through_motor_lag_and_latency_as_in_the_nominal_world() {
    let (nominal, _) = flight(&Scenario::default(), true);
    let (bare, _) = flight(&Scenario::default(), false);
    assert_eq!(nominal.reward, bare.reward, "on the nominal plant the compensation is the controller itself");
    // The claims (docs/results.md, the compensation table: paper_asym, the default set): the lag
    // cells lose nothing against the nominal flight (183.62 and 183.55 against 183.40), one step
    // of latency 0.81 (0.78 with the paper12 set).
    let said = ["delay 0 steps, motor lag 60 ms", "delay 0 steps, motor lag 80 ms", "delay 1 step, motor lag 0 ms"];
    let max_loss = [0.0, 0.0, 0.9];
    for (((name, sc), said), max_loss) in
        [("motor_tau 60 ms", lag(0.06)), ("motor_tau 80 ms", lag(0.08)), ("latency 1 step", latency(1))]
            .into_iter()
            .zip(said)
            .zip(max_loss)
    {
        let (r, events) = flight(&sc, true);
        // The operator is told what was found (a STATUSTEXT over MAVLink).
        assert!(events.iter().any(|e| e == &format!("compensating: {said}")), "{name}: {events:?}");
        assert!(!r.crashed && r.collisions == 0 && r.channel_passes == 4, "{name}: {r:?}");
        assert!(nominal.reward - r.reward <= max_loss, "{name}: {} against {}", r.reward, nominal.reward);
        assert!(!events.iter().any(|e| e.contains("abort")), "{name}: {events:?}");
        let (raw, raw_events) = flight(&sc, false);
        assert!(
            raw.crashed || raw_events.iter().any(|e| e.contains("abort")),
            "{name}: without the compensation the flight should fail: {raw:?}"
        );
    }
}

/// Told the sensor's noise (as an EKF is told its sensors'), the compensation's observer
/// (`ccdrl_sitl::observer`) lifts cc-DRL on paper_asym under the robustness sweep's low noise
/// (0.005 m, 0.025 m/s, 0.005 rad, 0.01 rad/s) by 1 or more on every seed, to 180 or more
/// without a wall contact (the default set: told 182.29-182.41, untold 180.15-180.30 on seeds
/// 2-4; the paper12 set was below 180 untold); told of no noise it changes nothing.
#[test]
fn told_the_sensor_noise_the_observer_lifts_ccdrl_under_the_low_noise_above_180() {
    let low = SensorSpec::gaussian(0.005, 0.025, 0.005, 0.01);
    let mut failures = Vec::new();
    for seed in 1..=5 {
        let sc = Scenario { sensor: low, seed, ..Scenario::default() };
        let (told, _) = flight_told(&sc, true, &low);
        let (untold, _) = flight(&sc, true);
        if told.reward < 180.0 || told.reward < untold.reward + 1.0 || told.collisions > 0 || told.channel_passes != 4 {
            failures.push(format!(
                "seed {seed}: told {:.2} ({} coll.), untold {:.2}",
                told.reward, told.collisions, untold.reward
            ));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
    // Told of no noise the observer is not built: the compensated flight is the bare policy's
    // flight, an independent path (no `Compensated` at all), metric for metric. (Before, this
    // compared `flight_told(.., default)` with `flight(..)`, which is that same call.)
    let (told, _) = flight_told(&Scenario::default(), true, &SensorSpec::default());
    let (bare, _) = flight_told(&Scenario::default(), false, &SensorSpec::default());
    assert_eq!(format!("{told:?}"), format!("{bare:?}"));
}
