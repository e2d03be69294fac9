//! The scenario world (MODEL.md "The ground, uncertainty and disturbances"): the ground, the
//! sensor's noise and latency, the gust process, and the plant/belief split, tested by their
//! laws and by exact reproducibility from the seed.
use ccdrl_sitl::controller::{Controller, Measurement};
use ccdrl_sitl::metrics::{FlightEnd, FlightReport};
use ccdrl_sitl::mission::{ArmPlan, Mission};
use ccdrl_sitl::pid::{GeometricPid, PidGains};
use ccdrl_sitl::scenario::{Scenario, SensorSpec, WindSpec};
use ccdrl_sitl::sensor::Sensor;
use ccdrl_sitl::stepper::{Course, Stepper};
use ccdrl_sitl::trajectory::Reference;
use ccdrl_sitl::wind::Wind;
use ccdrl_sitl::{hover_speeds, Command, State, Vehicle, VehicleParams};
use nalgebra::Vector3;

fn course(reference: Reference, steps: usize) -> Course {
    Course::open(reference, steps)
}

/// Open loop from rest at `z0` with every rotor at `frac` of the hover speed.
fn drop_test(z0: f64, frac: f64) -> (Stepper, Vec<f64>) {
    let p = VehicleParams::paper();
    let v = Vehicle::new(p, State::at_rest(Vector3::new(0.0, 0.0, z0)), [0.15; 4]);
    let r = Reference::Hover { position: [0.0, 0.0, z0] };
    let mut st = Stepper::new(v, course(r, 100), Wind::calm());
    let cmd = Command { rotors: hover_speeds(&p, &[0.15; 4]).map(|n| n * frac), arm_setpoints: [0.15; 4] };
    let mut z = Vec::new();
    for _ in 0..100 {
        let s = st.step(&cmd);
        z.push(st.vehicle.state.p.z);
        if s.end.is_over() {
            break;
        }
    }
    (st, z)
}

#[test]
fn a_gentle_touchdown_is_a_landing_and_the_vehicle_rests() {
    // 0.3 m above the ground's contact height, at 99 % of hover thrust: it settles slowly.
    let (st, z) = drop_test(-1.5 + 0.05 + 0.3, 0.99);
    let r = st.report();
    assert_eq!(r.end, FlightEnd::Landed, "{r:?}");
    let v = r.touchdown_speed.unwrap();
    assert!(v <= 0.5, "sink rate {v}");
    assert!(st.resting());
    assert!(st.vehicle.state.v.norm() == 0.0 && st.vehicle.state.w.norm() == 0.0);
    assert!(z.iter().all(|z| *z >= -1.5), "{z:?}");
}

#[test]
fn a_hard_touchdown_is_a_crash_and_nothing_goes_below_the_plane() {
    let (st, z) = drop_test(0.0, 0.0);
    let r = st.report();
    assert_eq!(r.end, FlightEnd::CrashGround, "{r:?}");
    assert!(r.crashed);
    let v = r.touchdown_speed.unwrap();
    assert!((5.0..5.6).contains(&v), "free fall of about 1.45 m: {v} m/s");
    // The hub sphere (0.05 m) rests on the plane: the CoM is never below z_g + hub radius.
    assert!(z.iter().all(|z| *z >= -1.5 + 0.05 - 1e-9), "{z:?}");
}

fn pid_flight(sc: &Scenario, secs: f64) -> (FlightReport, State) {
    let nominal = VehicleParams::paper();
    let mission = Mission {
        name: "t".into(),
        description: String::new(),
        duration: secs,
        home: Default::default(),
        reference: Reference::figure8(),
        channels: vec![],
        arms: ArmPlan::Fixed { lengths: [0.15; 4] },
    };
    let plant = sc.plant_params(&nominal);
    let mut st = Stepper::for_mission(&mission, &plant, sc);
    let mut sensor = Sensor::new(sc.sensor, sc.seed);
    // The controller believes the nominal profile (the plant/belief split).
    let mut pid = GeometricPid::new(nominal, PidGains::default());
    while !st.end().is_over() {
        let m: Measurement = sensor.measure(&st.vehicle, st.t());
        let u = pid.update(&m, &mission.reference.sample(m.t));
        st.step(&Command { rotors: u, arm_setpoints: [0.15; 4] });
    }
    (st.report(), st.vehicle.state)
}

