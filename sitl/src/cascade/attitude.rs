//! The cascade's attitude: the setpoint from the demanded thrust direction (PX4
//! `ControlMath::bodyzToAttitude`), the reduced-attitude-first yaw weighting of PX4
//! `AttitudeControl::update` (Brescianini, Hehn and D'Andrea 2013), and the body-rate
//! feedforward of the reference's jerk by differential flatness (Mellinger and Kumar 2011, eq. 7).
use nalgebra::{Matrix3, Quaternion, Rotation3, UnitQuaternion, Vector3};

/// The attitude whose body z is along `f` (world) and whose body x points toward yaw `psi`
/// (ENU; 0 = East) as far as the tilt allows.
pub fn thrust_attitude(f: &Vector3<f64>, psi: f64) -> UnitQuaternion<f64> {
    let b3 = f.try_normalize(1e-9).unwrap_or_else(Vector3::z);
    let c1 = Vector3::new(psi.cos(), psi.sin(), 0.0);
    let b2 = b3.cross(&c1).try_normalize(1e-9).unwrap_or_else(Vector3::y);
    let b1 = b2.cross(&b3);
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[b1, b2, b3])))
}

/// PX4's yaw weighting: first the shortest rotation that brings the thrust axis of `q` onto that
/// of `qd` (the reduced attitude), then only the fraction `yaw_w` of the remaining rotation
/// about the thrust axis, so a yaw error never costs roll/pitch authority.
pub fn weighted_setpoint(q: &UnitQuaternion<f64>, qd: &UnitQuaternion<f64>, yaw_w: f64) -> UnitQuaternion<f64> {
    let (e_z, e_zd) = (q * Vector3::z(), qd * Vector3::z());
    let Some(red) = UnitQuaternion::rotation_between(&e_z, &e_zd) else {
        return *qd; // thrust axes opposite: no reduced attitude, fly the full setpoint
    };
    let qd_red = red * q;
    let mut mix = (qd_red.inverse() * qd).into_inner();
    if mix.w < 0.0 {
        mix = -mix;
    }
    let (w, z) = (mix.w.clamp(-1.0, 1.0), mix.k.clamp(-1.0, 1.0));
    let part = Quaternion::new((yaw_w * w.acos()).cos(), 0.0, 0.0, (yaw_w * z.asin()).sin());
    qd_red * UnitQuaternion::new_normalize(part)
}

/// The attitude error of `q` against the setpoint `qd`, body frame, rad: 2 sign(w) vec(q^-1 qd).
pub fn attitude_error(q: &UnitQuaternion<f64>, qd: &UnitQuaternion<f64>) -> Vector3<f64> {
    let qe = q.inverse() * qd;
    qe.vector() * (2.0 * qe.w.signum())
}

/// The body rates (rad/s, in the setpoint's frame `qd`) that turn the thrust axis along `f` as
/// `f` changes at `f_dot` (both world; in N and N/s or any common scale): the flat output's
/// rates omega = b3 x b3', b3' = (I - b3 b3^T) f' / |f|, with no yaw rate.
pub fn rate_feedforward(qd: &UnitQuaternion<f64>, f: &Vector3<f64>, f_dot: &Vector3<f64>) -> Vector3<f64> {
    let n = f.norm();
    if n < 1e-9 {
        return Vector3::zeros();
    }
    let b3 = f / n;
    let b3_dot = (f_dot - b3 * b3.dot(f_dot)) / n;
    let w_world = b3.cross(&b3_dot);
    let w = qd.inverse() * w_world;
    Vector3::new(w.x, w.y, 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Broken by dropping the yaw fraction (w = 1): the yaw error passes in full.
    #[test]
    fn yaw_is_weighted_and_tilt_is_not() {
        let q = UnitQuaternion::identity();
        let qd = UnitQuaternion::from_euler_angles(0.2, 0.0, 1.0);
        let full = attitude_error(&q, &qd);
        let w = attitude_error(&q, &weighted_setpoint(&q, &qd, 0.4));
        let tilt = |v: &Vector3<f64>| v.xy().norm();
        assert!((tilt(&w) - 0.2).abs() < 0.05, "tilt kept: {w}");
        assert!((w.z.abs() - 0.4 * full.z.abs()).abs() < 0.05, "yaw weighted: {w} vs {full}");
    }

    /// A thrust axis turning about world y at 0.5 rad/s gives body rate q = 0.5. Broken by a
    /// sign flip in the cross product.
    #[test]
    fn the_feedforward_is_the_rate_of_the_thrust_axis() {
        let f = Vector3::new(0.0, 0.0, 10.0);
        let f_dot = Vector3::new(5.0, 0.0, 0.0); // b3' = (0.5, 0, 0): rotation about +y
        let w = rate_feedforward(&UnitQuaternion::identity(), &f, &f_dot);
        assert!((w - Vector3::new(0.0, 0.5, 0.0)).norm() < 1e-12, "{w}");
    }
}
