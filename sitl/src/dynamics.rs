//! Rigid-body dynamics with moving arm masses (MODEL.md "Dynamics") and its RK4 step.
use crate::mass::{inertia_rate, mass_props, MassProps, YAW_SIGN};
use crate::params::VehicleParams;
use crate::state::State;
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

/// Time derivative of the integrated quantities.
#[derive(Debug, Clone, Copy)]
struct Deriv {
    dp: Vector3<f64>,
    dv: Vector3<f64>,
    dq: Quaternion<f64>,
    dw: Vector3<f64>,
    dn: [f64; 4],
}

/// Where the arms are at a point inside a physics step and how fast they move.
#[derive(Debug, Clone, Copy)]
pub struct ArmMotion {
    /// Lengths at the start of the step, m.
    pub l0: [f64; 4],
    /// Setpoints (already clamped to [l_min, l_max]), m.
    pub sp: [f64; 4],
    /// Rate limit, m/s.
    pub rate: f64,
}

impl ArmMotion {
    /// Lengths and rates `s` seconds into the step: each arm moves toward its setpoint at `rate`.
    pub fn at(&self, s: f64) -> ([f64; 4], [f64; 4]) {
        let mut l = self.l0;
        let mut ld = [0.0; 4];
        for i in 0..4 {
            let gap = self.sp[i] - self.l0[i];
            let reach = self.rate * s;
            if gap == 0.0 {
                continue;
            }
            if reach <= gap.abs() * (1.0 + 1e-9) {
                // Still moving, or arriving exactly now: the rate is the left limit, so an RK4
                // step that ends at the arrival instant (see `Vehicle::substep`) sees no kink.
                l[i] = self.l0[i] + reach.min(gap.abs()).copysign(gap);
                ld[i] = self.rate.copysign(gap);
            } else {
                l[i] = self.sp[i];
            }
        }
        (l, ld)
    }

    /// True if no arm moves during this step.
    pub fn is_still(&self) -> bool {
        self.l0 == self.sp
    }
}

/// Cached mass properties for arms that are not moving (the common case on the hot path).
#[derive(Debug, Clone, Copy)]
pub struct MassCache {
    arms: [f64; 4],
    props: MassProps,
    inv: Matrix3<f64>,
}

impl MassCache {
    /// Mass properties and inverse inertia at `arms`.
    pub fn new(p: &VehicleParams, j_hub: &Matrix3<f64>, arms: &[f64; 4]) -> Self {
        let props = mass_props(p, j_hub, arms);
        let inv = props.inertia.try_inverse().unwrap_or_else(Matrix3::identity);
        MassCache { arms: *arms, props, inv }
    }

    /// The cached properties, recomputed if `arms` changed.
    pub fn get(&mut self, p: &VehicleParams, j_hub: &Matrix3<f64>, arms: &[f64; 4]) -> (&MassProps, &Matrix3<f64>) {
        if self.arms != *arms {
            *self = MassCache::new(p, j_hub, arms);
        }
        (&self.props, &self.inv)
    }
}

/// The vehicle's integrated state for one RK4 step: rigid body plus actual rotor speeds.
#[derive(Debug, Clone, Copy)]
pub struct Integrand {
    pub state: State,
    pub rotors: [f64; 4],
}

/// Collective thrust (N) and body torque (N m) of rotor speeds `n` with levers `props` (MODEL.md
/// "Dynamics"): T_i = k_f n_i^2, tau = sum (r_i - c) x (0, 0, T_i) + (0, 0, sum sigma_i k_m n_i^2).
/// THE rotor wrench: the plant's derivative and the controllers' lead state use it.
pub fn rotor_wrench(p: &VehicleParams, props: &MassProps, n: &[f64; 4]) -> (f64, Vector3<f64>) {
    let mut t_sum = 0.0;
    let mut tau = Vector3::zeros();
    for i in 0..4 {
        let n2 = n[i] * n[i];
        let t = p.k_f * n2;
        t_sum += t;
        tau.x += props.levers[i].y * t;
        tau.y -= props.levers[i].x * t;
        tau.z += YAW_SIGN[i] * p.k_m * n2;
    }
    (t_sum, tau)
}

