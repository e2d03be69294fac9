//! Latency, motor-lag and sensor-noise compensation around any flight controller (issue 9): a
//! controller built, or trained, for the paper's vehicle (ideal motors, an immediate
//! measurement) flown on one whose rotors lag and whose measurement arrives late or noisy.
//! [`Compensated`] is the companion's front end ([`crate::companion::Companion`], whose module
//! docs give the estimates and the laws) wrapped around the controller: each tick the front end
//! turns the measurement into what the controller is given, and the controller's rotor speeds
//! into the command. With no latency and no lag estimated (the nominal world) and no noise told,
//! it is the inner controller, tick for tick.
use crate::companion::Companion;
use crate::controller::{Controller, Measurement};
use crate::oracle::TrueGusts;
use crate::params::VehicleParams;
use crate::scenario::SensorSpec;
use crate::trajectory::RefPoint;

pub use crate::companion::{advance, MAX_LATENCY};

/// A controller with latency and motor-lag compensation (see the module docs).
pub struct Compensated<C> {
    inner: C,
    front: Companion,
}

impl<C: Controller> Compensated<C> {
    /// `inner` flying the vehicle it believes in, `params` (its motor_tau is the lag prior).
    pub fn new(inner: C, params: VehicleParams) -> Self {
        let ff = inner.feeds_forward_acceleration();
        let gravity = inner.sees_disturbance_as_gravity();
        Compensated {
            inner,
            front: Companion::new(params).with_disturbance_feedforward(ff).with_gravity_frame(gravity),
        }
    }

    /// Told the sensor's `noise`: the observer on the measurement ([`Companion::with_sensor_noise`]).
    pub fn with_sensor_noise(mut self, noise: &SensorSpec) -> Self {
        self.front = self.front.with_sensor_noise(noise);
        self
    }

    /// With `on`, the disturbance estimate shown as part of gravity
    /// ([`Companion::with_gravity_frame`]; on by default for an error-state controller).
    pub fn with_gravity_frame(mut self, on: bool) -> Self {
        self.front = self.front.with_gravity_frame(on);
        self
    }

    /// An oracle: the flight's true gusts in place of the disturbance estimate
    /// ([`Companion::with_true_gusts`]).
    pub fn with_true_gusts(mut self, gusts: TrueGusts) -> Self {
        self.front = self.front.with_true_gusts(gusts);
        self
    }

    /// The latency estimated so far, control steps.
    pub fn latency_estimate(&self) -> usize {
        self.front.latency_estimate()
    }

    /// The motor time constant estimated so far, s (0: ideal motors).
    pub fn motor_tau_estimate(&self) -> f64 {
        self.front.motor_tau_estimate()
    }
}

impl<C: Controller> Controller for Compensated<C> {
    fn name(&self) -> String {
        self.inner.name()
    }

    fn reset(&mut self) {
        self.inner.reset();
        self.front.reset();
    }

    fn update(&mut self, m: &Measurement, r: &RefPoint) -> [f64; 4] {
        let (m, r) = self.front.front(m, r);
        let n_a = self.inner.update(&m, &r);
        self.front.back(n_a)
    }

    fn status(&self) -> Option<String> {
        self.front.status()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pid::{GeometricPid, PidGains};
    use crate::state::State;
    use crate::trajectory::RefPoint;
    use nalgebra::Vector3;

    fn meas(t: f64, rotors: [f64; 4]) -> Measurement {
        Measurement { t, state: State::at_rest(Vector3::zeros()), arms: [0.2; 4], rotors, ages: Default::default() }
    }

    fn pid() -> GeometricPid {
        GeometricPid::new(VehicleParams::paper(), PidGains::default())
    }

    /// Flies `c` against rotors with decay `e` per hold, seen `d` ticks late; returns it.
    fn fly(mut c: Compensated<GeometricPid>, e: f64, d: usize, ticks: usize) -> Compensated<GeometricPid> {
        let p = VehicleParams::paper();
        let r = RefPoint::new(Vector3::new(0.3, -0.2, 0.1), Vector3::zeros(), Vector3::zeros());
        let mut n = vec![[300.0, 320.0, 280.0, 310.0]; d + 1]; // newest last
        for k in 0..ticks {
            let seen = n[n.len() - 1 - d];
            let u = c.update(&meas(k as f64 * p.control_dt, seen), &r);
            let now = n[n.len() - 1];
            n.push(std::array::from_fn(|i| u[i] + (now[i] - u[i]) * e));
        }
        c
    }

    #[test]
    fn on_the_nominal_plant_it_is_the_inner_controller_tick_for_tick() {
        let p = VehicleParams::paper();
        let r = RefPoint::new(Vector3::new(0.1, 0.0, 0.0), Vector3::zeros(), Vector3::zeros());
        let (mut bare, mut comp) = (pid(), Compensated::new(pid(), p));
        let mut last = [0.0; 4];
        for k in 0..20 {
            let m = meas(k as f64 * p.control_dt, last);
            let (a, b) = (bare.update(&m, &r), comp.update(&m, &r));
            assert_eq!(a, b, "tick {k}");
            last = a;
        }
        assert_eq!((comp.latency_estimate(), comp.motor_tau_estimate()), (0, 0.0));
        assert_eq!(comp.status(), None, "nothing to report on the nominal plant");
    }

    #[test]
    fn it_finds_the_latency_and_the_motor_lag_from_the_rotor_feedback() {
        let p = VehicleParams::paper();
        for (tau, d) in [(0.0, 1), (0.0, 2), (0.06, 0), (0.06, 1), (0.03, 2)] {
            let e = if tau > 0.0 { (-p.control_dt / tau).exp() } else { 0.0 };
            let c = fly(Compensated::new(pid(), p), e, d, 15);
            assert_eq!(c.latency_estimate(), d, "tau {tau}, d {d}");
            assert!((c.motor_tau_estimate() - tau).abs() < 1e-6, "tau {tau}, d {d}: {}", c.motor_tau_estimate());
            let s = c.status().unwrap();
            assert!(
                s.contains(&format!("delay {d} step")) && s.contains(&format!("motor lag {:.0} ms", tau * 1e3)),
                "{s}"
            );
        }
    }
}
