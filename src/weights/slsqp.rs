//! The paper's Algorithm 2: SLSQP on eq. 25b from random starts until at most 5 weights are
//! nonzero (a local optimum), through the pure-Rust `slsqp` crate (Kraft's SLSQP as in NLopt).
//!
//! The `slsqp` crate takes bounds and inequality constraints only, so the five equalities of
//! eq. 25a are eliminated exactly (a reformulation, not an approximation): the weights of the
//! Kuhn chain basis `B0 = {0000, 1000, 1100, 1110, 1111}` are written as affine functions of the
//! other 11, `chi_B0 = A_B0^{-1} (1, u) - A_B0^{-1} A_N chi_N`, the 11 free weights are the
//! variables with bounds `[0, 1]`, and `chi_B0 >= 0` are 5 linear inequality constraints. The
//! objective is `-sum chi^2` over all 16. Each restart draws 16 uniform numbers, normalises them
//! to sum 1 (Algorithm 2, line 2) and starts from their free components. A run that ends with at
//! most 5 weights above [`NONZERO_TOL`] is accepted and polished onto its exact vertex (see
//! `polish`).
//!
//! Weights below [`NONZERO_TOL`] count as zero (they are then set to zero and the rest
//! renormalised, Algorithm 2's "normalize the solution"). The RNG is ChaCha8 seeded from the
//! configured seed mixed with the bits of `u`, so a given `l` always gets the same answer,
//! whatever was solved before. This reference allocates (inside the crate); it is not a hot path.
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use slsqp::{minimize, FailStatus, StopTols};

use super::basis::{scatter, Basis, IDENTITY_MAP};
use super::brute;
use super::{clean, normalise, Weights, WeightsError, N_MODES};

/// SLSQP weights at or above this count as nonzero.
pub const NONZERO_TOL: f64 = 1e-9;

/// Modes of the eliminated basis (Kuhn chain of the identity order).
const B0: [u8; 5] = [0, 8, 12, 14, 15];
/// The 11 free modes.
const FREE: [u8; 11] = [1, 2, 3, 4, 5, 6, 7, 9, 10, 11, 13];

/// Settings of the SLSQP reference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlsqpConfig {
    /// Base seed of the restart RNG.
    pub seed: u64,
    /// Restarts before giving up with [`WeightsError::SlsqpFailed`].
    pub max_restarts: usize,
    /// Objective evaluations per SLSQP run (SciPy's default `maxiter` is 100).
    pub max_eval: usize,
    /// Relative objective tolerance of one run.
    pub ftol_rel: f64,
}

impl Default for SlsqpConfig {
    fn default() -> Self {
        Self { seed: 0x00c0_ffee, max_restarts: 100, max_eval: 200, ftol_rel: 1e-12 }
    }
}

/// A solution of the reference and what it took.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlsqpOutcome {
    /// The weights (mode order), at most 5 nonzero.
    pub weights: Weights,
    /// SLSQP runs made (1 = the first start already had at most 5 nonzero).
    pub runs: usize,
}

