//! `cascade`: a PX4-grade cascaded controller for the morphing quadrotor at the 0.1 s control
//! interval (PX4 `PositionControl`, `AttitudeControl` and `mc_hover_thrust_estimator` are the
//! reference; the code is written from their documented laws, not copied).
//!
//! Per tick: the thrust-effectiveness estimate ([`crate::hover_thrust`]) from the last interval's
//! vertical acceleration; the translational PID with three ZOH poles per axis and conditional
//! integration ([`position`]), feedforward of the reference's acceleration; the attitude with
//! body z along the demanded force and a tilt limit, yaw weighted as PX4, the body-rate
//! feedforward from the reference's jerk ([`attitude`]); the torque for a double-pole ZOH
//! attitude loop on the inertia the measured arms give (as `pid`); the mixer rebuilt from the
//! arms with PX4-style desaturation ([`desaturate`]). `cascade:noff` is the same without either
//! feedforward (it sees what the policies see: the error state of eq. 6).
pub mod attitude;
pub mod desaturate;
pub mod gains;
pub mod position;

use crate::controller::{Controller, Measurement};
use crate::mass::{hub_inertia, mass_props};
use crate::mixer::Mixer;
use crate::params::VehicleParams;
use crate::pid::zoh_gains;
use crate::trajectory::RefPoint;
pub use gains::CascadeGains;
use nalgebra::{Matrix3, Vector3};
use position::{ForceLoop, Translation};

/// The PX4-grade cascade (see the module docs).
#[derive(Debug, Clone)]
pub struct Cascade {
    params: VehicleParams,
    j_hub: Matrix3<f64>,
    gains: CascadeGains,
    feedforward: bool,
    att: (f64, f64),
    outer: ForceLoop,
    /// Desired yaw, rad (ENU; 0 = body x along East).
    pub yaw: f64,
}

impl Cascade {
    /// The cascade for `params` with `gains`; `feedforward` false is `cascade:noff`.
    pub fn new(params: VehicleParams, gains: CascadeGains, feedforward: bool) -> Self {
        let t = params.control_dt;
        let g = gains;
        Cascade {
            j_hub: hub_inertia(&params),
            outer: ForceLoop::new(
                g.xy_poles,
                g.z_poles,
                t,
                g.thrust_scale(t),
                g.max_tilt,
                (g.thrust_min, g.thrust_max),
                g.i_limit,
            ),
            att: zoh_gains(gains.att_pole, gains.att_pole, t),
            params,
            gains,
            feedforward,
            yaw: 0.0,
        }
    }

    /// The estimated thrust effectiveness (1 = the nominal profile's thrust per command).
    pub fn effectiveness(&self) -> f64 {
        self.outer.ht.eff.eta
    }

    /// The translational loop's memory (integral and frozen axes), for tests and logs.
    pub fn translation(&self) -> &Translation {
        &self.outer.trans
    }

    /// Collective thrust (N, nominal profile) and body torque (N m) for this tick.
    pub fn wrench(&mut self, m: &Measurement, r: &RefPoint) -> (f64, Vector3<f64>) {
        let (p, s, gn) = (self.params, &m.state, self.gains);
        let a_ff = if self.feedforward { r.a } else { Vector3::zeros() };
        let f = self.outer.force(&p, s, r, &a_ff);
        let qd = attitude::thrust_attitude(&f, self.yaw);
        let w_ff =
            if self.feedforward { attitude::rate_feedforward(&qd, &f, &(r.j * p.mass)) } else { Vector3::zeros() };
        let e = attitude::attitude_error(&s.q, &attitude::weighted_setpoint(&s.q, &qd, gn.yaw_weight));
        let (ka, kd) = self.att;
        let alpha = e * ka + (w_ff - s.w) * kd;
        let props = mass_props(&p, &self.j_hub, &m.arms);
        let tau = props.inertia * alpha + s.w.cross(&(props.inertia * s.w));
        (f.dot(&(s.q * Vector3::z())).max(0.0), tau)
    }
}

impl Controller for Cascade {
    fn name(&self) -> String {
        if self.feedforward { "cascade" } else { "cascade:noff" }.into()
    }

    fn reset(&mut self) {
        self.outer.reset();
    }

    fn update(&mut self, m: &Measurement, r: &RefPoint) -> [f64; 4] {
        if !m.state.is_finite() {
            return [f64::NAN; 4]; // a fault: the caller withholds it and reports
        }
        let (thrust, tau) = self.wrench(m, r);
        let p = &self.params;
        let props = mass_props(p, &self.j_hub, &m.arms);
        let out = desaturate::mix(&Mixer::new(p, &props), p.k_f, p.n_max, thrust, &tau);
        self.outer.record(p, &m.state, &out.speeds);
        out.speeds
    }
}
