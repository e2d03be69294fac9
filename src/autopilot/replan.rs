//! New channels for the mission: the vehicle's geofence, which the service downloads from the
//! vehicle (MAVLINK.md "Geofence"). They are planned at once, so a fence the arm scheduler
//! cannot plan is refused with the reason while the current channels and plan stay; planned
//! ones are flown from the next mission start.
use std::path::Path;

use ccdrl_sitl::mission::{ArmPlan, Mission};
use ccdrl_sitl::node::Severity;
use ccdrl_sitl::world::Channel;
use ccdrl_sitl::VehicleParams;

use super::scheduler::{plan_arms, ScheduleError};
use super::Autopilot;

/// `mission` through `channels`, and its arm plan.
///
/// # Errors
/// A channel with a bad size, or a scheduled plan the scheduler cannot plan: a short reason
/// (it goes in a STATUSTEXT).
pub fn replan(mission: &Mission, params: &VehicleParams, channels: &[Channel]) -> Result<(Mission, ArmPlan), String> {
    let mut m = mission.clone();
    m.channels = channels.to_vec();
    m.validate(Path::new("fence"), params).map_err(|e| e.to_string())?;
    let plan = plan_arms(&m, params).map_err(|e| short_reason(&e))?;
    Ok((m, plan))
}

/// A scheduler error in a few words.
pub fn short_reason(e: &ScheduleError) -> String {
    match e {
        ScheduleError::TooNarrow { channel, width, .. } => format!("ch {channel} too narrow ({width:.2} m)"),
        ScheduleError::NoTimeToRetract { channel, .. } => format!("ch {channel}: no time to retract"),
        ScheduleError::CheckFailed { channel, .. } => format!("ch {channel}: plan check fails"),
    }
}

impl Autopilot {
    /// New channels (the vehicle's fence): planned now, flown from the next mission start.
    ///
    /// # Errors
    /// Why the arms cannot be planned through them (nothing changes).
    pub fn set_channels(&mut self, channels: Vec<Channel>) -> Result<(), String> {
        let planned = replan(&self.setup.mission, &self.setup.params, &channels)?;
        self.replanned = Some(Box::new(planned));
        Ok(())
    }

    /// At a mission start: fly the re-planned channels, if there are new ones.
    pub(super) fn apply_replanned(&mut self) {
        if let Some(b) = self.replanned.take() {
            let (m, plan) = *b;
            let n = m.channels.len();
            self.setup.mission = m;
            self.setup.plan = plan;
            self.say(Severity::Info, format!("arms re-planned for {n} fence channels"));
        }
    }
}
