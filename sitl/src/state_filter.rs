//! A state observer for a noisy measurement (issue 9, the sensor-noise cells of
//! `config/scenarios/robustness.toml`): the companion is told the sensor's noise (its standard
//! deviations, as an EKF is told its sensors'), predicts each tick's state on the vehicle it
//! believes in from the last estimate and the command that moved it, and corrects the prediction
//! toward the measurement by a fixed gain per quantity.
//!
//! The gain is the steady-state Kalman gain of a scalar random walk: measurement variance
//! r = sigma^2, process variance q = s^2 per control step, where s is how far the believed
//! model's one-step prediction may be off ([`ProcessNoise`]). P solves the Riccati equation
//! P^2 - qP - qr = 0 (P is the prior variance) and K = P / (P + r). An exact sensor (sigma = 0)
//! gives K = 1: the estimate is the measurement, so the filter changes nothing in a world
//! without noise.
use crate::scenario::SensorSpec;
use crate::state::State;
use nalgebra::{Matrix2, Matrix2x3, Matrix3, Matrix3x2, UnitQuaternion, Vector2, Vector3};

/// How far (1 sigma, per control step) the believed model's one-step prediction may be off.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProcessNoise {
    /// Position, m.
    pub p: f64,
    /// Velocity, m/s.
    pub v: f64,
    /// Attitude, rad.
    pub att: f64,
    /// Body rates, rad/s.
    pub w: f64,
    /// The unmodelled acceleration (mass and thrust errors, wind) as a random walk, m/s^2.
    pub a: f64,
}

impl Default for ProcessNoise {
    /// Chosen on the noise cells of `config/scenarios/robustness.toml` and those cells combined
    /// with a mass, k_f, gust, lag or latency error (README, "Sensor noise"): the unmodelled
    /// acceleration carries the plant's errors, so the rest can be small. `a` was 0.1 until the
    /// companion showed eq.-6 policies the estimate as gravity (issue 21, docs/training.md):
    /// issue 21's noise cell on 6 seeds, cc-DRL 7 contacts at 0.1 and 3 at 0.03, the tuned
    /// cascade and geometric controllers 6 -> 7 and 7 -> 6, all three rewards higher.
    fn default() -> Self {
        ProcessNoise { p: 0.0005, v: 0.005, att: 0.001, w: 0.005, a: 0.03 }
    }
}

/// The steady-state Kalman gain of a random walk with process sigma `s` seen through a sensor
/// with sigma `sigma` (see the module docs).
pub fn steady_gain(s: f64, sigma: f64) -> f64 {
    let (q, r) = (s * s, sigma * sigma);
    if r == 0.0 {
        return 1.0;
    }
    let p = 0.5 * (q + (q * q + 4.0 * q * r).sqrt());
    p / (p + r)
}

/// The steady-state Kalman gain (3 x 2) of one axis's position, velocity and unmodelled
/// acceleration, measured in position and velocity: the error state e = (p, v, a) moves by
/// F = [[1, T, T^2/2], [0, 1, T], [0, 0, 1]] with process variances `q` per step, and is
/// seen through H = [I 0] with variances `r`. The Riccati recursion is iterated to its fixed
/// point. An exact sensor (r = 0) gives K = [I; 0].
pub fn translational_gain(q: [f64; 3], r: [f64; 2], dt: f64) -> Matrix3x2<f64> {
    if r == [0.0, 0.0] {
        return Matrix3x2::new(1.0, 0.0, 0.0, 1.0, 0.0, 0.0);
    }
    let f = Matrix3::new(1.0, dt, 0.5 * dt * dt, 0.0, 1.0, dt, 0.0, 0.0, 1.0);
    let h = Matrix2x3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0);
    let qm = Matrix3::from_diagonal(&Vector3::new(q[0], q[1], q[2]));
    let rm = Matrix2::from_diagonal(&Vector2::new(r[0], r[1]));
    let mut p = qm;
    let mut k = Matrix3x2::zeros();
    for _ in 0..10_000 {
        let prior = f * p * f.transpose() + qm;
        let s = h * prior * h.transpose() + rm;
        let Some(s_inv) = s.try_inverse() else { break };
        let next_k = prior * h.transpose() * s_inv;
        p = (Matrix3::identity() - next_k * h) * prior;
        let done = (next_k - k).abs().max() < 1e-13;
        k = next_k;
        if done {
            break;
        }
    }
    k
}

/// The observer's gains: per world axis for position, velocity and the unmodelled
/// acceleration ([`translational_gain`]), and scalar ones for attitude and body rates. The
/// model's prediction (and so the last estimate) is kept by the caller, which holds the model
/// ([`crate::companion::Companion`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateFilter {
    k_trans: Matrix3x2<f64>,
    k_att: f64,
    k_w: f64,
    dt: f64,
}

