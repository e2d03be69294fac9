//! `ccdrl schedule <mission.toml>`: plans the arms of a scheduled mission and prints the plan,
//! its notes and its clearance checks (or the reason the mission cannot be flown).
use super::common::VehicleArgs;
use anyhow::{bail, Result};
use ccdrl_sitl::mission::ArmPlan;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Mission file with `[arms] kind = "scheduled"`.
    pub mission: PathBuf,
    #[command(flatten)]
    pub vehicle: VehicleArgs,
}

pub fn run(a: Args) -> Result<()> {
    let params = a.vehicle.load()?;
    let mission = crate::mission_setup::load_mission(&a.mission, &params)?;
    let Some(s) = crate::mission_setup::schedule(&mission, &params)? else {
        bail!("{}: the arm plan is not `scheduled`; nothing to plan", a.mission.display());
    };
    println!("mission {}: {} window(s)", mission.name, s.windows.len());
    for w in &s.windows {
        let chans: Vec<String> = w.channels.iter().map(|c| (c + 1).to_string()).collect();
        println!(
            "  channel {:>5}: cruise footprint too close from t = {:.2} to {:.2} s",
            chans.join(","),
            w.t_in,
            w.t_out
        );
    }
    println!("notes:");
    for n in &s.notes {
        println!("  t = {:6.2} s  {}", n.t, n.text);
    }
    if let ArmPlan::Timeline { events, .. } = &s.plan {
        println!("arm events (t s: arm -> m):");
        for e in events {
            println!("  {:6.3}: arm {} -> {:.3}", e.t, e.arm, e.to);
        }
    }
    println!("checks (predicted clearance, m):");
    for c in &s.checks {
        println!(
            "  channel {} entry t={:.2} {:.4}  exit t={:.2} {:.4}  min {:.4}",
            c.channel + 1,
            c.t_entry,
            c.clearance_entry,
            c.t_exit,
            c.clearance_exit,
            c.min_clearance
        );
    }
    Ok(())
}
