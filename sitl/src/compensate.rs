//! Latency and motor-lag compensation around any flight controller (issue 9): a controller built,
//! or trained, for the paper's vehicle (ideal motors, an immediate measurement) flown on one
//! whose rotors lag and whose measurement arrives late. Both are estimated online from the
//! actuator feedback; nothing is configured.
//!
//! MODEL.md ("The ground, uncertainty and disturbances"): the plant's rotors may lag,
//! n' = (n_cmd - n)/tau, and the measurement (state, arms and rotor speeds) may reach the
//! controller d = 0, 1 or 2 control steps late, stamped with the current time. The rotor speeds
//! are measured exactly ([`crate::sensor`]), and the wrapper knows every command it sent, so:
//!
//! **Estimate.** Seen with latency d, the measured speeds at tick k are the rotors' response to
//! the command of tick k-1-d: n_k - c = e (n_{k-1} - c) with c = c_{k-1-d} and e = exp(-T/tau)
//! (e = 0 for ideal motors). One [`LagEstimator`] per candidate d fits that first-order response
//! with its own alignment of the commands; only the right d explains the ticks (to 0.1 %, the
//! estimator's test), so the estimate is the candidate that has explained the most rotor
//! movement (ties: the smaller d), and tau is its fit.
//!
//! **Latency.** With d > 0 the delayed measurement is advanced by the d commands sent since it
//! was taken, integrating the vehicle the controller believes in (its profile with the estimated
//! tau; arms held) over d control steps: a predictor in the manner of a Smith predictor, exact
//! for the nominal plant.
//!
//! **Motor lag** (as the recovery controller does it, [`crate::recovery_rotors`]). With a lag the
//! inner controller gets the **lead state** (the predicted measurement advanced by tau with the
//! wrench of its rotor speeds, [`lead`]), which obeys the lag-free dynamics driven by the
//! lag-free command, and the reference advanced by tau (p + v tau + a tau^2 / 2, v + a tau), so
//! the lead state tracking r(t + tau) puts the vehicle on it a time tau later. Its ideal-rotor
//! speeds n_a become the commands whose lag-free equivalent over the hold is n_a^2
//! ([`HoldResponse::command`]; thrust and torques are linear in the n_i^2), clamped to what a
//! rotor can reach. What is left of the lag is each rotor's own decay e, a stable pole.
//!
//! **Sensor noise.** Told the sensor's noise ([`Compensated::with_sensor_noise`]), the wrapper first
//! replaces the measured state by an observer's estimate ([`crate::state_filter`]): the believed
//! vehicle's one-step prediction from the last estimate, with the command that moved it, corrected
//! toward the measurement.
//!
//! With no latency and no lag estimated (the nominal world) and no noise told, the wrapper is the
//! inner controller, tick for tick.
use crate::controller::{Controller, Measurement};
use crate::mass::{hub_inertia, mass_props};
use crate::params::VehicleParams;
use crate::recovery_rotors::{lead, HoldResponse, LagEstimator};
use crate::scenario::SensorSpec;
use crate::scenario::MIN_MOTOR_TAU;
use crate::state_filter::{ProcessNoise, StateFilter};
use crate::trajectory::RefPoint;
use crate::vehicle::{Command, Vehicle};
use nalgebra::{Matrix3, Vector3};

/// Largest latency considered, control steps (MODEL.md: d = 0, 1, 2).
pub const MAX_LATENCY: usize = 2;

/// How far (s) the lag estimate moves before [`Controller::status`] reports it again.
pub const REPORT_TAU_STEP: f64 = 0.005;

/// A controller with latency and motor-lag compensation (see the module docs).
pub struct Compensated<C> {
    inner: C,
    params: VehicleParams,
    j_hub: Matrix3<f64>,
    /// One estimator per candidate latency d = 0..=MAX_LATENCY.
    fits: [LagEstimator; MAX_LATENCY + 1],
    /// The commands sent, newest first (c_{k-1}, c_{k-2}, ...).
    sent: Vec<[f64; 4]>,
    /// The estimates last reported by [`Controller::status`] (latency, tau).
    reported: (usize, f64),
    /// The observer for a noisy sensor ([`Compensated::with_sensor_noise`]), and its last estimate.
    filter: Option<StateFilter>,
    prev: Option<Measurement>,
    /// The observer's estimate of the unmodelled acceleration, world frame, m/s^2.
    accel: Vector3<f64>,
}

/// The reference `tau` seconds ahead, to second order.
pub fn advance(r: &RefPoint, tau: f64) -> RefPoint {
    RefPoint { p: r.p + r.v * tau + r.a * (0.5 * tau * tau), v: r.v + r.a * tau, a: r.a, j: r.j }
}

impl<C: Controller> Compensated<C> {
    /// `inner` flying the vehicle it believes in, `params` (its motor_tau is the lag prior).
    pub fn new(inner: C, params: VehicleParams) -> Self {
        let fit = LagEstimator::new(params.motor_tau, params.control_dt);
        Compensated {
            inner,
            j_hub: hub_inertia(&params),
            fits: std::array::from_fn(|_| fit.clone()),
            sent: Vec::with_capacity(MAX_LATENCY + 1),
            reported: (0, 0.0),
            params,
            filter: None,
            prev: None,
            accel: Vector3::zeros(),
        }
    }

