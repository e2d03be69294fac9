//! The cascade's translational loop: per world axis a PID with three discrete poles under
//! zero-order hold ([`super::gains::zoh3_gains`]), its integral clamped and integrated only
//! while the tilt limit or the thrust clip does not cut the axis's demand toward its error
//! (conditional integration; PX4 `PositionControl::_velocityControl` freezes the vertical
//! integral the same way and back-calculates the horizontal one), then the tilt limit and the
//! thrust clip (PX4 `PositionControl::_accelerationControl`, `ControlMath::limitTilt`).
use crate::hover_thrust::ThrustScale;
use crate::params::VehicleParams;
use crate::state::State;
use crate::trajectory::RefPoint;
use nalgebra::Vector3;

/// The three PID gains of one axis (kp 1/s^2, kd 1/s, ki 1/s^3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisGains {
    pub kp: f64,
    pub kd: f64,
    pub ki: f64,
}

/// The limits the translational demand meets (m/s^2, the vertical as specific thrust a_z + g)
/// and the loop's constants.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Gravity, m/s^2.
    pub g: f64,
    /// Control interval, s.
    pub dt: f64,
    /// Largest tilt of the demanded specific force from the vertical, rad.
    pub max_tilt: f64,
    /// Bounds on the vertical specific force a_z + g, m/s^2.
    pub vert_min: f64,
    pub vert_max: f64,
    /// Bound on each axis's integral term, m/s^2.
    pub i_limit: f64,
}

impl Limits {
    /// The limits for vehicle `p` with thrust effectiveness `eta`: tilt `max_tilt` (rad), the
    /// collective within [`thrust_min`, `thrust_max`] of the largest (4 k_f n_max^2, times eta),
    /// each integral term within `i_limit` (m/s^2).
    pub fn new(p: &VehicleParams, eta: f64, max_tilt: f64, thrust: (f64, f64), i_limit: f64) -> Self {
        let f_cap = 4.0 * p.k_f * p.n_max * p.n_max * eta / p.mass; // specific force at full thrust
        Limits {
            g: p.gravity,
            dt: p.control_dt,
            max_tilt,
            vert_min: thrust.0 * f_cap,
            vert_max: thrust.1 * f_cap,
            i_limit,
        }
    }
}

/// The translational PID's memory: the integral of the position error per axis, m s.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Translation {
    /// Integral of the position error, m s (the term is ki times this).
    pub integral: Vector3<f64>,
    /// Which axes were frozen at the last tick (saturated toward their error).
    pub frozen: [bool; 3],
}

impl Translation {
    /// The demanded acceleration (world, m/s^2, gravity not included) for position error `e_p`,
    /// velocity error `e_v` and feedforward `a_ff`, after the tilt limit and the thrust clip;
    /// then the integral steps by `dt` e_p on each axis the limits did not cut toward its error.
    pub fn demand(
        &mut self,
        gains: &[AxisGains; 3],
        lim: &Limits,
        e_p: &Vector3<f64>,
        e_v: &Vector3<f64>,
        a_ff: &Vector3<f64>,
    ) -> Vector3<f64> {
        let (g, dt) = (lim.g, lim.dt);
        let raw = Vector3::from_fn(|i, _| {
            let k = gains[i];
            a_ff[i] + k.kp * e_p[i] + k.kd * e_v[i] + k.ki * self.integral[i]
        });
        let vert = (raw.z + g).clamp(lim.vert_min, lim.vert_max);
        let mut acc = Vector3::new(raw.x, raw.y, vert - g);
        let max_h = vert * lim.max_tilt.tan();
        let h = raw.xy().norm();
        if h > max_h {
            acc.x = raw.x * max_h / h;
            acc.y = raw.y * max_h / h;
        }
        for i in 0..3 {
            // Cut toward the error: the limit took demand away in the direction the error asks for.
            let cut = (raw[i] - acc[i]).abs() > 1e-12 && (raw[i] - acc[i]) * e_p[i] > 0.0;
            self.frozen[i] = cut;
            if !cut {
                let k = gains[i].ki.max(1e-12);
                let s_lim = lim.i_limit / k;
                self.integral[i] = (self.integral[i] + e_p[i] * dt).clamp(-s_lim, s_lim);
            }
        }
        acc
    }
}

/// The translational half `cascade` and `geometric` share: the thrust-effectiveness estimate, the
/// per-axis PID with its limits and conditional integration, and the demanded force
/// f = m (a + g e3) / eta (world, N, on the nominal profile).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceLoop {
    /// The per-axis PID gains (x, y, z).
    pub axes: [AxisGains; 3],
    /// The PID's memory.
    pub trans: Translation,
    /// The thrust-effectiveness estimate.
    pub ht: ThrustScale,
    /// Largest tilt (rad), the collective's bounds as fractions of the largest, the integral
    /// term's bound (m/s^2): see [`Limits::new`].
    pub max_tilt: f64,
    pub thrust: (f64, f64),
    pub i_limit: f64,
}

