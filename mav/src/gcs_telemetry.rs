//! The messages a ground station draws a vehicle from (MAVLINK.md "What real ground stations
//! need"), built from the vehicle's [`WireState`] in its local frame and the frame's geodetic
//! [`Origin`]: ATTITUDE, GLOBAL_POSITION_INT, GPS_RAW_INT (3D fix), VFR_HUD, HOME_POSITION,
//! EXTENDED_SYS_STATE and the vehicle's SYS_STATUS. Time stamps are the vehicle's boot clock
//! ([`crate::streams::BootClock`]).
use ccdrl_sitl::wire::WireState;
use mavlink::dialects::common::*;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use crate::geo::{e7, Origin};

fn quat(w: &WireState) -> UnitQuaternion<f64> {
    let q = Quaternion::new(w.q_ned[0] as f64, w.q_ned[1] as f64, w.q_ned[2] as f64, w.q_ned[3] as f64);
    if q.norm().is_finite() && q.norm() > 1e-6 {
        UnitQuaternion::from_quaternion(q)
    } else {
        UnitQuaternion::identity()
    }
}

/// World NED velocity, m/s.
fn vel_ned(w: &WireState) -> Vector3<f64> {
    quat(w) * Vector3::new(w.vel_frd[0] as f64, w.vel_frd[1] as f64, w.vel_frd[2] as f64)
}

/// Heading 0..360 degrees (0 north, clockwise).
fn heading_deg(w: &WireState) -> f64 {
    quat(w).euler_angles().2.to_degrees().rem_euclid(360.0)
}

fn ms(boot_us: u64) -> u32 {
    (boot_us / 1000) as u32
}

/// A wire state `f` of the way from `a` to `b` (telemetry between two control steps).
pub fn lerp(a: &WireState, b: &WireState, f: f64) -> WireState {
    let f = f.clamp(0.0, 1.0) as f32;
    let mix = |x: f32, y: f32| x + (y - x) * f;
    let mut out = *b;
    for i in 0..3 {
        out.pos_ned[i] = mix(a.pos_ned[i], b.pos_ned[i]);
        out.vel_frd[i] = mix(a.vel_frd[i], b.vel_frd[i]);
        out.rates_frd[i] = mix(a.rates_frd[i], b.rates_frd[i]);
    }
    // nlerp on the shorter arc.
    let dot: f32 = (0..4).map(|i| a.q_ned[i] * b.q_ned[i]).sum();
    let s = if dot < 0.0 { -1.0 } else { 1.0 };
    let q: [f32; 4] = std::array::from_fn(|i| mix(s * a.q_ned[i], b.q_ned[i]));
    let n = q.iter().map(|x| x * x).sum::<f32>().sqrt();
    if n.is_finite() && n > 1e-6 {
        out.q_ned = q.map(|x| x / n);
    }
    for i in 0..4 {
        out.rotors[i] = mix(a.rotors[i], b.rotors[i]);
        out.arms[i] = mix(a.arms[i], b.arms[i]);
    }
    out
}

/// ATTITUDE (Euler angles FRD -> NED, body rates).
pub fn attitude(w: &WireState, boot_us: u64) -> MavMessage {
    let (roll, pitch, yaw) = quat(w).euler_angles();
    MavMessage::ATTITUDE(ATTITUDE_DATA {
        time_boot_ms: ms(boot_us),
        roll: roll as f32,
        pitch: pitch as f32,
        yaw: yaw as f32,
        rollspeed: w.rates_frd[0],
        pitchspeed: w.rates_frd[1],
        yawspeed: w.rates_frd[2],
    })
}

fn cm_s(v: f64) -> i16 {
    (v * 100.0).round().clamp(i16::MIN as f64, i16::MAX as f64) as i16
}

/// GLOBAL_POSITION_INT: lat/lon of the local position, altitude AMSL and above home (mm), NED
/// velocity (cm/s), heading (cdeg).
pub fn global_position(w: &WireState, o: &Origin, boot_us: u64) -> MavMessage {
    let (lat, lon) = o.to_global_e7(w.pos_ned[0] as f64, w.pos_ned[1] as f64);
    let up = -(w.pos_ned[2] as f64);
    let v = vel_ned(w);
    MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
        time_boot_ms: ms(boot_us),
        lat,
        lon,
        alt: ((o.home().alt + up) * 1000.0).round() as i32,
        relative_alt: (up * 1000.0).round() as i32,
        vx: cm_s(v.x),
        vy: cm_s(v.y),
        vz: cm_s(v.z),
        hdg: ((heading_deg(w) * 100.0).round() as u16) % 36000,
    })
}