fn mix(seed: u64, u: &[f64; 4]) -> u64 {
    let mut h = seed;
    for x in u {
        h ^= x.to_bits();
        // splitmix64 finaliser
        h = h.wrapping_add(0x9e37_79b9_7f4a_7c15);
        h = (h ^ (h >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        h = (h ^ (h >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        h ^= h >> 31;
    }
    h
}

/// Replaces SLSQP's iterate (accurate to its stopping tolerance, ~1e-9) by the exact basic
/// solution of a basis containing its support, when one is feasible: the same vertex of the
/// polytope, to machine precision, so eq. 25a holds to 1e-9 as for the other methods. A support
/// that is not a vertex (SLSQP stopped elsewhere) keeps the normalised iterate.
fn polish(w: &mut Weights, u: &[f64; 4]) {
    let support: u32 = (0..N_MODES).filter(|&k| w[k] > 0.0).map(|k| 1u32 << k).sum();
    for b in brute::bases() {
        let mask: u32 = b.modes.iter().map(|&m| 1u32 << m).sum();
        if support & !mask != 0 {
            continue;
        }
        if let Some(c) = b.feasible_weights(u) {
            let mut exact = scatter(&b.modes, &c, &IDENTITY_MAP);
            clean(&mut exact);
            let drift: f64 = (0..N_MODES).map(|k| (exact[k] - w[k]).abs()).sum();
            if drift < 1e-6 {
                *w = exact;
                return;
            }
        }
    }
}

/// Algorithm 2 at `u` in `[0, 1]^4`.
///
/// # Errors
/// [`WeightsError::SlsqpFailed`] when no run within `max_restarts` ends with at most 5 nonzero.
pub fn solve_normalised(u: &[f64; 4], cfg: &SlsqpConfig) -> Result<SlsqpOutcome, WeightsError> {
    let b0 = Basis::new(B0).expect("the Kuhn chain is a basis");
    let uu = [1.0, u[0], u[1], u[2], u[3]];
    // chi_B0 = c0 - D x
    let c0: [f64; 5] = std::array::from_fn(|j| (0..5).map(|r| b0.inv[j][r] * uu[r]).sum());
    let d: [[f64; 11]; 5] = std::array::from_fn(|j| {
        std::array::from_fn(|k| {
            let v = super::VERTICES[FREE[k] as usize];
            let col = [1.0, v[0], v[1], v[2], v[3]];
            (0..5).map(|r| b0.inv[j][r] * col[r]).sum()
        })
    });
    let basic = |x: &[f64], j: usize| c0[j] - (0..11).map(|k| d[j][k] * x[k]).sum::<f64>();
    let objective = |x: &[f64], grad: Option<&mut [f64]>, _: &mut ()| -> f64 {
        let cb: [f64; 5] = std::array::from_fn(|j| basic(x, j));
        if let Some(g) = grad {
            for k in 0..11 {
                g[k] = -2.0 * x[k] + 2.0 * (0..5).map(|j| cb[j] * d[j][k]).sum::<f64>();
            }
        }
        -(x.iter().map(|v| v * v).sum::<f64>() + cb.iter().map(|v| v * v).sum::<f64>())
    };
    let cons: [_; 5] = std::array::from_fn(|j| {
        move |x: &[f64], grad: Option<&mut [f64]>, _: &mut ()| -> f64 {
            if let Some(g) = grad {
                g.copy_from_slice(&d[j]);
            }
            -basic(x, j)
        }
    });
    let bounds = [(0.0, 1.0); 11];
    let tols = StopTols { ftol_rel: cfg.ftol_rel, ..StopTols::default() };
    let mut rng = ChaCha8Rng::seed_from_u64(mix(cfg.seed, u));
    for run in 1..=cfg.max_restarts {
        let mut chi0 = [0.0; N_MODES];
        for c in chi0.iter_mut() {
            *c = rng.gen::<f64>();
        }
        let s: f64 = chi0.iter().sum();
        let x0: [f64; 11] = std::array::from_fn(|k| chi0[FREE[k] as usize] / s);
        // A roundoff-limited stop still returns the last iterate, which is usually a converged
        // vertex; it is checked for feasibility below like any other result.
        let x = match minimize(objective, &x0, &bounds, &cons, (), cfg.max_eval, Some(tols.clone())) {
            Ok((_, x, _)) | Err((FailStatus::RoundoffLimited, x, _)) => x,
            Err(_) => continue,
        };
        let mut w = [0.0; N_MODES];
        for k in 0..11 {
            w[FREE[k] as usize] = x[k];
        }
        for j in 0..5 {
            w[B0[j] as usize] = basic(&x, j);
        }
        // Feasible to rounding? (SLSQP may stop at an infeasible iterate.)
        if w.iter().any(|&c| c < -1e-7) {
            continue;
        }
        let nonzero = w.iter().filter(|&&c| c >= NONZERO_TOL).count();
        if nonzero <= 5 {
            for c in w.iter_mut() {
                if *c < NONZERO_TOL {
                    *c = 0.0;
                }
            }
            let s: f64 = w.iter().sum();
            for c in w.iter_mut() {
                *c /= s;
            }
            polish(&mut w, u);
            return Ok(SlsqpOutcome { weights: w, runs: run });
        }
    }
    Err(WeightsError::SlsqpFailed { restarts: cfg.max_restarts })
}

/// Algorithm 2 for arm lengths `l` (m), default settings.
///
/// # Errors
/// As [`normalise`] and [`solve_normalised`].
pub fn weights(l: &[f64; 4], l_min: f64, l_max: f64) -> Result<Weights, WeightsError> {
    Ok(solve_normalised(&normalise(l, l_min, l_max)?, &SlsqpConfig::default())?.weights)
}