impl StateFilter {
    /// Gains for the sensor `noise` and the model error `process`, at control interval `dt`.
    pub fn new(noise: &SensorSpec, process: &ProcessNoise, dt: f64) -> Self {
        let q = [process.p * process.p, process.v * process.v, process.a * process.a];
        let r = [noise.sigma_p * noise.sigma_p, noise.sigma_v * noise.sigma_v];
        StateFilter {
            k_trans: translational_gain(q, r, dt),
            k_att: steady_gain(process.att, noise.sigma_att),
            k_w: steady_gain(process.w, noise.sigma_w),
            dt,
        }
    }

    /// True for an exact sensor: the estimate is the measurement.
    pub fn is_identity(&self) -> bool {
        self.k_trans == Matrix3x2::new(1.0, 0.0, 0.0, 1.0, 0.0, 0.0) && self.k_att == 1.0 && self.k_w == 1.0
    }

    /// The estimate: the believed model's `predicted` state (plus the unmodelled acceleration
    /// `accel` over the step) moved toward the `measured` one; `accel` is updated too.
    pub fn correct(&self, measured: &State, predicted: &State, accel: &mut Vector3<f64>) -> State {
        let dt = self.dt;
        let p = predicted.p + *accel * (0.5 * dt * dt);
        let v = predicted.v + *accel * dt;
        let (yp, yv) = (measured.p - p, measured.v - v);
        let k = &self.k_trans;
        let out = State {
            p: p + yp * k[(0, 0)] + yv * k[(0, 1)],
            v: v + yp * k[(1, 0)] + yv * k[(1, 1)],
            q: predicted.q
                * UnitQuaternion::from_scaled_axis((predicted.q.inverse() * measured.q).scaled_axis() * self.k_att),
            w: predicted.w + (measured.w - predicted.w) * self.k_w,
        };
        *accel += yp * k[(2, 0)] + yv * k[(2, 1)];
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_gain_solves_the_riccati_equation_and_is_one_for_an_exact_sensor() {
        assert_eq!(steady_gain(0.01, 0.0), 1.0);
        for (s, sigma) in [(0.002, 0.01), (0.02, 0.05), (0.1, 0.02), (1e-4, 1.0)] {
            let k = steady_gain(s, sigma);
            let (q, r) = (s * s, sigma * sigma);
            // The posterior variance (1 - K) P, one step on, gives the same prior back.
            let prior = k * r / (1.0 - k);
            let next = (1.0 - k) * prior + q;
            assert!((next - prior).abs() < 1e-12 * prior.max(1e-18), "s {s}, sigma {sigma}: {prior} -> {next}");
            assert!(k > 0.0 && k < 1.0);
        }
        // More sensor noise, less trust in the sensor.
        assert!(steady_gain(0.002, 0.01) < steady_gain(0.002, 0.005));
    }

    #[test]
    fn the_translational_gain_is_the_fixed_point_of_the_kalman_recursion() {
        let dt = 0.1;
        assert_eq!(
            translational_gain([1e-6, 1e-4, 1e-2], [0.0, 0.0], dt),
            Matrix3x2::new(1.0, 0.0, 0.0, 1.0, 0.0, 0.0)
        );
        let (q, r) = ([0.0005f64.powi(2), 0.005f64.powi(2), 0.01], [0.005f64.powi(2), 0.025f64.powi(2)]);
        let k = translational_gain(q, r, dt);
        // One more step of the recursion from the posterior that K implies gives K again.
        let f = Matrix3::new(1.0, dt, 0.5 * dt * dt, 0.0, 1.0, dt, 0.0, 0.0, 1.0);
        let h = Matrix2x3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0);
        let (qm, rm) = (Matrix3::from_diagonal(&Vector3::from(q)), Matrix2::from_diagonal(&Vector2::from(r)));
        let mut p = qm;
        for _ in 0..5000 {
            let prior = f * p * f.transpose() + qm;
            let gain = prior * h.transpose() * (h * prior * h.transpose() + rm).try_inverse().unwrap();
            p = (Matrix3::identity() - gain * h) * prior;
        }
        let prior = f * p * f.transpose() + qm;
        let again = prior * h.transpose() * (h * prior * h.transpose() + rm).try_inverse().unwrap();
        assert!((again - k).abs().max() < 1e-9, "{k} vs {again}");
        // It trusts the model in position and velocity and learns an acceleration from both.
        assert!(k[(0, 0)] > 0.0 && k[(0, 0)] < 1.0 && k[(1, 1)] > 0.0 && k[(1, 1)] < 1.0);
        assert!(k[(2, 1)] > 0.0, "{k}");
    }

