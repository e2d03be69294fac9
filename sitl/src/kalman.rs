//! The steady-state Kalman gain of a linear time-invariant model, shared by the observer's
//! filters ([`crate::state_filter::translational_gain`], [`crate::tilt_gain::tilt_filter`]).
use nalgebra::{SMatrix, SVector};

/// The steady-state gain K (N x M) and innovation covariance S = H P H' + R (M x M, P the prior)
/// of the error state moved by `f` with process variances `q` per step and seen through `h` with
/// measurement variances `r`: the Riccati recursion iterated from P = Q to its fixed point. An
/// exact sensor (r = 0) gives K = [I; 0]: the estimate is the measurement.
pub fn steady_state<const N: usize, const M: usize>(
    f: &SMatrix<f64, N, N>,
    h: &SMatrix<f64, M, N>,
    q: [f64; N],
    r: [f64; M],
) -> (SMatrix<f64, N, M>, SMatrix<f64, M, M>) {
    let rm = SMatrix::<f64, M, M>::from_diagonal(&SVector::from(r));
    if r.iter().all(|x| *x == 0.0) {
        return (SMatrix::<f64, N, M>::identity(), rm);
    }
    let qm = SMatrix::<f64, N, N>::from_diagonal(&SVector::from(q));
    let mut p = qm;
    let mut k = SMatrix::<f64, N, M>::zeros();
    let mut s = rm;
    for _ in 0..20_000 {
        let prior = f * p * f.transpose() + qm;
        s = h * prior * h.transpose() + rm;
        let Some(s_inv) = s.try_inverse() else { break };
        let next = prior * h.transpose() * s_inv;
        p = (SMatrix::<f64, N, N>::identity() - next * h) * prior;
        let done = (next - k).abs().max() < 1e-13;
        k = next;
        if done {
            break;
        }
    }
    (k, s)
}
