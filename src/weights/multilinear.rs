//! Multilinear (tensor-product) weights: `chi_v = prod_i (v_i ? u_i : 1 - u_i)`.
//!
//! These are the weights of multilinear interpolation on the 4-cube. They are smooth in `l`,
//! reproduce `l` exactly (the coordinates are independent marginals), and are all nonzero in the
//! interior.
use super::{normalise, vertex::mode_bits, Weights, WeightsError};

/// Multilinear weights at `u` in `[0, 1]^4`.
pub fn solve_normalised(u: &[f64; 4]) -> Weights {
    std::array::from_fn(|k| {
        let b = mode_bits(k);
        (0..4).map(|i| if b[i] == 1 { u[i] } else { 1.0 - u[i] }).product()
    })
}

/// Multilinear weights for arm lengths `l` (m).
///
/// # Errors
/// As [`normalise`].
pub fn weights(l: &[f64; 4], l_min: f64, l_max: f64) -> Result<Weights, WeightsError> {
    Ok(solve_normalised(&normalise(l, l_min, l_max)?))
}
