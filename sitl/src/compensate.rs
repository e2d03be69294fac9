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
//! **Motor lag** (as the recovery controller does it, [`crate::rotor_lag`]). With a lag the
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
//! **A stamped late state** (issue 20, [`crate::predict`]). A state estimate whose age the
//! measurement carries ([`crate::controller::Ages`]: its time stamp, on the vehicle's clock) is
//! predicted from the time it was taken to the tick's time, one physics step at a time with the
//! commands that acted meanwhile, on the believed vehicle; the rotor feedback's own latency is
//! still the estimated d.
//!
//! **Noisy rotor telemetry** ([`crate::lag_robust`]). When the exact fits have rejected rotor
//! movement and none has explained more than it rejected (noise or rounding on the reported
//! speeds), the latency and tau come from the pooled robust fits instead.
//!
//! With no latency and no lag estimated (the nominal world) and no noise told, the wrapper is the
//! inner controller, tick for tick.
use crate::controller::{Controller, Measurement};
use crate::lag_robust::RobustLag;
use crate::mass::{hub_inertia, mass_props};
use crate::params::VehicleParams;
use crate::predict::History;
use crate::rotor_lag::{lead, HoldResponse, LagEstimator};
use crate::scenario::SensorSpec;
use crate::scenario::MIN_MOTOR_TAU;
use crate::state_filter::{steady_gain, ProcessNoise, StateFilter};
use crate::trajectory::RefPoint;
use crate::vehicle::{Command, Vehicle};
use nalgebra::{Matrix3, Vector3};

/// Largest latency considered, control steps (MODEL.md: d = 0, 1, 2).
pub const MAX_LATENCY: usize = 2;

/// How far (1 sigma, rad/s) the rotor model's one-hold prediction may be off.
pub const ROTOR_MODEL_SIGMA: f64 = 2.0;

/// A first-order fit's residual (rad/s, per rotor sample) above this means noisy telemetry.
pub const NOISE_FLOOR: f64 = 0.05;

/// With noisy telemetry, a longer latency must halve the shorter one's residual score.
pub const ROBUST_MARGIN: f64 = 0.5;

/// How far (s) the lag estimate moves before [`Controller::status`] reports it again.
pub const REPORT_TAU_STEP: f64 = 0.005;

