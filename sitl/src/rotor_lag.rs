//! The rotors under motor lag as a controller sees them, the rotor side of the recovery controller
//! ([`crate::recovery`]) and of the compensation ([`crate::compensate`]): the torque-first mix, the
//! online estimate of the rotors' time constant, the lead state that gives the recovery law back
//! the lag-free plant it is built for, and the rotor commands that drive that state as asked.
//!
//! **Mixing** ([`mix_torque_first`]): rotor thrusts below their lower limit raise the collective
//! and thrusts above the upper limit lower it, along the mixer's pure-collective direction (so
//! the torque is kept); only a torque that fits at no collective is scaled down. For ideal
//! motors the limits are 0 and k_f n_max^2.
//!
//! **Motor lag.** MODEL.md ("The ground, uncertainty and disturbances") lets the plant's rotors
//! lag, n' = (n_cmd - n)/tau, while the controller keeps the nominal, lag-free profile. Over a
//! hold of length T from the measured speed n0 with command c: n(t) = c + (n0 - c) E(t) with
//! E(t) = exp(-t/tau), and e = E(T) is the decay over the hold.
//!
//! **Estimate.** The controller knows its last command and measures where the rotors started and
//! ended that hold: n_end - c = e (n_start - c) for every rotor. e is the least-squares slope over
//! the four rotors, averaged over the flight weighted by how far the rotors moved (the rotor
//! speeds are measured exactly, [`crate::sensor`]). A tick whose rotors barely moved, or
//! that a first-order response does not explain to 0.1 % (speeds that are not measured, or
//! echo the command), is skipped; a decay below exp(-10) (tau < T/10, as from the wire's f32
//! rounding) counts as none. Until a hold has been measured the profile's motor_tau is assumed.
//!
//! **Lead state.** When a wrench lags as w' = (w_cmd - w)/tau, the state advanced by tau,
//! x + tau x', obeys the lag-free dynamics driven by w_cmd: (omega + tau alpha)' = alpha +
//! (alpha_cmd - alpha) = alpha_cmd, and (theta + tau omega)' = omega + tau alpha. So the law runs
//! unchanged on q exp(tau omega), omega + tau alpha, p + tau v and v + tau a (alpha and a from
//! the measured rotor speeds): the torque already spun up in the rotors counts as rate the body
//! will have, a Smith-predictor-like correction. What is left of the lag is each rotor's own
//! decay e, a stable pole.
//!
//! **Lag-free commands.** Thrust is k_f n^2, not first order in n, so each rotor's command is the
//! c that moves the lead state exactly as an ideal rotor at the asked speed n_a would: the hold
//! mean of n^2 plus tau/T times its change over the hold equals n_a^2. With x = tau/T and the hold
//! means of E and E^2, phi1 = x (1 - e) and phi2 = x (1 - e^2)/2,
//! mean n^2 = c^2 + 2 c (n0 - c) phi1 + (n0 - c)^2 phi2, so the condition is a quadratic in c that
//! rises for c >= 0. Thrust and the three torques are linear in the n_i^2, so the lead rate
//! follows the mixed torques exactly, and the lead velocity the mixed thrust but for the body's
//! turn within the hold (this matters most for yaw: with k_m / k_f = 1.8 m a rotor pair spinning
//! up and down at different rates is a large yaw kick). What a rotor can reach from n0 (c = 0 and
//! c = n_max) bounds the mix. The wrench of rotor speeds is the plant's
//! ([`crate::dynamics::rotor_wrench`]). Ideal motors (e = 0) give back n_a = c.
//!
//! **Gyroscopic term.** The lead rate also carries omega x J omega, which the lagging torques
//! (the yaw kicks above all) change within the hold. It is integrated along the rate the
//! commands give, and the commands are mixed once more with it.
use crate::controller::Measurement;
use crate::dynamics::rotor_wrench;
pub use crate::lag_estimate::LagEstimator;
use crate::mass::MassProps;
use crate::mixer::Mixer;
use crate::params::VehicleParams;
use nalgebra::{Matrix3, UnitQuaternion, Vector3};

/// A rotor's response over one hold for decay `e` (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoldResponse {
    /// Decay over the hold, E(T).
    pub e: f64,
    /// tau / T.
    pub x: f64,
    /// Hold mean of E.
    pub phi1: f64,
    /// Hold mean of E^2.
    pub phi2: f64,
}

