//! Issue 20's sensing cells over MAVLink in lockstep equal the in-process flights bit for bit:
//! for each cell file of `config/scenarios/outside/` that the bar names (the state
//! estimate 30 and 50 ms late, the state and the rotor telemetry both 100 ms late, 2 % rotor-speed
//! noise with 60 ms motor lag), on paper_asym, the sensing (and the lag) in the SITL only and the
//! companion on the nominal profile, `ccdrl` and `pid` are flown over MAVLink (`ccdrl demo
//! --scenario FILE`'s path) and in process as `ccdrl fly --quantise --scenario FILE` flies them.
//! Their metrics must be equal, each cell must differ from the nominal flight (the sensing
//! reached the companion), and cc-DRL must hold the bar in each: reward >= 180.0, 4 of 4
//! passes, 0 collisions, no crash. Seen to fail by giving the SITL the nominal world in the
//! `MavFlight`: "ccdrl state30: MAVLink and in process differ".
//! The real-time cells flown as two processes are `scripts/outside.py` (docs/sensing.md).
mod common;
use ccdrl::sitl::scenario::Scenario;
use ccdrl::sitl::VehicleParams;
use common::both_ways::both_ways;
use std::path::Path;

const CELLS: [&str; 4] = ["state30", "state50", "both100", "noise2_lag60"];

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_sensing_cells_over_mavlink_are_the_in_process_flights_and_cc_drl_holds_the_bar() {
    let p = VehicleParams::paper();
    let mut table = String::from("| controller | cell | reward | passes | collisions |\n|---|---|---|---|---|\n");
    for name in ["ccdrl", "pid"] {
        let (nominal, _) = both_ways(&p, name, Scenario::default()).await;
        for cell in CELLS {
            let sc = Scenario::load(Path::new(&format!("config/scenarios/outside/{cell}.toml"))).unwrap();
            let (mav, local) = both_ways(&p, name, sc).await;
            table +=
                &format!("| {name} | {cell} | {:.2} | {} | {} |\n", mav.reward, mav.channel_passes, mav.collisions);
            assert_eq!(mav, local, "{name} {cell}: MAVLink and in process differ");
            assert_ne!(mav, nominal, "{name} {cell}: the sensing did not reach the companion");
            if name == "ccdrl" {
                assert!(mav.reward >= 180.0, "{name} {cell}: reward {:.3} < 180", mav.reward);
                assert_eq!((mav.channel_passes, mav.collisions, mav.crashed), (4, 0, false), "{name} {cell}: {mav:?}");
            }
        }
    }
    eprintln!("{table}");
}
