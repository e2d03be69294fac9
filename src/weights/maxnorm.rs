//! The exact global maximiser of `sum chi^2` over the weights of eq. 25a (eq. 25b).
//!
//! # Why the answer is the global optimum (proof sketch)
//! 1. **A vertex suffices.** The feasible set `P = {chi >= 0, sum chi = 1, sum chi_k v_k = u}`
//!    is a nonempty polytope (bounded by `0 <= chi <= 1`). `f(chi) = sum chi^2` is convex, so for
//!    any `chi = sum_t a_t x_t` written as a convex combination of extreme points `x_t` of `P`,
//!    `f(chi) <= sum_t a_t f(x_t) <= max_t f(x_t)`: the maximum is attained at an extreme point.
//!    The extreme points of a standard-form polytope `{A chi = b, chi >= 0}` are its basic
//!    feasible solutions: `A` (5x16) has rank 5 because the corners affinely span `R^4`, so every
//!    extreme point is `chi_B = A_B^{-1} b >= 0` for some nonsingular 5-column basis `B` (a
//!    degenerate one is completed to a basis with zero weights). Hence
//!    `max_P f = max { f(chi_B) : B nonsingular, chi_B >= 0 }`, with at most 5 nonzero weights.
//!    [`super::brute`] evaluates this over all 4368 column sets directly.
//! 2. **Symmetry.** The hyperoctahedral group (reflections `u_i -> 1 - u_i` and permutations of
//!    the arms, 384 elements) permutes the corners. It maps feasible weights for `u` to feasible
//!    weights for the image of `u`, and it preserves `f`. So we map `u` to `z` in the fundamental
//!    simplex `R = {1/2 >= z_1 >= z_2 >= z_3 >= z_4 >= 0}` (reflect each coordinate above 1/2,
//!    then sort in descending order), solve there, and map the weights back.
//! 3. **Candidates.** If the basis `B` is feasible at `z` in `R`, then `z` lies in the simplex
//!    `conv(B)`, so `conv(B)` meets `R`. A basis is dropped from the candidate table only with a
//!    certificate that `conv(B)` and `R` are disjoint: one barycentric coordinate of `conv(B)` is
//!    negative at all five corners of `R` (so on all of `R`, by linearity), or one of the five
//!    inequalities defining `R` fails at all five corners of `B`. Each certificate needs a
//!    margin of `1e-9`, so rounding can only keep a basis, never drop a needed one. The table is
//!    therefore a superset of the bases that can be feasible anywhere in `R`, and the maximum over
//!    it equals the maximum of step 1. It is built once (from exact 0/1 data) on first use.
//! 4. **Cells and bounds.** [`super::cells`] grids `R` into cubes and keeps, per cube, only the
//!    bases that neither an infeasibility certificate nor a bound comparison rules out: a lower
//!    bound on the optimum over the cube (tangent planes of convex `f` for bases feasible on all
//!    of it) against an upper bound for the basis (the maximum of convex `f` over the cube's
//!    corners). A basis whose upper bound is below the lower bound by more than the tie
//!    tolerance is strictly beaten everywhere in the cube. Each list is sorted by decreasing
//!    upper bound, and the scan stops at the first entry whose bound is below the incumbent:
//!    every later entry is bounded lower still, so none can win or tie.
//!
//! The solve itself is the Kuhn chain (feasible on all of `R`, it seeds the incumbent) and a
//! scan of one cube's list (one 5x5 affine map each, stopping at the first negative weight),
//! with no allocation. Call [`table`] once at start-up to build the tables (~0.4 s) outside the
//! control loop.
//!
//! # Ties
//! Ties are common (at the centre all 8 antipodal pairs of corners reach 1/2). They are broken by
//! [`Incumbent`]: the highest objective, then the lexicographically greatest weights in mode
//! order 1..16, compared in the original (not the reduced) coordinates, so the answer does not
//! depend on the order in which the bases are visited. [`super::brute`] uses the same rule.
use std::sync::OnceLock;

use super::basis::{all_bases, scatter, Basis, Incumbent};
use super::cells::{cell_of, CellTable, KUHN, STOP_SLACK};
use super::vertex::{mode_bits, mode_index};
use super::{clean, normalise, Weights, WeightsError, N_MODES};

/// Margin of the disjointness certificates of step 3.
const CERT_TOL: f64 = 1e-9;

