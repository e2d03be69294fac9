//! `geometric`: geometric tracking control on SE(3) with integral terms (Lee, Leok and
//! McClamroch 2010; Goodarzi, Lee and Lee 2015) for the morphing quadrotor at the 0.1 s control
//! interval, the second classical family of issue 19 beside `cascade`.
//!
//! Per tick: the demanded force f_d = m (a_d - k_x e_x - k_v e_v - k_i e_i + g e3) / eta (Lee
//! et al. 2010 Sec. III with Goodarzi et al.'s position integral), shared with the cascade
//! ([`crate::cascade::position::ForceLoop`]: three ZOH poles per axis, the clamped integral with
//! conditional integration, the tilt limit and the thrust clip, the hover-thrust estimate eta);
//! the desired attitude R_d = [b2d x b3d, b2d, b3d] with b3d along f_d and b2d normal to b3d and
//! the heading (Lee et al.; [`crate::cascade::attitude::thrust_attitude`] builds exactly that);
//! Omega_d from the reference's jerk; the thrust f = f_d . R e3; the moment on SO(3) with the
//! attitude integral ([`so3`]) on the inertia the measured arms give; the geometry-aware mixer
//! with the cascade's desaturation ([`crate::cascade::desaturate`]); the attitude integral is
//! frozen on the axes the desaturation cut. `geometric:noff` drops the acceleration and the
//! Omega_d feedforward (the error state of eq. 6 and the arms only).
pub mod gains;
pub mod so3;

use crate::cascade::position::{AxisGains, ForceLoop};
use crate::cascade::{attitude, desaturate, CascadeGains};
use crate::controller::{Controller, Measurement};
use crate::mass::{hub_inertia, mass_props};
use crate::mixer::Mixer;
use crate::params::VehicleParams;
use crate::trajectory::RefPoint;
pub use gains::GeometricGains;
use nalgebra::{Matrix3, Vector3};
use so3::AttitudeLoop;

/// Geometric tracking control on SE(3) with integral terms (see the module docs).
#[derive(Debug, Clone)]
pub struct Geometric {
    params: VehicleParams,
    j_hub: Matrix3<f64>,
    feedforward: bool,
    outer: ForceLoop,
    att: AttitudeLoop,
    /// Desired heading, rad (ENU; 0 = body x along East): Lee et al.'s b1c.
    pub yaw: f64,
}

impl Geometric {
    /// The controller for `params` with `gains`; `feedforward` false is `geometric:noff`.
    pub fn new(params: VehicleParams, gains: GeometricGains, feedforward: bool) -> Self {
        let (t, g) = (params.control_dt, gains);
        let ht = CascadeGains { ht_slew: g.ht_slew, ..CascadeGains::default() }.thrust_scale(t);
        let thrust = (g.thrust_min, g.thrust_max);
        let (kp, kd, ki) = crate::cascade::gains::zoh3_gains(g.att_poles, t);
        Geometric {
            j_hub: hub_inertia(&params),
            outer: ForceLoop::new(g.xy_poles, g.z_poles, t, ht, g.max_tilt, thrust, g.i_limit),
            att: AttitudeLoop { k: AxisGains { kp, kd, ki }, integral: Vector3::zeros(), i_limit: g.att_i_limit },
            params,
            feedforward,
            yaw: 0.0,
        }
    }

    /// The translational loop (the position integral and the thrust-effectiveness estimate).
    pub fn outer(&self) -> &ForceLoop {
        &self.outer
    }

    /// The attitude loop (gains and integral).
    pub fn attitude(&self) -> &AttitudeLoop {
        &self.att
    }
}

impl Controller for Geometric {
    fn name(&self) -> String {
        if self.feedforward { "geometric" } else { "geometric:noff" }.into()
    }

    fn reset(&mut self) {
        self.outer.reset();
        self.att.integral = Vector3::zeros();
    }

    fn update(&mut self, m: &Measurement, r: &RefPoint) -> [f64; 4] {
        if !m.state.is_finite() {
            return [f64::NAN; 4]; // a fault: the caller withholds it and reports
        }
        let (p, s) = (self.params, &m.state);
        let a_ff = if self.feedforward { r.a } else { Vector3::zeros() };
        let f = self.outer.force(&p, s, r, &a_ff);
        let qd = attitude::thrust_attitude(&f, self.yaw);
        let wd = if self.feedforward { attitude::rate_feedforward(&qd, &f, &(r.j * p.mass)) } else { Vector3::zeros() };
        let (rot, rot_d) = (s.q.to_rotation_matrix(), qd.to_rotation_matrix());
        let (e_r, e_w) = so3::errors(&rot, &rot_d, &s.w, &wd);
        let props = mass_props(&p, &self.j_hub, &m.arms);
        let tau = so3::moment(&props.inertia, &self.att.alpha(&e_r, &e_w), &s.w, &rot, &rot_d, &wd);
        let thrust = f.dot(&(s.q * Vector3::z())).max(0.0);
        let out = desaturate::mix(&Mixer::new(&p, &props), p.k_f, p.n_max, thrust, &tau);
        let (rp_cut, yaw_cut) = (out.rp_scale < 1.0, out.yaw_scale < 1.0);
        self.att.integrate(&e_r, p.control_dt, [rp_cut, rp_cut, yaw_cut]);
        self.outer.record(&p, s, &out.speeds);
        out.speeds
    }
}
