//! A basis of eq. 25a: five affinely independent corners and the inverse that gives their weights.
//!
//! With `A` the 5x16 constraint matrix of eq. 25a (a row of ones over the normalised corner
//! coordinates), a basis is a set of 5 columns `B` with `det A_B != 0`; its basic solution is
//! `chi_B = A_B^{-1} (1, u)`, feasible when `chi_B >= 0`. Geometrically `chi_B` are the
//! barycentric coordinates of `u` in the 4-simplex spanned by the 5 corners.
use super::{Weights, N_MODES, VERTICES, ZERO_TOL};

/// Basic weights down to this (negative) value count as feasible (rounding of the affine map;
/// the entries of `A_B^{-1}` are small rationals, so true negatives are far larger than this).
pub const FEAS_TOL: f64 = 1e-12;

/// Objective values within this of each other are ties (see [`Incumbent`]).
pub const TIE_TOL: f64 = 1e-12;

/// Five corners (0-based mode indices, increasing) and the affine map `u -> chi_B`.
#[derive(Debug, Clone, Copy)]
pub struct Basis {
    /// Mode indices of the basis columns.
    pub modes: [u8; 5],
    /// `inv[j] = (c, g)`: `chi_j = c + g . u`, i.e. row `j` of `A_B^{-1}` split into the constant
    /// (column of the ones row) and the coefficients of `u`.
    pub inv: [[f64; 5]; 5],
}

impl Basis {
    /// The basis of the given corners, or `None` when they are affinely dependent.
    ///
    /// `det A_B` is an integer (0/1 entries), so `|det| < 0.5` is an exact singularity test.
    pub fn new(modes: [u8; 5]) -> Option<Self> {
        let mut a = [[0.0f64; 10]; 5];
        for (j, &m) in modes.iter().enumerate() {
            a[0][j] = 1.0;
            for i in 0..4 {
                a[i + 1][j] = VERTICES[m as usize][i];
            }
        }
        for (r, row) in a.iter_mut().enumerate() {
            row[5 + r] = 1.0;
        }
        let mut det = 1.0;
        for c in 0..5 {
            let p = (c..5).max_by(|&x, &y| a[x][c].abs().total_cmp(&a[y][c].abs()))?;
            if a[p][c].abs() < 1e-9 {
                return None;
            }
            if p != c {
                a.swap(p, c);
                det = -det;
            }
            det *= a[c][c];
            let piv = a[c][c];
            for x in a[c].iter_mut() {
                *x /= piv;
            }
            for r in 0..5 {
                if r != c {
                    let f = a[r][c];
                    if f != 0.0 {
                        let src = a[c];
                        for (x, s) in a[r].iter_mut().zip(src) {
                            *x -= f * s;
                        }
                    }
                }
            }
        }
        if det.abs() < 0.5 {
            return None;
        }
        let mut inv = [[0.0; 5]; 5];
        for (j, row) in inv.iter_mut().enumerate() {
            row.copy_from_slice(&a[j][5..10]);
        }
        Some(Self { modes, inv })
    }

    /// Basic weight `j` at `u`.
    #[inline(always)]
    pub fn weight(&self, j: usize, u: &[f64; 4]) -> f64 {
        let r = &self.inv[j];
        r[0] + r[1] * u[0] + r[2] * u[1] + r[3] * u[2] + r[4] * u[3]
    }

    /// The basic weights at `u` if they are feasible (all `>= -FEAS_TOL`), stopping at the first
    /// negative one.
    #[inline(always)]
    pub fn feasible_weights(&self, u: &[f64; 4]) -> Option<[f64; 5]> {
        let mut c = [0.0; 5];
        for (j, cj) in c.iter_mut().enumerate() {
            *cj = self.weight(j, u);
            if *cj < -FEAS_TOL {
                return None;
            }
        }
        Some(c)
    }
}

/// Every affinely independent 5-subset of the 16 corners, in lexicographic order of modes.
pub fn all_bases() -> Vec<Basis> {
    let mut out = Vec::new();
    for a in 0..N_MODES {
        for b in a + 1..N_MODES {
            for c in b + 1..N_MODES {
                for d in c + 1..N_MODES {
                    for e in d + 1..N_MODES {
                        if let Some(basis) = Basis::new([a, b, c, d, e].map(|x| x as u8)) {
                            out.push(basis);
                        }
                    }
                }
            }
        }
    }
    out
}

