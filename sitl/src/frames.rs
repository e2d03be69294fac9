//! Frames and attitude conventions (MODEL.md "Frames"): world ENU, body FLU, ZYX Euler angles,
//! and the MAVROS conversion to NED / FRD used at the MAVLink boundary.
use nalgebra::{Matrix3, Quaternion, Rotation3, UnitQuaternion, Vector3};

/// ZYX Euler angles (phi roll, theta pitch, psi yaw), each wrapped to [-pi, pi], of the
/// body->world quaternion: R = Rz(psi) Ry(theta) Rx(phi) (the paper's eq. 1).
pub fn euler_zyx(q: &UnitQuaternion<f64>) -> [f64; 3] {
    let (w, x, y, z) = (q.w, q.i, q.j, q.k);
    let phi = (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y));
    let theta = (2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin();
    let psi = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
    [phi, theta, psi]
}

/// The body->world quaternion of ZYX Euler angles.
pub fn quat_from_euler(phi: f64, theta: f64, psi: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_euler_angles(phi, theta, psi)
}

/// Euler-angle rates (phi', theta', psi') = W(phi, theta) omega for body rates omega (MODEL.md).
/// Singular at theta = +-pi/2; cos(theta) is floored at 1e-6 so the result stays finite.
pub fn euler_rates(euler: &[f64; 3], w: &Vector3<f64>) -> [f64; 3] {
    let (sp, cp) = euler[0].sin_cos();
    let (st, ct) = euler[1].sin_cos();
    let ct = if ct.abs() < 1e-6 { 1e-6f64.copysign(ct) } else { ct };
    let tt = st / ct;
    [w.x + sp * tt * w.y + cp * tt * w.z, cp * w.y - sp * w.z, (sp * w.y + cp * w.z) / ct]
}

/// Wraps an angle to [-pi, pi].
pub fn wrap_pi(a: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    let r = (a + std::f64::consts::PI).rem_euclid(two_pi) - std::f64::consts::PI;
    if r == -std::f64::consts::PI && a > 0.0 {
        std::f64::consts::PI
    } else {
        r
    }
}

/// ENU -> NED for a world vector (MAVROS: x_ned = y_enu, y_ned = x_enu, z_ned = -z_enu). Its own inverse.
pub fn enu_to_ned(v: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(v.y, v.x, -v.z)
}

/// NED -> ENU for a world vector.
pub fn ned_to_enu(v: &Vector3<f64>) -> Vector3<f64> {
    enu_to_ned(v)
}

/// FLU -> FRD for a body vector (body y and z negated). Its own inverse.
pub fn flu_to_frd(v: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(v.x, -v.y, -v.z)
}

/// FRD -> FLU for a body vector.
pub fn frd_to_flu(v: &Vector3<f64>) -> Vector3<f64> {
    flu_to_frd(v)
}

fn enu_ned_rotation() -> Rotation3<f64> {
    Rotation3::from_matrix_unchecked(Matrix3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -1.0))
}

fn flu_frd_rotation() -> Rotation3<f64> {
    Rotation3::from_matrix_unchecked(Matrix3::new(1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0))
}

/// Attitude FLU->ENU to FRD->NED: q_ned = q(ENU->NED) * q_enu * q(FRD->FLU), as MAVROS does.
/// Yaw becomes pi/2 - yaw_enu; roll and pitch keep their meaning.
pub fn quat_enu_to_ned(q: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
    let a = UnitQuaternion::from_rotation_matrix(&enu_ned_rotation());
    let b = UnitQuaternion::from_rotation_matrix(&flu_frd_rotation());
    a * q * b
}

/// Attitude FRD->NED back to FLU->ENU (the inverse of [`quat_enu_to_ned`]).
pub fn quat_ned_to_enu(q: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
    quat_enu_to_ned(q)
}

/// A unit quaternion from raw (w, x, y, z), normalised; `None` if not finite or near zero norm.
pub fn quat_from_wxyz(w: f64, x: f64, y: f64, z: f64) -> Option<UnitQuaternion<f64>> {
    let q = Quaternion::new(w, x, y, z);
    let n = q.norm();
    if !n.is_finite() || n < 1e-6 {
        return None;
    }
    Some(UnitQuaternion::from_quaternion(q))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn euler_round_trips_through_the_quaternion() {
        for &(p, t, y) in &[(0.1, -0.2, 0.3), (-1.0, 0.5, 3.0), (0.0, 0.0, -2.5)] {
            let e = euler_zyx(&quat_from_euler(p, t, y));
            assert!((e[0] - p).abs() < 1e-12 && (e[1] - t).abs() < 1e-12 && (e[2] - y).abs() < 1e-12);
        }
    }

    #[test]
    fn wrap_keeps_angles_in_range() {
        assert!((wrap_pi(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12);
        assert!((wrap_pi(-0.5) + 0.5).abs() < 1e-15);
        assert!((wrap_pi(7.0) - (7.0 - std::f64::consts::TAU)).abs() < 1e-12);
    }
}
