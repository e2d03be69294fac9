//! The 16 corners of the arm-length box in Table IV mode order, and normalisation into `[0,1]^4`.
use super::{WeightsError, N_MODES};

/// How far outside `[0, 1]` (in normalised units, i.e. a fraction of `l_max - l_min`) an input may
/// lie and still be accepted (and clamped): absorbs rounding of lengths read from f32 telemetry.
pub const RANGE_TOL: f64 = 1e-9;

/// Bits of mode `k = index + 1`: `bits[i]` is 1 when arm `i + 1` is at `l_max` (Table IV:
/// the index is `L1 L2 L3 L4` in binary, `L1` most significant).
pub const fn mode_bits(index: usize) -> [u8; 4] {
    [((index >> 3) & 1) as u8, ((index >> 2) & 1) as u8, ((index >> 1) & 1) as u8, (index & 1) as u8]
}

const fn vertices() -> [[f64; 4]; N_MODES] {
    let mut v = [[0.0; 4]; N_MODES];
    let mut k = 0;
    while k < N_MODES {
        let b = mode_bits(k);
        let mut i = 0;
        while i < 4 {
            v[k][i] = b[i] as f64;
            i += 1;
        }
        k += 1;
    }
    v
}

/// The corners in normalised coordinates, `VERTICES[k - 1]` for mode `k`.
pub const VERTICES: [[f64; 4]; N_MODES] = vertices();

/// Mode index (0-based) of a corner given as bits (`bits[0]` = arm 1).
pub const fn mode_index(bits: [u8; 4]) -> usize {
    ((bits[0] as usize) << 3) | ((bits[1] as usize) << 2) | ((bits[2] as usize) << 1) | bits[3] as usize
}

/// Arm lengths (m) of mode `index + 1`.
pub fn vertex_lengths(index: usize, l_min: f64, l_max: f64) -> [f64; 4] {
    mode_bits(index).map(|b| if b == 1 { l_max } else { l_min })
}

/// Maps arm lengths (m) to `u = (l - l_min) / (l_max - l_min)`, clamping values within
/// [`RANGE_TOL`] of the box into `[0, 1]`.
///
/// # Errors
/// [`WeightsError::BadRange`] for a bad range, [`WeightsError::NotFinite`] for NaN/inf lengths,
/// [`WeightsError::OutOfRange`] for lengths outside the box beyond the tolerance.
pub fn normalise(l: &[f64; 4], l_min: f64, l_max: f64) -> Result<[f64; 4], WeightsError> {
    if !(l_min.is_finite() && l_max.is_finite() && l_min < l_max) {
        return Err(WeightsError::BadRange { l_min, l_max });
    }
    let span = l_max - l_min;
    let mut u = [0.0; 4];
    for (i, (&li, ui)) in l.iter().zip(u.iter_mut()).enumerate() {
        if !li.is_finite() {
            return Err(WeightsError::NotFinite { arm: i + 1, value: li });
        }
        let x = (li - l_min) / span;
        if !(-RANGE_TOL..=1.0 + RANGE_TOL).contains(&x) {
            return Err(WeightsError::OutOfRange { arm: i + 1, value: li, l_min, l_max });
        }
        *ui = x.clamp(0.0, 1.0);
    }
    Ok(u)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mode_bits_follow_table_iv_with_l1_most_significant() {
        assert_eq!(mode_bits(0), [0, 0, 0, 0]);
        assert_eq!(mode_bits(8), [1, 0, 0, 0]);
        assert_eq!(mode_bits(1), [0, 0, 0, 1]);
        assert_eq!(mode_bits(15), [1, 1, 1, 1]);
        for k in 0..N_MODES {
            assert_eq!(mode_index(mode_bits(k)), k);
        }
    }

    #[test]
    fn lengths_at_the_box_edge_within_tolerance_are_clamped() {
        let u = normalise(&[0.15 - 1e-12, 0.25 + 1e-12, 0.2, 0.15], 0.15, 0.25).unwrap();
        assert_eq!(u[0], 0.0);
        assert_eq!(u[1], 1.0);
        assert!((u[2] - 0.5).abs() < 1e-12);
    }

    #[test]
    fn lengths_outside_the_box_or_nan_are_errors() {
        assert!(matches!(normalise(&[0.26, 0.2, 0.2, 0.2], 0.15, 0.25), Err(WeightsError::OutOfRange { arm: 1, .. })));
        assert!(matches!(
            normalise(&[0.2, 0.2, f64::NAN, 0.2], 0.15, 0.25),
            Err(WeightsError::NotFinite { arm: 3, .. })
        ));
        assert!(matches!(normalise(&[0.2; 4], 0.25, 0.15), Err(WeightsError::BadRange { .. })));
    }
}
