//! Loading a mission and turning its arm plan into setpoints the pilot can follow (the
//! planning itself is the autopilot's [`crate::autopilot::scheduler`]; this adds the files and
//! the mission's name to its errors).
use crate::autopilot::scheduler::{Schedule, ScheduleError};
use ccdrl_sitl::error::ConfigError;
use ccdrl_sitl::mission::{ArmPlan, Mission};
use ccdrl_sitl::VehicleParams;
use std::path::{Path, PathBuf};

/// What can go wrong loading a vehicle or a mission or planning its arms; each names the file
/// or the mission and the problem.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    /// The vehicle profile could not be loaded (the loader's error names the file and key).
    #[error(transparent)]
    Vehicle(#[from] ConfigError),
    /// The mission file could not be loaded.
    #[error("loading mission {}: {cause}", file.display())]
    Mission {
        /// The mission file.
        file: PathBuf,
        /// The loader's error.
        cause: ConfigError,
    },
    /// A scheduled mission whose arms cannot be planned.
    #[error("mission `{mission}` cannot be flown: {cause}")]
    CannotFly {
        /// The mission's name.
        mission: String,
        /// The scheduler's reason (the channel and why).
        cause: ScheduleError,
    },
}

/// Loads the vehicle profile `profile` (or the file's default) from `vehicle_file`.
///
/// # Errors
/// [`SetupError::Vehicle`].
pub fn load_vehicle(vehicle_file: &Path, profile: Option<&str>) -> Result<VehicleParams, SetupError> {
    Ok(ccdrl_sitl::params::load_profile(vehicle_file, profile)?)
}

/// Loads and validates a mission.
///
/// # Errors
/// [`SetupError::Mission`].
pub fn load_mission(file: &Path, params: &VehicleParams) -> Result<Mission, SetupError> {
    Mission::load(file, params).map_err(|cause| SetupError::Mission { file: file.to_path_buf(), cause })
}

/// The arm plan the pilot follows ([`crate::autopilot::scheduler::plan_arms`]).
///
/// # Errors
/// A scheduled mission that cannot be flown (names the mission, the channel and why).
pub fn plan_arms(mission: &Mission, params: &VehicleParams) -> Result<ArmPlan, SetupError> {
    crate::autopilot::scheduler::plan_arms(mission, params).map_err(|cause| cannot_fly(mission, cause))
}

/// The scheduler's full output for a scheduled mission, `None` for other arm plans.
///
/// # Errors
/// As [`plan_arms`].
pub fn schedule(mission: &Mission, params: &VehicleParams) -> Result<Option<Schedule>, SetupError> {
    crate::autopilot::scheduler::schedule(mission, params).map_err(|cause| cannot_fly(mission, cause))
}

fn cannot_fly(mission: &Mission, cause: ScheduleError) -> SetupError {
    SetupError::CannotFly { mission: mission.name.clone(), cause }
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
