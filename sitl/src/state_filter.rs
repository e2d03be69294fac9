//! A state observer for a noisy measurement (issue 9, the sensor-noise cells of
//! `config/scenarios/robustness.toml`): the companion is told the sensor's noise (its standard
//! deviations, as an EKF is told its sensors'), predicts each tick's state on the vehicle it
//! believes in from the last estimate and the command that moved it, and corrects the prediction
//! toward the measurement by a fixed gain.
//!
//! The gains are steady-state Kalman gains: measurement variance r = sigma^2 per quantity,
//! process variance q = s^2 per control step, where s is how far the believed model's one-step
//! prediction may be off ([`ProcessNoise`]). Each horizontal axis is one coupled filter of
//! position, velocity, the tilt that accelerates along it, its rate and an unmodelled
//! acceleration ([`crate::tilt_gain`], issue 21); the vertical axis is position, velocity and
//! an unmodelled acceleration ([`translational_gain`]); yaw and the yaw rate are scalar random
//! walks ([`steady_gain`]: P solves P^2 - qP - qr = 0 and K = P / (P + r)). An exact sensor
//! (sigma = 0) gives K = 1: the estimate is the measurement, so the filter changes nothing in a
//! world without noise.
use crate::scenario::SensorSpec;
use crate::state::State;
use crate::tilt_gain::tilt_filter;
use nalgebra::{Matrix2x3, Matrix3, Matrix3x2, SMatrix, SVector, UnitQuaternion, Vector3, Vector4};

/// How far (1 sigma, per control step) the believed model's one-step prediction may be off.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProcessNoise {
    /// Horizontal position, m.
    pub p: f64,
    /// Horizontal velocity, m/s.
    pub v: f64,
    /// Attitude, rad.
    pub att: f64,
    /// Body rates, rad/s.
    pub w: f64,
    /// The horizontal unmodelled acceleration (wind, a tilted thrust error) as a random walk, m/s^2.
    pub a: f64,
    /// The vertical axis's position (m), velocity (m/s) and unmodelled acceleration (m/s^2):
    /// mass and thrust errors act along the thrust, so this one must follow them.
    pub vertical: [f64; 3],
}

impl ProcessNoise {
    /// The calm model ([`crate::observer`]): the horizontal acceleration barely moves, so the
    /// model is trusted. Chosen on the noise cells (docs/training.md, "The observer").
    pub fn calm() -> Self {
        ProcessNoise { p: 0.0002, v: 0.001, att: 0.0003, w: 0.005, a: 0.001, vertical: [0.0005, 0.005, 0.03] }
    }

    /// The gusty model: the horizontal acceleration may move as the observer's shipped until
    /// 2026-12-25 let it (0.03 m/s^2 per step), and so position and velocity.
    pub fn gusty() -> Self {
        ProcessNoise { p: 0.0005, v: 0.005, a: 0.03, ..Self::calm() }
    }
}

impl Default for ProcessNoise {
    /// [`ProcessNoise::calm`].
    fn default() -> Self {
        Self::calm()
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
/// seen through H = [I 0] with variances `r` ([`crate::kalman::steady_state`]). An exact sensor
/// (r = 0) gives K = [I; 0].
pub fn translational_gain(q: [f64; 3], r: [f64; 2], dt: f64) -> Matrix3x2<f64> {
    let f = Matrix3::new(1.0, dt, 0.5 * dt * dt, 0.0, 1.0, dt, 0.0, 0.0, 1.0);
    let h = Matrix2x3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0);
    crate::kalman::steady_state(&f, &h, q, r).0
}

/// The observer's gains: a coupled filter per horizontal axis ([`crate::tilt_gain`]), the
/// vertical one ([`translational_gain`]) and scalar ones for yaw and the yaw rate. The model's
/// prediction (and so the last estimate) is kept by the caller, which holds the model
/// ([`crate::companion::Companion`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateFilter {
    k_tilt: SMatrix<f64, 5, 4>,
    s_tilt: SMatrix<f64, 4, 4>,
    k_vert: Matrix3x2<f64>,
    k_yaw: f64,
    k_yaw_rate: f64,
    dt: f64,
}