/// GPS_RAW_INT: a 3D fix at the true position (the SITL's GPS is perfect; HDOP 0.5).
pub fn gps_raw(w: &WireState, o: &Origin, boot_us: u64) -> MavMessage {
    let (lat, lon) = o.to_global_e7(w.pos_ned[0] as f64, w.pos_ned[1] as f64);
    let v = vel_ned(w);
    let speed = v.x.hypot(v.y);
    let cog = if speed > 0.05 { (v.y.atan2(v.x).to_degrees().rem_euclid(360.0) * 100.0) as u16 % 36000 } else { 0 };
    MavMessage::GPS_RAW_INT(GPS_RAW_INT_DATA {
        time_usec: boot_us,
        lat,
        lon,
        alt: ((o.home().alt - w.pos_ned[2] as f64) * 1000.0).round() as i32,
        eph: 50,
        epv: 80,
        vel: (speed * 100.0).round().min(u16::MAX as f64 - 1.0) as u16,
        cog,
        fix_type: GpsFixType::GPS_FIX_TYPE_3D_FIX,
        satellites_visible: 12,
    })
}

/// VFR_HUD: ground speed (also as airspeed: the SITL has no airspeed sensor), AMSL altitude,
/// climb rate, heading and throttle (mean rotor speed over `n_max`, %).
pub fn vfr_hud(w: &WireState, o: &Origin, n_max: f64) -> MavMessage {
    let v = vel_ned(w);
    let speed = v.x.hypot(v.y) as f32;
    let mean = w.rotors.iter().map(|&x| x as f64).sum::<f64>() / 4.0;
    MavMessage::VFR_HUD(VFR_HUD_DATA {
        airspeed: speed,
        groundspeed: speed,
        alt: (o.home().alt - w.pos_ned[2] as f64) as f32,
        climb: -v.z as f32,
        heading: heading_deg(w).round() as i16 % 360,
        throttle: (mean / n_max * 100.0).round().clamp(0.0, 100.0) as u16,
    })
}

/// The message of the ground-station set with id `id` (see [`crate::streams::VEHICLE_GCS_SET`])
/// for state `w` at boot time `boot_us`, for a healthy vehicle in the air.
pub fn by_id(id: u32, w: &WireState, o: &Origin, boot_us: u64, n_max: f64) -> MavMessage {
    use crate::streams::id as ids;
    match id {
        ids::ATTITUDE => attitude(w, boot_us),
        ids::GLOBAL_POSITION_INT => global_position(w, o, boot_us),
        ids::VFR_HUD => vfr_hud(w, o, n_max),
        ids::GPS_RAW_INT => gps_raw(w, o, boot_us),
        ids::SYS_STATUS => vehicle_sys_status(0, false),
        ids::HOME_POSITION => home_position(o),
        _ => extended_sys_state(MavLandedState::MAV_LANDED_STATE_IN_AIR),
    }
}

/// HOME_POSITION: home is the local frame's origin.
pub fn home_position(o: &Origin) -> MavMessage {
    let h = o.home();
    MavMessage::HOME_POSITION(HOME_POSITION_DATA {
        latitude: e7(h.lat),
        longitude: e7(h.lon),
        altitude: (h.alt * 1000.0).round() as i32,
        q: [1.0, 0.0, 0.0, 0.0],
        ..Default::default()
    })
}

/// The home a HOME_POSITION names, shifted by its local x, y, z to the frame's origin.
pub fn origin_of_home(h: &HOME_POSITION_DATA) -> Origin {
    let at = Origin::new(ccdrl_sitl::mission::Home {
        lat: h.latitude as f64 * 1e-7,
        lon: h.longitude as f64 * 1e-7,
        alt: h.altitude as f64 * 1e-3,
    });
    let (lat, lon) = at.to_global(-(h.x as f64), -(h.y as f64));
    Origin::new(ccdrl_sitl::mission::Home { lat, lon, alt: h.altitude as f64 * 1e-3 + h.z as f64 })
}

