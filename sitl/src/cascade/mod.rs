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
use crate::hover_thrust::ThrustEffectiveness;
use crate::mass::{hub_inertia, mass_props};
use crate::mixer::Mixer;
use crate::params::VehicleParams;
use crate::pid::zoh_gains;
use crate::trajectory::RefPoint;
pub use gains::CascadeGains;
use nalgebra::{Matrix3, Vector3};
use position::{AxisGains, Limits, Translation};

/// What the cascade remembers of the last tick for the estimator.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Last {
    /// Measured vertical velocity, m/s.
    vz: f64,
    /// Vertical component of the body z axis.
    b3z: f64,
    /// Collective thrust the commanded speeds make on the nominal profile, N.
    thrust: f64,
}

/// The PX4-grade cascade (see the module docs).
#[derive(Debug, Clone)]
pub struct Cascade {
    params: VehicleParams,
    j_hub: Matrix3<f64>,
    gains: CascadeGains,
    feedforward: bool,
    axes: [AxisGains; 3],
    att: (f64, f64),
    trans: Translation,
    eff: ThrustEffectiveness,
    /// The effectiveness the thrust divides by: follows the estimate at most `ht_slew` per s.
    eta: f64,
    last: Option<Last>,
    /// Desired yaw, rad (ENU; 0 = body x along East).
    pub yaw: f64,
}

impl Cascade {
    /// The cascade for `params` with `gains`; `feedforward` false is `cascade:noff`.
    pub fn new(params: VehicleParams, gains: CascadeGains, feedforward: bool) -> Self {
        let t = params.control_dt;
        let axis = |z: [f64; 3]| {
            let (kp, kd, ki) = gains::zoh3_gains(z, t);
            AxisGains { kp, kd, ki }
        };
        let xy = axis(gains.xy_poles);
        Cascade {
            j_hub: hub_inertia(&params),
            axes: [xy, xy, axis(gains.z_poles)],
            att: zoh_gains(gains.att_pole, gains.att_pole, t),
            eff: ThrustEffectiveness::new(gains.ht_acc_sigma, gains.ht_process_sigma, gains.ht_gate, t),
            params,
            gains,
            feedforward,
            trans: Translation::default(),
            eta: 1.0,
            last: None,
            yaw: 0.0,
        }
    }

    /// The estimated thrust effectiveness (1 = the nominal profile's thrust per command).
    pub fn effectiveness(&self) -> f64 {
        self.eff.eta
    }

    /// The translational loop's memory (integral and frozen axes), for tests and logs.
    pub fn translation(&self) -> &Translation {
        &self.trans
    }

    /// Steps the estimator on the interval that just ended and moves the thrust's effectiveness.
    fn estimate(&mut self, m: &Measurement) {
        let (p, s) = (&self.params, &m.state);
        let b3z = (s.q * Vector3::z()).z;
        if let Some(l) = self.last {
            let y = (s.v.z - l.vz) / p.control_dt + p.gravity;
            self.eff.update(y, 0.5 * (b3z + l.b3z) * l.thrust / p.mass);
        }
        let step = self.gains.ht_slew * p.control_dt;
        self.eta = self.eff.eta.clamp(self.eta - step, self.eta + step).clamp(0.3, 3.0);
    }

    /// Collective thrust (N, nominal profile) and body torque (N m) for this tick.
    pub fn wrench(&mut self, m: &Measurement, r: &RefPoint) -> (f64, Vector3<f64>) {
        self.estimate(m);
        let (p, s, gn) = (self.params, &m.state, self.gains);
        let g = p.gravity;
        let f_cap = 4.0 * p.k_f * p.n_max * p.n_max * self.eta / p.mass; // specific force at full thrust
        let lim = Limits {
            g,
            dt: p.control_dt,
            max_tilt: gn.max_tilt,
            vert_min: gn.thrust_min * f_cap,
            vert_max: gn.thrust_max * f_cap,
            i_limit: gn.i_limit,
        };
        let a_ff = if self.feedforward { r.a } else { Vector3::zeros() };
        let acc = self.trans.demand(&self.axes, &lim, &(r.p - s.p), &(r.v - s.v), &a_ff);
        let f = (acc + Vector3::new(0.0, 0.0, g)) * (p.mass / self.eta);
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
        self.trans = Translation::default();
        self.eff.reset();
        self.eta = 1.0;
        self.last = None;
    }

    fn update(&mut self, m: &Measurement, r: &RefPoint) -> [f64; 4] {
        if !m.state.is_finite() {
            return [f64::NAN; 4]; // a fault: the caller withholds it and reports
        }
        let (thrust, tau) = self.wrench(m, r);
        let p = &self.params;
        let props = mass_props(p, &self.j_hub, &m.arms);
        let out = desaturate::mix(&Mixer::new(p, &props), p.k_f, p.n_max, thrust, &tau);
        let thrust = out.speeds.iter().map(|n| p.k_f * n * n).sum();
        self.last = Some(Last { vz: m.state.v.z, b3z: (m.state.q * Vector3::z()).z, thrust });
        out.speeds
    }
}
