//! The companion's path for a stamped late state (issue 20's timing, issue 21's sensing): a
//! state taken `ages.state` before it arrived is corrected and its disturbance estimated at the
//! time it was taken, from the last stamped state predicted to that time with the commands that
//! acted meanwhile ([`crate::predict::predict`]), then predicted to now.
use super::Companion;
use crate::controller::Measurement;
use crate::predict::predict;
use crate::scenario::steppable_tau;
use crate::state::State;

impl Companion {
    /// The believed vehicle's state at the time `m` was taken, predicted from the last stamped
    /// state, and the span between the two; none unless they were taken one control interval
    /// apart (to half of one: a real-time link's states come at the control rate, with jitter).
    fn stamped_prior(&self, m: &Measurement, tau: f64) -> Option<(State, f64)> {
        let (dt, taken) = (self.params.control_dt, m.t - m.ages.state);
        let prev = self.prev.as_ref()?;
        let span = taken - (prev.t - prev.ages.state);
        ((span - dt).abs() <= 0.5 * dt)
            .then(|| (predict(&self.params, prev, taken, &self.history, steppable_tau(tau)).state, span))
    }

    /// [`Companion::track_disturbance`] for a stamped late state: the velocity the prior
    /// ([`Companion::stamped_prior`]) missed, over the span.
    pub(super) fn track_disturbance_aged(&mut self, m: &Measurement, tau: f64) {
        let miss = self.stamped_prior(m, tau).map(|(prior, span)| (m.state.v - prior.v) / span);
        self.estimate.take(miss, self.lag.noisy());
        self.prev = Some(*m);
    }

    /// [`Companion::estimate`] for a stamped late state: the observer's correction of the prior
    /// toward `m`, at the time `m` was taken (`m` itself without an observer or a prior).
    pub(super) fn estimate_aged(&mut self, m: &Measurement, tau: f64) -> Measurement {
        let Some(mut f) = self.filter.take() else { return *m };
        let est = match self.stamped_prior(m, tau) {
            Some((prior, _)) => Measurement { state: f.correct(&m.state, &prior, &mut self.accel), ..*m },
            None => *m,
        };
        self.filter = Some(f);
        self.prev = Some(est);
        est
    }

    /// The stamped late state of `m` predicted to `m.t` (see the module docs of
    /// [`crate::companion`]); the rotor speeds predicted too when the feedback is `late`.
    pub(super) fn predict_aged(&self, m: &Measurement, tau: f64, late: bool) -> Measurement {
        let v = predict(&self.params, m, m.t, &self.history, steppable_tau(tau));
        let rotors = if late { v.rotors } else { m.rotors };
        Measurement { t: m.t, state: v.state, arms: m.arms, rotors, ages: Default::default() }
    }
}
