//! Builders for the housekeeping messages both components send: HEARTBEAT, SYS_STATUS,
//! STATUSTEXT, COMMAND_ACK and AUTOPILOT_VERSION.
use mavlink::dialects::common::*;

/// HEARTBEAT custom_mode bit of the bundled SITL: its flight is over (landed, crashed, or the
/// end of a lockstep run); the companion stops commanding.
pub const FLIGHT_OVER: u32 = 0x10;

/// HEARTBEAT of the vehicle (MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_GENERIC) or of the companion
/// (MAV_TYPE_ONBOARD_CONTROLLER, MAV_AUTOPILOT_INVALID).
pub fn heartbeat(vehicle: bool, armed: bool, status: MavState, custom_mode: u32) -> MavMessage {
    let mut base = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED;
    if armed {
        base |= MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
    }
    if vehicle {
        base |= MavModeFlag::MAV_MODE_FLAG_HIL_ENABLED;
    }
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode,
        mavtype: if vehicle { MavType::MAV_TYPE_QUADROTOR } else { MavType::MAV_TYPE_ONBOARD_CONTROLLER },
        autopilot: if vehicle { MavAutopilot::MAV_AUTOPILOT_GENERIC } else { MavAutopilot::MAV_AUTOPILOT_INVALID },
        base_mode: base,
        system_status: status,
        mavlink_version: 3,
    })
}

/// STATUSTEXT (text cut to the 50 characters the message holds).
pub fn statustext(severity: MavSeverity, text: &str) -> MavMessage {
    let mut end = text.len().min(50);
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    MavMessage::STATUSTEXT(STATUSTEXT_DATA { severity, text: text[..end].into() })
}

/// SYS_STATUS with the communication error counter (saturating) and CPU load in permille.
pub fn sys_status(errors_comm: u64, drop_rate_permille: u16, healthy: bool) -> MavMessage {
    let sensors = MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_3D_GYRO
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS;
    MavMessage::SYS_STATUS(SYS_STATUS_DATA {
        onboard_control_sensors_present: sensors,
        onboard_control_sensors_enabled: sensors,
        onboard_control_sensors_health: if healthy { sensors } else { MavSysStatusSensor::empty() },
        load: 0,
        voltage_battery: u16::MAX,
        current_battery: -1,
        drop_rate_comm: drop_rate_permille.min(10_000),
        errors_comm: errors_comm.min(u16::MAX as u64) as u16,
        battery_remaining: -1,
        ..Default::default()
    })
}

/// COMMAND_ACK.
pub fn command_ack(command: MavCmd, result: MavResult) -> MavMessage {
    MavMessage::COMMAND_ACK(COMMAND_ACK_DATA { command, result })
}

/// The COMMAND_ACK payload for a raw command id (one the dialect may not know).
pub fn command_ack_payload(command: u16, result: MavResult) -> [u8; 3] {
    let c = command.to_le_bytes();
    [c[0], c[1], result as u8]
}

/// COMMAND_ACK's message id and CRC_EXTRA, for [`command_ack_payload`].
pub fn command_ack_id() -> (u32, u8) {
    (77, <MavMessage as mavlink::Message>::extra_crc(77))
}

/// AUTOPILOT_VERSION: MAVLink 2, C-cast parameters, COMMAND_INT not claimed.
pub fn autopilot_version(uid: u64) -> MavMessage {
    let v = env!("CARGO_PKG_VERSION").split('.').map(|x| x.parse::<u32>().unwrap_or(0)).collect::<Vec<_>>();
    let sw = (v.first().copied().unwrap_or(0) << 24)
        | (v.get(1).copied().unwrap_or(0) << 16)
        | (v.get(2).copied().unwrap_or(0) << 8)
        | 255; // FIRMWARE_VERSION_TYPE_OFFICIAL
    MavMessage::AUTOPILOT_VERSION(AUTOPILOT_VERSION_DATA {
        capabilities: MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MAVLINK2
            | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST,
        uid,
        flight_sw_version: sw,
        ..Default::default()
    })
}

/// The text of a STATUSTEXT.
pub fn text_of(m: &STATUSTEXT_DATA) -> String {
    let b: &[u8] = &m.text[..];
    let n = b.iter().position(|&c| c == 0).unwrap_or(b.len());
    String::from_utf8_lossy(&b[..n]).into_owned()
}
