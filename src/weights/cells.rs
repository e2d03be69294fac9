//! Per-cell candidate lists for the exact max-norm solver: a grid over the fundamental simplex
//! with, in each cell, only the bases that bounds cannot rule out (step 4 of [`super::maxnorm`]).
//!
//! The box `[0, 1/2]^4` holding the fundamental simplex `R` is cut into `GRID^4` cubes of side
//! `h = 1 / (2 GRID)`; only cubes with sorted indices `k_1 >= k_2 >= k_3 >= k_4` meet `R`. For a
//! cube `C` (widened by [`MARGIN`] against rounding at its faces):
//! - **lower bound** `LB(C)`: a basis feasible at every point of `C ∩ R` gives, at each such
//!   point, an achievable objective `f_B(z) = sum_j chi_j(z)^2`. `f_B` is a convex quadratic, so
//!   its tangent plane at the cube centre `z0` bounds it from below:
//!   `f_B(z) >= f_B(z0) - sum_i |df_B/dz_i(z0)| h_i / 2` on the cube. The bases used are the Kuhn
//!   chain `0000, 1000, 1100, 1110, 1111` (feasible on all of `R`: its weights are `1 - z_1`,
//!   `z_1 - z_2`, ..., `z_4`) and every basis whose weights are `>= 0` at all 16 cube corners
//!   (affine weights, so then on the whole cube). `LB(C)` is the largest such bound.
//! - **upper bound** `UB_B(C)`: `f_B` is convex, so its maximum over the cube is at a corner;
//!   this bounds `f_B` on the part of the cube where `B` is feasible.
//! - a basis is kept for `C` unless some weight is below `-1e-9` at all 16 corners (then it is
//!   infeasible on the whole cube) or `UB_B(C) < LB(C) - PRUNE_TOL`: then at every `z` in `C ∩ R`
//!   the optimum is at least `LB(C)`, more than `PRUNE_TOL > TIE_TOL` above anything `B` gives,
//!   so `B` is neither the optimum nor a tie.
//!
//! Each list is sorted by decreasing `UB_B(C)`, so the solve can stop at the first basis whose
//! upper bound is below the incumbent's objective minus the tie tolerance.
use super::basis::{Basis, TIE_TOL};

/// Cells per axis over `[0, 1/2]`.
pub const GRID: usize = 12;
/// Cell side in `z` units.
pub const H: f64 = 0.5 / GRID as f64;
/// Widening of each cell on every side.
pub const MARGIN: f64 = 1e-9;
/// Bases whose upper bound is this far below the cell's lower bound are dropped.
pub const PRUNE_TOL: f64 = 1e-9;

/// The Kuhn chain `0000, 1000, 1100, 1110, 1111` of the identity order.
pub const KUHN: [u8; 5] = [0, 8, 12, 14, 15];

/// A kept basis and its upper bound on the cell.
#[derive(Debug, Clone, Copy)]
pub struct Entry {
    /// Upper bound of `sum chi^2` for this basis on the cell (rounded up to f32, to keep the
    /// table small).
    pub ub: f32,
    /// Index of the basis in the candidates (`super::maxnorm::candidates`).
    pub basis: u16,
}

/// The candidate lists of all cells.
#[derive(Debug)]
pub struct CellTable {
    /// `offsets[c]..offsets[c + 1]` indexes `entries` for cell `c`.
    pub offsets: Vec<u32>,
    /// All lists, one after the other.
    pub entries: Vec<Entry>,
}

/// Cell number of a point of `R`.
#[inline(always)]
pub fn cell_of(z: &[f64; 4]) -> usize {
    let k = z.map(|x| ((x * (2 * GRID) as f64) as usize).min(GRID - 1));
    ((k[0] * GRID + k[1]) * GRID + k[2]) * GRID + k[3]
}

fn f_and_grad(b: &Basis, z: &[f64; 4]) -> (f64, [f64; 4]) {
    let mut f = 0.0;
    let mut g = [0.0; 4];
    for j in 0..5 {
        let c = b.weight(j, z);
        f += c * c;
        for (i, gi) in g.iter_mut().enumerate() {
            *gi += 2.0 * c * b.inv[j][i + 1];
        }
    }
    (f, g)
}

fn corners(lo: &[f64; 4], hi: &[f64; 4]) -> [[f64; 4]; 16] {
    std::array::from_fn(|m| std::array::from_fn(|i| if (m >> i) & 1 == 1 { hi[i] } else { lo[i] }))
}

fn round_up_f32(x: f64) -> f32 {
    let y = x as f32;
    if f64::from(y) < x {
        y.next_up()
    } else {
        y
    }
}

