//! `ccdrl fly <mission.toml> --controller NAME | --compare`: flies a mission in-process with one
//! controller or with every controller, prints the flight metrics (or `--json`), and writes the
//! per-step CSVs and the plots into `--out`.
use super::common::{ControllerArgs, VehicleArgs};
use crate::flight::plots::{max_command_step, write_all, AFTER_TAKEOFF};
use crate::flight::{fly, write_csv, FlightResult, FlyOptions};
use anyhow::{Context, Result};
use ccdrl_sitl::metrics::FlightReport;
use ccdrl_sitl::mission::{ArmPlan, Mission};
use ccdrl_sitl::VehicleParams;
use std::path::{Path, PathBuf};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Mission file (config/missions/*.toml).
    pub mission: PathBuf,
    #[command(flatten)]
    pub ctl: ControllerArgs,
    /// Fly every controller (ccdrl, single:1, pid, cascade and geometric with their shipped tuned
    /// gains, and each blend method) on the same mission.
    #[arg(long)]
    pub compare: bool,
    /// Output folder for the per-step CSVs and the plots.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// Print the metrics as JSON (keyed by controller name with `--compare`).
    #[arg(long)]
    pub json: bool,
    /// Quantise state and commands to f32 as on MAVLink.
    #[arg(long)]
    pub quantise: bool,
    /// Scenario file (plant, sensor, wind, initial condition, ground); default: nominal.
    #[arg(long)]
    pub scenario: Option<PathBuf>,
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
    s += &format!("end                 {}\n", r.end.word());
    s += &format!("channel passes      {}\n", r.channel_passes);
    s += &format!("collisions          {}\n", r.collisions);
    s += &format!("min clearance (m)   {}\n", r.min_clearance.map_or("-".to_string(), |c| format!("{c:.4}")));
    s += &format!("flown (s)           {:.1} ({} steps)\n", r.duration, r.steps);
    s
}

/// One controller's flight of the comparison.
pub struct Flown {
    /// Controller name.
    pub name: String,
    /// The flight.
    pub result: FlightResult,
}

/// The comparison as a markdown table, one row per controller, every metric of MODEL.md plus
/// the largest rotor-command step between ticks, over the whole flight and from `AFTER_TAKEOFF` on.
pub fn compare_table(flights: &[Flown]) -> String {
    let mut s = String::from(
        "| controller | reward | RMSE (m) | max error (m) | P1 | P2 | P3 | P4 | crashed | passes | collisions | min clearance (m) | flown (s) | max cmd step (rad/s) | max cmd step after 2 s (rad/s) |\n",
    );
    s += "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    for f in flights {
        let r = &f.result.report;
        s += &format!(
            "| {} | {:.2} | {:.4} | {:.4} | {:.2} | {:.2} | {:.2} | {:.2} | {} | {} | {} | {} | {:.1} | {:.1} | {:.1} |\n",
            f.name,
            r.reward,
            r.rmse,
            r.max_error,
            r.power[0],
            r.power[1],
            r.power[2],
            r.power[3],
            if r.crashed { "yes" } else { "no" },
            r.channel_passes,
            r.collisions,
            r.min_clearance.map_or("-".to_string(), |c| format!("{c:.4}")),
            r.duration,
            max_command_step(&f.result.log, 0.0),
            max_command_step(&f.result.log, AFTER_TAKEOFF),
        );
    }
    s
}

/// Flies `mission` with its arm plan `plan` and the controller `name`.
///
/// # Errors
/// A controller that cannot be built.
pub fn fly_one(
    mission: &Mission,
    plan: &ArmPlan,
    params: &VehicleParams,
    ctl: &ControllerArgs,
    name: &str,
    opts: &FlyOptions,
) -> Result<Flown> {
    // The companion is told the sensor's noise, as an EKF is told its sensors' (not the plant's errors).
    let c = crate::catalog::build(name, params, &ctl.opts().told(&opts.scenario.sensor))?;
    let name = c.name();
    let result = fly(mission, params, plan, c, opts);
    Ok(Flown { name, result })
}

fn csv_name(out: &Path, mission: &Mission, name: &str) -> PathBuf {
    out.join(format!("{}_{}.csv", mission.name, crate::flight::log::file_stem(name)))
}

pub fn run(a: Args) -> Result<()> {
    let params = a.vehicle.load()?;
    let mission = crate::mission_setup::load_mission(&a.mission, &params)?;
    let names = if a.compare { crate::catalog::compare_names() } else { vec![a.ctl.controller.clone()] };
    let plan = crate::mission_setup::plan_arms(&mission, &params)?;
    let mut opts = FlyOptions { quantise: a.quantise, ..Default::default() };
    if let Some(p) = &a.scenario {
        opts.scenario = ccdrl_sitl::scenario::Scenario::load(p)?;
    }
    let flights =
        names.iter().map(|n| fly_one(&mission, &plan, &params, &a.ctl, n, &opts)).collect::<Result<Vec<_>>>()?;
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    for f in &flights {
        let csv = csv_name(&a.out, &mission, &f.name);
        write_csv(&csv, &f.result.log).with_context(|| format!("writing {}", csv.display()))?;
    }
    let logs: Vec<_> = flights.iter().map(|f| (f.name.as_str(), f.result.log.as_slice())).collect();
    let plots = write_all(&a.out, &mission.name, &mission, &logs)?;
    if a.json {
        if a.compare {
            let m: serde_json::Map<String, serde_json::Value> = flights
                .iter()
                .map(|f| {
                    let mut v = serde_json::to_value(&f.result.report)?;
                    v["max_command_step"] = max_command_step(&f.result.log, 0.0).into();
                    v["max_command_step_after_takeoff"] = max_command_step(&f.result.log, AFTER_TAKEOFF).into();
                    Ok((f.name.clone(), v))
                })
                .collect::<Result<_>>()?;
            println!("{}", serde_json::Value::Object(m));
        } else {
            println!("{}", serde_json::to_string(&flights[0].result.report)?);
        }
    } else if a.compare {
        println!("mission {} ({:.0} s)\n", mission.name, mission.duration);
        print!("{}", compare_table(&flights));
    } else {
        print!("{}", metrics_table(&flights[0].name, &flights[0].result.report));
    }
    if !a.json {
        for f in &flights {
            let said: Vec<_> = f.result.companion.events.iter().filter(|e| !e.starts_with("arms ")).collect();
            eprintln!("{}: companion said {said:?}", f.name);
        }
    }
    eprintln!("wrote {} per-step CSVs and {} plots to {}", flights.len(), plots.len(), a.out.display());
    Ok(())
}
