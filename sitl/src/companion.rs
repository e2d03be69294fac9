//! The companion's front end (issues 9, 20, 21): what stands between the measurement and any flight
//! controller, and between its command and the rotors. [`crate::compensate::Compensated`] wraps a
//! [`Controller`](crate::controller::Controller) in it for flight; the training environment
//! ([`crate::env`]) steps the same front end around the policy being trained, so a policy's inputs
//! in training are distributed as in flight. Latency and motor-lag compensation: a controller built,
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
//! (e = 0 for ideal motors). One [`LagEstimator`](crate::lag_estimate::LagEstimator) per candidate d fits that first-order response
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
//! **Sensor noise.** Told the sensor's noise ([`Companion::with_sensor_noise`]), the wrapper first
//! replaces the measured state by an observer's estimate ([`crate::observer`]): the believed
//! vehicle's one-step prediction from the last estimate, with the command that moved it, corrected
//! toward the measurement.
//!
//! **A stamped late state** (issue 20, [`crate::predict`]). A state estimate whose age the
//! measurement carries ([`crate::controller::Ages`]: its time stamp, on the vehicle's clock) is
//! predicted from the time it was taken to the tick's time, one physics step at a time with the
//! commands that acted meanwhile, on the believed vehicle; the rotor feedback's own latency is
//! still the estimated d. With a noise told, the observer corrects it first, at the time it was
//! taken, from the last stamped estimate predicted to that time (`aged.rs`).
//!
//! **Noisy rotor telemetry** ([`crate::lag_robust`]). When the exact fits have rejected rotor
//! movement and none has explained more than it rejected (noise or rounding on the reported
//! speeds), the latency and tau come from the pooled robust fits instead.
//!
//! **Disturbance feedforward** (issue 21, [`Companion::with_disturbance_feedforward`], for a
//! classical controller that flies the reference acceleration: `ff:cascade`). The unmodelled
//! acceleration (gusts, mass and thrust errors) is the observer's estimate when it is told a
//! noise, else the velocity the believed vehicle's one-step prediction missed, over the step
//! ([`crate::disturbance`]: withheld while the misses look like noise); it is taken from the
//! reference acceleration (a_ref - d), as the oracle ([`crate::oracle`]) takes the true force.
//!
//! **Disturbance as gravity** (issue 21, [`Companion::with_gravity_frame`], for the policies of
//! every observation variant): the same estimate shown as part of gravity
//! ([`crate::gravity_frame`]); an `ff15` policy's reference acceleration is shown in that frame too.
//!
//! With no latency and no lag estimated (the nominal world) and no noise told, the wrapper is the
//! inner controller, tick for tick (the estimate is then exactly zero).
use crate::controller::Measurement;
use crate::disturbance::DisturbanceEstimate;
use crate::gravity_frame::GravityFrame;
use crate::lag_select::LagSelect;
use crate::mass::{hub_inertia, mass_props};
use crate::observer::Observer;
use crate::oracle::TrueGusts;
use crate::params::VehicleParams;
use crate::predict::History;
use crate::rotor_lag::{lead, HoldResponse};
use crate::scenario::steppable_tau;
use crate::scenario::SensorSpec;
use crate::trajectory::RefPoint;
use crate::vehicle::{Command, Vehicle};
use nalgebra::{Matrix3, Vector3};

mod aged;

pub use crate::lag_select::MAX_LATENCY;

/// How far (s) the lag estimate moves before [`crate::controller::Controller::status`] reports it again.
pub const REPORT_TAU_STEP: f64 = 0.005;

