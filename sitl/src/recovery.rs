//! The recovery controller: attitude first, on SO(3), then altitude and position. It is the one
//! failsafe: the companion aborts to it (crash distance, divergence, controller fault, hold,
//! land) and the SITL flies it when the companion's commands stop. It sees only the measurement
//! and the reference, and believes the nominal [`VehicleParams`] it was built with.
//!
//! **Phases.** [`Phase::Upset`] and [`Phase::Leveling`] control only the reduced attitude (body z
//! to the vertical; yaw is free, its rate damped) and the sink; [`Phase::Holding`] starts once the
//! vehicle is level as MODEL.md counts it (tilt < 10 deg, every rate < 0.5 rad/s) and is a
//! PX4-style cascade: position -> bounded velocity setpoint -> acceleration (velocity integral
//! within 1 m of the target, tilt limit) -> thrust vector. A tilt past [`RecoveryGains::gate`]
//! while holding starts the recovery again.
//!
//! **Attitude.** As in Lee, Leok and McClamroch (2010, geometric tracking control on SE(3)) the
//! error lives on the attitude manifold, not in Euler angles, so it is defined from any attitude;
//! the torque is tau = J alpha + w x J w (nominal inertia at the measured arms), and while holding
//! the collective is their projection f . b3 of the desired force on the body z axis. Changes for
//! recovery at the 0.1 s hold:
//! - The error is the rotation vector e taking body z to the desired axis (the logarithm on the
//!   sphere, exact up to pi), not their sin-like vee error, which fades near upside down.
//! - The law is a discrete braking curve instead of a PD. Each tick, alpha (held for T) is the
//!   one that puts the rate at the end of the hold onto w = f(|e|) e/|e| of the error predicted
//!   there. Near level f(s) = k s with k = (2/T)(1-z)/(1+z), which places the closed-loop poles
//!   of the double integrator under zero-order hold at 0 and z ([`RecoveryGains::att_pole`];
//!   [`RecoveryGains::hold_pole`] while holding, 0 = deadbeat, to brake the drift the upset left);
//!   beyond s0 = a/k^2 it is f(s) = sqrt(2 a (s - s0/2)), continuous in value and slope, with
//!   a = b alpha_max, so the vehicle can still stop, with margin 1 - b, at the largest
//!   acceleration. A saturated PD brakes on a straight line instead and creeps toward level. The
//!   end-of-hold condition has a closed form: the predicted end error is parallel to
//!   u = e - w T/2, and s + f(s) T/2 = |u|.
//! - u is not extrapolated linearly but taken as the exact error at the attitude the body reaches
//!   half-way through the hold at its current rate (mid-point rule). Near upside down the log
//!   map's axis turns quickly, and this picks the axis the body actually swings through. The
//!   body also yaws during the hold while the torque stays fixed in body axes, so the roll/pitch
//!   acceleration is turned against the mean yaw angle of the hold.
//! - Near upside down it can be quicker to keep swinging through inverted than to reverse: the
//!   error is taken the long way (2 pi - |e|) when the bang-bang time to go is shorter that way.
//!
//! **Thrust while recovering.** Torque needs collective: a roll/pitch torque tau needs at least
//! |tau|/l of thrust (l = 0.106 m lever about x or y), pushing along body z. So:
//! - Upset: the thrust axis, averaged over the hold as predicted from the rate, points below the
//!   horizon. The collective is only what the torque needs (the mix adds it; more would push down).
//! - Leveling: the axis is above the horizon. Within [`RecoveryGains::thrust_tilt`] of the
//!   vertical the collective arrests the sink (climb-rate loop up to
//!   [`RecoveryGains::thrust_max`] m g, about 6 g: the rotors give 4 k_f n_max^2 = 121 N against a
//!   weight of 17 N). Further from the vertical it gets only the torque's collective: tilted
//!   thrust pushes mostly sideways, and horizontal speed is several times costlier to remove
//!   (about g tan(max_tilt) of braking) than sink (about 5 g once upright).
//!
//! **Mixing** ([`mix_torque_first`]): the torque is met before the collective. Negative rotor
//! thrusts raise the collective, thrusts above the limit lower it, both along the mixer's
//! pure-collective direction (which keeps the torque even with asymmetric arms). Only a torque
//! that does not fit at any collective is scaled down.
//!
//! **Motor lag** ([`crate::rotor_lag`] has the derivations). The plant's rotors may lag,
//! n' = (n_cmd - n)/tau (MODEL.md "The ground, uncertainty and disturbances"), while the profile
//! the controller believes says they do not. Each tick it compares what it commanded for the last
//! hold with the rotor speeds it then measured, n_end = n_cmd + (n_start - n_cmd) exp(-T/tau),
//! and estimates tau ([`Recovery::motor_tau_estimate`]). While a lag is estimated:
//! - The law above runs on the lead state, the measurement advanced by tau with the torque and
//!   thrust of the measured rotor speeds (attitude q exp(tau w), rate w + tau alpha, p + tau v,
//!   v + tau a). It obeys the lag-free dynamics the law is built for, driven by the command
//!   itself: the torque already in the rotors counts as rate the body will have (a
//!   Smith-predictor-like correction), and the lag's own pole exp(-T/tau) is left, stable.
//! - Each rotor's command is the one that moves the lead state as an ideal rotor at the mixed
//!   speed would, from the speed it has now: exact for thrust and all three torques although
//!   thrust is k_f n^2 (a rotor pair spinning up and down at different rates would otherwise be a
//!   yaw kick). The mix keeps each rotor within what it can reach in one hold, and takes the
//!   gyroscopic term along the rate the lagging rotors give.
//! - The slow tilt pole is [`RecoveryGains::lag_att_pole`]: the lead rate now follows the law to
//!   about 1 %, and a quicker tail shortens the time a lagging, tilted thrust pushes sideways.
//! - Holding starts once both the measured and the lead state are level (the measured state
//!   trails the lead by about tau).
//!
//! Until a hold has been measured it assumes the profile's motor_tau (0 for the paper's), so on
//! ideal motors it flies exactly the lag-free controller, tick for tick.
//!
//! **Measured** on the 1,000 seeded cases of `sitl/tests/recovery_any_attitude.rs` (attitudes
//! uniform on SO(3), rates uniform in +-5 rad/s, at rest 3 m above the ground, hover reference):
//! 1000/1000 level within 2 s (median 0.38 s, p99 0.50 s), height lost median 0.15 m, p99 1.30 m
//! (worst 1.42 m), no ground contact, no crash, farthest from the start p99 4.0 m (worst 4.5 m).
//! The small-angle PID recovers 94. On plants it does not know (inertia -20 % / +25 %, body mass
//! -20 % / +20 %, k_f -15 %) it recovers 983 to 1000 of them. With a motor lag of 20 / 30 ms it
//! recovers 989 / 955 (the lag-free law gave 809 / 258); from the companion's hand-over
//! (`sitl/tests/recovery_motor_lag.rs`: tilt up to 60 deg, rates up to 6 rad/s, 1.5 m above the
//! ground) it levels and holds 200, 199 and 196 of 200 under 30, 60 and 80 ms (it gave 92, 0, 0).
//! Its limits: from the full SO(3) set a 60 / 80 ms lag still gives only 753 / 633 (the first
//! hold is flown before the lag is known, and upside down the lagging thrust costs height and
//! drift past the 5 m crash distance), and it is not built for a measurement one control step
//! late (nor was the controller it replaces).
use crate::controller::{Controller, Measurement};
use crate::mass::{hub_inertia, mass_props};
use crate::metrics::{tilt, LEVEL_RATE, LEVEL_TILT};
use crate::params::VehicleParams;
pub use crate::rotor_lag::mix_torque_first;
use crate::rotor_lag::{commands, lead, LagEstimator};
use crate::trajectory::RefPoint;
use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// The landing descent rate, m/s: the companion's Land mode and the vehicle's own failsafe
/// descent (its SIM_FS_DESC default).
pub const LAND_RATE: f64 = 0.3;

