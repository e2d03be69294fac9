//! The numeric facts of MODEL.md hold: hold-still rotor speeds, inertia and CoM at the stated arm
//! lengths (to 1e-3), and the vehicle stays within 1e-6 m of its start over 2 s at trim.
use ccdrl_sitl::mass::{hub_inertia, mass_props};
use ccdrl_sitl::{hover_speeds, Command, State, Vehicle, VehicleParams};
use nalgebra::Vector3;

const CASES: [([f64; 4], [f64; 4]); 4] = [
    ([0.15; 4], [374.418; 4]),
    ([0.25; 4], [374.418; 4]),
    ([0.25, 0.15, 0.15, 0.15], [342.466, 403.851, 374.418, 374.418]),
    ([0.15, 0.25, 0.20, 0.18], [403.851, 342.466, 367.922, 380.804]),
];

#[test]
fn hold_still_rotor_speeds_match_model_md() {
    let p = VehicleParams::paper();
    for (arms, want) in CASES {
        let got = hover_speeds(&p, &arms);
        for i in 0..4 {
            assert!((got[i] - want[i]).abs() < 1e-3, "arms {arms:?}: n{} = {} want {}", i + 1, got[i], want[i]);
        }
    }
}

#[test]
fn inertia_and_com_match_model_md() {
    let p = VehicleParams::paper();
    let jh = hub_inertia(&p);
    // At l_min the total is diag(inertia_min) by construction of J_hub (MODEL.md), so that is not
    // checked. Between the corners the law is the parallel-axis theorem for four tips on 45 deg
    // arms: J_xx = J_yy = I_x + 2 m_tip (l^2 - l_min^2), J_zz = I_z + 4 m_tip (l^2 - l_min^2),
    // closed form here, independent of `mass_props`' matrices (seen to fail with the tip term of
    // `mass_props` scaled by 1.01).
    for l in [0.17, 0.20, 0.23, 0.25] {
        let j = mass_props(&p, &jh, &[l; 4]).inertia;
        let d = l * l - p.l_min * p.l_min;
        let want = [
            p.inertia_min[0] + 2.0 * p.m_tip * d,
            p.inertia_min[1] + 2.0 * p.m_tip * d,
            p.inertia_min[2] + 4.0 * p.m_tip * d,
        ];
        for (i, w) in want.iter().enumerate() {
            assert!((j[(i, i)] - w).abs() < 1e-12, "l {l}: J{i}{i} = {}, law {w}", j[(i, i)]);
        }
    }
    let at_max = mass_props(&p, &jh, &[0.25; 4]);
    for (i, want) in [0.0495, 0.0495, 0.0989].iter().enumerate() {
        assert!((at_max.inertia[(i, i)] - want).abs() < 1e-3 * want, "J{i}{i} = {}", at_max.inertia[(i, i)]);
    }
    assert!(at_max.com.norm() < 1e-15);
    let one_long = mass_props(&p, &jh, &[0.25, 0.15, 0.15, 0.15]);
    assert!(
        (one_long.com.x - 0.006124).abs() < 1e-6 && (one_long.com.y + 0.006124).abs() < 1e-6 && one_long.com.z == 0.0
    );
    assert!((one_long.inertia[(0, 1)] - 0.002935).abs() < 1e-3 * 0.002935, "J_xy = {}", one_long.inertia[(0, 1)]);
    assert_eq!(one_long.inertia[(0, 1)], one_long.inertia[(1, 0)]);
}

#[test]
fn the_vehicle_holds_still_at_trim_for_two_seconds() {
    let p = VehicleParams::paper();
    for (arms, _) in CASES {
        let start = Vector3::new(1.0, 0.0, 0.0);
        let mut v = Vehicle::new(p, State::at_rest(start), arms);
        let cmd = Command { rotors: hover_speeds(&p, &arms), arm_setpoints: arms };
        for _ in 0..20 {
            v.step(&cmd);
        }
        let drift = (v.state.p - start).norm();
        assert!(drift < 1e-6, "arms {arms:?}: drifted {drift} m");
        assert!((v.t - 2.0).abs() < 1e-9);
    }
}
