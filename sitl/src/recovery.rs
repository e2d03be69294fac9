//! The recovery controller: attitude first, on SO(3), then altitude and position. It is the one
//! failsafe: the companion aborts to it (crash distance, divergence, controller fault, hold,
//! land) and the SITL flies it when the companion's commands stop.
//!
//! After Lee, Leok and McClamroch (2010), with two changes for recovery from any attitude at the
//! 0.1 s control interval (input held):
//! - The tilt error is the rotation vector taking the body z axis to the desired one (the
//!   logarithm on S^2), exact up to pi, not the sin-like vee error, so the correcting torque
//!   does not fade near upside down.
//! - While the tilt exceeds [`RecoveryGains::gate`], the desired axis is the vertical and the
//!   collective thrust is only what the torque needs ("attitude first"); the rotor thrusts are
//!   then shifted and scaled so the torque is met before the collective.
//!
//! The gains come from discrete pole placement for a double integrator under zero-order hold
//! (the PID's [`zoh_gains`]), so the loop is designed for the rate it runs at.
use crate::controller::{Controller, Measurement};
use crate::mass::{hub_inertia, mass_props};
use crate::mixer::Mixer;
use crate::params::VehicleParams;
use crate::pid::zoh_gains;
use crate::trajectory::RefPoint;
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// Tuning of the recovery controller. Poles are per control interval (0 < z < 1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RecoveryGains {
    /// Double pole of the attitude loop.
    pub att_pole: f64,
    /// Double pole of the yaw-rate damping (as an attitude loop with zero yaw stiffness).
    pub yaw_pole: f64,
    /// Horizontal position error -> velocity setpoint, 1/s (PX4-style cascade: the velocity
    /// setpoint is bounded, so a large excursion after an upset does not wind the loop up).
    pub pos_gain: f64,
    /// Horizontal velocity error -> acceleration, 1/s.
    pub vel_gain: f64,
    /// Largest horizontal speed setpoint, m/s.
    pub max_speed: f64,
    /// Height error -> climb-rate setpoint, 1/s.
    pub alt_gain: f64,
    /// Climb-rate error -> vertical acceleration, 1/s (stiff: it arrests the sink after an upset).
    pub climb_gain: f64,
    /// Largest climb or sink rate setpoint, m/s.
    pub max_climb: f64,
    /// Integral gain on position error, 1/s^3 (holds height under a mass error); it runs only
    /// while holding within 1 m of the target.
    pub pos_ki: f64,
    /// Bound on the integral term, m/s^2.
    pub pos_i_limit: f64,
    /// Largest commanded roll/pitch angular acceleration, rad/s^2 (bounds the differential
    /// thrust, and with it the collective the torque-first mix adds while upset).
    pub alpha_max: f64,
    /// Largest commanded tilt once level, rad.
    pub max_tilt: f64,
    /// Above this tilt only attitude is controlled, rad.
    pub gate: f64,
    /// Collective thrust while attitude comes first, in units of m g.
    pub thrust_upset: f64,
    /// Largest collective thrust, in units of m g.
    pub thrust_max: f64,
}

impl Default for RecoveryGains {
    fn default() -> Self {
        RecoveryGains {
            att_pole: 0.3,
            yaw_pole: 0.3,
            pos_gain: 1.0,
            vel_gain: 2.5,
            max_speed: 1.5,
            alt_gain: 1.5,
            climb_gain: 8.0,
            max_climb: 1.5,
            pos_ki: 0.3,
            pos_i_limit: 2.0,
            alpha_max: 80.0,
            max_tilt: 0.5,
            gate: 60f64.to_radians(),
            thrust_upset: 0.1,
            thrust_max: 5.0,
        }
    }
}

/// The recovery controller (see the module docs).
#[derive(Debug, Clone)]
pub struct Recovery {
    params: VehicleParams,
    j_hub: Matrix3<f64>,
    gains: RecoveryGains,
    att: (f64, f64),
    yaw_kd: f64,
    integral: Vector3<f64>,
    phase: Phase,
}