/// The front end's state: the lag and latency fits, the observer, the commands sent.
#[derive(Debug, Clone)]
pub struct Companion {
    params: VehicleParams,
    j_hub: Matrix3<f64>,
    /// The latency and motor-lag fits of the rotor feedback.
    lag: LagSelect,
    /// The commands sent and the rotor reports, for a stamped late state.
    history: History,
    /// The commands sent, newest first (c_{k-1}, c_{k-2}, ...).
    sent: Vec<[f64; 4]>,
    /// The estimates last reported by [`Companion::status`] (latency, tau).
    reported: (usize, f64),
    /// The observer for a noisy sensor ([`Companion::with_sensor_noise`]), and its last estimate.
    filter: Option<Observer>,
    prev: Option<Measurement>,
    /// The observer's estimate of the unmodelled acceleration, world frame, m/s^2.
    accel: Vector3<f64>,
    /// What [`Companion::back`] needs of the tick [`Companion::front`] began.
    pending: Option<Pending>,
    /// The disturbance feedforward is on, and its exact-sensor estimate (m/s^2, world; predicted
    /// from `prev`, which the observer does not use without a noise).
    feedforward: bool,
    estimate: DisturbanceEstimate,
    /// The disturbance shown as part of gravity ([`crate::gravity_frame`]) to a controller that
    /// does not fly the reference acceleration.
    gravity_frame: bool,
    /// An oracle's true gusts in place of the estimate ([`Companion::with_true_gusts`]).
    told: Option<TrueGusts>,
}

/// One tick between [`Companion::front`] and [`Companion::back`].
#[derive(Debug, Clone, Copy)]
struct Pending {
    /// The measurement as it arrived (the fits pair it with the command).
    raw: Measurement,
    /// The estimated latency (control steps), motor lag (s) and its decay per hold; the rotor
    /// speeds now.
    d: usize,
    tau: f64,
    decay: f64,
    rotors: [f64; 4],
    /// A stamped late state: the command goes into the history at this time.
    aged: Option<f64>,
    /// The frame the controller was shown the tick in.
    frame: GravityFrame,
}

/// The reference `tau` seconds ahead, to second order.
pub fn advance(r: &RefPoint, tau: f64) -> RefPoint {
    RefPoint { p: r.p + r.v * tau + r.a * (0.5 * tau * tau), v: r.v + r.a * tau, a: r.a, j: r.j }
}

impl Companion {
    /// The front end of a controller flying the vehicle it believes in, `params` (its motor_tau
    /// is the lag prior).
    pub fn new(params: VehicleParams) -> Self {
        Companion {
            j_hub: hub_inertia(&params),
            lag: LagSelect::new(&params),
            history: History::new(),
            sent: Vec::with_capacity(MAX_LATENCY + 1),
            reported: (0, 0.0),
            params,
            filter: None,
            prev: None,
            accel: Vector3::zeros(),
            pending: None,
            feedforward: false,
            estimate: DisturbanceEstimate::new(),
            gravity_frame: false,
            told: None,
        }
    }

    /// With `on`, the disturbance feedforward (see the module docs).
    pub fn with_disturbance_feedforward(mut self, on: bool) -> Self {
        self.feedforward = on;
        self
    }

    /// With `on`, the disturbance estimate shown to an error-state controller as part of gravity
    /// (see the module docs); ignored with the feedforward on.
    pub fn with_gravity_frame(mut self, on: bool) -> Self {
        self.gravity_frame = on;
        self
    }

    /// An oracle (issue 21 item 4): the flight's true gust acceleration over the coming control
    /// interval in place of the estimate, wherever the estimate would act (the feedforward or
    /// the gravity frame).
    pub fn with_true_gusts(mut self, gusts: TrueGusts) -> Self {
        self.told = Some(gusts);
        self
    }

    /// The unmodelled acceleration estimated so far (world, m/s^2): the observer's when there is
    /// one, else the exact sensor's (zero unless the feedforward is on).
    pub fn disturbance(&self) -> Vector3<f64> {
        if self.filter.is_some() {
            self.accel
        } else {
            self.estimate.value()
        }
    }

