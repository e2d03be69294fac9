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

/// The MAVLink severity of a pure core's [`ccdrl_sitl::node::Severity`] (the vehicle node's
/// and the companion autopilot's STATUSTEXTs).
pub fn mav_severity(s: ccdrl_sitl::node::Severity) -> MavSeverity {
    use ccdrl_sitl::node::Severity;
    match s {
        Severity::Info => MavSeverity::MAV_SEVERITY_INFO,
        Severity::Notice => MavSeverity::MAV_SEVERITY_NOTICE,
        Severity::Warning => MavSeverity::MAV_SEVERITY_WARNING,
        Severity::Critical => MavSeverity::MAV_SEVERITY_CRITICAL,
    }
}

/// STATUSTEXT (text cut to the 50 characters the message holds).
pub fn statustext(severity: MavSeverity, text: &str) -> MavMessage {
    let mut end = text.len().min(50);
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    MavMessage::STATUSTEXT(STATUSTEXT_DATA { severity, text: text[..end].into() })
}

/// The sensor bits of a vehicle's SYS_STATUS.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleSensors {
    /// `onboard_control_sensors_present`.
    pub present: MavSysStatusSensor,
    /// `onboard_control_sensors_enabled`.
    pub enabled: MavSysStatusSensor,
    /// `onboard_control_sensors_health`.
    pub health: MavSysStatusSensor,
}

/// The companion's SYS_STATUS: `errors_comm` (saturating at 65535), `load_permille` (`load`,
/// 0-1000 ‰ of the main loop's time busy) and `drop_rate_centi_percent` (`drop_rate_comm`,
/// 0-10000 c% of the received packets dropped), each capped at its field's range; its control
/// bits present and enabled, and healthy unless a failsafe holds the commands back.
///
/// Ground stations that do not filter SYS_STATUS by component (MAVSDK's telemetry) read every
/// SYS_STATUS of the system as the system's, so the bits of the `vehicle`'s last SYS_STATUS
/// are merged in: without them its GPS and pre-arm bits would flap off once a second. The
/// companion's own control bits then carry its health (a failsafe clears them).
pub fn sys_status(
    errors_comm: u64,
    load_permille: u16,
    drop_rate_centi_percent: u16,
    healthy: bool,
    vehicle: Option<VehicleSensors>,
) -> MavMessage {
    let sensors = MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_3D_GYRO
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS;
    let own = if healthy { sensors } else { MavSysStatusSensor::empty() };
    let v = vehicle.unwrap_or(VehicleSensors {
        present: MavSysStatusSensor::empty(),
        enabled: MavSysStatusSensor::empty(),
        health: MavSysStatusSensor::empty(),
    });
    MavMessage::SYS_STATUS(SYS_STATUS_DATA {
        onboard_control_sensors_present: sensors | v.present,
        onboard_control_sensors_enabled: sensors | v.enabled,
        onboard_control_sensors_health: own | (v.health - sensors),
        load: load_permille.min(1000),
        voltage_battery: u16::MAX,
        current_battery: -1,
        drop_rate_comm: drop_rate_centi_percent.min(10_000),
        errors_comm: errors_comm.min(u16::MAX as u64) as u16,
        battery_remaining: -1,
        ..Default::default()
    })
}