/// Corners of the fundamental simplex `R`.
const R_CORNERS: [[f64; 4]; 5] =
    [[0.0, 0.0, 0.0, 0.0], [0.5, 0.0, 0.0, 0.0], [0.5, 0.5, 0.0, 0.0], [0.5, 0.5, 0.5, 0.0], [0.5, 0.5, 0.5, 0.5]];

/// The five linear inequalities `g(z) >= 0` defining `R`.
fn r_constraints(z: &[f64; 4]) -> [f64; 5] {
    [0.5 - z[0], z[0] - z[1], z[1] - z[2], z[2] - z[3], z[3]]
}

fn meets_fundamental_simplex(b: &Basis) -> bool {
    // A barycentric coordinate of conv(B) negative on all corners of R => disjoint.
    for j in 0..5 {
        if R_CORNERS.iter().all(|r| b.weight(j, r) < -CERT_TOL) {
            return false;
        }
    }
    // An inequality of R violated at all corners of B => disjoint.
    for c in 0..5 {
        if b.modes.iter().all(|&m| {
            let v = mode_bits(m as usize).map(f64::from);
            r_constraints(&v)[c] < -CERT_TOL
        }) {
            return false;
        }
    }
    true
}

/// The candidate bases for `z` in `R` (step 3 of the module doc).
pub fn candidates() -> &'static [Basis] {
    static TABLE: OnceLock<Vec<Basis>> = OnceLock::new();
    TABLE.get_or_init(|| all_bases().into_iter().filter(meets_fundamental_simplex).collect())
}

/// The per-cell candidate lists (step 4), built once on first use.
pub fn table() -> &'static CellTable {
    static TABLE: OnceLock<CellTable> = OnceLock::new();
    TABLE.get_or_init(|| CellTable::build(candidates()))
}

/// The symmetry that maps `u` into `R`: reduced coordinate `j` is original arm `perm[j]`,
/// reflected when `flip[perm[j]]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reduction {
    /// The point in `R`.
    pub z: [f64; 4],
    /// Original arm of reduced coordinate `j`.
    pub perm: [usize; 4],
    /// Whether original arm `i` was reflected.
    pub flip: [bool; 4],
}

impl Reduction {
    /// Reflects every coordinate above 1/2 (exact in floating point for `u` in `[1/2, 1]`), then
    /// sorts in descending order (stable: equal values keep arm order).
    pub fn of(u: &[f64; 4]) -> Self {
        let flip = u.map(|x| x > 0.5);
        let w: [f64; 4] = std::array::from_fn(|i| if flip[i] { 1.0 - u[i] } else { u[i] });
        let mut perm = [0, 1, 2, 3];
        // insertion sort, descending, stable
        for a in 1..4 {
            let mut b = a;
            while b > 0 && w[perm[b - 1]] < w[perm[b]] {
                perm.swap(b - 1, b);
                b -= 1;
            }
        }
        Self { z: perm.map(|i| w[i]), perm, flip }
    }

    /// `map[r]` = original mode index of reduced corner `r`.
    pub fn mode_map(&self) -> [u8; N_MODES] {
        std::array::from_fn(|r| {
            let bits = mode_bits(r);
            let mut orig = [0u8; 4];
            for (&i, &bit) in self.perm.iter().zip(&bits) {
                orig[i] = bit ^ u8::from(self.flip[i]);
            }
            mode_index(orig) as u8
        })
    }
}

/// The global maximiser of eq. 25b at normalised lengths `u` in `[0, 1]^4` (not checked).
pub fn solve_normalised(u: &[f64; 4]) -> Weights {
    let red = Reduction::of(u);
    let map = red.mode_map();
    let table = table();
    let bases = candidates();
    let mut best = Incumbent::default();
    // Seed with the Kuhn chain of the identity order, feasible on all of R (its weights are
    // 1 - z_1, z_1 - z_2, ..., z_4), so the bound test below can stop the scan early.
    let z = &red.z;
    let kuhn = [1.0 - z[0], z[0] - z[1], z[1] - z[2], z[2] - z[3], z[3]];
    best.offer(kuhn.iter().map(|x| x * x).sum(), &scatter(&KUHN, &kuhn, &map));
    for e in table.list(cell_of(&red.z)) {
        if f64::from(e.ub) < best.objective - STOP_SLACK {
            break;
        }
        let b = &bases[e.basis as usize];
        if let Some(c) = b.feasible_weights(&red.z) {
            let f = c.iter().map(|x| x * x).sum::<f64>();
            if best.could_take(f) {
                best.offer(f, &scatter(&b.modes, &c, &map));
            }
        }
    }
    let mut w = best.weights;
    clean(&mut w);
    w
}