impl StateFilter {
    /// Gains for the sensor `noise` and the model error `process`, at control interval `dt` and
    /// gravity `g`.
    pub fn new(noise: &SensorSpec, process: &ProcessNoise, dt: f64, g: f64) -> Self {
        let sq = |x: f64| x * x;
        let [zp, zv, za] = process.vertical;
        let q = [sq(process.p), sq(process.v), sq(process.att), sq(process.w), sq(process.a)];
        let r = [sq(noise.sigma_p), sq(noise.sigma_v), sq(noise.sigma_att), sq(noise.sigma_w)];
        let (k_tilt, s_tilt) = tilt_filter(q, r, dt, g);
        StateFilter {
            k_tilt,
            s_tilt,
            k_vert: translational_gain([sq(zp), sq(zv), sq(za)], [r[0], r[1]], dt),
            k_yaw: steady_gain(process.att, noise.sigma_att),
            k_yaw_rate: steady_gain(process.w, noise.sigma_w),
            dt,
        }
    }

    /// True for an exact sensor: the estimate is the measurement.
    pub fn is_identity(&self) -> bool {
        self.k_tilt == SMatrix::<f64, 5, 4>::identity()
            && self.k_vert == Matrix3x2::new(1.0, 0.0, 0.0, 1.0, 0.0, 0.0)
            && self.k_yaw == 1.0
            && self.k_yaw_rate == 1.0
    }

    /// The estimate: the believed model's `predicted` state (plus the unmodelled acceleration
    /// `accel` over the step) moved toward the `measured` one; `accel` is updated too. The
    /// attitude and rate surprises are taken in the world frame (the attitude's as the rotation
    /// from the predicted attitude to the measured one), as the coupled model has them.
    pub fn correct(&self, measured: &State, predicted: &State, accel: &mut Vector3<f64>) -> State {
        let s = self.surprise(measured, predicted, accel);
        self.apply(&s, predicted, accel)
    }

    /// The surprises of `measured` against `predicted` carried by `accel` over the step.
    pub fn surprise(&self, measured: &State, predicted: &State, accel: &Vector3<f64>) -> Surprise {
        let dt = self.dt;
        let p = predicted.p + *accel * (0.5 * dt * dt);
        let v = predicted.v + *accel * dt;
        let (yp, yv) = (measured.p - p, measured.v - v);
        let yq = (measured.q * predicted.q.inverse()).scaled_axis();
        let yw = predicted.q * (measured.w - predicted.w);
        // x is moved by the tilt about y, y by the tilt about -x (the module docs of tilt_gain).
        let horizontal = [Vector4::new(yp.x, yv.x, yq.y, yw.y), Vector4::new(yp.y, yv.y, -yq.x, -yw.x)];
        Surprise { p, v, yp, yv, yq, yw, horizontal }
    }

    /// The estimate from surprise `s` (its prediction moved by the gains); `accel` updated.
    pub fn apply(&self, s: &Surprise, predicted: &State, accel: &mut Vector3<f64>) -> State {
        let ex = self.k_tilt * s.horizontal[0];
        let ey = self.k_tilt * s.horizontal[1];
        let kz = &self.k_vert;
        let (yp, yv) = (s.yp, s.yv);
        let dp = Vector3::new(ex[0], ey[0], yp.z * kz[(0, 0)] + yv.z * kz[(0, 1)]);
        let dv = Vector3::new(ex[1], ey[1], yp.z * kz[(1, 0)] + yv.z * kz[(1, 1)]);
        let dq = Vector3::new(-ey[2], ex[2], s.yq.z * self.k_yaw);
        let dw = Vector3::new(-ey[3], ex[3], s.yw.z * self.k_yaw_rate);
        *accel += Vector3::new(ex[4], ey[4], yp.z * kz[(2, 0)] + yv.z * kz[(2, 1)]);
        State {
            p: s.p + dp,
            v: s.v + dv,
            q: UnitQuaternion::from_scaled_axis(dq) * predicted.q,
            w: predicted.w + predicted.q.inverse() * dw,
        }
    }

