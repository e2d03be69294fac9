//! The geometry-aware PID baseline flies the 20 s figure-8 in every one of the 16 arm modes and
//! while the arms move, without a crash or a large tracking error.
use ccdrl::flight::{fly, FlyOptions};
use ccdrl::sitl::mission::{ArmPlan, Mission};
use ccdrl::sitl::pid::{GeometricPid, PidGains};
use ccdrl::sitl::trajectory::Reference;
use ccdrl::sitl::VehicleParams;

fn mission(arms: ArmPlan) -> Mission {
    Mission {
        name: "t".into(),
        description: String::new(),
        duration: 20.0,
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
fn pid_flies_the_figure8_in_every_mode() {
    let p = VehicleParams::paper();
    for k in 1..=16 {
        let r = fly_pid(ArmPlan::Fixed { lengths: p.mode_arms(k) });
        eprintln!("mode {k:2}: reward {:.2} rmse {:.4} max {:.4}", r.reward, r.rmse, r.max_error);
        assert!(!r.crashed, "mode {k} crashed");
        assert_eq!(r.steps, 200);
        assert!(r.rmse < 0.1, "mode {k}: rmse {}", r.rmse);
    }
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