impl HoldResponse {
    /// The response for decay `e` (0 = ideal motors).
    pub fn new(e: f64) -> Self {
        if e <= 0.0 {
            return HoldResponse { e: 0.0, x: 0.0, phi1: 0.0, phi2: 0.0 };
        }
        let x = -1.0 / e.ln();
        HoldResponse { e, x, phi1: x * (1.0 - e), phi2: 0.5 * x * (1.0 - e * e) }
    }

    /// True for ideal motors.
    pub fn ideal(&self) -> bool {
        self.e == 0.0
    }

    /// Hold mean of n^2 for command `c` from speed `n0`.
    pub fn mean_sq(&self, n0: f64, c: f64) -> f64 {
        let d = n0 - c;
        c * c + 2.0 * c * d * self.phi1 + d * d * self.phi2
    }

    /// The lag-free equivalent of command `c` from `n0`: the squared speed of an ideal rotor that
    /// moves the lead state as far over the hold (may be negative: a fast spin-down).
    pub fn lag_free_sq(&self, n0: f64, c: f64) -> f64 {
        let n1 = c + (n0 - c) * self.e;
        self.mean_sq(n0, c) + self.x * (n1 * n1 - n0 * n0)
    }

    /// The command in [0, `n_max`] whose lag-free equivalent from `n0` is `target` (the nearest
    /// reachable one).
    pub fn command(&self, n0: f64, target: f64, n_max: f64) -> f64 {
        if self.ideal() {
            return target.max(0.0).sqrt().min(n_max);
        }
        // a c^2 + b c + c0 = 0 with a = mean (1 - E)^2 + x (1 - e)^2 > 0 and b >= 0 (E^2 <= E).
        let (e, x, n02) = (self.e, self.x, n0 * n0);
        let a = 1.0 - 2.0 * self.phi1 + self.phi2 + x * (1.0 - e) * (1.0 - e);
        let b = 2.0 * n0 * (self.phi1 - self.phi2 + x * e * (1.0 - e));
        let c0 = n02 * (self.phi2 + x * (e * e - 1.0)) - target;
        if c0 >= 0.0 {
            return 0.0;
        }
        ((-b + (b * b - 4.0 * a * c0).sqrt()) / (2.0 * a)).min(n_max)
    }
}

fn inverse(j: &Matrix3<f64>) -> Matrix3<f64> {
    j.try_inverse().unwrap_or_else(Matrix3::identity)
}

/// The measurement advanced by the motor time constant `tau` (the lead state of the module docs),
/// with the wrench of the measured rotor speeds on the vehicle `p` believes in.
pub fn lead(p: &VehicleParams, props: &MassProps, m: &Measurement, tau: f64) -> Measurement {
    let s = &m.state;
    let (thrust, torque) = rotor_wrench(p, props, &m.rotors);
    let alpha = inverse(&props.inertia) * (torque - s.w.cross(&(props.inertia * s.w)));
    let acc = s.q * Vector3::new(0.0, 0.0, thrust / p.mass) - Vector3::new(0.0, 0.0, p.gravity);
    let mut out = *m;
    out.state.p = s.p + s.v * tau;
    out.state.v = s.v + acc * tau;
    out.state.q = s.q * UnitQuaternion::from_scaled_axis(s.w * tau);
    out.state.w = s.w + alpha * tau;
    out
}

/// The gyroscopic torque omega x J omega as the lead rate feels it over the coming hold with
/// commands `u`: its hold mean plus tau/T times its change, along the rate the lagging rotors
/// give from the measurement `m` (midpoint rule, 20 steps).
pub fn gyro_over_hold(p: &VehicleParams, props: &MassProps, m: &Measurement, u: &[f64; 4], tau: f64) -> Vector3<f64> {
    let (j, jinv) = (props.inertia, inverse(&props.inertia));
    let g = |w: &Vector3<f64>| w.cross(&(j * w));
    let steps = 20;
    let dt = p.control_dt / steps as f64;
    let (mut w, mut sum) = (m.state.w, Vector3::zeros());
    for k in 0..steps {
        let e = (-(k as f64 + 0.5) * dt / tau).exp();
        let n: [f64; 4] = std::array::from_fn(|i| u[i] + (m.rotors[i] - u[i]) * e);
        let torque = rotor_wrench(p, props, &n).1;
        let wm = w + jinv * (torque - g(&w)) * (dt / 2.0);
        sum += g(&wm) * dt;
        w += jinv * (torque - g(&wm)) * dt;
    }
    (sum + (g(&w) - g(&m.state.w)) * tau) / p.control_dt
}