fn cells() -> Vec<(&'static str, Scenario)> {
    let mut v = Vec::new();
    let mut add = |name, f: &dyn Fn(&mut Scenario)| {
        let mut s = Scenario { seed: 3, ..Default::default() };
        f(&mut s);
        v.push((name, s));
    };
    add("mass", &|s| s.plant.mass = 1.1);
    add("inertia", &|s| s.plant.inertia = 1.3);
    add("k_f", &|s| s.plant.k_f = 0.9);
    // k_m acts through the yaw torque: with symmetric arms the PID needs one only to correct a yaw
    // error, so this cell (and its base, below) start 0.5 rad off in yaw.
    add("k_m", &|s| {
        s.plant.k_m = 1.5;
        s.initial.attitude = [0.0, 0.0, 0.5];
    });
    add("motor_tau", &|s| s.plant.motor_tau = Some(0.03));
    add("arm_rate", &|s| s.plant.arm_rate = Some(0.05));
    add("noise", &|s| s.sensor = SensorSpec::gaussian(0.005, 0.025, 0.005, 0.01));
    add("latency", &|s| s.sensor.latency = 1);
    add("wind", &|s| s.wind = WindSpec { force: [0.3, 0.0, 0.0], sigma_g: 0.0, tau_g: 1.0 });
    add("gusts", &|s| s.wind.sigma_g = 0.5);
    add("initial", &|s| s.initial.attitude = [0.2, 0.0, 0.0]);
    v
}

#[test]
fn each_perturbation_changes_the_flight_and_its_seed_reproduces_it_exactly() {
    let (_, nominal) = pid_flight(&Scenario::default(), 3.0);
    let mut yawed = Scenario::default();
    yawed.initial.attitude = [0.0, 0.0, 0.5];
    let (_, nominal_yawed) = pid_flight(&yawed, 3.0);
    for (name, sc) in cells() {
        let nominal = if name == "k_m" { nominal_yawed } else { nominal };
        if name == "arm_rate" {
            continue; // fixed arms: the arm rate cannot show; it is tested with moving arms below
        }
        let (r1, s1) = pid_flight(&sc, 3.0);
        let (r2, s2) = pid_flight(&sc, 3.0);
        assert_eq!(r1, r2, "{name}: same seed, same report");
        assert_eq!(s1, s2, "{name}: same seed, same state");
        // Position, velocity and attitude at the end, in m, m/s and rad.
        let d = (s1.p - nominal.p).norm() + (s1.v - nominal.v).norm() + s1.q.angle_to(&nominal.q);
        assert!(d > 1e-4, "{name}: changed the 3 s end state by only {d}");
        let random = sc.sensor.sigma_p > 0.0 || sc.wind.sigma_g > 0.0;
        if random {
            let (_, s3) = pid_flight(&Scenario { seed: 4, ..sc }, 3.0);
            assert!((s3.p - s1.p).norm() > 1e-6, "{name}: another seed, another flight");
        }
    }
}

#[test]
fn the_arm_rate_of_the_plant_slows_the_arms() {
    let mut v_fast = Vehicle::new(VehicleParams::paper(), State::at_rest(Vector3::zeros()), [0.15; 4]);
    let slow = Scenario {
        plant: ccdrl_sitl::scenario::PlantSpec { arm_rate: Some(0.05), ..Default::default() },
        ..Default::default()
    };
    let mut v_slow =
        Vehicle::new(slow.plant_params(&VehicleParams::paper()), State::at_rest(Vector3::zeros()), [0.15; 4]);
    let cmd = Command { rotors: [374.418; 4], arm_setpoints: [0.25; 4] };
    v_fast.step(&cmd);
    v_slow.step(&cmd);
    assert!(
        (v_fast.arms[0] - 0.16).abs() < 1e-9 && (v_slow.arms[0] - 0.155).abs() < 1e-9,
        "{:?} {:?}",
        v_fast.arms,
        v_slow.arms
    );
}

