//! Nearest-vertex weights: one-hot on the mode whose corner is closest to `l`.
//!
//! Arm `i` counts as long when `u_i > 1/2` (a tie at exactly 1/2 goes to the short arm). These
//! weights reproduce `l` only at the corners; they are the "switch to the closest trained mode"
//! baseline.
use super::{normalise, vertex::mode_index, Weights, WeightsError, N_MODES};

/// Nearest-vertex weights at `u` in `[0, 1]^4`.
pub fn solve_normalised(u: &[f64; 4]) -> Weights {
    let mut w = [0.0; N_MODES];
    w[mode_index(u.map(|x| u8::from(x > 0.5)))] = 1.0;
    w
}

/// Nearest-vertex weights for arm lengths `l` (m).
///
/// # Errors
/// As [`normalise`].
pub fn weights(l: &[f64; 4], l_min: f64, l_max: f64) -> Result<Weights, WeightsError> {
    Ok(solve_normalised(&normalise(l, l_min, l_max)?))
}
