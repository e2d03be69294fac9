//! Loading a mission and turning its arm plan into setpoints the pilot can follow (the
//! planning itself is the autopilot's [`crate::autopilot::scheduler`]; this adds the files and
//! the mission's name to its errors).
use crate::autopilot::scheduler::Schedule;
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

/// The arm plan the pilot follows ([`crate::autopilot::scheduler::plan_arms`]).
///
/// # Errors
/// A scheduled mission that cannot be flown (names the mission, the channel and why).
pub fn plan_arms(mission: &Mission, params: &VehicleParams) -> Result<ArmPlan> {
    crate::autopilot::scheduler::plan_arms(mission, params).with_context(|| cannot_fly(mission))
}

/// The scheduler's full output for a scheduled mission, `None` for other arm plans.
///
/// # Errors
/// As [`plan_arms`].
pub fn schedule(mission: &Mission, params: &VehicleParams) -> Result<Option<Schedule>> {
    crate::autopilot::scheduler::schedule(mission, params).with_context(|| cannot_fly(mission))
}

fn cannot_fly(mission: &Mission) -> String {
    format!("mission `{}` cannot be flown", mission.name)
}

/// The check a SITL in the companion's process makes of an uploaded fence: the arms of
/// `mission` can be planned through its channels (so the vehicle refuses what the companion
/// could not fly, with a MISSION_ACK error, and keeps its channels).
pub fn vehicle_fence_check(mission: &Mission, params: &VehicleParams) -> ccdrl_mav::vehicle::FenceCheck {
    let (m, p) = (mission.clone(), *params);
    ccdrl_mav::vehicle::FenceCheck(std::sync::Arc::new(move |ch| {
        crate::autopilot::replan::replan(&m, &p, ch).map(|_| ())
    }))
}
