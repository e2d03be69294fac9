//! The classical, geometry-aware baseline: cascaded position -> attitude -> rate control with a
//! mixer rebuilt every tick from the measured arm lengths and CoM.
//!
//! The loop runs at the control interval (0.1 s, input held), so the gains come from discrete
//! pole placement for a double integrator under zero-order hold: for poles z1, z2 and step T,
//! kd = (2 - (z1 + z2) + 1 - z1 z2) / (2T) ... solved in [`zoh_gains`].
use crate::controller::{Controller, Measurement};
use crate::mass::{hub_inertia, mass_props};
use crate::mixer::Mixer;
use crate::params::VehicleParams;
use crate::trajectory::RefPoint;
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// PD gains (kp, kd) that put the closed-loop poles of x'' = u (u held for T) at `z1`, `z2`.
/// Closed loop: trace = 2 - T kd - T^2 kp / 2, det = 1 - T kd + T^2 kp / 2.
pub fn zoh_gains(z1: f64, z2: f64, t: f64) -> (f64, f64) {
    let (tr, det) = (z1 + z2, z1 * z2);
    let tkd = (3.0 - tr - det) / 2.0;
    let t2kp = 2.0 * (det - 1.0 + tkd);
    (t2kp / (t * t), tkd / t)
}

/// Tuning of the cascaded baseline. Poles are per control interval (0 < z < 1, smaller = faster).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PidGains {
    /// Double pole of the position loop.
    pub pos_pole: f64,
    /// Integral gain on position error, 1/s^3.
    pub pos_ki: f64,
    /// Bound on the integral term, m/s^2.
    pub pos_i_limit: f64,
    /// Double pole of the attitude loop (roll, pitch, yaw).
    pub att_pole: f64,
    /// Largest commanded tilt, rad.
    pub max_tilt: f64,
}

impl Default for PidGains {
    fn default() -> Self {
        PidGains { pos_pole: 0.82, pos_ki: 0.3, pos_i_limit: 1.0, att_pole: 0.45, max_tilt: 0.6 }
    }
}

/// The geometry-aware cascaded PID (the model-based baseline).
#[derive(Debug, Clone)]
pub struct GeometricPid {
    params: VehicleParams,
    j_hub: Matrix3<f64>,
    gains: PidGains,
    pos: (f64, f64),
    att: (f64, f64),
    integral: Vector3<f64>,
    /// Desired yaw, rad (ENU; 0 = body x along East).
    pub yaw: f64,
}

impl GeometricPid {
    /// A baseline for this vehicle with `gains`.
    pub fn new(params: VehicleParams, gains: PidGains) -> Self {
        let t = params.control_dt;
        GeometricPid {
            j_hub: hub_inertia(&params),
            pos: zoh_gains(gains.pos_pole, gains.pos_pole, t),
            att: zoh_gains(gains.att_pole, gains.att_pole, t),
            params,
            gains,
            integral: Vector3::zeros(),
            yaw: 0.0,
        }
    }

    /// Collective thrust (N) and body torque (N m) for this tick.
    pub fn wrench(&mut self, m: &Measurement, r: &RefPoint) -> (f64, Vector3<f64>) {
        let p = &self.params;
        let s = &m.state;
        let dt = p.control_dt;
        let e_p = r.p - s.p;
        let e_v = r.v - s.v;
        self.integral += e_p * (self.gains.pos_ki * dt);
        let lim = self.gains.pos_i_limit;
        self.integral = self.integral.map(|x| x.clamp(-lim, lim));
        let (kp, kd) = self.pos;
        let mut acc = r.a + e_p * kp + e_v * kd + self.integral;
        // Tilt limit: keep the horizontal demand inside max_tilt of the vertical one.
        let g = p.gravity;
        let vert = (acc.z + g).max(0.2 * g);
        let horiz = Vector3::new(acc.x, acc.y, 0.0);
        let max_h = vert * self.gains.max_tilt.tan();
        if horiz.norm() > max_h {
            let h = horiz * (max_h / horiz.norm());
            acc.x = h.x;
            acc.y = h.y;
        }
        acc.z = vert - g;
        let f = (acc + Vector3::new(0.0, 0.0, g)) * p.mass;
        // Desired attitude: body z along f, body x toward the desired yaw.
        let b3 = f.normalize();
        let c1 = Vector3::new(self.yaw.cos(), self.yaw.sin(), 0.0);
        let b2 = b3.cross(&c1).normalize();
        let b1 = b2.cross(&b3);
        let rd = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[b1, b2, b3]));
        let qd = UnitQuaternion::from_rotation_matrix(&rd);
        // Attitude error in the body frame: q_e = q_d^-1 q, e = 2 sign(w) vec(q_e).
        let qe = qd.inverse() * s.q;
        let e = qe.vector() * (2.0 * qe.w.signum());
        let (ka, kad) = self.att;
        let alpha = -e * ka - s.w * kad;
        let props = mass_props(p, &self.j_hub, &m.arms);
        let jw = props.inertia * s.w;
        let tau = props.inertia * alpha + s.w.cross(&jw);
        let thrust = f.dot(&(s.q * Vector3::z()));
        (thrust.max(0.0), tau)
    }
}

impl Controller for GeometricPid {
    fn name(&self) -> String {
        "pid".into()
    }

    fn reset(&mut self) {
        self.integral = Vector3::zeros();
    }

    fn update(&mut self, m: &Measurement, r: &RefPoint) -> [f64; 4] {
        if !m.state.is_finite() {
            return [f64::NAN; 4]; // a fault: the caller withholds it and reports
        }
        let (thrust, tau) = self.wrench(m, r);
        // The mixer is rebuilt from the measured arm lengths and the CoM they imply.
        let props = mass_props(&self.params, &self.j_hub, &m.arms);
        Mixer::new(&self.params, &props).speeds(thrust, &tau)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zoh_gains_place_the_poles() {
        let t = 0.1;
        let (kp, kd) = zoh_gains(0.5, 0.5, t);
        let tr = 2.0 - t * kd - t * t * kp / 2.0;
        let det = 1.0 - t * kd + t * t * kp / 2.0;
        assert!((tr - 1.0).abs() < 1e-12 && (det - 0.25).abs() < 1e-12);
    }
}
