//! The recovery controller flown as a tracking controller (`--controller recovery`): holding, it
//! flies the reference's horizontal velocity as a feedforward, so a reference moving at a
//! constant speed is tracked without the lag of a position loop alone (with the feedforward's
//! sign flipped, 2 v / pos_gain = 0.72 m at 0.36 m/s). The failsafe's own references (a hold point, a
//! vertical descent) have no horizontal velocity, so no other test holds this term. Seen to fail
//! with `-=` for the `+=` of the reference velocity in `Recovery::acceleration` (the mutation
//! sample's): the error is then 0.720 m.
use ccdrl_sitl::controller::{Controller, Measurement};
use ccdrl_sitl::recovery::{Recovery, RecoveryGains};
use ccdrl_sitl::trajectory::RefPoint;
use ccdrl_sitl::{Command, State, Vehicle, VehicleParams};
use nalgebra::Vector3;

#[test]
fn holding_the_recovery_controller_tracks_a_reference_moving_at_constant_speed() {
    let p = VehicleParams::paper();
    let arms = [p.l_min; 4];
    let start = Vector3::new(0.0, 0.0, 1.5);
    let speed = Vector3::new(0.3, -0.2, 0.0);
    let mut v = Vehicle::new(p, State::at_rest(start), arms);
    v.rotors = ccdrl_sitl::hover_speeds(&p, &arms);
    let mut c = Recovery::new(p, RecoveryGains::default());
    c.reset();
    let mut worst: f64 = 0.0;
    for k in 0..100 {
        let r = RefPoint::new(start + speed * v.t, speed, Vector3::zeros());
        let m = Measurement { t: v.t, state: v.state, arms: v.arms, rotors: v.rotors, ages: Default::default() };
        let u = c.update(&m, &r);
        v.step(&Command { rotors: u, arm_setpoints: arms });
        if k >= 50 {
            let e = start + speed * v.t - v.state.p;
            worst = worst.max(e.norm());
        }
    }
    assert!(worst < 0.1, "from 5 s to 10 s the vehicle was up to {worst:.3} m off the moving reference");
}
