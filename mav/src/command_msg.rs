//! The companion's rotor and arm command as it goes to the vehicle: HIL_ACTUATOR_CONTROLS
//! (MAVLINK.md), its controls from [`ccdrl_sitl::command_wire`]. (The state's messages, the other
//! direction, are [`crate::telemetry`]: one file per direction, so the state's path through the
//! companion enters each once; docs/architecture.md.)
use mavlink::dialects::common::{HilActuatorControlsFlags, MavMessage, MavModeFlag, HIL_ACTUATOR_CONTROLS_DATA};

/// HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP.
pub const FLAG_LOCKSTEP: u64 = 1;

/// HIL_ACTUATOR_CONTROLS for the interval starting at `time_usec` (controls from
/// [`ccdrl_sitl::command_wire::encode_command`]). `armed` sets MAV_MODE_FLAG_SAFETY_ARMED.
pub fn actuator_controls(time_usec: u64, controls: &[f32; 8], armed: bool, lockstep: bool) -> MavMessage {
    let mut c = [0.0f32; 16];
    c[..8].copy_from_slice(controls);
    MavMessage::HIL_ACTUATOR_CONTROLS(HIL_ACTUATOR_CONTROLS_DATA {
        time_usec,
        flags: HilActuatorControlsFlags::from_bits_truncate(if lockstep { FLAG_LOCKSTEP } else { 0 }),
        controls: c,
        mode: if armed {
            MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED | MavModeFlag::MAV_MODE_FLAG_HIL_ENABLED
        } else {
            MavModeFlag::MAV_MODE_FLAG_HIL_ENABLED
        },
    })
}