/// The reference of a descent from `from` at `rate` m/s, `t` s after it began.
pub fn descent(from: Vector3<f64>, t: f64, rate: f64) -> RefPoint {
    RefPoint::new(from - Vector3::new(0.0, 0.0, t * rate), Vector3::new(0.0, 0.0, -rate), Vector3::zeros())
}

/// Tuning of the recovery controller. Poles are per control interval (0 <= z < 1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RecoveryGains {
    /// Slow pole of the tilt loop near level while recovering (the other pole is at 0).
    pub att_pole: f64,
    /// The same while holding.
    pub hold_pole: f64,
    /// The slow pole while recovering with a motor lag estimated (see the module docs).
    pub lag_att_pole: f64,
    /// Largest commanded roll/pitch angular acceleration, rad/s^2 (two rotors at full thrust give
    /// about 170 about body x or y, 120 about a diagonal).
    pub alpha_max: f64,
    /// Fraction of `alpha_max` the braking curve plans with (the rest is margin).
    pub brake: f64,
    /// Pole of the yaw-rate damping (yaw itself is free).
    pub yaw_pole: f64,
    /// Horizontal position error -> velocity setpoint, 1/s.
    pub pos_gain: f64,
    /// Horizontal velocity error -> acceleration, 1/s.
    pub vel_gain: f64,
    /// Largest horizontal speed setpoint, m/s.
    pub max_speed: f64,
    /// Height error -> climb-rate setpoint, 1/s.
    pub alt_gain: f64,
    /// Climb-rate error -> vertical acceleration, 1/s (stiff: it arrests the sink).
    pub climb_gain: f64,
    /// Largest climb or sink rate setpoint, m/s.
    pub max_climb: f64,
    /// Integral gain on the velocity error while holding within 1 m of the target, 1/s^2.
    pub vel_ki: f64,
    /// Bound on the integral term, m/s^2.
    pub i_limit: f64,
    /// Largest commanded tilt while holding, rad.
    pub max_tilt: f64,
    /// Holding gives way to recovery above this tilt, rad.
    pub gate: f64,
    /// While recovering, the sink is arrested only within this tilt of the thrust axis, rad.
    pub thrust_tilt: f64,
    /// Smallest vertical thrust while holding, in units of m g (a lower one would command large
    /// tilts at little thrust).
    pub thrust_min: f64,
    /// Largest collective thrust, in units of m g.
    pub thrust_max: f64,
}

