//! The reward of eq. 20b with Table II on hand-computed steps, and the environment's two
//! episode endings: a crash (|x~| > 5 m, terminal, -150) and the time limit (200 steps, -10|x~|).
use ccdrl_sitl::env::{Done, Env, EnvConfig};
use ccdrl_sitl::reward::{RewardParams, StepKind};
use ccdrl_sitl::{hover_speeds, VehicleParams};

// |x~| = 0.3, |varpi| = 0.05, |x~'| = 1.0, |varpi'| = 0.2, |u| = 500:
// r_{s,u} = 0.4*0.3 + 0.02*0.05 + 0.03*1.0 + 0.05*0.2 + 1e-4*500 = 0.211.
const S: [f64; 12] = [0.1, -0.2, 0.2, 0.03, 0.04, 0.0, 0.0, 0.6, 0.8, 0.0, 0.0, 0.2];
const U: [f64; 4] = [300.0, 400.0, 0.0, 0.0];

#[test]
fn a_running_step_earns_survival_minus_the_weighted_norms() {
    let r = RewardParams::default();
    assert!((r.running_cost(&S, &U) - 0.211).abs() < 1e-12);
    assert!((r.reward(&S, &U, StepKind::Running) - 0.789).abs() < 1e-12);
}

/// |u| over all four rotors: U leaves rotors 3 and 4 at rest, so these speeds (the same norm,
/// 500) give every rotor its own term. Seen to fail (2026-12-22) with each mutant cargo-mutants
/// found missed in `running_cost`'s norm (`scripts/mutants.sh --file sitl/src/reward.rs`):
/// the last `+` as `-` (a NaN cost) or `*`, the third `+` as `-`, `u[2] * u[2]` as `u[2] + u[2]`.
#[test]
fn the_rotor_term_is_the_norm_of_all_four_speeds() {
    let r = RewardParams::default();
    let all = [100.0, 200.0, 200.0, 400.0];
    assert!((r.running_cost(&S, &all) - 0.211).abs() < 1e-12, "{}", r.running_cost(&S, &all));
}

#[test]
fn the_final_step_subtracts_ten_times_the_position_error() {
    let r = RewardParams::default();
    assert!((r.reward(&S, &U, StepKind::Final) - (0.789 - 3.0)).abs() < 1e-12);
}

#[test]
fn a_crash_step_adds_the_crash_penalty() {
    let r = RewardParams::default();
    assert!((r.reward(&S, &U, StepKind::Crash) - (0.789 - 150.0)).abs() < 1e-12);
    let mut far = S;
    far[0] = 5.01;
    assert!(r.is_crash(&far) && !r.is_crash(&S));
}

#[test]
fn an_unpowered_vehicle_crashes_and_the_episode_is_terminal() {
    let mut env = Env::new(EnvConfig::for_mode(VehicleParams::paper(), 1), 0);
    env.reset();
    let mut steps = 0;
    let last = loop {
        let s = env.step(&[0.0; 4]);
        steps += 1;
        if s.done.is_done() {
            break s;
        }
    };
    assert_eq!(last.done, Done::Crashed);
    assert!(last.reward < -140.0);
    // The ground is 1.5 m below the start (MODEL.md "The ground"): free fall reaches it after
    // sqrt(2 * 1.5 / 9.81) = 0.55 s, less the hub radius, at about 5.4 m/s: a hard touchdown.
    assert!((5..=6).contains(&steps), "crashed after {steps} steps");
    let r = env.stepper.report();
    assert_eq!(r.end, ccdrl_sitl::metrics::FlightEnd::CrashGround, "{r:?}");
    let v = r.touchdown_speed.expect("touched down");
    assert!((5.0..5.5).contains(&v), "touchdown at {v} m/s");
    assert!(env.vehicle().state.p.z >= -1.5, "nothing flies below the plane");
}

#[test]
fn hovering_reaches_the_time_limit_as_a_truncation() {
    let p = VehicleParams::paper();
    let mut env = Env::new(EnvConfig::for_mode(p, 1), 0);
    env.reset();
    let a = hover_speeds(&p, &[0.15; 4]).map(|n| n / p.n_max);
    let mut n = 0;
    let last = loop {
        let s = env.step(&a);
        n += 1;
        if s.done.is_done() {
            break s;
        }
    };
    assert_eq!((last.done, n), (Done::TimeLimit, 200));
}