fn mean_std(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    let var = x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (n - 1.0);
    (m, var.sqrt())
}

#[test]
fn sensor_noise_has_the_stated_mean_and_sigma() {
    let spec = SensorSpec::gaussian(0.01, 0.05, 0.01, 0.02);
    let mut s = Sensor::new(spec, 11);
    let v = Vehicle::new(VehicleParams::paper(), State::at_rest(Vector3::new(1.0, 2.0, 3.0)), [0.15; 4]);
    let n = 10_000;
    let mut cols: Vec<Vec<f64>> = (0..12).map(|_| Vec::with_capacity(n)).collect();
    for k in 0..n {
        let m = s.measure(&v, k as f64 * 0.1);
        let d = [
            m.state.p - v.state.p,
            m.state.v - v.state.v,
            (v.state.q.inverse() * m.state.q).scaled_axis(),
            m.state.w - v.state.w,
        ];
        for (i, x) in d.iter().flat_map(|d| d.iter()).enumerate() {
            cols[i].push(*x);
        }
    }
    let sig = [spec.sigma_p, spec.sigma_v, spec.sigma_att, spec.sigma_w];
    for (i, c) in cols.iter().enumerate() {
        let s0 = sig[i / 3];
        let (m, sd) = mean_std(c);
        let se_mean = s0 / (n as f64).sqrt();
        let se_sd = s0 / (2.0 * n as f64).sqrt();
        assert!(m.abs() < 3.0 * se_mean, "component {i}: mean {m} vs 3 SE {}", 3.0 * se_mean);
        assert!((sd - s0).abs() < 3.0 * se_sd, "component {i}: sd {sd} vs {s0} +- {}", 3.0 * se_sd);
    }
}

#[test]
fn latency_delivers_the_sample_of_d_steps_ago_stamped_now() {
    let p = VehicleParams::paper();
    let mut s = Sensor::new(SensorSpec { latency: 2, ..Default::default() }, 0);
    let mut truth = Vec::new();
    for k in 0..6usize {
        let v = Vehicle::new(p, State::at_rest(Vector3::new(k as f64, 0.0, 0.0)), [0.15; 4]);
        truth.push(v.state.p.x);
        let m = s.measure(&v, k as f64 * 0.1);
        assert_eq!(m.t, k as f64 * 0.1);
        assert_eq!(m.state.p.x, truth[k.saturating_sub(2)], "step {k}");
    }
}

#[test]
fn gusts_have_the_stationary_sigma_and_the_correlation_time() {
    let (sigma, tau, h) = (0.8, 1.0, 0.01);
    let mut w = Wind::new(WindSpec { force: [0.0; 3], sigma_g: sigma, tau_g: tau }, 5);
    let n = 400_000;
    let mut x = Vec::with_capacity(n);
    for _ in 0..n {
        x.push(w.force().x);
        w.advance(h);
    }
    let (m, sd) = mean_std(&x);
    // 4e5 samples correlated over 100 steps: about 2000 independent ones.
    let n_eff = n as f64 * h / (2.0 * tau);
    assert!(m.abs() < 3.0 * sigma / n_eff.sqrt(), "mean {m}");
    assert!((sd - sigma).abs() < 3.0 * sigma / (2.0 * n_eff).sqrt(), "sd {sd} vs {sigma}");
    // Autocorrelation at lag tau is exp(-1); the lag where it falls below 1/e is tau.
    let acf = |lag: usize| {
        let c: f64 = x.iter().zip(&x[lag..]).map(|(a, b)| (a - m) * (b - m)).sum::<f64>() / (n - lag) as f64;
        c / (sd * sd)
    };
    let at_tau = acf((tau / h) as usize);
    assert!((at_tau - (-1.0f64).exp()).abs() < 0.06, "acf(tau) = {at_tau}");
    let t_c = (1..400).find(|&l| acf(l) < (-1.0f64).exp()).unwrap() as f64 * h;
    assert!((t_c - tau).abs() < 0.15, "correlation time {t_c} s");
}