/// COMMAND_LONG `command` with parameters 1..=7 `p` to component `to` (system, component),
/// confirmation 0.
pub fn command_long(command: MavCmd, to: (u8, u8), p: [f32; 7]) -> MavMessage {
    MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1: p[0],
        param2: p[1],
        param3: p[2],
        param4: p[3],
        param5: p[4],
        param6: p[5],
        param7: p[6],
        command,
        target_system: to.0,
        target_component: to.1,
        confirmation: 0,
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

/// A COMMAND_ACK payload addressed to `to` (the MAVLink 2 target extension fields), so that
/// routers deliver it only there.
pub fn command_ack_to(command: u16, result: MavResult, to: (u8, u8)) -> [u8; 10] {
    let c = command.to_le_bytes();
    [c[0], c[1], result as u8, 0, 0, 0, 0, 0, to.0, to.1]
}

/// COMMAND_ACK's message id and CRC_EXTRA, for [`command_ack_payload`].
pub fn command_ack_id() -> (u32, u8) {
    (77, <MavMessage as mavlink::Message>::extra_crc(77))
}

/// AUTOPILOT_VERSION: MAVLink 2, C-cast parameters, COMMAND_INT not claimed (the companion's).
pub fn autopilot_version(uid: u64) -> MavMessage {
    autopilot_version_with(
        uid,
        MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MAVLINK2
            | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST,
    )
}

/// The vehicle's capabilities: MAVLink 2, the mission protocol with integer items for missions,
/// the geofence and rally points, COMMAND_INT, C-cast parameters.
pub fn vehicle_capabilities() -> MavProtocolCapability {
    use MavProtocolCapability as C;
    C::MAV_PROTOCOL_CAPABILITY_MAVLINK2
        | C::MAV_PROTOCOL_CAPABILITY_MISSION_INT
        | C::MAV_PROTOCOL_CAPABILITY_COMMAND_INT
        | C::MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
        | C::MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
        | C::MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST
}

/// AUTOPILOT_VERSION claiming `capabilities`.
pub fn autopilot_version_with(uid: u64, capabilities: MavProtocolCapability) -> MavMessage {
    let v = env!("CARGO_PKG_VERSION").split('.').map(|x| x.parse::<u32>().unwrap_or(0)).collect::<Vec<_>>();
    let sw = (v.first().copied().unwrap_or(0) << 24)
        | (v.get(1).copied().unwrap_or(0) << 16)
        | (v.get(2).copied().unwrap_or(0) << 8)
        | 255; // FIRMWARE_VERSION_TYPE_OFFICIAL
    MavMessage::AUTOPILOT_VERSION(AUTOPILOT_VERSION_DATA {
        capabilities,
        uid,
        flight_sw_version: sw,
        ..Default::default()
    })
}

/// MAVLink FTP opcodes and errors used by [`ftp_nak`].
pub mod ftp {
    /// OpenFileRO.
    pub const OPEN_FILE_RO: u8 = 4;
    /// NAK.
    pub const NAK: u8 = 129;
    /// File not found.
    pub const ERR_FILE_NOT_FOUND: u8 = 10;
    /// Unknown command.
    pub const ERR_UNKNOWN_COMMAND: u8 = 7;
}

/// The NAK to a MAVLink FTP request (FILE_TRANSFER_PROTOCOL payload `request`) from `to`: this
/// component has no file system, so a client (MAVProxy fetching `@PARAM/param.pck`) falls back
/// to the parameter protocol at once instead of timing out.
pub fn ftp_nak(to: (u8, u8), request: &[u8]) -> MavMessage {
    let mut req = [0u8; 12];
    req[..request.len().min(12)].copy_from_slice(&request[..request.len().min(12)]);
    let seq = u16::from_le_bytes([req[0], req[1]]).wrapping_add(1).to_le_bytes();
    let error = if req[3] == ftp::OPEN_FILE_RO { ftp::ERR_FILE_NOT_FOUND } else { ftp::ERR_UNKNOWN_COMMAND };
    let mut payload = [0u8; 251];
    // seq, session, opcode, size, req_opcode, burst_complete, padding, offset (u32), data.
    payload[..13].copy_from_slice(&[seq[0], seq[1], req[2], ftp::NAK, 1, req[3], 0, 0, 0, 0, 0, 0, error]);
    MavMessage::FILE_TRANSFER_PROTOCOL(FILE_TRANSFER_PROTOCOL_DATA {
        target_network: 0,
        target_system: to.0,
        target_component: to.1,
        payload,
    })
}

/// The text of a STATUSTEXT.
pub fn text_of(m: &STATUSTEXT_DATA) -> String {
    let b: &[u8] = &m.text[..];
    let n = b.iter().position(|&c| c == 0).unwrap_or(b.len());
    String::from_utf8_lossy(&b[..n]).into_owned()
}
