//! One controller on one scenario flown both ways on paper_asym: over MAVLink in lockstep (the
//! scenario in the SITL only, the companion on the nominal profile, `ccdrl demo --scenario`'s
//! path) and in process as `ccdrl fly --quantise --scenario` flies it.
use ccdrl::catalog::ControllerOpts;
use ccdrl::cli::demo::{fly_over_mavlink, MavFlight};
use ccdrl::flight::{fly, FlyOptions};
use ccdrl::sitl::metrics::FlightReport;
use ccdrl::sitl::scenario::Scenario;
use ccdrl::sitl::VehicleParams;
use std::path::Path;

/// `name` on `scenario`: (the MAVLink flight's report, the in-process flight's report).
pub async fn both_ways(p: &VehicleParams, name: &str, scenario: Scenario) -> (FlightReport, FlightReport) {
    let m = ccdrl::mission_setup::load_mission(Path::new("config/missions/paper_asym.toml"), p).unwrap();
    let plan = ccdrl::mission_setup::plan_arms(&m, p).unwrap();
    let opts = ControllerOpts::default().told(&scenario.sensor);
    let f = MavFlight {
        params: *p,
        mission: m.clone(),
        plan: plan.clone(),
        controller: name.to_string(),
        controller_opts: opts.clone(),
        scenario,
        realtime: false,
        logs: None,
        verbose: false,
    };
    let mav = fly_over_mavlink(&f).await.unwrap().sim.report;
    let c = ccdrl::catalog::build(name, p, &opts).unwrap();
    let local = fly(&m, p, &plan, c, &FlyOptions { quantise: true, scenario, ..Default::default() }).report;
    (mav, local)
}
