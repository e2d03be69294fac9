//! Issue 19's bar flown as a user flies it: for each cell file of `config/scenarios/cells/`
//! (paper_asym; nominal, mass +-10 %, k_f -10 %, inertia +30 %, motor lag 30 and 60 ms), the
//! plant perturbed in the SITL only and the companion on the nominal profile (`ccdrl demo
//! --scenario FILE`: `MavFlight` gives the scenario to the SITL's `SitlConfig` alone), each
//! controller is flown over MAVLink in lockstep and in process as `ccdrl fly --quantise
//! --scenario FILE` flies it. The two flights' metrics must be equal, every perturbed cell must
//! differ from the nominal one (the perturbation reached the vehicle), and the bar must hold:
//! the tuned and the hand-placed `cascade` score >= 182.0 nominal and >= 181.0 in every other
//! cell, and so does the tuned `geometric` (measured: its thinnest margin is nominal, 184.22),
//! all with 4 of 4 passes and 0 collisions. `ccdrl` and `pid` are flown for the table (equality
//! only). Prints the table (`cargo test --release --workspace --test cells_mavlink --
//! --nocapture`; 35 MAVLink and 35 in-process flights, 8 s). Seen to fail by giving the SITL the
//! nominal world (`scenario: Scenario::default()` in the `MavFlight`): the tuned cascade's mass
//! +10 % cell differs (183.97 over MAVLink against 183.41 in process).
mod common;
use ccdrl::catalog::TUNED;
use ccdrl::sitl::scenario::Scenario;
use ccdrl::sitl::VehicleParams;
use common::both_ways::both_ways;
use std::path::Path;

const CELLS: [&str; 7] =
    ["nominal", "mass_plus10", "mass_minus10", "kf_minus10", "inertia_plus30", "motor_lag_30ms", "motor_lag_60ms"];

/// The controllers held to the bar, then those flown for comparison.
const BAR: [&str; 3] = [TUNED[0], "cascade", TUNED[2]];
const COMPARED: [&str; 2] = ["ccdrl", "pid"];

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_cell_flown_over_mavlink_is_the_in_process_flight_and_holds_the_bar() {
    let p = VehicleParams::paper();
    let mut table = String::from("| controller | cell | reward | passes | collisions |\n|---|---|---|---|---|\n");
    for name in BAR.iter().chain(&COMPARED) {
        let mut nominal = None;
        for cell in CELLS {
            let sc = Scenario::load(Path::new(&format!("config/scenarios/cells/{cell}.toml"))).unwrap();
            let (mav, local) = both_ways(&p, name, sc).await;
            table +=
                &format!("| {name} | {cell} | {:.2} | {} | {} |\n", mav.reward, mav.channel_passes, mav.collisions);
            assert_eq!(mav, local, "{name} {cell}: MAVLink and in process differ");
            match &nominal {
                None => nominal = Some(mav.clone()),
                Some(n) => assert_ne!(&mav, n, "{name} {cell}: the perturbation did not reach the vehicle"),
            }
            if BAR.contains(name) {
                let bar = if cell == "nominal" { 182.0 } else { 181.0 };
                assert!(mav.reward >= bar, "{name} {cell}: reward {:.3} < {bar}", mav.reward);
                assert_eq!((mav.channel_passes, mav.collisions, mav.crashed), (4, 0, false), "{name} {cell}: {mav:?}");
            }
        }
    }
    eprintln!("{table}");
}