impl Default for RecoveryGains {
    fn default() -> Self {
        RecoveryGains {
            att_pole: 0.3,
            hold_pole: 0.0,
            lag_att_pole: 0.1,
            alpha_max: 100.0,
            brake: 0.9,
            yaw_pole: 0.2,
            pos_gain: 1.0,
            vel_gain: 2.5,
            max_speed: 1.5,
            alt_gain: 1.5,
            climb_gain: 8.0,
            max_climb: 1.5,
            vel_ki: 2.0,
            i_limit: 3.0,
            max_tilt: 1.0,
            gate: 75f64.to_radians(),
            thrust_tilt: 30f64.to_radians(),
            thrust_min: 0.7,
            thrust_max: 6.0,
        }
    }
}

/// The recovery controller (see the module docs).
#[derive(Debug, Clone)]
pub struct Recovery {
    params: VehicleParams,
    j_hub: Matrix3<f64>,
    gains: RecoveryGains,
    integral: Vector3<f64>,
    phase: Phase,
    lag: LagEstimator,
}

/// Where the recovery stands (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// The thrust axis points below the horizon over this hold: only the torque's collective.
    Upset,
    /// The thrust axis is above the horizon, not yet level: level, and arrest the sink.
    Leveling,
    /// Level (tilt < 10 deg, rates < 0.5 rad/s, MODEL.md): hold altitude and position.
    Holding,
}

impl Recovery {
    /// A recovery controller for the vehicle the controller believes in.
    pub fn new(params: VehicleParams, gains: RecoveryGains) -> Self {
        let lag = LagEstimator::new(params.motor_tau, params.control_dt);
        Recovery { j_hub: hub_inertia(&params), params, gains, integral: Vector3::zeros(), phase: Phase::Leveling, lag }
    }

    /// The motor time constant the controller assumes now, s (estimated online; 0 = ideal).
    pub fn motor_tau_estimate(&self) -> f64 {
        self.lag.tau()
    }

