//! The arm-length-dependent mass model (MODEL.md "Mass model"): CoM shift and full inertia tensor.
use crate::params::VehicleParams;
use nalgebra::{Matrix3, Vector3};

const S: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// Arm directions d_i in FLU, PX4 quad-X order: front right, rear left, front left, rear right.
pub const ARM_DIRS: [[f64; 3]; 4] = [[S, -S, 0.0], [-S, S, 0.0], [S, S, 0.0], [-S, -S, 0.0]];

/// Yaw-torque sign sigma_i of each rotor (CCW = -1, CW = +1), MODEL.md geometry table.
pub const YAW_SIGN: [f64; 4] = [-1.0, -1.0, 1.0, 1.0];

/// Mass properties at one set of arm lengths.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MassProps {
    /// CoM offset from the hub centre, body FLU, m: c = m_tip sum r_i / m.
    pub com: Vector3<f64>,
    /// Inertia about the CoM, kg m^2 (full tensor).
    pub inertia: Matrix3<f64>,
    /// Rotor positions relative to the CoM, r_i - c, m.
    pub levers: [Vector3<f64>; 4],
}

fn dir(i: usize) -> Vector3<f64> {
    Vector3::from(ARM_DIRS[i])
}

/// Point-mass inertia contribution |r|^2 I - r r^T.
fn point(r: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::identity() * r.norm_squared() - r * r.transpose()
}

/// Hub inertia J_hub: chosen so that the total equals diag(inertia_min) with all arms at l_min.
pub fn hub_inertia(p: &VehicleParams) -> Matrix3<f64> {
    let mut j = Matrix3::from_diagonal(&Vector3::from(p.inertia_min));
    for i in 0..4 {
        j -= point(&(dir(i) * p.l_min)) * p.m_tip;
    }
    j
}

/// CoM offset, inertia about the CoM and rotor levers for arm lengths `l` (MODEL.md mass model).
pub fn mass_props(p: &VehicleParams, j_hub: &Matrix3<f64>, l: &[f64; 4]) -> MassProps {
    let r: [Vector3<f64>; 4] = std::array::from_fn(|i| dir(i) * l[i]);
    let sum_r = r[0] + r[1] + r[2] + r[3];
    let com = sum_r * (p.m_tip / p.mass);
    let mut j0 = *j_hub;
    for ri in &r {
        j0 += point(ri) * p.m_tip;
    }
    let inertia = j0 - point(&com) * p.mass;
    MassProps { com, inertia, levers: std::array::from_fn(|i| r[i] - com) }
}

/// dJ/dt for arm lengths `l` moving at rates `ldot` (the J' of MODEL.md's rotational dynamics).
pub fn inertia_rate(p: &VehicleParams, l: &[f64; 4], ldot: &[f64; 4]) -> Matrix3<f64> {
    // d/dt(|r|^2 I - r r^T) = 2 (r . r') I - (r' r^T + r r'^T)
    let dpoint = |r: &Vector3<f64>, rd: &Vector3<f64>| {
        Matrix3::identity() * (2.0 * r.dot(rd)) - (rd * r.transpose() + r * rd.transpose())
    };
    let mut jd = Matrix3::zeros();
    let mut c = Vector3::zeros();
    let mut cd = Vector3::zeros();
    for i in 0..4 {
        let r = dir(i) * l[i];
        let rd = dir(i) * ldot[i];
        jd += dpoint(&r, &rd) * p.m_tip;
        c += r;
        cd += rd;
    }
    let k = p.m_tip / p.mass;
    jd - dpoint(&(c * k), &(cd * k)) * p.mass
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inertia_rate_matches_a_finite_difference() {
        let p = VehicleParams::paper();
        let jh = hub_inertia(&p);
        let l = [0.2, 0.17, 0.23, 0.16];
        let ld = [0.1, -0.1, 0.05, 0.0];
        let h = 1e-6;
        let lp: [f64; 4] = std::array::from_fn(|i| l[i] + h * ld[i]);
        let lm: [f64; 4] = std::array::from_fn(|i| l[i] - h * ld[i]);
        let fd = (mass_props(&p, &jh, &lp).inertia - mass_props(&p, &jh, &lm).inertia) / (2.0 * h);
        assert!((fd - inertia_rate(&p, &l, &ld)).abs().max() < 1e-9);
    }
}
