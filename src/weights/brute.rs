//! Brute-force reference for eq. 25b: every nonsingular 5-column basis, no symmetry, no pruning.
//!
//! Step 1 of the [`super::maxnorm`] proof sketch says the global maximum is the best feasible
//! basic solution; this evaluates all of them (4368 column sets, the singular ones skipped) with
//! the same tie rule ([`Incumbent`]). It is the correctness reference for the fast solver, not a
//! solver to fly with.
use std::sync::OnceLock;

use super::basis::{all_bases, scatter, Basis, Incumbent, IDENTITY_MAP};
use super::{clean, Weights};

/// All nonsingular bases (built once).
pub fn bases() -> &'static [Basis] {
    static TABLE: OnceLock<Vec<Basis>> = OnceLock::new();
    TABLE.get_or_init(all_bases)
}

/// The global maximiser of eq. 25b at `u` in `[0, 1]^4`, by enumeration, and its objective.
pub fn solve_normalised(u: &[f64; 4]) -> (Weights, f64) {
    let mut best = Incumbent::default();
    for b in bases() {
        if let Some(c) = b.feasible_weights(u) {
            let f = c.iter().map(|x| x * x).sum::<f64>();
            best.offer(f, &scatter(&b.modes, &c, &IDENTITY_MAP));
        }
    }
    let mut w = best.weights;
    clean(&mut w);
    (w, best.objective)
}