impl ForceLoop {
    /// The loop with the horizontal and vertical PIDs' poles placed at `xy_poles` and `z_poles`
    /// under ZOH at interval `dt` ([`super::gains::zoh3_gains`]); the other fields as documented.
    pub fn new(
        xy_poles: [f64; 3],
        z_poles: [f64; 3],
        dt: f64,
        ht: ThrustScale,
        max_tilt: f64,
        thrust: (f64, f64),
        i_limit: f64,
    ) -> Self {
        let axis = |z: [f64; 3]| {
            let (kp, kd, ki) = super::gains::zoh3_gains(z, dt);
            AxisGains { kp, kd, ki }
        };
        let xy = axis(xy_poles);
        ForceLoop { axes: [xy, xy, axis(z_poles)], trans: Translation::default(), ht, max_tilt, thrust, i_limit }
    }

    /// Forgets the integral and the estimate (at take-off).
    pub fn reset(&mut self) {
        self.trans = Translation::default();
        self.ht.reset();
    }

    /// The demanded force (world, N) toward `r` from state `s` after the estimator's step; `a_ff`
    /// is the acceleration feedforward (the reference's, or zero).
    pub fn force(&mut self, p: &VehicleParams, s: &State, r: &RefPoint, a_ff: &Vector3<f64>) -> Vector3<f64> {
        self.ht.estimate(p, s.v.z, (s.q * Vector3::z()).z);
        let eta = self.ht.eta;
        let lim = Limits::new(p, eta, self.max_tilt, self.thrust, self.i_limit);
        let acc = self.trans.demand(&self.axes, &lim, &(r.p - s.p), &(r.v - s.v), a_ff);
        (acc + Vector3::new(0.0, 0.0, p.gravity)) * (p.mass / eta)
    }

    /// Records the rotor speeds flown this tick from state `s` (for the estimator).
    pub fn record(&mut self, p: &VehicleParams, s: &State, speeds: &[f64; 4]) {
        self.ht.record(p, s.v.z, (s.q * Vector3::z()).z, speeds);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gains() -> [AxisGains; 3] {
        [AxisGains { kp: 4.0, kd: 3.0, ki: 1.0 }; 3]
    }

    const LIM: Limits = Limits { g: 9.81, dt: 0.1, max_tilt: 0.3, vert_min: 1.0, vert_max: 20.0, i_limit: 3.0 };

    /// Anti-windup under saturation: a 10 m step in x drives the horizontal demand into the tilt
    /// limit; the x integral must not grow while it does. Broken by dropping the `cut` test
    /// (integrate always): the integral winds to its clamp and the assertion fails.
    #[test]
    fn the_integral_holds_while_the_tilt_limit_cuts_the_demand() {
        let mut t = Translation::default();
        let e_p = Vector3::new(10.0, 0.0, 0.0);
        for _ in 0..100 {
            let a = t.demand(&gains(), &LIM, &e_p, &Vector3::zeros(), &Vector3::zeros());
            assert!((a.x - 9.81 * 0.3f64.tan()).abs() < 1e-9, "saturated at the tilt limit: {a}");
        }
        assert_eq!(t.integral.x, 0.0, "frozen while saturated");
        assert!(t.frozen[0]);
        // Unsaturated, a small error integrates.
        let e_p = Vector3::new(0.1, 0.0, 0.0);
        t.demand(&gains(), &LIM, &e_p, &Vector3::zeros(), &Vector3::zeros());
        assert!((t.integral.x - 0.01).abs() < 1e-12 && !t.frozen[0]);
    }

    /// The thrust clip freezes the vertical axis; the clamp bounds the integral term.
    /// Broken by removing the clamp: the term exceeds i_limit.
    #[test]
    fn the_vertical_integral_freezes_at_the_thrust_clip_and_the_term_is_clamped() {
        let mut t = Translation::default();
        let up = Vector3::new(0.0, 0.0, 50.0);
        t.demand(&gains(), &LIM, &up, &Vector3::zeros(), &Vector3::zeros());
        assert!(t.frozen[2] && t.integral.z == 0.0);
        let small = Vector3::new(0.0, 0.0, 1.0);
        for _ in 0..1000 {
            t.demand(&gains(), &LIM, &small, &Vector3::zeros(), &Vector3::zeros());
        }
        assert!((gains()[2].ki * t.integral.z - LIM.i_limit).abs() < 1e-12, "{}", t.integral.z);
    }
}
