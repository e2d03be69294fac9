//! The geometry-aware mixer ([`crate::mixer::Mixer`]) with PX4-style desaturation: roll and
//! pitch before collective before yaw (PX4 `ControlAllocationSequentialDesaturation`, airmode
//! off): the collective shifts to fit the roll/pitch torques, the roll/pitch torques shrink only
//! if no collective fits them, and the yaw torque gets what room is left.
use crate::mixer::Mixer;
use nalgebra::Vector3;

/// What the desaturation did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mixed {
    /// Rotor speeds, rad/s, each in [0, n_max].
    pub speeds: [f64; 4],
    /// The collective thrust flown, N (the demand, shifted if roll/pitch needed the room).
    pub collective: f64,
    /// The fractions of the roll/pitch and of the yaw torque flown (1 = all).
    pub rp_scale: f64,
    pub yaw_scale: f64,
}

/// Rotor speeds for collective thrust `t` (N) and body torque `tau` (N m) with rotor thrusts kept
/// in [0, f_max] (f_max = k_f n_max^2).
pub fn mix(mixer: &Mixer, k_f: f64, n_max: f64, t: f64, tau: &Vector3<f64>) -> Mixed {
    let f_max = k_f * n_max * n_max;
    let ct = mixer.thrusts(1.0, &Vector3::zeros());
    let rp = mixer.thrusts(0.0, &Vector3::new(tau.x, tau.y, 0.0));
    let yw = mixer.thrusts(0.0, &Vector3::new(0.0, 0.0, tau.z));
    // The collectives that keep every rotor in range with the roll/pitch torques scaled by s
    // (ct_i > 0 for every arm set: each rotor carries a share of the collective).
    let window = |s: f64| {
        let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
        for i in 0..4 {
            let c = ct[i].max(1e-9);
            lo = lo.max(-s * rp[i] / c);
            hi = hi.min((f_max - s * rp[i]) / c);
        }
        (lo, hi)
    };
    let mut s = 1.0;
    if window(1.0).0 > window(1.0).1 {
        let (mut a, mut b) = (0.0, 1.0);
        for _ in 0..30 {
            let mid = 0.5 * (a + b);
            let (lo, hi) = window(mid);
            if lo <= hi {
                a = mid;
            } else {
                b = mid;
            }
        }
        s = a;
    }
    let (lo, hi) = window(s);
    let collective = t.clamp(lo, hi.max(lo));
    let f: [f64; 4] = std::array::from_fn(|i| collective * ct[i] + s * rp[i]);
    let mut ys = 1.0f64;
    for i in 0..4 {
        if yw[i] > 1e-12 {
            ys = ys.min(((f_max - f[i]) / yw[i]).max(0.0));
        } else if yw[i] < -1e-12 {
            ys = ys.min((-f[i] / yw[i]).max(0.0));
        }
    }
    let speeds = std::array::from_fn(|i| ((f[i] + ys * yw[i]).max(0.0) / k_f).sqrt().min(n_max));
    Mixed { speeds, collective, rp_scale: s, yaw_scale: ys }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mass::{hub_inertia, mass_props};
    use crate::params::VehicleParams;

    fn mixer() -> (VehicleParams, Mixer) {
        let p = VehicleParams::paper();
        let props = mass_props(&p, &hub_inertia(&p), &[0.25, 0.15, 0.2, 0.15]);
        (p, Mixer::new(&p, &props))
    }

    /// Unsaturated, the desaturating mixer is the plain one. Broken by scaling yaw always.
    #[test]
    fn inside_the_limits_it_is_the_plain_mixer() {
        let (p, m) = mixer();
        let tau = Vector3::new(0.05, -0.03, 0.02);
        let a = mix(&m, p.k_f, p.n_max, 17.0, &tau);
        let b = m.speeds(17.0, &tau);
        for i in 0..4 {
            assert!((a.speeds[i] - b[i]).abs() < 1e-9);
        }
        assert_eq!((a.rp_scale, a.yaw_scale, a.collective), (1.0, 1.0, 17.0));
    }

    /// Near full thrust a roll torque is kept by lowering the collective, and the yaw torque is
    /// the first to give. Broken by flying the demanded collective unshifted.
    #[test]
    fn roll_and_pitch_come_before_collective_before_yaw() {
        let (p, m) = mixer();
        let t = 4.0 * p.k_f * p.n_max * p.n_max * 0.98;
        let a = mix(&m, p.k_f, p.n_max, t, &Vector3::new(2.0, 0.0, 50.0));
        assert_eq!(a.rp_scale, 1.0, "roll kept");
        assert!(a.collective < t, "collective gave");
        assert!(a.yaw_scale < 1.0, "yaw gave: {a:?}");
    }
}