    #[test]
    fn an_exact_sensor_gives_the_identity_and_a_noisy_one_moves_toward_the_measurement() {
        use nalgebra::Vector3 as V;
        let exact = StateFilter::new(&SensorSpec::default(), &ProcessNoise::default(), 0.1);
        assert!(exact.is_identity());
        let noisy = SensorSpec::gaussian(0.005, 0.025, 0.005, 0.01);
        let f = StateFilter::new(&noisy, &ProcessNoise::default(), 0.1);
        assert!(!f.is_identity());
        let predicted = State::at_rest(V::zeros());
        let measured = State {
            p: V::new(0.01, 0.0, 0.0),
            v: V::new(0.0, 0.05, 0.0),
            q: UnitQuaternion::from_euler_angles(0.01, 0.0, 0.0),
            w: V::new(0.0, 0.0, 0.02),
        };
        let mut accel = V::zeros();
        let e = f.correct(&measured, &predicted, &mut accel);
        assert!(e.p.x > 0.0 && e.p.x < 0.01, "{}", e.p);
        assert!(e.v.y > 0.0 && e.v.y < 0.05, "{}", e.v);
        let roll = e.q.euler_angles().0;
        assert!(roll > 0.0 && roll < 0.01, "{roll}");
        assert!(e.w.z > 0.0 && e.w.z < 0.02, "{}", e.w);
        assert!(accel.y > 0.0, "a velocity surprise is read as an acceleration: {accel}");
        // The same measurement as predicted changes nothing.
        let mut a2 = V::zeros();
        assert_eq!(f.correct(&predicted, &predicted, &mut a2).p, predicted.p);
        assert_eq!(a2, V::zeros());
    }

    /// `correct` against the Kalman update written as matrices, per world axis: the error state
    /// (p, v, a) predicted by F with the acceleration carried, then x + K (y - H x). Every input
    /// nonzero, so no term can hide. The attitude moves k_att of the way along the geodesic to the
    /// measurement and the rates k_w of the way. An exact attitude sensor with noisy positions is
    /// no identity. Seen to fail with `yv * k[(0, 1)]` as `yv / k[(0, 1)]`, the carried `0.5 *
    /// dt * dt` as `0.5 + dt * dt`, and `is_identity`'s first `&&` as `||`.
    #[test]
    fn the_correction_is_the_kalman_update_of_each_axis_and_the_attitude_moves_along_the_geodesic() {
        use nalgebra::Vector3 as V;
        let dt = 0.1;
        let noisy = SensorSpec::gaussian(0.01, 0.05, 0.01, 0.02);
        let f = StateFilter::new(&noisy, &ProcessNoise::default(), dt);
        let predicted = State {
            p: V::new(0.3, -0.2, 1.1),
            v: V::new(0.4, 0.1, -0.3),
            q: UnitQuaternion::from_euler_angles(0.1, -0.05, 0.3),
            w: V::new(0.2, -0.1, 0.05),
        };
        let measured = State {
            p: V::new(0.32, -0.17, 1.06),
            v: V::new(0.35, 0.16, -0.22),
            q: UnitQuaternion::from_euler_angles(0.13, -0.02, 0.26),
            w: V::new(0.25, -0.16, 0.1),
        };
        let a0 = V::new(0.5, -0.8, 0.3);
        let mut accel = a0;
        let est = f.correct(&measured, &predicted, &mut accel);
        let fm = Matrix3::new(1.0, dt, 0.5 * dt * dt, 0.0, 1.0, dt, 0.0, 0.0, 1.0);
        let h = Matrix2x3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0);
        let (mut got, mut want) = ([0.0; 6], [0.0; 6]);
        for i in 0..3 {
            // The believed model's prediction already moved p and v; F adds the carried acceleration.
            let x = fm * V::new(0.0, 0.0, a0[i]) + V::new(predicted.p[i], predicted.v[i], 0.0);
            let y = nalgebra::Vector2::new(measured.p[i], measured.v[i]);
            let post = x + f.k_trans * (y - h * x);
            (want[i], want[3 + i]) = (post[0], post[1]);
            (got[i], got[3 + i]) = (est.p[i], est.v[i]);
            assert!((accel[i] - post[2]).abs() < 1e-12, "axis {i}: a {} vs {}", accel[i], post[2]);
        }
        assert!(got.iter().zip(want).all(|(g, w)| (g - w).abs() < 1e-12), "{got:?} vs {want:?}");
        let (to_meas, to_est) = (predicted.q.angle_to(&measured.q), predicted.q.angle_to(&est.q));
        assert!((to_est - f.k_att * to_meas).abs() < 1e-12, "{to_est} vs {} of {to_meas}", f.k_att);
        assert!((est.q.angle_to(&measured.q) - (1.0 - f.k_att) * to_meas).abs() < 1e-12, "on the geodesic");
        assert!((est.w - (predicted.w + (measured.w - predicted.w) * f.k_w)).amax() < 1e-15);
        assert!(f.k_att > 0.0 && f.k_att < 1.0 && f.k_w > 0.0 && f.k_w < 1.0);
        let exact_att = SensorSpec::gaussian(0.01, 0.05, 0.0, 0.0);
        assert!(!StateFilter::new(&exact_att, &ProcessNoise::default(), dt).is_identity());
    }
}