    /// Told the sensor's `noise` (its `latency` is not used: it is estimated): the observer
    /// ([`crate::state_filter`], the default process noise) on the measurement, each tick's
    /// measurement corrected toward the believed vehicle's prediction from the last estimate and
    /// the command that moved it. An exact sensor gives no observer.
    pub fn with_sensor_noise(mut self, noise: &SensorSpec) -> Self {
        let f = StateFilter::new(noise, &ProcessNoise::default(), self.params.control_dt);
        self.filter = (!f.is_identity()).then_some(f);
        self
    }

    /// The believed vehicle (its profile with motor lag `tau`) from `from`, stepped by `cmds`
    /// (oldest first) toward the arm setpoints `arms`.
    fn on_model<'a>(
        &self,
        from: &Measurement,
        cmds: impl Iterator<Item = &'a [f64; 4]>,
        arms: [f64; 4],
        tau: f64,
    ) -> Vehicle {
        let params = VehicleParams { motor_tau: if tau >= MIN_MOTOR_TAU { tau } else { 0.0 }, ..self.params };
        let mut v = Vehicle::new(params, from.state, from.arms);
        v.rotors = from.rotors;
        for c in cmds {
            v.step(&Command { rotors: *c, arm_setpoints: arms });
        }
        v
    }

    /// The measurement `m` as the observer estimates it (`m` itself without one). With latency
    /// `d`, the command that moved the vehicle since the last measurement is c_{k-1-d}.
    fn estimate(&mut self, m: &Measurement, d: usize, tau: f64) -> Measurement {
        let Some(f) = self.filter else { return *m };
        let est = match (&self.prev, self.sent.get(d)) {
            (Some(prev), Some(c)) => {
                let predicted = self.on_model(prev, std::iter::once(c), m.arms, tau).state;
                Measurement { state: f.correct(&m.state, &predicted, &mut self.accel), ..*m }
            }
            _ => *m,
        };
        self.prev = Some(est);
        est
    }

    /// The latency estimated so far, control steps.
    pub fn latency_estimate(&self) -> usize {
        let mut best = 0;
        for d in 1..=MAX_LATENCY {
            if self.fits[d].evidence() > self.fits[best].evidence() {
                best = d;
            }
        }
        best
    }

    /// The motor time constant estimated so far, s (0: ideal motors).
    pub fn motor_tau_estimate(&self) -> f64 {
        self.fits[self.latency_estimate()].tau()
    }

    /// The measurement `m` (taken `d` steps ago) advanced by the `d` commands sent since, on the
    /// believed vehicle with motor lag `tau`.
    fn predict(&self, m: &Measurement, d: usize, tau: f64) -> Measurement {
        let v = self.on_model(m, self.sent[..d].iter().rev(), m.arms, tau);
        Measurement { t: m.t, state: v.state, arms: v.arms, rotors: v.rotors }
    }
}

impl<C: Controller> Controller for Compensated<C> {
    fn name(&self) -> String {
        self.inner.name()
    }

    fn reset(&mut self) {
        self.inner.reset();
        self.fits.iter_mut().for_each(LagEstimator::reset);
        self.sent.clear();
        self.reported = (0, 0.0);
        self.prev = None;
        self.accel = Vector3::zeros();
    }

    fn update(&mut self, m: &Measurement, r: &RefPoint) -> [f64; 4] {
        self.fits.iter_mut().for_each(|f| f.observe(m));
        let d = self.latency_estimate();
        let (tau, decay) = (self.fits[d].tau(), self.fits[d].decay());
        let est = self.estimate(m, d, tau);
        let now = if d > 0 && self.sent.len() >= d { self.predict(&est, d, tau) } else { est };
        let cmd = if tau > 0.0 {
            let p = &self.params;
            let props = mass_props(p, &self.j_hub, &now.arms);
            let n_a = self.inner.update(&lead(p, &props, &now, tau), &advance(r, tau));
            let h = HoldResponse::new(decay);
            std::array::from_fn(|i| h.command(now.rotors[i], n_a[i] * n_a[i], p.n_max))
        } else {
            self.inner.update(&now, r)
        };
        // Candidate d pairs this measurement with the command that moves its rotors next, c_{k-d}.
        self.sent.insert(0, cmd);
        self.sent.truncate(MAX_LATENCY + 1);
        for (d, f) in self.fits.iter_mut().enumerate() {
            match self.sent.get(d) {
                Some(c) => f.record(m, c),
                None => f.skip(),
            }
        }
        // The report moves on a new latency or a lag 5 ms away from the one reported.
        if d != self.reported.0 || (tau - self.reported.1).abs() > REPORT_TAU_STEP {
            self.reported = (d, tau);
        }
        cmd
    }

    fn status(&self) -> Option<String> {
        let (d, tau) = self.reported;
        (d > 0 || tau > 0.0).then(|| {
            // At most 44 characters: a STATUSTEXT carries 50.
            format!("compensating: delay {d} step{}, motor lag {:.0} ms", if d == 1 { "" } else { "s" }, tau * 1e3)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pid::{GeometricPid, PidGains};
    use crate::state::State;

    fn meas(t: f64, rotors: [f64; 4]) -> Measurement {
        Measurement { t, state: State::at_rest(Vector3::zeros()), arms: [0.2; 4], rotors }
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