/// The best candidate seen so far under the deterministic rule of eq. 25b's solvers:
/// higher `sum chi^2` wins; objectives within [`TIE_TOL`] tie, and a tie goes to the weights
/// that are lexicographically greatest in mode order 1..16 (a component counts as greater only
/// by more than [`TIE_TOL`]). So at `u = (1/2, 1/2, 1/2, 1/2)`, where the 8 antipodal pairs of
/// corners all reach `1/2`, the answer is modes 1 and 16 with weight 1/2 each.
#[derive(Debug, Clone, Copy)]
pub struct Incumbent {
    /// Best objective so far (`-inf` before the first offer).
    pub objective: f64,
    /// Its weights (mode order).
    pub weights: Weights,
}

impl Default for Incumbent {
    fn default() -> Self {
        Self { objective: f64::NEG_INFINITY, weights: [0.0; N_MODES] }
    }
}

impl Incumbent {
    /// Whether a candidate with this objective could replace the incumbent (cheap pre-check
    /// before the caller assembles the full weight vector).
    #[inline(always)]
    pub fn could_take(&self, objective: f64) -> bool {
        objective >= self.objective - TIE_TOL
    }

    /// Offers a candidate; keeps it if it wins under the rule above.
    pub fn offer(&mut self, objective: f64, weights: &Weights) {
        let take = if objective > self.objective + TIE_TOL {
            true
        } else if objective >= self.objective - TIE_TOL {
            lex_greater(weights, &self.weights)
        } else {
            false
        };
        if take {
            self.objective = objective;
            self.weights = *weights;
        }
    }
}

fn lex_greater(a: &Weights, b: &Weights) -> bool {
    for (x, y) in a.iter().zip(b) {
        if *x > *y + TIE_TOL {
            return true;
        }
        if *x < *y - TIE_TOL {
            return false;
        }
    }
    false
}

/// Scatters basic weights into a mode-order vector, zeroing rounding noise below [`ZERO_TOL`].
#[inline(always)]
pub fn scatter(modes: &[u8; 5], c: &[f64; 5], map: &[u8; N_MODES]) -> Weights {
    let mut w = [0.0; N_MODES];
    for (m, &x) in modes.iter().zip(c) {
        w[map[*m as usize] as usize] = if x < ZERO_TOL { 0.0 } else { x };
    }
    w
}

/// The identity mode map for [`scatter`].
pub const IDENTITY_MAP: [u8; N_MODES] = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_kuhn_chain_is_a_basis_and_gives_barycentric_weights() {
        // 0000, 1000, 1100, 1110, 1111
        let b = Basis::new([0, 8, 12, 14, 15]).unwrap();
        let c = b.feasible_weights(&[0.4, 0.3, 0.2, 0.1]).unwrap();
        for (x, y) in c.iter().zip([0.6, 0.1, 0.1, 0.1, 0.1]) {
            assert!((x - y).abs() < 1e-15);
        }
    }

    #[test]
    fn five_corners_of_one_facet_are_not_a_basis() {
        // all with L1 = 0: 0000, 0001, 0010, 0100, 0111
        assert!(Basis::new([0, 1, 2, 4, 7]).is_none());
    }

    /// The pre-check agrees with `offer`: what it turns away `offer` would not take, and a tie
    /// within TIE_TOL passes it. (Seen to fail with `could_take` always true.)
    #[test]
    fn the_pre_check_turns_away_exactly_what_offer_would_not_take() {
        let mut inc = Incumbent::default();
        let a = [0.5, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        inc.offer(0.5, &a);
        for (f, takes) in [(0.4, false), (0.5 - 2.0 * TIE_TOL, false), (0.5 - 0.5 * TIE_TOL, true), (0.6, true)] {
            assert_eq!(inc.could_take(f), takes, "objective {f}");
            // Lexicographically greater than `a`, so that a tie goes to it.
            let mut probe = inc;
            let b = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
            probe.offer(f, &b);
            assert_eq!(probe.weights == b, takes, "offer at {f}");
        }
    }
}
