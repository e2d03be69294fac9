//! The geometry-aware PID baseline flies the 20 s figure-8 in every one of the 16 arm modes, with
//! the same reward in each, and while the arms move, without a crash or a large tracking error.
use ccdrl::flight::{fly, FlyOptions};
use ccdrl::sitl::mission::{ArmPlan, Mission};
use ccdrl::sitl::pid::{GeometricPid, PidGains};
use ccdrl::sitl::trajectory::Reference;
use ccdrl::sitl::VehicleParams;

/// Largest reward difference between modes taken for "the same".
const SAME_REWARD: f64 = 1e-6;

fn mission(arms: ArmPlan) -> Mission {
    Mission {
        name: "t".into(),
        description: String::new(),
        duration: 20.0,
        home: Default::default(),
        reference: Reference::figure8(),
        channels: vec![],
        arms,
    }
}

fn fly_pid(arms: ArmPlan) -> ccdrl::sitl::metrics::FlightReport {
    let p = VehicleParams::paper();
    let m = mission(arms);
    fly(&m, &p, &m.arms, Box::new(GeometricPid::new(p, PidGains::default())), &FlyOptions::default()).report
}

#[test]
fn pid_flies_the_figure8_in_every_mode_with_the_same_reward() {
    let p = VehicleParams::paper();
    let mut rewards = Vec::new();
    for k in 1..=16 {
        let r = fly_pid(ArmPlan::Fixed { lengths: p.mode_arms(k) });
        eprintln!("mode {k:2}: reward {:.6} rmse {:.6} max {:.6}", r.reward, r.rmse, r.max_error);
        assert!(!r.crashed, "mode {k} crashed");
        assert_eq!(r.steps, 200);
        assert!(r.rmse < 0.1, "mode {k}: rmse {}", r.rmse);
        rewards.push(r.reward);
    }
    // The PID inverts the model of each arm configuration exactly (mixer and CoM from the
    // measured arms), so the flight, and with it the reward, is the same in every mode (README).
    let (lo, hi) = rewards.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &r| (a.min(r), b.max(r)));
    eprintln!("reward {lo:.6} .. {hi:.6} over the 16 modes (spread {:.2e})", hi - lo);
    assert!(hi - lo < SAME_REWARD, "reward differs between modes: {rewards:?}");
    assert!((lo - 182.41).abs() < 0.005, "the README's figure: {lo}");
}

#[test]
fn pid_flies_the_figure8_while_every_arm_moves() {
    let r = fly_pid(ArmPlan::Sinusoid {
        mean: [0.2; 4],
        amplitude: [0.05, 0.05, 0.05, 0.05],
        period: [4.0, 5.0, 6.0, 7.0],
        phase: [0.0, 1.0, 2.0, 3.0],
    });
    eprintln!("moving arms: reward {:.2} rmse {:.4} max {:.4}", r.reward, r.rmse, r.max_error);
    assert!(!r.crashed);
    assert!(r.rmse < 0.1);
}
