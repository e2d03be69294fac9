//! The exact max-norm solver returns the global optimum of eq. 25b: on thousands of seeded random
//! arm lengths (and on points of faces, edges and the centre, where ties and degenerate bases are
//! common) it matches the brute-force enumeration of all 4368 bases in objective and in weights,
//! and it is never worse than the paper's SLSQP-with-restarts (Algorithm 2).
use ccdrl::weights::{brute, maxnorm, objective, slsqp, BlendMethod};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn random_u(rng: &mut ChaCha8Rng) -> [f64; 4] {
    std::array::from_fn(|_| rng.gen::<f64>())
}

/// Points on faces of all dimensions and at the centre: coordinates in {0, 1/4, 1/2, 3/4, 1} or
/// random, mixed.
fn structured_u(rng: &mut ChaCha8Rng) -> [f64; 4] {
    std::array::from_fn(|_| match rng.gen_range(0..6) {
        0 => 0.0,
        1 => 1.0,
        2 => 0.5,
        3 => 0.25,
        4 => 0.75,
        _ => rng.gen::<f64>(),
    })
}

fn assert_matches_brute(u: &[f64; 4]) {
    let w = maxnorm::solve_normalised(u);
    let (wb, fb) = brute::solve_normalised(u);
    let f = objective(&w);
    assert!((f - fb).abs() < 1e-10, "u = {u:?}: maxnorm {f} vs brute force {fb}");
    assert!((f - objective(&wb)).abs() < 1e-10);
    for k in 0..16 {
        assert!((w[k] - wb[k]).abs() < 1e-9, "u = {u:?}: weights differ at mode {}: {w:?} vs {wb:?}", k + 1);
    }
}

#[test]
fn maxnorm_equals_brute_force_on_random_interior_points() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for _ in 0..5000 {
        assert_matches_brute(&random_u(&mut rng));
    }
}

#[test]
fn maxnorm_equals_brute_force_on_faces_edges_and_symmetric_points() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    for _ in 0..5000 {
        assert_matches_brute(&structured_u(&mut rng));
    }
}

#[test]
fn maxnorm_equals_brute_force_on_points_with_equal_or_mirrored_coordinates() {
    // Cell and symmetry boundaries of the fast solver: u_i = u_j, u_i = 1 - u_j, u_i = 1/2.
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for _ in 0..3000 {
        let a: f64 = rng.gen();
        let b: f64 = rng.gen();
        let u = match rng.gen_range(0..4) {
            0 => [a, a, b, a],
            1 => [a, 1.0 - a, b, 1.0 - b],
            2 => [0.5, a, 0.5, b],
            _ => [a, b, (a * 8.0).round() / 8.0, (b * 16.0).round() / 16.0],
        };
        assert_matches_brute(&u);
    }
}

#[test]
fn maxnorm_equals_brute_force_on_and_beside_the_cell_faces_of_its_lookup_grid() {
    // The grid has cells of side 1/(2 GRID) in the reduced coordinates; put coordinates on the
    // faces, a rounding error to either side, and mirrored (u -> 1 - u).
    let h = 0.5 / ccdrl::weights::cells::GRID as f64;
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    for _ in 0..4000 {
        let u: [f64; 4] = std::array::from_fn(|_| {
            let k = rng.gen_range(0..=ccdrl::weights::cells::GRID) as f64;
            let x = (k * h + [0.0, 1e-13, -1e-13][rng.gen_range(0..3)]).clamp(0.0, 0.5);
            if rng.gen() {
                1.0 - x
            } else {
                x
            }
        });
        assert_matches_brute(&u);
    }
}

#[test]
fn maxnorm_is_never_worse_than_the_slsqp_reference() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let cfg = slsqp::SlsqpConfig::default();
    let mut strictly_better = 0;
    let n = 2000;
    for _ in 0..n {
        let u = random_u(&mut rng);
        let f = objective(&maxnorm::solve_normalised(&u));
        let fs = objective(&slsqp::solve_normalised(&u, &cfg).unwrap().weights);
        assert!(f >= fs - 1e-9, "u = {u:?}: maxnorm {f} < SLSQP {fs}");
        if f > fs + 1e-6 {
            strictly_better += 1;
        }
    }
    // SLSQP is a local method: with its restarts it ends at the global maximum on 521 of these
    // 2,000 points and at a lower vertex on the rest. The count pins the reference itself (it
    // is seeded and reproducible): a wrong gradient or a changed restart seed moves it.
    // (Seen to fail with the gradient's `2.0 * sum` as `2.0 + sum`: 1,903; its `-2.0 * x[k]` as
    // `-2.0 + x[k]`: SLSQP fails; `mix`'s `^=` as `|=`: 1,510.)
    assert_eq!(strictly_better, 1479, "maxnorm strictly better than SLSQP on {strictly_better} of {n} points");
}

#[test]
fn the_centre_tie_goes_to_modes_1_and_16() {
    let w = BlendMethod::Maxnorm.weights(&[0.2; 4], 0.15, 0.25).unwrap();
    assert!((w[0] - 0.5).abs() < 1e-12 && (w[15] - 0.5).abs() < 1e-12, "{w:?}");
    assert!((objective(&w) - 0.5).abs() < 1e-12);
}

#[test]
fn maxnorm_is_deterministic_bit_for_bit() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for _ in 0..200 {
        let u = random_u(&mut rng);
        let a = maxnorm::solve_normalised(&u);
        let b = maxnorm::solve_normalised(&u);
        assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits));
    }
}

#[test]
fn slsqp_reference_is_reproducible_bit_for_bit() {
    let cfg = slsqp::SlsqpConfig::default();
    for u in [[0.3, 0.7, 0.1, 0.9], [0.5, 0.25, 0.6, 0.05]] {
        let a = slsqp::solve_normalised(&u, &cfg).unwrap();
        let b = slsqp::solve_normalised(&u, &cfg).unwrap();
        assert_eq!(a.weights.map(f64::to_bits), b.weights.map(f64::to_bits));
        assert_eq!(a.runs, b.runs);
    }
}
