//! Loading a mission and turning its arm plan into setpoints the pilot can follow.
use anyhow::{Context, Result};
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
///
/// # Errors
/// A scheduled mission that cannot be flown (names the channel and why).
pub fn plan_arms(mission: &Mission, params: &VehicleParams) -> Result<ArmPlan> {
    Ok(schedule(mission, params)?.map_or_else(|| mission.arms.clone(), |s| s.plan))
}

/// The scheduler's full output for a scheduled mission, `None` for other arm plans.
pub fn schedule(mission: &Mission, params: &VehicleParams) -> Result<Option<crate::scheduler::Schedule>> {
    match &mission.arms {
        ArmPlan::Scheduled(spec) => crate::scheduler::plan(mission, spec, params)
            .map(Some)
            .with_context(|| format!("mission `{}` cannot be flown", mission.name)),
        _ => Ok(None),
    }
}