    /// The exact sensor's disturbance estimate ([`crate::disturbance`]): the velocity the believed
    /// vehicle's prediction from the last measurement (with the command that moved it, latency
    /// `d`) missed.
    fn track_disturbance(&mut self, m: &Measurement, d: usize, tau: f64) {
        let miss = self.one_step(m, d, tau).map(|predicted| (m.state.v - predicted.v) / self.params.control_dt);
        self.estimate.take(miss, self.lag.noisy());
        self.prev = Some(*m);
    }

    /// Told the sensor's `noise` (its `latency` is not used: it is estimated): the observer
    /// ([`crate::observer`]: two coupled filters, calm and gusty) on the measurement, each tick's
    /// measurement corrected toward the believed vehicle's prediction from the last estimate and
    /// the command that moved it. An exact sensor gives no observer.
    pub fn with_sensor_noise(mut self, noise: &SensorSpec) -> Self {
        let f = Observer::new(noise, self.params.control_dt, self.params.gravity);
        self.filter = (!f.is_identity()).then_some(f);
        self
    }

    /// Forgets the flight (a new one starts).
    pub fn reset(&mut self) {
        self.lag.reset();
        self.history.clear();
        self.sent.clear();
        self.reported = (0, 0.0);
        self.prev = None;
        self.accel = Vector3::zeros();
        self.filter.iter_mut().for_each(Observer::reset);
        self.pending = None;
        self.estimate = DisturbanceEstimate::new();
        if let Some(g) = &mut self.told {
            g.reset();
        }
    }

    /// The first half of a tick: what the controller is given for measurement `m` and reference
    /// point `r` (the estimate, predicted to now; with a motor lag the lead state and the
    /// reference advanced by tau). Call [`Companion::back`] with the controller's rotor speeds.
    pub fn front(&mut self, m: &Measurement, r: &RefPoint) -> (Measurement, RefPoint) {
        self.lag.observe(m);
        let (d, tau, decay) = self.lag.lag();
        let filtered = if self.lag.noisy() { Some(self.lag.filter_rotors(m, self.sent.get(d), decay)) } else { None };
        let raw = *m;
        let m = filtered.unwrap_or(raw);
        let aged = m.ages.state > 0.0;
        // The feedback's own stamp when it has one, else the estimated whole-step latency.
        let fb_age = if m.ages.feedback > 0.0 { m.ages.feedback } else { d as f64 * self.params.control_dt };
        if aged {
            self.history.reported(m.t - fb_age, m.rotors);
        }
        let est = if aged { self.estimate_aged(&m, tau) } else { self.estimate(&m, d, tau) };
        if (self.feedforward || self.gravity_frame) && self.filter.is_none() {
            if aged {
                self.track_disturbance_aged(&m, tau);
            } else {
                self.track_disturbance(&m, d, tau);
            }
        }
        let now = if aged {
            self.predict_aged(&est, tau, fb_age > 0.0)
        } else if d > 0 && self.sent.len() >= d {
            self.predict(&est, d, tau)
        } else {
            est
        };
        let dist = match &mut self.told {
            Some(g) => g.accel_from(m.t),
            None => self.disturbance(),
        };
        let shown = if self.gravity_frame && !self.feedforward { dist } else { Vector3::zeros() };
        let frame = GravityFrame::new(&shown, self.params.gravity);
        self.pending = Some(Pending { raw, d, tau, decay, rotors: now.rotors, aged: aged.then_some(m.t), frame });
        let r = if self.feedforward { RefPoint { a: r.a - dist, ..*r } } else { *r };
        let (m, r) = if tau > 0.0 {
            let props = mass_props(&self.params, &self.j_hub, &now.arms);
            (lead(&self.params, &props, &now, tau), advance(&r, tau))
        } else {
            (now, r)
        };
        (Measurement { state: frame.state(&m.state, &r), ..m }, frame.reference(&r))
    }

