//! The attitude half of geometric tracking control on SE(3): the errors on SO(3) and the moment
//! of Lee, Leok and McClamroch 2010 ("Geometric tracking control of a quadrotor UAV on SE(3)",
//! CDC 2010, Sec. III: the error function Psi, the errors e_R and e_Omega, the moment M), with
//! the attitude integral of Goodarzi, Lee and Lee 2015 ("Geometric adaptive tracking control of
//! a quadrotor UAV on SE(3) for agile maneuvers", ASME JDSMC 137(9), Sec. 3: e_I, clamped).
//!
//! Frames as in the rest of the crate (world ENU, body FLU, thrust along +b3), so Lee's thrust
//! -f R e3 and gravity +m g e3 (NED) read +f R e3 and -m g e3 here; the error formulas on SO(3)
//! are frame-free.
use crate::cascade::position::AxisGains;
use nalgebra::{Matrix3, Rotation3, Vector3};

/// The vee map of a skew matrix: (S)^vee = s with S = s^ (the mean of the two copies of each
/// entry, so a nearly skew matrix gives its skew part's vector).
fn vee(s: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(s[(2, 1)] - s[(1, 2)], s[(0, 2)] - s[(2, 0)], s[(1, 0)] - s[(0, 1)]) * 0.5
}

/// Lee et al.'s attitude error function Psi(R, R_d) = 1/2 tr(I - R_d^T R), in [0, 2]; 0 at
/// R = R_d, 1 - cos(theta) for a rotation angle theta between them.
pub fn psi(r: &Rotation3<f64>, rd: &Rotation3<f64>) -> f64 {
    0.5 * (3.0 - (rd.matrix().transpose() * r.matrix()).trace())
}

/// Lee et al.'s errors: e_R = 1/2 (R_d^T R - R^T R_d)^vee (sin theta times the axis: theta for
/// small errors) and e_Omega = Omega - R^T R_d Omega_d (body rates `w`, desired `wd` in R_d's
/// frame), both in the body frame.
pub fn errors(
    r: &Rotation3<f64>,
    rd: &Rotation3<f64>,
    w: &Vector3<f64>,
    wd: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let (r, rd) = (r.matrix(), rd.matrix());
    let e_r = vee(&(rd.transpose() * r - r.transpose() * rd)) * 0.5;
    let e_w = w - r.transpose() * rd * wd;
    (e_r, e_w)
}

/// The attitude loop: gains per unit inertia and the clamped integral of e_R.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttitudeLoop {
    /// k_R (1/s^2), k_Omega (1/s) and k_I (1/s^3) per unit inertia, placed as three ZOH poles
    /// ([`crate::cascade::gains::zoh3_gains`]) on the linearised loop theta'' = alpha.
    pub k: AxisGains,
    /// e_I = integral of e_R, rad s, each axis within `i_limit / k_I`.
    pub integral: Vector3<f64>,
    /// Bound on each axis's integral term k_I e_I, rad/s^2.
    pub i_limit: f64,
}

impl AttitudeLoop {
    /// The demanded angular acceleration -(k_R e_R + k_Omega e_Omega + k_I e_I), rad/s^2.
    pub fn alpha(&self, e_r: &Vector3<f64>, e_w: &Vector3<f64>) -> Vector3<f64> {
        -(e_r * self.k.kp + e_w * self.k.kd + self.integral * self.k.ki)
    }

    /// Steps the integral by `dt` e_R on every axis not `frozen` (the mixer cut that axis's
    /// torque: conditional integration as the cascade's position loop), then clamps it.
    /// Goodarzi et al. integrate e_Omega + c2 e_R; the integral of e_Omega is the attitude error
    /// itself, which k_R already weighs, so the pure integral of e_R is kept here and its pole
    /// placed with the other two.
    pub fn integrate(&mut self, e_r: &Vector3<f64>, dt: f64, frozen: [bool; 3]) {
        let s_lim = self.i_limit / self.k.ki.max(1e-12);
        for i in 0..3 {
            if !frozen[i] {
                self.integral[i] = (self.integral[i] + e_r[i] * dt).clamp(-s_lim, s_lim);
            }
        }
    }
}

/// Lee et al.'s moment for the demanded angular acceleration `alpha`:
/// M = J alpha + Omega x J Omega - J (Omega^ R^T R_d Omega_d - R^T R_d Omega_d'), with
/// Omega_d' = 0 (the reference gives the jerk, not the snap).
pub fn moment(
    j: &Matrix3<f64>,
    alpha: &Vector3<f64>,
    w: &Vector3<f64>,
    r: &Rotation3<f64>,
    rd: &Rotation3<f64>,
    wd: &Vector3<f64>,
) -> Vector3<f64> {
    let wd_body = r.matrix().transpose() * rd.matrix() * wd;
    j * alpha + w.cross(&(j * w)) - j * w.cross(&wd_body)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// e_R is sin(theta) about the rotation's axis and Psi is 1 - cos(theta). Broken by swapping
    /// the two products in e_R (the sign flips).
    #[test]
    fn the_errors_are_the_rotation_between_the_attitudes() {
        let rd = Rotation3::from_euler_angles(0.1, -0.2, 0.3);
        let axis = Vector3::new(1.0, 2.0, -0.5).normalize();
        let th = 0.4;
        let r = rd * Rotation3::from_scaled_axis(axis * th);
        let (e_r, e_w) = errors(&r, &rd, &Vector3::zeros(), &Vector3::zeros());
        assert!((e_r - axis * th.sin()).norm() < 1e-12, "{e_r}");
        assert!((psi(&r, &rd) - (1.0 - th.cos())).abs() < 1e-12);
        assert_eq!(e_w, Vector3::zeros());
    }
}
