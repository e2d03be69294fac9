//! `ccdrl fly <mission.toml> --controller NAME`: flies a mission in-process, prints the flight
//! metrics (or `--json`), and writes the per-step CSV into `--out`.
use super::common::VehicleArgs;
use crate::flight::{fly, write_csv, FlyOptions, Pilot};
use anyhow::{Context, Result};
use ccdrl_sitl::metrics::FlightReport;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Mission file (config/missions/*.toml).
    pub mission: PathBuf,
    /// Controller: pid.
    #[arg(long, default_value = "pid")]
    pub controller: String,
    /// Output folder for the per-step CSV.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// Print the metrics as one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Quantise state and commands to f32 as on MAVLink.
    #[arg(long)]
    pub quantise: bool,
    #[command(flatten)]
    pub vehicle: VehicleArgs,
}

/// The metrics as a two-column table.
pub fn metrics_table(name: &str, r: &FlightReport) -> String {
    let mut s = format!("controller          {name}\n");
    s += &format!("reward              {:.2}\n", r.reward);
    s += &format!("position RMSE (m)   {:.4}\n", r.rmse);
    s += &format!("max error (m)       {:.4}\n", r.max_error);
    s += &format!("power P1..P4        {:.2} {:.2} {:.2} {:.2}\n", r.power[0], r.power[1], r.power[2], r.power[3]);
    s += &format!("crashed             {}\n", r.crashed);
    s += &format!("channel passes      {}\n", r.channel_passes);
    s += &format!("collisions          {}\n", r.collisions);
    s += &format!("min clearance (m)   {}\n", r.min_clearance.map_or("-".to_string(), |c| format!("{c:.4}")));
    s += &format!("flown (s)           {:.1} ({} steps)\n", r.duration, r.steps);
    s
}

pub fn run(a: Args) -> Result<()> {
    let params = a.vehicle.load()?;
    let mission = crate::missions::load_mission(&a.mission, &params)?;
    let plan = crate::missions::plan_arms(&mission, &params)?;
    let controller = crate::controllers::build(&a.controller, &params)?;
    let name = controller.name();
    let mut pilot = Pilot::new(params, mission.reference, plan, controller);
    let res = fly(&mission, &params, &mut pilot, FlyOptions { quantise: a.quantise });
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let csv = a.out.join(format!("{}_{}.csv", mission.name, name.replace(':', "")));
    write_csv(&csv, &res.log).with_context(|| format!("writing {}", csv.display()))?;
    if a.json {
        println!("{}", serde_json::to_string(&res.report)?);
    } else {
        print!("{}", metrics_table(&name, &res.report));
        eprintln!("per-step log: {}", csv.display());
    }
    Ok(())
}
