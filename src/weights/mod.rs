//! Convex-combination weights over the 16 arm-length modes (paper Sec. IV, eq. 25a/25b, Alg. 2).
//!
//! Arm lengths `l` in the box `[l_min, l_max]^4` are written as a convex combination of the box's
//! 16 corners, the arm-length modes of Table IV. Mode `k` in `1..=16` has the bits `k - 1` =
//! `L1 L2 L3 L4`, `L1` the most significant, a 1 meaning `l_max`. Everything is computed in the
//! normalised coordinates `u = (l - l_min) / (l_max - l_min)` in `[0, 1]^4`.
//!
//! A weight vector `chi` ([`Weights`], index `k - 1` for mode `k`) satisfies `sum chi = 1`,
//! `chi >= 0` and `sum chi_k v_k = u` (eq. 25a). The methods ([`BlendMethod`]):
//! - [`maxnorm`]: the exact global maximiser of `sum chi^2` (eq. 25b), at most 5 nonzero;
//! - [`slsqp`]: the paper's Algorithm 2, SLSQP from random starts until at most 5 are nonzero
//!   (a local optimum; kept as the reference the benchmark compares against);
//! - [`simplex`]: Kuhn/Freudenthal simplex weights, continuous in `l`, at most 5 nonzero;
//! - [`multilinear`]: tensor-product weights, all 16, smooth in `l`;
//! - [`nearest`]: one-hot on the nearest mode (does *not* reproduce `l` off the vertices).
//!
//! [`brute`] is the brute-force reference over all `C(16, 5) = 4368` bases; [`cells`] holds the
//! exact solver's per-cell candidate lists; [`bench`](mod@bench) times the methods side by side.
pub mod basis;
pub mod bench;
pub mod brute;
pub mod cells;
pub mod error;
pub mod maxnorm;
pub mod method;
pub mod multilinear;
pub mod nearest;
pub mod simplex;
pub mod slsqp;
pub mod vertex;

pub use error::WeightsError;
pub use method::BlendMethod;
pub use vertex::{mode_bits, normalise, vertex_lengths, VERTICES};

/// Number of arm-length modes (corners of the 4-cube), Table IV.
pub const N_MODES: usize = 16;

/// Weights `chi` over the 16 modes, index `k - 1` for mode `k` (Table IV order).
pub type Weights = [f64; N_MODES];

/// Weights below this are reported as exactly zero (they are rounding noise of a basis solve).
pub const ZERO_TOL: f64 = 1e-12;

/// Number of weights that are not exactly zero.
pub fn nonzero_count(w: &Weights) -> usize {
    w.iter().filter(|&&x| x != 0.0).count()
}

/// The objective of eq. 25b (as a maximisation): `sum chi^2`.
pub fn objective(w: &Weights) -> f64 {
    w.iter().map(|x| x * x).sum()
}

/// The normalised point `sum chi_k v_k` the weights represent, in `[0, 1]^4`.
pub fn reconstruct_u(w: &Weights) -> [f64; 4] {
    let mut u = [0.0; 4];
    for (k, &c) in w.iter().enumerate() {
        for (i, ui) in u.iter_mut().enumerate() {
            *ui += c * VERTICES[k][i];
        }
    }
    u
}

/// The arm lengths (m) the weights represent, `sum chi_k l_k` (eq. 25a).
pub fn reconstruct(w: &Weights, l_min: f64, l_max: f64) -> [f64; 4] {
    let u = reconstruct_u(w);
    u.map(|ui| l_min + ui * (l_max - l_min))
}

/// Sets weights within [`ZERO_TOL`] of zero (or negative by rounding) to exactly zero and rescales
/// the rest to sum to one.
pub(crate) fn clean(w: &mut Weights) {
    let mut s = 0.0;
    for x in w.iter_mut() {
        if *x < ZERO_TOL {
            *x = 0.0;
        }
        s += *x;
    }
    for x in w.iter_mut() {
        *x /= s;
    }
}
