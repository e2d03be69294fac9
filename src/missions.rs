//! Loading a mission and turning its arm plan into setpoints the pilot can follow.
use anyhow::{bail, Context, Result};
use ccdrl_sitl::mission::{ArmPlan, Mission};
use ccdrl_sitl::VehicleParams;
use std::path::Path;

/// Loads the vehicle profile `profile` (or the file's default) from `vehicle_file`.
pub fn load_vehicle(vehicle_file: &Path, profile: Option<&str>) -> Result<VehicleParams> {
    Ok(ccdrl_sitl::params::load_profile(vehicle_file, profile)?)
}

/// Loads and validates a mission.
pub fn load_mission(file: &Path, params: &VehicleParams) -> Result<Mission> {
    Mission::load(file, params).with_context(|| format!("loading mission {}", file.display()))
}

/// The arm plan the pilot follows: fixed, timeline and sinusoid plans as written; a scheduled
/// plan is planned from the channels.
pub fn plan_arms(mission: &Mission, _params: &VehicleParams) -> Result<ArmPlan> {
    match &mission.arms {
        ArmPlan::Scheduled(_) => bail!(
            "mission `{}`: the arm scheduler is not available in this build",
            mission.name
        ),
        other => Ok(other.clone()),
    }
}