#[allow(clippy::too_many_arguments)]
fn deriv(
    p: &VehicleParams,
    x: &State,
    n: &[f64; 4],
    n_cmd: &[f64; 4],
    props: &MassProps,
    j_inv: &Matrix3<f64>,
    jdot: Option<&Matrix3<f64>>,
    fixed_wrench: Option<(f64, Vector3<f64>)>,
    f_ext: &Vector3<f64>,
) -> Deriv {
    let (t_sum, tau) = fixed_wrench.unwrap_or_else(|| rotor_wrench(p, props, n));
    let w = x.w;
    let jw = props.inertia * w;
    let mut rhs = tau - w.cross(&jw);
    if let Some(jd) = jdot {
        rhs -= jd * w;
    }
    // m p'' = R [0, 0, sum T]^T - m g e_z + F_wind (MODEL.md "Wind": a world-frame force on the CoM)
    let body_z = x.q * Vector3::z();
    let dv = body_z * (t_sum / p.mass) - Vector3::new(0.0, 0.0, p.gravity) + f_ext / p.mass;
    let dq = x.q.quaternion() * Quaternion::from_parts(0.0, w) * 0.5;
    let dn = if p.motor_tau > 0.0 { std::array::from_fn(|i| (n_cmd[i] - n[i]) / p.motor_tau) } else { [0.0; 4] };
    Deriv { dp: x.v, dv, dq, dw: j_inv * rhs, dn }
}

fn add(x: &Integrand, d: &Deriv, h: f64) -> Integrand {
    let q = x.state.q.quaternion() + d.dq * h;
    Integrand {
        state: State {
            p: x.state.p + d.dp * h,
            v: x.state.v + d.dv * h,
            // Intermediate RK4 stages use the unnormalised sum; only the step's end is renormalised.
            q: UnitQuaternion::new_unchecked(q),
            w: x.state.w + d.dw * h,
        },
        rotors: std::array::from_fn(|i| x.rotors[i] + d.dn[i] * h),
    }
}

/// One classical RK4 step of length `h` with rotor command `n_cmd` held and arms moving as `arms`.
/// With an ideal motor (`motor_tau == 0`) the rotor speeds equal the command.
#[allow(clippy::too_many_arguments)]
pub fn rk4_step(
    p: &VehicleParams,
    j_hub: &Matrix3<f64>,
    cache: &mut MassCache,
    x: &Integrand,
    n_cmd: &[f64; 4],
    arms: &ArmMotion,
    f_ext: &Vector3<f64>,
    h: f64,
) -> Integrand {
    let mut x0 = *x;
    if p.motor_tau <= 0.0 {
        x0.rotors = *n_cmd;
    }
    let still = arms.is_still();
    if still {
        cache.get(p, j_hub, &arms.l0);
    }
    let cache = &*cache;
    // With fixed arms and ideal motors the wrench is constant over the step: compute it once.
    let fixed = (still && p.motor_tau <= 0.0).then(|| rotor_wrench(p, &cache.props, n_cmd));
    let d = |xs: &Integrand, s: f64| -> Deriv {
        if still {
            deriv(p, &xs.state, &xs.rotors, n_cmd, &cache.props, &cache.inv, None, fixed, f_ext)
        } else {
            let (l, ld) = arms.at(s);
            let mc = MassCache::new(p, j_hub, &l);
            let jd = inertia_rate(p, &l, &ld);
            deriv(p, &xs.state, &xs.rotors, n_cmd, &mc.props, &mc.inv, Some(&jd), None, f_ext)
        }
    };
    let k1 = d(&x0, 0.0);
    let k2 = d(&add(&x0, &k1, h / 2.0), h / 2.0);
    let k3 = d(&add(&x0, &k2, h / 2.0), h / 2.0);
    let k4 = d(&add(&x0, &k3, h), h);
    let c = h / 6.0;
    let q = x0.state.q.quaternion() + (k1.dq + (k2.dq + k3.dq) * 2.0 + k4.dq) * c;
    Integrand {
        state: State {
            p: x0.state.p + (k1.dp + (k2.dp + k3.dp) * 2.0 + k4.dp) * c,
            v: x0.state.v + (k1.dv + (k2.dv + k3.dv) * 2.0 + k4.dv) * c,
            q: UnitQuaternion::from_quaternion(q),
            w: x0.state.w + (k1.dw + (k2.dw + k3.dw) * 2.0 + k4.dw) * c,
        },
        rotors: std::array::from_fn(|i| x0.rotors[i] + (k1.dn[i] + 2.0 * (k2.dn[i] + k3.dn[i]) + k4.dn[i]) * c),
    }
}
