//! A stamped late state predicted to the time its command acts (`ccdrl_sitl::predict`, issue 20):
//! the true vehicle flown by the PID along the paper's figure eight, its every physics step kept
//! (`Stepper::keep_history`); at each control tick the state taken 40 ms (and 150 ms) earlier,
//! rounded as on the wire (f32), is predicted to the tick with the commands that acted and the
//! rotor reports, and compared with the true state at the tick.
use ccdrl_sitl::controller::{Ages, Controller, Measurement};
use ccdrl_sitl::pid::{GeometricPid, PidGains};
use ccdrl_sitl::predict::{predict_state, History};
use ccdrl_sitl::reward::RewardParams;
use ccdrl_sitl::scenario::GroundSpec;
use ccdrl_sitl::stepper::{Course, Stepper};
use ccdrl_sitl::trajectory::Reference;
use ccdrl_sitl::wind::Wind;
use ccdrl_sitl::wire::quantise_state;
use ccdrl_sitl::world::World;
use ccdrl_sitl::{Command, State, Vehicle, VehicleParams};

/// The largest errors (position m, velocity m/s, attitude rad, rate rad/s) over the ticks from
/// 1 s to 6 s of the prediction of a state `age` s old, on a plant with motor lag `tau` (the
/// predictor told the same), and of the old state itself taken as now.
fn errors(age: f64, tau: f64) -> ([f64; 4], [f64; 4]) {
    let p = VehicleParams { motor_tau: tau, ..VehicleParams::paper() };
    let reference = Reference::figure8();
    let r0 = reference.sample(0.0);
    let course = Course {
        reference,
        world: World { channels: Vec::new() },
        reward: RewardParams::default(),
        ground: GroundSpec::default(),
        steps: 100,
    };
    let vehicle = Vehicle::new(p, State::at_rest(r0.p), [0.15; 4]);
    let mut st = Stepper::new(vehicle, course, Wind::calm());
    st.keep_history(0.5);
    let mut pid = GeometricPid::new(VehicleParams::paper(), PidGains::default());
    let mut h = History::new();
    let (mut pred, mut stale) = ([0.0f64; 4], [0.0f64; 4]);
    for k in 0..60 {
        let t = k as f64 * p.control_dt;
        let truth = st.vehicle.state;
        if t >= 1.0 {
            let then = st.at(t - age);
            let m = Measurement {
                t,
                state: then.state,
                arms: then.arms,
                rotors: then.rotors,
                ages: Ages { state: age, feedback: age },
            };
            let m = quantise_state(&m);
            h.reported(t - age, m.rotors);
            let got = predict_state(&p, &m, t, &h, tau);
            for (worst, s) in [(&mut pred, &got), (&mut stale, &m.state)] {
                let e =
                    [(s.p - truth.p).norm(), (s.v - truth.v).norm(), s.q.angle_to(&truth.q), (s.w - truth.w).norm()];
                for i in 0..4 {
                    worst[i] = worst[i].max(e[i]);
                }
            }
        }
        let now =
            Measurement { t, state: truth, arms: st.vehicle.arms, rotors: st.vehicle.rotors, ages: Ages::default() };
        let u = pid.update(&now, &reference.sample(t));
        let cmd = Command { rotors: u, arm_setpoints: [0.15; 4] };
        h.sent(t, cmd);
        st.step(&cmd);
    }
    (pred, stale)
}

/// Bounds, 40 ms and 150 ms old, ideal motors and 60 ms of motor lag: position 1e-6 m, velocity
/// 1e-6 m/s, attitude 1e-6 rad, rate 1e-5 rad/s. The predictor's model is the plant here (no
/// wind), so what is left is the wire's f32 rounding: measured at most 5.9e-8 m, 4.5e-8 m/s,
/// 1.9e-8 rad, 1.9e-7 rad/s (`--nocapture` prints them); the old state taken as now is off by
/// 3.5 cm / 13 cm at 40 / 150 ms (also asserted: at least 10 times the prediction's error).
///
/// Broken by predicting with the command one control step earlier than the one that acted
/// (`History::command_at(mid - 0.1)` in `predict`): the 40 ms position error is 8.4e-5 m.
#[test]
fn a_state_40_ms_and_150_ms_old_is_predicted_to_within_the_stated_error_of_the_true_state() {
    let bound = [1e-6, 1e-6, 1e-6, 1e-5];
    for (age, tau) in [(0.04, 0.0), (0.15, 0.0), (0.04, 0.06), (0.15, 0.06)] {
        let (pred, stale) = errors(age, tau);
        println!("age {age} s, tau {tau} s: predicted {pred:?}, unpredicted {stale:?}");
        for i in 0..4 {
            assert!(pred[i] < bound[i], "age {age}, tau {tau}: error {i} {:.3e} >= {:.0e}", pred[i], bound[i]);
        }
        assert!(stale[1] > 10.0 * pred[1] && stale[0] > 10.0 * pred[0], "the old state is off by more: {stale:?}");
    }
}