/// Rotor speeds for (`thrust`, `tau`) with torque first: rotor thrusts below zero raise the
/// collective and thrusts above the rotor limit lower it, along the mixer's pure-collective
/// direction (so the torque is kept); only a torque that fits at no collective is scaled down.
pub fn mix_torque_first(p: &VehicleParams, mixer: &Mixer, thrust: f64, tau: &Vector3<f64>) -> [f64; 4] {
    let t_max = p.k_f * p.n_max * p.n_max;
    mix_within(mixer, thrust, tau, &[0.0; 4], &[t_max; 4]).map(|x| (x.max(0.0) / p.k_f).sqrt().min(p.n_max))
}

/// Rotor thrusts (N) for (`thrust`, `tau`) as [`mix_torque_first`] mixes them, rotor i within
/// [`lo_f[i]`, `hi_f[i]`] (N).
fn mix_within(mixer: &Mixer, thrust: f64, tau: &Vector3<f64>, lo_f: &[f64; 4], hi_f: &[f64; 4]) -> [f64; 4] {
    let d = mixer.thrusts(1.0, &Vector3::zeros());
    let base = mixer.thrusts(thrust, &Vector3::zeros());
    let ft = mixer.thrusts(0.0, tau);
    // With the torque scaled by k: the collective shift closest to zero that fits, if any.
    let fit = |k: f64| -> Option<[f64; 4]> {
        let f: [f64; 4] = std::array::from_fn(|i| base[i] + k * ft[i]);
        let lo = (0..4).map(|i| (lo_f[i] - f[i]) / d[i]).fold(f64::NEG_INFINITY, f64::max);
        let hi = (0..4).map(|i| (hi_f[i] - f[i]) / d[i]).fold(f64::INFINITY, f64::min);
        (lo <= hi).then(|| {
            let shift = 0f64.clamp(lo, hi);
            std::array::from_fn(|i| f[i] + shift * d[i])
        })
    };
    fit(1.0).unwrap_or_else(|| {
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..30 {
            let mid = 0.5 * (lo + hi);
            if fit(mid).is_some() {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        fit(lo).unwrap_or(base)
    })
}

/// Rotor speed commands for the collective `thrust` (N) and body torque `tau` (N m): with ideal
/// motors [`mix_torque_first`]; with the lag `lag` estimates, lag-free thrusts within what each
/// rotor reaches from its measured speed, mixed once more with the gyroscopic term along the rate
/// these commands give (see the module docs).
pub fn commands(
    p: &VehicleParams,
    props: &MassProps,
    m: &Measurement,
    thrust: f64,
    tau: &Vector3<f64>,
    lag: &LagEstimator,
) -> [f64; 4] {
    let mixer = Mixer::new(p, props);
    let h = HoldResponse::new(lag.decay());
    if h.ideal() {
        return mix_torque_first(p, &mixer, thrust, tau);
    }
    let n = m.rotors;
    let lo = n.map(|n0| p.k_f * h.lag_free_sq(n0, 0.0));
    let hi = n.map(|n0| p.k_f * h.lag_free_sq(n0, p.n_max));
    let cmd = |tau: &Vector3<f64>| -> [f64; 4] {
        let f = mix_within(&mixer, thrust, tau, &lo, &hi);
        std::array::from_fn(|i| h.command(n[i], f[i] / p.k_f, p.n_max))
    };
    let w = lead(p, props, m, lag.tau()).state.w;
    let gyro = gyro_over_hold(p, props, m, &cmd(tau), lag.tau());
    cmd(&(tau - w.cross(&(props.inertia * w)) + gyro))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::state::State;

    #[test]
    fn the_hold_response_matches_a_fine_integration_and_inverts() {
        let (tau, hold) = (0.06f64, 0.1f64);
        let r = HoldResponse::new((-hold / tau).exp());
        let k = 10_000;
        for (n0, c) in [(300.0, 800.0), (900.0, 100.0), (0.0, 1000.0)] {
            let n = |t: f64| c + (n0 - c) * (-t / tau).exp();
            let mean = (0..k).map(|i| n(hold * (i as f64 + 0.5) / k as f64).powi(2)).sum::<f64>() / k as f64;
            assert!((mean / r.mean_sq(n0, c) - 1.0).abs() < 1e-6);
            let lead = mean + tau / hold * (n(hold).powi(2) - n0 * n0);
            assert!((lead - r.lag_free_sq(n0, c)).abs() < 1e-3 * n0.max(c).powi(2));
            assert!((r.command(n0, r.lag_free_sq(n0, c), 1000.0) - c).abs() < 1e-6);
        }
        assert_eq!(HoldResponse::new(0.0).command(300.0, 640_000.0, 1000.0), 800.0);
    }

    /// The lead state's claim: after one hold of lag-free commands on a lagging plant, the lead
    /// rate has moved as the asked torque moves an ideal plant's rate (to 2 % of the move; the
    /// commands of an ideal-motor mix miss by far more).
    #[test]
    fn lag_free_commands_move_the_lead_rate_as_ideal_rotors_would() {
        use crate::mass::{hub_inertia, mass_props};
        use crate::vehicle::{Command, Vehicle};
        let p = VehicleParams::paper();
        let arms = [0.15, 0.25, 0.2, 0.15];
        let props = mass_props(&p, &hub_inertia(&p), &arms);
        let jinv = inverse(&props.inertia);
        for tau in [0.03, 0.08] {
            let mut plant = p;
            plant.motor_tau = tau;
            let state = State { w: Vector3::new(3.0, -2.0, 1.5), ..State::at_rest(Vector3::zeros()) };
            let measure =
                |v: &Vehicle| Measurement { t: v.t, state: v.state, arms, rotors: v.rotors, ages: Default::default() };
            let (thrust, torque) = (25.0, Vector3::new(0.6, -0.9, 0.4));
            let miss = |lagged: bool| {
                let mut v = Vehicle::new(plant, state, arms);
                v.rotors = [250.0, 520.0, 300.0, 480.0];
                let m0 = measure(&v);
                let lag = LagEstimator::new(if lagged { tau } else { 0.0 }, p.control_dt);
                let u = commands(&p, &props, &m0, thrust, &torque, &lag);
                let w0 = lead(&p, &props, &m0, tau).state.w;
                v.step(&Command { rotors: u, arm_setpoints: arms });
                let w1 = lead(&p, &props, &measure(&v), tau).state.w;
                let ideal = w0 + jinv * (torque - w0.cross(&(props.inertia * w0))) * p.control_dt;
                ((w1 - ideal).norm(), (ideal - w0).norm())
            };
            let ((lagged, moved), (naive, _)) = (miss(true), miss(false));
            eprintln!(
                "tau {tau}: lead rate moved {moved:.2} rad/s, missed by {lagged:.4} (ideal-motor mix {naive:.3})"
            );
            assert!(lagged < 0.02 * moved && naive > 10.0 * lagged);
        }
    }

    #[test]
    fn the_estimate_ignores_rounding_and_echoes() {
        let mut est = LagEstimator::new(0.0, 0.1);
        let m = |t: f64, rotors: [f64; 4]| Measurement {
            t,
            state: State::at_rest(Vector3::zeros()),
            arms: [0.15; 4],
            rotors,
            ages: Default::default(),
        };
        est.record(&m(0.0, [400.0; 4]), &[500.0, 300.0, 450.0, 350.0]);
        // Rotors at the command to within f32 rounding: no lag.
        est.observe(&m(0.1, [500.00003, 300.00002, 450.00003, 350.00002]));
        assert_eq!(est.tau(), 0.0);
        // Rotors that never moved (speeds not measured): no evidence.
        est.record(&m(0.1, [400.0; 4]), &[500.0, 300.0, 450.0, 350.0]);
        est.observe(&m(0.2, [400.0; 4]));
        assert_eq!(est.tau(), 0.0);
    }
}