    /// The second half of a tick: the rotor command for the controller's rotor speeds `n_a`
    /// (with a motor lag, the command whose lag-free equivalent over the hold is n_a^2).
    ///
    /// # Panics
    /// If [`Companion::front`] did not begin the tick.
    pub fn back(&mut self, n_a: [f64; 4]) -> [f64; 4] {
        let Pending { raw, d, tau, decay, rotors, aged, frame } =
            self.pending.take().expect("Companion::back follows Companion::front");
        let n_a = frame.rotors(&self.params, || mass_props(&self.params, &self.j_hub, &raw.arms), n_a);
        let cmd = if tau > 0.0 {
            let h = HoldResponse::new(decay);
            std::array::from_fn(|i| h.command(rotors[i], n_a[i] * n_a[i], self.params.n_max))
        } else {
            n_a
        };
        // Candidate d pairs this measurement with the command that moves its rotors next, c_{k-d}.
        self.sent.insert(0, cmd);
        self.sent.truncate(MAX_LATENCY + 1);
        self.lag.record(&raw, &self.sent);
        if let Some(t) = aged {
            self.history.sent(t, Command { rotors: cmd, arm_setpoints: raw.arms });
        }
        // The report moves on a new latency or a lag 5 ms away from the one reported.
        if d != self.reported.0 || (tau - self.reported.1).abs() > REPORT_TAU_STEP {
            self.reported = (d, tau);
        }
        cmd
    }

    /// A status line when there is something to report (a latency or a motor lag).
    pub fn status(&self) -> Option<String> {
        let (d, tau) = self.reported;
        (d > 0 || tau > 0.0).then(|| {
            // At most 44 characters: a STATUSTEXT carries 50.
            format!("compensating: delay {d} step{}, motor lag {:.0} ms", if d == 1 { "" } else { "s" }, tau * 1e3)
        })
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
        let params = VehicleParams { motor_tau: steppable_tau(tau), ..self.params };
        let mut v = Vehicle::new(params, from.state, from.arms);
        v.rotors = from.rotors;
        for c in cmds {
            v.step(&Command { rotors: *c, arm_setpoints: arms });
        }
        v
    }

    /// The believed vehicle's state one step on from the last estimate `prev`, moved by the
    /// command c_{k-1-d} (latency `d`) toward `m`'s arm setpoints; none before the first, or when
    /// `prev` is not one control interval before `m`.
    fn one_step(&self, m: &Measurement, d: usize, tau: f64) -> Option<crate::state::State> {
        let (prev, c) = (self.prev.as_ref()?, self.sent.get(d)?);
        // The model steps one control interval: the last estimate must be that old (to half a
        // physics step; a real-time link's first ticks, or a stamped state, are not).
        if (m.t - prev.t - self.params.control_dt).abs() > 0.5 * self.params.physics_dt {
            return None;
        }
        Some(self.on_model(prev, std::iter::once(c), m.arms, tau).state)
    }

    /// The measurement `m` as the observer estimates it (`m` itself without one). With latency
    /// `d`, the command that moved the vehicle since the last measurement is c_{k-1-d}.
    fn estimate(&mut self, m: &Measurement, d: usize, tau: f64) -> Measurement {
        let Some(mut f) = self.filter.take() else { return *m };
        let est = match self.one_step(m, d, tau) {
            Some(predicted) => Measurement { state: f.correct(&m.state, &predicted, &mut self.accel), ..*m },
            None => *m,
        };
        self.filter = Some(f);
        self.prev = Some(est);
        est
    }

    /// The latency estimated so far, control steps.
    pub fn latency_estimate(&self) -> usize {
        self.lag.lag().0
    }

    /// The motor time constant estimated so far, s (0: ideal motors).
    pub fn motor_tau_estimate(&self) -> f64 {
        self.lag.lag().1
    }

    /// The measurement `m` (taken `d` steps ago) advanced by the `d` commands sent since, on the
    /// believed vehicle with motor lag `tau`.
    fn predict(&self, m: &Measurement, d: usize, tau: f64) -> Measurement {
        let v = self.on_model(m, self.sent[..d].iter().rev(), m.arms, tau);
        Measurement { t: m.t, state: v.state, arms: v.arms, rotors: v.rotors, ages: m.ages }
    }
}
