//! Kuhn/Freudenthal simplex weights: barycentric coordinates in the simplex of the Kuhn
//! triangulation of the 4-cube that contains `u`.
//!
//! Sort `u` in descending order, `u_(1) >= ... >= u_(4)`; the simplex is the chain of corners
//! `0 -> e_(1) -> e_(1)+e_(2) -> ... -> 1111` and the weights are `1 - u_(1)`, `u_(1) - u_(2)`,
//! ..., `u_(4)`. At most 5 are nonzero. Neighbouring simplices share their common face, and on
//! it both give the same weights, so the weights are continuous (piecewise linear) in `l`.
use super::{clean, normalise, Weights, WeightsError, N_MODES};

/// Kuhn simplex weights at `u` in `[0, 1]^4`.
pub fn solve_normalised(u: &[f64; 4]) -> Weights {
    let mut perm = [0usize, 1, 2, 3];
    for a in 1..4 {
        let mut b = a;
        while b > 0 && u[perm[b - 1]] < u[perm[b]] {
            perm.swap(b - 1, b);
            b -= 1;
        }
    }
    let mut w = [0.0; N_MODES];
    let mut idx = 0usize; // corner index, bit 3 - i for arm i
    let mut prev = 1.0;
    for &i in &perm {
        w[idx] += prev - u[i];
        prev = u[i];
        idx |= 1 << (3 - i);
    }
    w[idx] += prev;
    clean(&mut w);
    w
}

/// Kuhn simplex weights for arm lengths `l` (m).
///
/// # Errors
/// As [`normalise`].
pub fn weights(l: &[f64; 4], l_min: f64, l_max: f64) -> Result<Weights, WeightsError> {
    Ok(solve_normalised(&normalise(l, l_min, l_max)?))
}
