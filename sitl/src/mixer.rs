//! Control allocation for the current geometry: rotor thrusts from collective thrust and body
//! torques, rebuilt from the arm lengths and the CoM (what PX4 does once, for a fixed frame).
use crate::mass::{MassProps, YAW_SIGN};
use crate::params::VehicleParams;
use nalgebra::{Matrix4, Vector3, Vector4};

/// The inverse of the 4x4 effectiveness matrix [sum T; tau_x; tau_y; tau_z] = A T.
#[derive(Debug, Clone, Copy)]
pub struct Mixer {
    inv: Matrix4<f64>,
    k_f: f64,
    n_max: f64,
}

impl Mixer {
    /// Builds the mixer from the lever arms r_i - c (MODEL.md: tau = sum (r_i - c) x (0,0,T_i) +
    /// (0,0,sum sigma_i k_m n_i^2), with k_m n^2 = (k_m/k_f) T).
    pub fn new(p: &VehicleParams, props: &MassProps) -> Self {
        let r = &props.levers;
        let ratio = p.k_m / p.k_f;
        let a = Matrix4::new(
            1.0,
            1.0,
            1.0,
            1.0,
            r[0].y,
            r[1].y,
            r[2].y,
            r[3].y,
            -r[0].x,
            -r[1].x,
            -r[2].x,
            -r[3].x,
            YAW_SIGN[0] * ratio,
            YAW_SIGN[1] * ratio,
            YAW_SIGN[2] * ratio,
            YAW_SIGN[3] * ratio,
        );
        // A is invertible for every arm set in the box: the quad-X levers span roll and pitch and
        // the yaw signs split the rotors two against two.
        let inv = a.try_inverse().unwrap_or_else(Matrix4::identity);
        Mixer { inv, k_f: p.k_f, n_max: p.n_max }
    }

    /// Rotor thrusts (N, unclipped) for collective thrust `t` (N) and body torque `tau` (N m).
    pub fn thrusts(&self, t: f64, tau: &Vector3<f64>) -> [f64; 4] {
        let f = self.inv * Vector4::new(t, tau.x, tau.y, tau.z);
        [f[0], f[1], f[2], f[3]]
    }

    /// Rotor speeds (rad/s) in [0, n_max] for thrust `t` and torque `tau`; negative thrusts clip to 0.
    pub fn speeds(&self, t: f64, tau: &Vector3<f64>) -> [f64; 4] {
        self.thrusts(t, tau).map(|f| (f.max(0.0) / self.k_f).sqrt().min(self.n_max))
    }
}