/// The global maximiser of eq. 25b for arm lengths `l` (m) in `[l_min, l_max]^4`.
///
/// # Errors
/// As [`normalise`].
pub fn weights(l: &[f64; 4], l_min: f64, l_max: f64) -> Result<Weights, WeightsError> {
    Ok(solve_normalised(&normalise(l, l_min, l_max)?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reduction_lands_in_the_fundamental_simplex() {
        let r = Reduction::of(&[0.9, 0.2, 0.6, 0.45]);
        assert_eq!(r.perm, [3, 2, 1, 0]);
        assert!(r.z[0] <= 0.5 && r.z.windows(2).all(|p| p[0] >= p[1]) && r.z[3] >= 0.0);
    }

    /// R's five inequalities hold at its corners, and a point just outside one face breaks that
    /// face's alone. (The disjointness certificates also drop every basis face 0 would, so
    /// the candidate count did not notice `0.5 + z[0]` for `0.5 - z[0]` in the mutation sample.)
    #[test]
    fn r_is_where_its_five_inequalities_hold() {
        for c in R_CORNERS {
            assert!(r_constraints(&c).iter().all(|&g| g >= 0.0), "{c:?}");
        }
        let outside = [
            [0.6, 0.0, 0.0, 0.0],
            [0.2, 0.3, 0.0, 0.0],
            [0.3, 0.2, 0.25, 0.0],
            [0.3, 0.2, 0.1, 0.15],
            [0.3, 0.2, 0.1, -0.05],
        ];
        for (face, z) in outside.iter().enumerate() {
            let g = r_constraints(z);
            for (c, v) in g.iter().enumerate() {
                assert_eq!(*v < 0.0, c == face, "{z:?}: {g:?}");
            }
        }
    }

    #[test]
    fn the_mode_map_is_a_permutation() {
        let m = Reduction::of(&[0.9, 0.2, 0.6, 0.45]).mode_map();
        let mut seen = [false; N_MODES];
        for x in m {
            seen[x as usize] = true;
        }
        assert!(seen.iter().all(|&s| s));
    }

    #[test]
    fn the_candidate_table_holds_every_basis_feasible_in_r_and_drops_only_the_others() {
        let cands = candidates();
        let all = all_bases();
        let t = table();
        let lens: Vec<usize> = (0..t.offsets.len() - 1).map(|c| t.list(c).len()).filter(|&l| l > 0).collect();
        eprintln!(
            "candidates {} of {} nonsingular bases; cells {} total entries {} max {}",
            cands.len(),
            all.len(),
            lens.len(),
            t.entries.len(),
            lens.iter().max().unwrap()
        );
        // Completeness (what the solver's optimality rests on): every basis feasible at a point
        // of R is a candidate. Points: random, and on R's faces (equal coordinates, 0 and 1/2).
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let kept: std::collections::HashSet<[u8; 5]> = cands.iter().map(|b| b.modes).collect();
        let mut seen = std::collections::HashSet::new();
        for k in 0..4000 {
            let mut z: [f64; 4] = std::array::from_fn(|_| match rng.gen_range(0..4) {
                0 if k % 2 == 0 => 0.0,
                1 if k % 2 == 0 => 0.5,
                _ => rng.gen_range(0.0..=0.5),
            });
            if k % 3 == 0 {
                z[2] = z[1];
            }
            z.sort_by(|a, b| b.total_cmp(a));
            for b in &all {
                if b.feasible_weights(&z).is_some() {
                    assert!(kept.contains(&b.modes), "basis {:?} is feasible at {z:?} but not a candidate", b.modes);
                    seen.insert(b.modes);
                }
            }
        }
        // The counts follow from exact 0/1 data: 3008 of the C(16, 5) = 4368 column sets are
        // nonsingular, and the certificates drop 354 of them.
        assert_eq!((cands.len(), all.len()), (2654, 3008));
        // And the kept ones are not a loose superset: most are feasible at some sampled point.
        eprintln!("{} of {} candidates feasible at a sampled point", seen.len(), cands.len());
        assert!(seen.len() * 10 >= cands.len() * 9, "{} of {}", seen.len(), cands.len());
    }
}