/// A controller with latency and motor-lag compensation (see the module docs).
pub struct Compensated<C> {
    inner: C,
    params: VehicleParams,
    j_hub: Matrix3<f64>,
    /// One estimator per candidate latency d = 0..=MAX_LATENCY.
    fits: [LagEstimator; MAX_LATENCY + 1],
    /// The same candidates fitted for noisy telemetry.
    robust: [RobustLag; MAX_LATENCY + 1],
    /// The commands sent and the rotor reports, for a stamped late state.
    history: History,
    /// The profile's lag (tau, decay per hold), assumed while nothing is known.
    prior: (f64, f64),
    /// Noisy telemetry: the rotor speeds as the first-order model and the reports estimate them.
    rotor_est: Option<[f64; 4]>,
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
            robust: std::array::from_fn(|_| RobustLag::new(params.control_dt, 0.0)),
            history: History::new(),
            prior: (fit.tau(), fit.decay()),
            rotor_est: None,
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
        self.lag().0
    }

    /// The motor time constant estimated so far, s (0: ideal motors).
    pub fn motor_tau_estimate(&self) -> f64 {
        self.lag().1
    }

    /// True when the rotor telemetry is noisy (see the module docs): every exact candidate has
    /// rejected more rotor movement than it explained, or even the best pooled first-order fit
    /// of the candidates fitted so far leaves a residual above [`NOISE_FLOOR`] (the right one
    /// on exact telemetry leaves only f32 rounding, from its first tick).
    fn noisy(&self) -> bool {
        if self.fits.iter().all(|f| f.evidence() < 0.0) {
            return true;
        }
        // Candidates not fitted yet have an infinite residual; none fitted: not known yet.
        let best = self.robust.iter().map(RobustLag::residual_var).fold(f64::INFINITY, f64::min);
        best.is_finite() && best > NOISE_FLOOR * NOISE_FLOOR
    }

    /// The latency (control steps), tau (s) and decay per hold estimated so far.
    fn lag(&self) -> (usize, f64, f64) {
        let mut best = 0;
        for d in 1..=MAX_LATENCY {
            if self.fits[d].evidence() > self.fits[best].evidence() {
                best = d;
            }
        }
        if !self.noisy() {
            let f = &self.fits[best];
            return (best, f.tau(), f.decay());
        }
        if !self.robust.iter().all(|f| f.score().is_finite()) {
            return (0, self.prior.0, self.prior.1); // not enough ticks yet: the profile's lag
        }
        // A longer latency only when it explains the rotors clearly better (noise alone makes
        // the scores of a steady flight nearly equal).
        let mut d = 0;
        for k in 1..=MAX_LATENCY {
            if self.robust[k].score() < ROBUST_MARGIN * self.robust[d].score() {
                d = k;
            }
        }
        (d, self.robust[d].tau(), self.robust[d].decay())
    }

    /// Noisy telemetry: the reported rotor speeds `m.rotors` (latency `d`, decay `decay` per
    /// hold) corrected from the first-order model's prediction, n = c + (n_prev - c) e with c the
    /// command that moved them, by the steady-state gain ([`steady_gain`]) for the noise the
    /// robust fit measured and a model error of [`ROTOR_MODEL_SIGMA`] per hold.
    fn filter_rotors(&mut self, m: &Measurement, d: usize, decay: f64) -> Measurement {
        let noise = self.robust.iter().map(RobustLag::residual_var).fold(f64::INFINITY, f64::min).sqrt();
        let est = match (self.rotor_est, self.sent.get(d)) {
            (Some(prev), Some(c)) if noise.is_finite() => {
                let k = steady_gain(ROTOR_MODEL_SIGMA, noise);
                std::array::from_fn(|i| {
                    let pred = c[i] + (prev[i] - c[i]) * decay;
                    pred + k * (m.rotors[i] - pred)
                })
            }
            _ => m.rotors,
        };
        self.rotor_est = Some(est);
        Measurement { rotors: est, ..*m }
    }

    /// The stamped late state of `m` predicted to `m.t` (see the module docs); the rotor speeds
    /// predicted too when the feedback is `late`.
    fn predict_aged(&self, m: &Measurement, tau: f64, late: bool) -> Measurement {
        let tau = if tau >= MIN_MOTOR_TAU { tau } else { 0.0 };
        let v = crate::predict::predict(&self.params, m, m.t, &self.history, tau);
        let rotors = if late { v.rotors } else { m.rotors };
        Measurement { t: m.t, state: v.state, arms: m.arms, rotors, ages: Default::default() }
    }

    /// The measurement `m` (taken `d` steps ago) advanced by the `d` commands sent since, on the
    /// believed vehicle with motor lag `tau`.
    fn predict(&self, m: &Measurement, d: usize, tau: f64) -> Measurement {
        let v = self.on_model(m, self.sent[..d].iter().rev(), m.arms, tau);
        Measurement { t: m.t, state: v.state, arms: v.arms, rotors: v.rotors, ages: m.ages }
    }
}

impl<C: Controller> Controller for Compensated<C> {
    fn name(&self) -> String {
        self.inner.name()
    }

    fn reset(&mut self) {
        self.inner.reset();
        self.fits.iter_mut().for_each(LagEstimator::reset);
        self.robust.iter_mut().for_each(RobustLag::reset);
        self.history.clear();
        self.rotor_est = None;
        self.sent.clear();
        self.reported = (0, 0.0);
        self.prev = None;
        self.accel = Vector3::zeros();
    }

    fn update(&mut self, m: &Measurement, r: &RefPoint) -> [f64; 4] {
        self.fits.iter_mut().for_each(|f| f.observe(m));
        self.robust.iter_mut().for_each(|f| f.observe(m));
        let (d, tau, decay) = self.lag();
        let filtered = if self.noisy() { Some(self.filter_rotors(m, d, decay)) } else { None };
        let raw = m;
        let m = filtered.as_ref().unwrap_or(raw);
        let aged = m.ages.state > 0.0;
        // The feedback's own stamp when it has one, else the estimated whole-step latency.
        let fb_age = if m.ages.feedback > 0.0 { m.ages.feedback } else { d as f64 * self.params.control_dt };
        if aged {
            self.history.reported(m.t - fb_age, m.rotors);
        }
        let est = if aged { *m } else { self.estimate(m, d, tau) };
        let now = if aged {
            self.predict_aged(&est, tau, fb_age > 0.0)
        } else if d > 0 && self.sent.len() >= d {
            self.predict(&est, d, tau)
        } else {
            est
        };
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
        for (d, (f, r)) in self.fits.iter_mut().zip(self.robust.iter_mut()).enumerate() {
            match self.sent.get(d) {
                Some(c) => {
                    f.record(raw, c);
                    r.record(raw, c);
                }
                None => {
                    f.skip();
                    r.skip();
                }
            }
        }
        if aged {
            self.history.sent(m.t, Command { rotors: cmd, arm_setpoints: m.arms });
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