    /// The current phase.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// Gain of the linear part of the braking curve (1/s) and the acceleration it plans with.
    fn curve(&self) -> (f64, f64) {
        let gn = &self.gains;
        let z = match (self.phase, self.lag.tau() > 0.0) {
            (Phase::Holding, _) => gn.hold_pole,
            (_, true) => gn.lag_att_pole,
            _ => gn.att_pole,
        };
        let t = self.params.control_dt;
        (2.0 / t * (1.0 - z) / (1.0 + z), gn.brake * gn.alpha_max)
    }

    /// The rate (rad/s) at the end of the hold on the braking curve, for the error `un` (rad)
    /// predicted half-way: the s with s + f(s) T/2 = un, then f(s).
    fn end_rate(&self, un: f64) -> f64 {
        let t = self.params.control_dt;
        let (k, a) = self.curve();
        let lin = a / (k * k);
        if un <= lin * (1.0 + k * t / 2.0) {
            return k * un / (1.0 + k * t / 2.0);
        }
        // y = f(s) = sqrt(2 a (s - lin/2)): y^2 / (2a) + y T/2 + lin/2 - un = 0.
        a * (-t / 2.0 + (t * t / 4.0 + 2.0 * (un - lin / 2.0) / a).sqrt())
    }

    /// Bang-bang time to zero error at rest from error `e` with approach rate `w`, acceleration `a`.
    fn time_to_go(e: f64, w: f64, a: f64) -> f64 {
        (2.0 * (0.5 * w * w + a * e).max(0.0).sqrt() - w) / a
    }