    /// The horizontal gain (5 x 4, [`crate::tilt_gain`]).
    pub fn k_tilt(&self) -> &SMatrix<f64, 5, 4> {
        &self.k_tilt
    }

    /// The horizontal surprises' covariance in the steady state (4 x 4, per axis).
    pub fn s_tilt(&self) -> &SMatrix<f64, 4, 4> {
        &self.s_tilt
    }
}

/// One tick's surprises ([`StateFilter::surprise`]): the prediction carried by the unmodelled
/// acceleration (p, v) and the measurement's differences from it, world frame; `horizontal` per
/// axis as the coupled filter takes them (p, v, tilt, tilt rate).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Surprise {
    pub p: Vector3<f64>,
    pub v: Vector3<f64>,
    pub yp: Vector3<f64>,
    pub yv: Vector3<f64>,
    pub yq: Vector3<f64>,
    pub yw: Vector3<f64>,
    pub horizontal: [Vector4<f64>; 2],
}

/// Moves estimate `e` and its unmodelled acceleration `accel` by the horizontal error-state
/// offsets `dx`, `dy` (p, v, tilt, tilt rate, a per axis, the axis convention of
/// [`crate::tilt_gain`]).
pub fn shift(e: &State, accel: &mut Vector3<f64>, dx: &SVector<f64, 5>, dy: &SVector<f64, 5>) -> State {
    *accel += Vector3::new(dx[4], dy[4], 0.0);
    State {
        p: e.p + Vector3::new(dx[0], dy[0], 0.0),
        v: e.v + Vector3::new(dx[1], dy[1], 0.0),
        q: UnitQuaternion::from_scaled_axis(Vector3::new(-dy[2], dx[2], 0.0)) * e.q,
        w: e.w + e.q.inverse() * Vector3::new(-dy[3], dx[3], 0.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix2, Vector2};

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
        let exact = StateFilter::new(&SensorSpec::default(), &ProcessNoise::default(), 0.1, 9.81);
        assert!(exact.is_identity());
        let noisy = SensorSpec::gaussian(0.005, 0.025, 0.005, 0.01);
        let f = StateFilter::new(&noisy, &ProcessNoise::default(), 0.1, 9.81);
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
        assert!(roll.abs() < 0.01, "{roll}");
        assert!(e.w.z > 0.0 && e.w.z < 0.02, "{}", e.w);
        assert!(accel.y > 0.0, "a velocity surprise is read as an acceleration: {accel}");
        // The same measurement as predicted changes nothing.
        let mut a2 = V::zeros();
        assert_eq!(f.correct(&predicted, &predicted, &mut a2).p, predicted.p);
        assert_eq!(a2, V::zeros());
        // An exact sensor: the estimate is the measurement, whatever was predicted.
        let mut a3 = V::new(0.3, 0.1, -0.2);
        let same = exact.correct(&measured, &predicted, &mut a3);
        assert!((same.p - measured.p).amax() < 1e-15 && (same.v - measured.v).amax() < 1e-15);
        assert!(same.q.angle_to(&measured.q) < 1e-12 && (same.w - measured.w).amax() < 1e-15);
    }

    /// The coupled tilt (issue 21): a vehicle moving faster along +y than predicted, with the
    /// attitude measured as predicted, is read as rolled toward +y (a rotation about -x, which
    /// tilts the thrust toward +y), and one faster along +x as pitched toward +x (about +y).
    /// Seen to fail with the transition's g T as -g T (`crate::tilt_gain::transition`).
    #[test]
    fn a_velocity_surprise_is_read_as_the_tilt_that_would_have_made_it() {
        use nalgebra::Vector3 as V;
        let f = StateFilter::new(&SensorSpec::gaussian(0.01, 0.05, 0.01, 0.02), &ProcessNoise::default(), 0.1, 9.81);
        let predicted = State::at_rest(V::zeros());
        for (dv, want) in
            [(V::new(0.0, 0.05, 0.0), V::new(-1.0, 0.0, 0.0)), (V::new(0.05, 0.0, 0.0), V::new(0.0, 1.0, 0.0))]
        {
            let measured = State { v: dv, ..predicted };
            let e = f.correct(&measured, &predicted, &mut V::zeros());
            let tilt = e.q.scaled_axis();
            assert!(
                tilt.dot(&want) > 0.0 && tilt.dot(&want) > 10.0 * (tilt - want * tilt.dot(&want)).norm(),
                "{dv}: {tilt}"
            );
            // The thrust axis now leans the way the velocity went.
            assert!((e.q * V::z()).dot(&dv) > 0.0, "{dv}: {}", e.q * V::z());
        }
    }

    /// `correct` against the Kalman update written as matrices: per horizontal axis the coupled
    /// error state (p, v, tilt, rate, a), the vertical (p, v, a), yaw and the yaw rate scalar;
    /// every input nonzero, so no term can hide. Seen to fail with the vertical's `yv.z *
    /// kz[(0, 1)]` as `yv.z / kz[(0, 1)]`, the carried `0.5 * dt * dt` as `0.5 + dt * dt`, the y
    /// axis's tilt surprise as +yq.x, and `is_identity`'s first `&&` as `||`.
    #[test]
    fn the_correction_is_the_kalman_update_of_each_axis() {
        use nalgebra::Vector3 as V;
        let dt = 0.1;
        let noisy = SensorSpec::gaussian(0.01, 0.05, 0.01, 0.02);
        let f = StateFilter::new(&noisy, &ProcessNoise::default(), dt, 9.81);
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
        // The prediction with the carried acceleration, and the world-frame surprises.
        let p = predicted.p + a0 * (0.5 * dt * dt);
        let v = predicted.v + a0 * dt;
        let yq = (measured.q * predicted.q.inverse()).scaled_axis();
        let yw = predicted.q * (measured.w - predicted.w);
        // Horizontal: e = K y in the error state; x takes the tilt about y, y the tilt about -x.
        let ex = f.k_tilt * Vector4::new(measured.p.x - p.x, measured.v.x - v.x, yq.y, yw.y);
        let ey = f.k_tilt * Vector4::new(measured.p.y - p.y, measured.v.y - v.y, -yq.x, -yw.x);
        // Vertical: the (p, v, a) Kalman update with F carrying a.
        let fm = Matrix3::new(1.0, dt, 0.5 * dt * dt, 0.0, 1.0, dt, 0.0, 0.0, 1.0);
        let h = Matrix2x3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0);
        let xz = fm * V::new(0.0, 0.0, a0.z) + V::new(predicted.p.z, predicted.v.z, 0.0);
        let z = xz + f.k_vert * (Vector2::new(measured.p.z, measured.v.z) - h * xz);
        let want_p = V::new(p.x + ex[0], p.y + ey[0], z[0]);
        let want_v = V::new(v.x + ex[1], v.y + ey[1], z[1]);
        let want_a = V::new(a0.x + ex[4], a0.y + ey[4], z[2]);
        assert!((est.p - want_p).amax() < 1e-12, "{} vs {want_p}", est.p);
        assert!((est.v - want_v).amax() < 1e-12, "{} vs {want_v}", est.v);
        assert!((accel - want_a).amax() < 1e-12, "{accel} vs {want_a}");
        let dq = V::new(-ey[2], ex[2], f.k_yaw * yq.z);
        let want_q = UnitQuaternion::from_scaled_axis(dq) * predicted.q;
        assert!(est.q.angle_to(&want_q) < 1e-12);
        let dw = V::new(-ey[3], ex[3], f.k_yaw_rate * yw.z);
        assert!((est.w - (predicted.w + predicted.q.inverse() * dw)).amax() < 1e-12);
        // Each state moves toward its measurement but not all the way.
        assert!((0..4).all(|i| f.k_tilt[(i, i)] > 0.0 && f.k_tilt[(i, i)] < 1.0), "{}", f.k_tilt);
        assert!(f.k_yaw > 0.0 && f.k_yaw < 1.0 && f.k_yaw_rate > 0.0 && f.k_yaw_rate < 1.0);
        let exact_att = SensorSpec::gaussian(0.01, 0.05, 0.0, 0.0);
        assert!(!StateFilter::new(&exact_att, &ProcessNoise::default(), dt, 9.81).is_identity());
    }
}