fn cell_list(k: [usize; 4], bases: &[Basis]) -> Vec<Entry> {
    let lo = k.map(|x| x as f64 * H - MARGIN);
    let hi = k.map(|x| (x + 1) as f64 * H + MARGIN);
    let z0: [f64; 4] = std::array::from_fn(|i| 0.5 * (lo[i] + hi[i]));
    let half = (hi[0] - lo[0]) / 2.0;
    let cs = corners(&lo, &hi);
    let tangent_lb = |b: &Basis| {
        let (f, g) = f_and_grad(b, &z0);
        f - g.iter().map(|x| x.abs() * half).sum::<f64>()
    };
    let mut lb = tangent_lb(&Basis::new(KUHN).expect("Kuhn chain is a basis"));
    let mut kept = Vec::new();
    for (n, b) in bases.iter().enumerate() {
        let w: [[f64; 5]; 16] = cs.map(|c| std::array::from_fn(|j| b.weight(j, &c)));
        if (0..5).any(|j| w.iter().all(|wc| wc[j] < -1e-9)) {
            continue;
        }
        if w.iter().all(|wc| wc.iter().all(|&x| x >= 0.0)) {
            lb = lb.max(tangent_lb(b));
        }
        let ub = w.iter().map(|wc| wc.iter().map(|x| x * x).sum::<f64>()).fold(0.0, f64::max);
        kept.push(Entry { ub: round_up_f32(ub), basis: n as u16 });
    }
    kept.retain(|e| f64::from(e.ub) >= lb - PRUNE_TOL);
    kept.sort_by(|a, b| b.ub.total_cmp(&a.ub));
    kept
}

impl CellTable {
    /// Builds the table over the candidate `bases` (`super::maxnorm::candidates`; a few tens
    /// of ms, done once, on first use).
    pub fn build(bases: &[Basis]) -> Self {
        let mut offsets = Vec::with_capacity(GRID.pow(4) + 1);
        let mut entries = Vec::new();
        offsets.push(0);
        for c in 0..GRID.pow(4) {
            let k = [c / GRID.pow(3), (c / GRID.pow(2)) % GRID, (c / GRID) % GRID, c % GRID];
            if k[0] >= k[1] && k[1] >= k[2] && k[2] >= k[3] {
                entries.extend(cell_list(k, bases));
            }
            offsets.push(entries.len() as u32);
        }
        Self { offsets, entries }
    }

    /// The candidates of cell `c`, by decreasing upper bound.
    #[inline(always)]
    pub fn list(&self, c: usize) -> &[Entry] {
        &self.entries[self.offsets[c] as usize..self.offsets[c + 1] as usize]
    }
}

/// Stop scanning a cell's list when the next upper bound is below `best - STOP_SLACK`.
pub const STOP_SLACK: f64 = TIE_TOL;

#[cfg(test)]
mod tests {
    /// The cell table's bounds are the least f32 not below the f64 bound (a looser one would
    /// still be safe, so only this test holds the tightness: `<=` for `<` went unnoticed by
    /// every solver test in the mutation sample).
    #[test]
    fn round_up_f32_is_the_least_f32_not_below_x() {
        for x in [1.0, 0.1, -0.1, 1e-30, 3.0e38, -2.5, 0.0] {
            let y = super::round_up_f32(x);
            assert!(f64::from(y) >= x, "{x}: {y}");
            assert!(f64::from(y.next_down()) < x, "{x}: {y} is not the least");
        }
    }

    /// Each cell's list is sorted by decreasing bound; at random points of `R` every listed
    /// basis feasible there stays within its bound, and the best of them (with the Kuhn chain
    /// that seeds the solve) is the brute-force optimum; and the table keeps `ENTRIES` of them.
    /// A looser prune is still correct but slower, so only the count holds the pruning. Seen to
    /// fail with the infeasibility certificate never taken (`-1e9` for `-1e-9`), with the lower
    /// bound left at the Kuhn chain's (304,762 entries), with the lists sorted ascending, and
    /// with each upper bound the corners' minimum.
    #[test]
    fn each_cells_list_is_sorted_bounds_its_bases_and_holds_the_optimum() {
        use super::super::{brute, maxnorm};
        use super::*;
        use rand::{Rng, SeedableRng};
        const ENTRIES: usize = 304_483;
        let (bases, t) = (maxnorm::candidates(), maxnorm::table());
        for c in 0..GRID.pow(4) {
            assert!(t.list(c).windows(2).all(|w| w[0].ub >= w[1].ub), "cell {c} not sorted");
        }
        let kuhn = Basis::new(KUHN).unwrap();
        let objective = |b: &Basis, z: &[f64; 4]| b.feasible_weights(z).map(|w| w.iter().map(|x| x * x).sum::<f64>());
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for _ in 0..3000 {
            let mut z: [f64; 4] = std::array::from_fn(|_| rng.gen_range(0.0..=0.5));
            z.sort_by(|a, b| b.total_cmp(a));
            let mut reach = objective(&kuhn, &z).expect("the Kuhn chain is feasible on R");
            for e in t.list(cell_of(&z)) {
                if let Some(f) = objective(&bases[e.basis as usize], &z) {
                    assert!(f <= f64::from(e.ub) + 1e-9, "{z:?}: basis {} reaches {f} > its bound {}", e.basis, e.ub);
                    reach = reach.max(f);
                }
            }
            let (_, best) = brute::solve_normalised(&z);
            assert!((reach - best).abs() < 1e-9, "{z:?}: the cell reaches {reach}, the optimum is {best}");
        }
        assert_eq!(t.entries.len(), ENTRIES);
    }
}