    /// Body angular acceleration taking body z to `b3d` (world); see the module docs.
    fn attitude(&self, m: &Measurement, b3d: &Vector3<f64>) -> Vector3<f64> {
        let (s, gn, t) = (&m.state, &self.gains, self.params.control_dt);
        let alpha_z = -s.w.z * (1.0 - gn.yaw_pole) / t;
        // Attitude half-way through the hold at the current rate (yaw decelerating).
        let qm = s.q * UnitQuaternion::from_scaled_axis(s.w * (t / 2.0) + Vector3::z() * (alpha_z * t * t / 8.0));
        let b3 = qm * Vector3::z();
        let c = b3.dot(b3d).clamp(-1.0, 1.0);
        let axis = b3.cross(b3d);
        let mut e = c.acos();
        // Tilt axis in body axes (in the body xy plane); exactly upside down, the swing's axis.
        let mut a = if axis.norm() > 1e-9 {
            qm.inverse() * (axis / axis.norm())
        } else if c < 0.0 && s.w.xy().norm() > 1e-9 {
            Vector3::new(s.w.x, s.w.y, 0.0).normalize()
        } else {
            Vector3::x()
        };
        let wa = s.w.dot(&a);
        let ab = self.curve().1;
        if Self::time_to_go(2.0 * PI - e, -wa, ab) < Self::time_to_go(e, wa, ab) {
            a = -a;
            e = 2.0 * PI - e;
        }
        let w1 = a * self.end_rate(e);
        let mut alpha = (w1 - Vector3::new(s.w.x, s.w.y, 0.0)) / t;
        let axy = alpha.xy().norm();
        if axy > gn.alpha_max {
            alpha *= gn.alpha_max / axy;
        }
        // The torque is held in body axes while the body yaws: lead it by the mean yaw angle.
        let phi = s.w.z * t / 2.0 + alpha_z * t * t / 6.0;
        let xy = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -phi) * alpha;
        Vector3::new(xy.x, xy.y, alpha_z)
    }

    /// World z of body z averaged over the hold, predicted from the rate and `alpha`.
    fn mean_up(&self, m: &Measurement, alpha: &Vector3<f64>) -> f64 {
        let t = self.params.control_dt;
        let up = m.state.q.inverse() * Vector3::z();
        let n = 4;
        let z = |i: usize| {
            let h = t * i as f64 / n as f64;
            (UnitQuaternion::from_scaled_axis(-(m.state.w * h + alpha * (0.5 * h * h))) * up).z
        };
        ((1..n).map(z).sum::<f64>() + 0.5 * (z(0) + z(n))) / n as f64
    }

    /// Desired acceleration (world, m/s^2, gravity not included): the climb-rate loop, and while
    /// holding the horizontal cascade with its integral and tilt limit.
    fn acceleration(&mut self, m: &Measurement, r: &RefPoint) -> Vector3<f64> {
        let (gn, s, g) = (self.gains, &m.state, self.params.gravity);
        let e_p = r.p - s.p;
        let mut v_sp = Vector3::new(e_p.x, e_p.y, 0.0) * gn.pos_gain;
        if v_sp.norm() > gn.max_speed {
            v_sp *= gn.max_speed / v_sp.norm();
        }
        v_sp += Vector3::new(r.v.x, r.v.y, 0.0);
        v_sp.z = r.v.z + (e_p.z * gn.alt_gain).clamp(-gn.max_climb, gn.max_climb);
        let e_v = v_sp - s.v;
        if self.phase != Phase::Holding {
            return Vector3::new(0.0, 0.0, (e_v.z * gn.climb_gain).clamp(-g, (gn.thrust_max - 1.0) * g));
        }
        if e_p.norm() < 1.0 {
            let lim = gn.i_limit;
            self.integral = (self.integral + e_v * (gn.vel_ki * self.params.control_dt)).map(|x| x.clamp(-lim, lim));
        }
        let mut acc =
            r.a + Vector3::new(e_v.x * gn.vel_gain, e_v.y * gn.vel_gain, e_v.z * gn.climb_gain) + self.integral;
        let vert = (acc.z + g).clamp(gn.thrust_min * g, gn.thrust_max * g);
        let max_h = vert * gn.max_tilt.tan();
        if acc.xy().norm() > max_h {
            let h = acc.xy() * (max_h / acc.xy().norm());
            acc.x = h.x;
            acc.y = h.y;
        }
        acc.z = vert - g;
        acc
    }

    /// Collective thrust (N) and body torque (N m) for this tick, from the measurement `measured`
    /// (with a motor lag: in lag-free terms, from the lead state; see the module docs).
    pub fn wrench(&mut self, measured: &Measurement, r: &RefPoint) -> (f64, Vector3<f64>) {
        let p = self.params;
        let props = mass_props(&p, &self.j_hub, &measured.arms);
        let tau_m = self.lag.tau();
        let m = &if tau_m > 0.0 { lead(&p, &props, measured, tau_m) } else { *measured };
        let s = &m.state;
        let level = |s: &crate::state::State| tilt(&s.q) < LEVEL_TILT && s.w.iter().all(|w| w.abs() < LEVEL_RATE);
        if tilt(&s.q).max(tilt(&measured.state.q)) > self.gains.gate {
            self.phase = Phase::Upset;
        } else if level(s) && level(&measured.state) {
            self.phase = Phase::Holding;
        }
        let holding = self.phase == Phase::Holding;
        let f = (self.acceleration(m, r) + Vector3::new(0.0, 0.0, p.gravity)) * p.mass;
        let alpha = self.attitude(m, &if holding { f.normalize() } else { Vector3::z() });
        let tau = props.inertia * alpha + s.w.cross(&(props.inertia * s.w));
        let thrust = if holding {
            f.dot(&(s.q * Vector3::z())).max(0.0)
        } else {
            let up = self.mean_up(m, &alpha);
            self.phase = if up > 0.0 { Phase::Leveling } else { Phase::Upset };
            if up >= self.gains.thrust_tilt.cos() {
                f.z / up
            } else {
                0.0
            }
        };
        (thrust.min(self.gains.thrust_max * p.mass * p.gravity), tau)
    }
}

impl Controller for Recovery {
    fn name(&self) -> String {
        "recovery".into()
    }

    fn reset(&mut self) {
        self.integral = Vector3::zeros();
        self.phase = Phase::Leveling;
        self.lag.reset();
    }

    fn update(&mut self, m: &Measurement, r: &RefPoint) -> [f64; 4] {
        if !m.state.is_finite() {
            return [f64::NAN; 4];
        }
        self.lag.observe(m);
        let (thrust, tau) = self.wrench(m, r);
        let props = mass_props(&self.params, &self.j_hub, &m.arms);
        let u = commands(&self.params, &props, m, thrust, &tau, &self.lag);
        self.lag.record(m, &u);
        u
    }
}
