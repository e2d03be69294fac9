//! Channel geometry of MODEL.md: with all arms at 0.15 m the vehicle passes the paper's channel
//! with 3.04 cm a side, at 0.25 m it collides, the all-arms boundary sits at 0.193 m and one
//! long arm alone at about 0.197 m; a flight through the slot counts one pass.
use ccdrl_sitl::world::{Channel, Footprint, PassCounter, World};
use ccdrl_sitl::{State, Vehicle, VehicleParams};
use nalgebra::Vector3;

fn clearance_at_centre(arms: [f64; 4]) -> f64 {
    let p = VehicleParams::paper();
    let c = Channel::paper(0.5);
    let v = Vehicle::new(p, State::at_rest(Vector3::from(c.center)), arms);
    let (rotors, hub) = v.geometry_world();
    World { channels: vec![c] }.clearance(&rotors, &hub, &Footprint { r_prop: p.r_prop, hub_radius: p.hub_radius })
}

fn boundary(f: impl Fn(f64) -> [f64; 4]) -> f64 {
    let (mut lo, mut hi) = (0.15, 0.25);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if clearance_at_centre(f(mid)) >= 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

#[test]
fn short_arms_pass_with_three_centimetres_a_side() {
    let c = clearance_at_centre([0.15; 4]);
    assert!((c - 0.0304).abs() < 5e-5, "clearance {c}");
}

#[test]
fn long_arms_collide() {
    assert!(clearance_at_centre([0.25; 4]) < 0.0);
}

#[test]
fn the_boundary_for_all_arms_sits_at_0_193_m() {
    let b = boundary(|l| [l; 4]);
    assert!((b - 0.193).abs() < 5e-4, "boundary {b}");
}

#[test]
fn one_long_arm_alone_fits_up_to_about_0_197_m() {
    let b = boundary(|l| [l, 0.15, 0.15, 0.15]);
    assert!((b - 0.197).abs() < 1e-3, "boundary {b}");
}

#[test]
fn flying_through_the_slot_counts_one_pass_and_turning_back_counts_none() {
    let w = World { channels: vec![Channel::paper(0.0)] };
    let mut pc = PassCounter::new(1);
    for i in 0..=100 {
        pc.update(&w, &Vector3::new(-0.5 + 0.01 * i as f64, 0.0, -0.5));
    }
    assert_eq!(pc.passes, vec![1]);
    let mut pc = PassCounter::new(1);
    for i in 0..=40 {
        pc.update(&w, &Vector3::new(-0.5 + 0.02 * i.min(20) as f64 - 0.02 * (i as f64 - 20.0).max(0.0), 0.0, -0.5));
    }
    assert_eq!(pc.passes, vec![0]);
}