/// Where the recovery stands. Attitude first: upset -> leveling -> holding; back to upset only
/// when the tilt passes the gate again.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Tilt above the gate: only attitude (and what thrust the torque needs).
    Upset,
    /// Below the gate: level (body z to the vertical) and hold altitude, no horizontal demand.
    Leveling,
    /// Level (tilt < 10 deg, rates < 0.5 rad/s, MODEL.md): hold altitude and position.
    Holding,
}

impl Recovery {
    /// A recovery controller for the vehicle the controller believes in, ticking at `control_dt`.
    pub fn new(params: VehicleParams, gains: RecoveryGains) -> Self {
        let t = params.control_dt;
        Recovery {
            j_hub: hub_inertia(&params),
            att: zoh_gains(gains.att_pole, gains.att_pole, t),
            yaw_kd: zoh_gains(gains.yaw_pole, gains.yaw_pole, t).1,
            params,
            gains,
            integral: Vector3::zeros(),
            phase: Phase::Holding,
        }
    }

    /// The current phase.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    fn update_phase(&mut self, m: &Measurement) {
        let s = &m.state;
        let tilt = crate::metrics::tilt(&s.q);
        self.phase = if tilt > self.gains.gate {
            Phase::Upset
        } else if self.phase == Phase::Holding
            || (s.v.xy().norm() < 0.5 && s.w.iter().all(|w| w.abs() < crate::metrics::LEVEL_RATE))
        {
            Phase::Holding
        } else {
            Phase::Leveling
        };
    }

    /// Desired world acceleration toward `r` (position loop with a tilt limit), m/s^2.
    fn acceleration(&mut self, m: &Measurement, r: &RefPoint) -> Vector3<f64> {
        let gn = self.gains;
        let e_p = r.p - m.state.p;
        let holding = self.phase == Phase::Holding;
        if holding && e_p.norm() < 1.0 {
            let dt = self.params.control_dt;
            let lim = gn.pos_i_limit;
            self.integral = (self.integral + e_p * (gn.pos_ki * dt)).map(|x| x.clamp(-lim, lim));
        }
        // Position -> bounded velocity setpoint -> acceleration.
        let mut v_sp = Vector3::new(e_p.x * gn.pos_gain, e_p.y * gn.pos_gain, 0.0);
        if v_sp.norm() > gn.max_speed {
            v_sp *= gn.max_speed / v_sp.norm();
        }
        v_sp += Vector3::new(r.v.x, r.v.y, 0.0);
        v_sp.z = r.v.z + (e_p.z * gn.alt_gain).clamp(-gn.max_climb, gn.max_climb);
        let e_v = v_sp - m.state.v;
        let mut acc = r.a + Vector3::new(e_v.x * gn.vel_gain, e_v.y * gn.vel_gain, e_v.z * gn.climb_gain) + self.integral;
        if !holding {
            // Leveling: no position demand, only braking of the horizontal drift.
            acc.x = -m.state.v.x * gn.vel_gain;
            acc.y = -m.state.v.y * gn.vel_gain;
        }
        let g = self.params.gravity;
        let vert = (acc.z + g).clamp(0.2 * g, gn.thrust_max * g);
        let horiz = Vector3::new(acc.x, acc.y, 0.0);
        let max_h = vert * gn.max_tilt.tan();
        if horiz.norm() > max_h {
            let h = horiz * (max_h / horiz.norm());
            acc.x = h.x;
            acc.y = h.y;
        }
        acc.z = vert - g;
        acc
    }

    /// Collective thrust (N) and body torque (N m) for this tick.
    pub fn wrench(&mut self, m: &Measurement, r: &RefPoint) -> (f64, Vector3<f64>) {
        let p = self.params;
        let s = &m.state;
        let b3 = s.q * Vector3::z();
        self.update_phase(m);
        let upset = self.phase == Phase::Upset;
        let acc = self.acceleration(m, r);
        let f = (acc + Vector3::new(0.0, 0.0, p.gravity)) * p.mass;
        let b3d = if upset { Vector3::z() } else { f.normalize() };
        // Rotation vector taking b3 to b3d (world), then into the body frame.
        let c = b3.dot(&b3d).clamp(-1.0, 1.0);
        let axis = b3.cross(&b3d);
        let angle = c.acos();
        let e_world = if axis.norm() > 1e-9 {
            axis * (angle / axis.norm())
        } else if c < 0.0 {
            // Exactly upside down: any horizontal axis will do; take body x.
            (s.q * Vector3::x()) * std::f64::consts::PI
        } else {
            Vector3::zeros()
        };
        let e = s.q.inverse() * e_world;
        let (ka, kad) = self.att;
        let mut alpha = Vector3::new(
            e.x * ka - s.w.x * kad,
            e.y * ka - s.w.y * kad,
            // Yaw is free during recovery: only its rate is damped.
            -s.w.z * self.yaw_kd,
        );
        let axy = alpha.xy().norm();
        if axy > self.gains.alpha_max {
            let k = self.gains.alpha_max / axy;
            alpha.x *= k;
            alpha.y *= k;
        }
        alpha.z = alpha.z.clamp(-self.gains.alpha_max, self.gains.alpha_max);
        let props = mass_props(&p, &self.j_hub, &m.arms);
        let jw = props.inertia * s.w;
        let tau = props.inertia * alpha + s.w.cross(&jw);
        let weight = p.mass * p.gravity;
        let thrust = if self.phase == Phase::Holding {
            f.dot(&b3).max(0.2 * weight)
        } else {
            // Upset and leveling: within 30 deg of level the vertical demand along the body axis;
            // beyond, the vertical demand times cos(tilt)^2, so a tilted vehicle pushes little
            // sideways; at least what the torque needs (the mix adds the rest).
            let k = if b3.z > 30f64.to_radians().cos() { 1.0 / b3.z } else { b3.z.max(0.0).powi(2) };
            (f.z * k).max(self.gains.thrust_upset * weight)
        };
        (thrust.min(self.gains.thrust_max * weight), tau)
    }
}

