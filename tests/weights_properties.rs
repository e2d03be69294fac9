//! Every blend method gives a convex combination of the 16 Table IV modes (eq. 25a): weights sum
//! to 1 and are non-negative; all but `nearest` reproduce the arm lengths to 1e-9; maxnorm,
//! simplex, slsqp and nearest use at most 5 modes (Caratheodory); a vertex gets one-hot weights
//! on its own mode; faces and the centre are handled; lengths outside the box or NaN are errors.
use ccdrl::weights::{nonzero_count, objective, reconstruct, vertex_lengths, BlendMethod, WeightsError};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const L_MIN: f64 = 0.15;
const L_MAX: f64 = 0.25;

fn random_l(rng: &mut ChaCha8Rng) -> [f64; 4] {
    std::array::from_fn(|_| rng.gen_range(L_MIN..=L_MAX))
}

fn check_convex_combination(m: BlendMethod, l: &[f64; 4]) {
    let w = m.weights(l, L_MIN, L_MAX).unwrap();
    let s: f64 = w.iter().sum();
    assert!((s - 1.0).abs() < 1e-9, "{m} at {l:?}: sum {s}");
    assert!(w.iter().all(|&c| c >= 0.0), "{m} at {l:?}: negative weight in {w:?}");
    if m.reconstructs() {
        let r = reconstruct(&w, L_MIN, L_MAX);
        for i in 0..4 {
            // 1e-9 in normalised units = 1e-10 m
            assert!((r[i] - l[i]).abs() < 1e-9 * (L_MAX - L_MIN), "{m} at {l:?}: reconstructs {r:?}");
        }
    }
    if m != BlendMethod::Multilinear {
        assert!(nonzero_count(&w) <= 5, "{m} at {l:?}: {} nonzero", nonzero_count(&w));
    }
}

#[test]
fn every_method_gives_a_convex_combination_on_random_lengths() {
    let mut rng = ChaCha8Rng::seed_from_u64(10);
    for m in BlendMethod::ALL {
        let n = if m == BlendMethod::Slsqp { 1000 } else { 5000 };
        for _ in 0..n {
            check_convex_combination(m, &random_l(&mut rng));
        }
    }
}

#[test]
fn every_method_gives_a_convex_combination_on_faces_and_edges() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for m in BlendMethod::ALL {
        for _ in 0..500 {
            let l: [f64; 4] = std::array::from_fn(|_| match rng.gen_range(0..4) {
                0 => L_MIN,
                1 => L_MAX,
                2 => 0.2,
                _ => rng.gen_range(L_MIN..=L_MAX),
            });
            check_convex_combination(m, &l);
        }
    }
}

#[test]
fn every_method_puts_all_weight_on_the_mode_of_a_vertex() {
    for m in BlendMethod::ALL {
        for k in 0..16 {
            let l = vertex_lengths(k, L_MIN, L_MAX);
            let w = m.weights(&l, L_MIN, L_MAX).unwrap();
            assert_eq!(nonzero_count(&w), 1, "{m} at mode {}: {w:?}", k + 1);
            assert!((w[k] - 1.0).abs() < 1e-12, "{m} at mode {}: {w:?}", k + 1);
        }
    }
}

#[test]
fn table_iv_mode_order_has_l1_as_the_most_significant_bit() {
    assert_eq!(vertex_lengths(0, L_MIN, L_MAX), [0.15, 0.15, 0.15, 0.15]);
    assert_eq!(vertex_lengths(1, L_MIN, L_MAX), [0.15, 0.15, 0.15, 0.25]);
    assert_eq!(vertex_lengths(8, L_MIN, L_MAX), [0.25, 0.15, 0.15, 0.15]);
    assert_eq!(vertex_lengths(15, L_MIN, L_MAX), [0.25, 0.25, 0.25, 0.25]);
}

#[test]
fn an_edge_midpoint_splits_evenly_between_its_two_modes() {
    // L1 halfway, others short: modes 1 (0000) and 9 (1000).
    for m in [BlendMethod::Maxnorm, BlendMethod::Simplex, BlendMethod::Multilinear, BlendMethod::Slsqp] {
        let w = m.weights(&[0.2, 0.15, 0.15, 0.15], L_MIN, L_MAX).unwrap();
        assert!((w[0] - 0.5).abs() < 1e-9 && (w[8] - 0.5).abs() < 1e-9, "{m}: {w:?}");
    }
}

#[test]
fn at_the_centre_maxnorm_and_simplex_reach_one_half_and_multilinear_one_sixteenth() {
    let c = [0.2; 4];
    let f = |m: BlendMethod| objective(&m.weights(&c, L_MIN, L_MAX).unwrap());
    assert!((f(BlendMethod::Maxnorm) - 0.5).abs() < 1e-12);
    assert!((f(BlendMethod::Simplex) - 0.5).abs() < 1e-12);
    assert!((f(BlendMethod::Multilinear) - 1.0 / 16.0).abs() < 1e-12);
}

#[test]
fn maxnorm_beats_the_kuhn_simplex_where_peeling_another_corner_pays() {
    // u = (0.4, 0.3, 0.2, 0.1): the Kuhn chain gives 0.6, 0.1, 0.1, 0.1, 0.1 (sum of squares
    // 0.40); putting 0.6 on 0000 and solving the rest on the L1 = 1 facet gives 0.42.
    let l = [0.19, 0.18, 0.17, 0.16];
    let fm = objective(&BlendMethod::Maxnorm.weights(&l, L_MIN, L_MAX).unwrap());
    let fs = objective(&BlendMethod::Simplex.weights(&l, L_MIN, L_MAX).unwrap());
    assert!((fs - 0.40).abs() < 1e-9, "{fs}");
    assert!(fm >= 0.42 - 1e-9, "{fm}");
}

#[test]
fn lengths_outside_the_box_are_errors_naming_the_arm() {
    for m in BlendMethod::ALL {
        match m.weights(&[0.2, 0.2, 0.2, 0.2501], L_MIN, L_MAX) {
            Err(WeightsError::OutOfRange { arm: 4, value, .. }) => assert_eq!(value, 0.2501),
            other => panic!("{m}: {other:?}"),
        }
        assert!(matches!(
            m.weights(&[0.1499, 0.2, 0.2, 0.2], L_MIN, L_MAX),
            Err(WeightsError::OutOfRange { arm: 1, .. })
        ));
        assert!(matches!(
            m.weights(&[0.2, f64::NAN, 0.2, 0.2], L_MIN, L_MAX),
            Err(WeightsError::NotFinite { arm: 2, .. })
        ));
        assert!(matches!(
            m.weights(&[0.2, 0.2, f64::INFINITY, 0.2], L_MIN, L_MAX),
            Err(WeightsError::NotFinite { arm: 3, .. })
        ));
    }
    let e = BlendMethod::Maxnorm.weights(&[0.3, 0.2, 0.2, 0.2], L_MIN, L_MAX).unwrap_err();
    assert!(e.to_string().contains("L1 = 0.3"), "{e}");
}

#[test]
fn lengths_a_hair_outside_the_box_are_clamped_onto_it() {
    let w = BlendMethod::Maxnorm.weights(&[0.25 + 1e-12, 0.15 - 1e-12, 0.15, 0.15], L_MIN, L_MAX).unwrap();
    assert!((w[8] - 1.0).abs() < 1e-12, "{w:?}");
}