/// EXTENDED_SYS_STATE (a multicopter: no VTOL state).
pub fn extended_sys_state(landed: MavLandedState) -> MavMessage {
    MavMessage::EXTENDED_SYS_STATE(EXTENDED_SYS_STATE_DATA {
        vtol_state: MavVtolState::MAV_VTOL_STATE_UNDEFINED,
        landed_state: landed,
    })
}

/// The sensors and controllers the simulated vehicle has: gyro, accelerometer, magnetometer,
/// barometer and GPS (simulated, perfect), the attitude estimate, rate / attitude / yaw /
/// altitude / position control, motor outputs and the pre-arm check. (Not the geofence bit:
/// MAVSDK's health then reports no global position.)
pub fn vehicle_sensors() -> MavSysStatusSensor {
    use MavSysStatusSensor as S;
    S::MAV_SYS_STATUS_SENSOR_3D_GYRO
        | S::MAV_SYS_STATUS_SENSOR_3D_ACCEL
        | S::MAV_SYS_STATUS_SENSOR_3D_MAG
        | S::MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
        | S::MAV_SYS_STATUS_SENSOR_GPS
        | S::MAV_SYS_STATUS_AHRS
        | S::MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
        | S::MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
        | S::MAV_SYS_STATUS_SENSOR_YAW_POSITION
        | S::MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
        | S::MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
        | S::MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
        | S::MAV_SYS_STATUS_PREARM_CHECK
}

/// The vehicle's SYS_STATUS: every sensor present and enabled, all healthy unless the vehicle
/// crashed (then only the sensors are); `errors_comm` saturating; no battery model.
pub fn vehicle_sys_status(errors_comm: u64, crashed: bool) -> MavMessage {
    use MavSysStatusSensor as S;
    let all = vehicle_sensors();
    let sensors = S::MAV_SYS_STATUS_SENSOR_3D_GYRO
        | S::MAV_SYS_STATUS_SENSOR_3D_ACCEL
        | S::MAV_SYS_STATUS_SENSOR_3D_MAG
        | S::MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
        | S::MAV_SYS_STATUS_SENSOR_GPS
        | S::MAV_SYS_STATUS_AHRS;
    MavMessage::SYS_STATUS(SYS_STATUS_DATA {
        onboard_control_sensors_present: all,
        onboard_control_sensors_enabled: all,
        onboard_control_sensors_health: if crashed { sensors } else { all },
        load: 0,
        voltage_battery: u16::MAX,
        current_battery: -1,
        drop_rate_comm: 0,
        errors_comm: errors_comm.min(u16::MAX as u64) as u16,
        battery_remaining: -1,
        ..Default::default()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use ccdrl_sitl::mission::Home;

    fn ws(north: f32, east: f32, down: f32) -> WireState {
        WireState {
            time_usec: 0,
            state_usec: 0,
            feedback_usec: 0,
            pos_ned: [north, east, down],
            q_ned: [1.0, 0.0, 0.0, 0.0],
            vel_frd: [1.0, 0.0, 0.0],
            rates_frd: [0.0; 3],
            rotors: [500.0; 4],
            arms: [0.15; 4],
        }
    }

    #[test]
    fn the_global_position_is_the_local_one_about_home() {
        let o = Origin::new(Home::default());
        let MavMessage::GLOBAL_POSITION_INT(g) = global_position(&ws(10.0, 0.0, -1.5), &o, 2_500_000) else { panic!() };
        assert_eq!(g.time_boot_ms, 2500);
        assert_eq!((g.relative_alt, g.alt), (1500, 489_500));
        assert!(((g.lat as f64 * 1e-7 - Home::default().lat) * 111_195.0 - 10.0).abs() < 0.01);
        assert_eq!((g.vx, g.vy, g.hdg), (100, 0, 0));
        let MavMessage::VFR_HUD(h) = vfr_hud(&ws(0.0, 0.0, 0.0), &o, 1000.0) else { panic!() };
        assert_eq!(h.throttle, 50);
    }

    #[test]
    fn a_home_position_gives_back_the_origin() {
        let o = Origin::new(Home { lat: -33.9, lon: 151.2, alt: 20.0 });
        let MavMessage::HOME_POSITION(h) = home_position(&o) else { panic!() };
        let back = origin_of_home(&h).home();
        assert!((back.lat + 33.9).abs() < 1e-7 && (back.lon - 151.2).abs() < 1e-7 && back.alt == 20.0);
    }
}