/// Rotor speeds for (`thrust`, `tau`) with torque first: thrusts below zero lift all rotors by
/// the same amount (the torque is kept, the collective grows), and thrusts above the rotor limit
/// shrink the differential part around the mean (the collective is kept).
pub fn mix_torque_first(p: &VehicleParams, mixer: &Mixer, thrust: f64, tau: &Vector3<f64>) -> [f64; 4] {
    let mut f = mixer.thrusts(thrust, tau);
    let low = f.iter().copied().fold(f64::INFINITY, f64::min);
    if low < 0.0 {
        f = f.map(|x| x - low);
    }
    let t_max = p.k_f * p.n_max * p.n_max;
    let high = f.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if high > t_max {
        let mean = (f.iter().sum::<f64>() / 4.0).min(t_max);
        let spread = high - mean;
        let k = if spread > 0.0 { ((t_max - mean) / spread).clamp(0.0, 1.0) } else { 0.0 };
        f = f.map(|x| mean + (x - mean) * k);
    }
    f.map(|x| (x.max(0.0) / p.k_f).sqrt().min(p.n_max))
}

impl Controller for Recovery {
    fn name(&self) -> String {
        "recovery".into()
    }

    fn reset(&mut self) {
        self.integral = Vector3::zeros();
        self.phase = Phase::Holding;
    }

    fn update(&mut self, m: &Measurement, r: &RefPoint) -> [f64; 4] {
        if !m.state.is_finite() {
            return [f64::NAN; 4];
        }
        let (thrust, tau) = self.wrench(m, r);
        let props = mass_props(&self.params, &self.j_hub, &m.arms);
        mix_torque_first(&self.params, &Mixer::new(&self.params, &props), thrust, &tau)
    }
}
