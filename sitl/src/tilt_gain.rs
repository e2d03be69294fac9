//! The observer's horizontal gain with the tilt coupled in (issue 21's noise cell). A thrust
//! tilted by a small world-frame rotation dtheta accelerates the vehicle sideways by about
//! g (dtheta_y, -dtheta_x), so a velocity surprise says something about the attitude estimate,
//! and an attitude error predicts a velocity one. Per horizontal world axis the error state is
//! e = (p, v, theta, omega, a): position, velocity, the tilt that accelerates along the axis
//! (dtheta_y for x, -dtheta_x for y), its world-frame rate and the unmodelled acceleration. Over a
//! control interval T, near hover (thrust = m g):
//!
//! ```text
//! p' = p + T v + g T^2/2 theta + g T^3/6 omega + T^2/2 a
//! v' = v + g T theta + g T^2/2 omega + T a
//! theta' = theta + T omega,  omega' = omega,  a' = a
//! ```
//!
//! seen through H = [I 0] (all but a measured). The steady-state Kalman gain is the fixed point
//! of the Riccati recursion ([`crate::kalman`]), as [`crate::state_filter::translational_gain`]
//! is for the vertical (p, v, a). Without the coupling the attitude filter's own error, through g, is a process noise
//! the translational filter cannot tell from a disturbance; with a small acceleration process
//! noise the position estimate then drifts (docs/training.md, the observer's levers).
use nalgebra::SMatrix;

/// The error state's size: p, v, theta, omega, a.
pub const N: usize = 5;

/// The horizontal error model's transition over `dt` at gravity `g` (the module docs).
#[rustfmt::skip]
pub fn transition(dt: f64, g: f64) -> SMatrix<f64, N, N> {
    let (t2, t3) = (dt * dt / 2.0, dt * dt * dt / 6.0);
    SMatrix::<f64, N, N>::from_row_slice(&[
        1.0, dt,  g * t2, g * t3, t2,
        0.0, 1.0, g * dt, g * t2, dt,
        0.0, 0.0, 1.0,    dt,     0.0,
        0.0, 0.0, 0.0,    1.0,    0.0,
        0.0, 0.0, 0.0,    0.0,    1.0,
    ])
}

/// The measurement matrix: p, v, theta and omega are measured, a is not.
pub fn measured() -> SMatrix<f64, 4, N> {
    let mut h = SMatrix::<f64, 4, N>::zeros();
    for i in 0..4 {
        h[(i, i)] = 1.0;
    }
    h
}

/// The steady-state gain K (5 x 4) for process variances `q` (p, v, theta, omega, a, per
/// control step) and measurement variances `r` (p, v, theta, omega) at interval `dt`, and the
/// steady state's innovation covariance S = H P H' + R (4 x 4, P the prior), which says how large
/// the surprises of a filter whose model is right are ([`crate::kalman::steady_state`]). An exact
/// sensor (r = 0) gives K = [I; 0]: the estimate is the measurement.
pub fn tilt_filter(q: [f64; N], r: [f64; 4], dt: f64, g: f64) -> (SMatrix<f64, N, 4>, SMatrix<f64, 4, 4>) {
    crate::kalman::steady_state(&transition(dt, g), &measured(), q, r)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::SVector;

    /// The gain is the Kalman recursion's fixed point (one more step from the posterior it
    /// implies gives it back), couples the tilt to the velocity (a velocity surprise moves the
    /// tilt estimate the way g would have made it), and an exact sensor is the identity. Seen to
    /// fail with g T (row 2 of the transition) as -g T: the tilt then moves the other way.
    #[test]
    fn the_gain_is_the_fixed_point_and_reads_a_tilt_from_a_velocity_surprise() {
        let (dt, g) = (0.1, 9.81);
        let q = [0.0002f64.powi(2), 0.001f64.powi(2), 0.0003f64.powi(2), 0.005f64.powi(2), 0.001f64.powi(2)];
        let r = [0.01f64.powi(2), 0.05f64.powi(2), 0.01f64.powi(2), 0.02f64.powi(2)];
        let k = tilt_filter(q, r, dt, g).0;
        let (f, h) = (transition(dt, g), measured());
        let (qm, rm) = (
            SMatrix::<f64, N, N>::from_diagonal(&SVector::from(q)),
            SMatrix::<f64, 4, 4>::from_diagonal(&SVector::from(r)),
        );
        // The posterior variance of the steady state, from its prior (solved by iteration here).
        let mut p = qm;
        for _ in 0..20_000 {
            let prior = f * p * f.transpose() + qm;
            let gain = prior * h.transpose() * (h * prior * h.transpose() + rm).try_inverse().unwrap();
            p = (SMatrix::<f64, N, N>::identity() - gain * h) * prior;
        }
        let prior = f * p * f.transpose() + qm;
        let again = prior * h.transpose() * (h * prior * h.transpose() + rm).try_inverse().unwrap();
        assert!((again - k).abs().max() < 1e-9, "{k} vs {again}");
        // A faster than predicted velocity along x: the thrust was tilted toward +x.
        assert!(k[(2, 1)] > 0.0, "{k}");
        // And it is read as an acceleration too, and trusted less than the sensor in every state.
        assert!(k[(4, 1)] > 0.0, "{k}");
        assert!((0..4).all(|i| k[(i, i)] > 0.0 && k[(i, i)] < 1.0), "{k}");
        assert_eq!(tilt_filter(q, [0.0; 4], dt, g).0, SMatrix::<f64, N, 4>::identity());
    }
}
