//! One control interval of the autopilot: the mode's command, the aborts that lead to the
//! recovery controller, and the output check before the command goes out.
use ccdrl_sitl::controller::{Controller, Measurement};
use ccdrl_sitl::metrics::tilt;
use ccdrl_sitl::node::Severity;
use ccdrl_sitl::recovery::{descent, Recovery, RecoveryGains};
use ccdrl_sitl::trajectory::RefPoint;
use ccdrl_sitl::{command_wire, Command};
use nalgebra::Vector3;

use super::age::Gate;
use super::pilot::check_output;
use super::{Active, Autopilot, FlightMode, Latest, LogRow, Out, Tunables, LAND_RATE};

/// Why a mission hands over to the recovery controller, if it must.
fn divergence(m: &Measurement, err: f64, tun: &Tunables) -> Option<String> {
    if err.is_nan() || err > tun.crash_distance {
        return Some(format!("abort: error {err:.2} m > {:.2} m, recovery", tun.crash_distance));
    }
    let tilt = tilt(&m.state.q);
    if tilt > tun.max_tilt {
        return Some(format!("abort: tilt {:.0} deg > {:.0}, recovery", tilt.to_degrees(), tun.max_tilt.to_degrees()));
    }
    let rate = m.state.w.amax();
    if rate > tun.max_rate {
        return Some(format!("abort: rate {rate:.1} rad/s > {:.1}, recovery", tun.max_rate));
    }
    None
}

impl Autopilot {
    /// One control interval on the latest state, if it is not too old (FS_STATE_AGE, [`super::age`]).
    pub(super) fn gated_tick(&mut self, l: Latest, tun: &Tunables) {
        if self.mode == FlightMode::Idle || self.stale || self.monitor.fault().is_some() {
            return;
        }
        match self.age.gate(l.m.ages.state, tun.max_state_age) {
            Gate::Fly => {}
            Gate::Skip => return,
            Gate::Trip(text) => {
                self.say(Severity::Critical, text);
                return;
            }
            Gate::Resume(text) => self.say(Severity::Notice, text),
        }
        if matches!(self.active, Active::Mission { .. }) {
            if let Some(text) = self.age.news(l.m.ages.state) {
                self.say(Severity::Info, text);
            }
        }
        self.tick(l, tun);
    }

    /// One control interval on the latest state.
    pub(super) fn tick(&mut self, l: Latest, tun: &Tunables) {
        if self.mode == FlightMode::Idle || self.stale || self.monitor.fault().is_some() {
            return;
        }
        let p = self.setup.params;
        let cmd = match self.active {
            Active::None => return,
            Active::Mission { .. } => match self.mission_cmd(l, tun) {
                Some(c) => c,
                None => return,
            },
            Active::Hold { .. } | Active::Land { .. } => match self.recovery_cmd(l) {
                Some(c) => c,
                None => return,
            },
        };
        // The range was checked (the mission's by `Pilot::tick`, the recovery's in `recovery_cmd`);
        // the encoding clamps into the wire's ranges (MAVLINK.md).
        let controls = command_wire::encode_command(&cmd, &p);
        let out = Out::Actuate { t_us: l.t_us, cmd, controls, armed: true };
        self.sent_for = Some((l.t_us, out.clone()));
        self.out.push(out);
    }

    /// The mission's command, or `None` when the tick ended otherwise (complete, or handed
    /// over to recovery, which then produced the command itself).
    fn mission_cmd(&mut self, l: Latest, tun: &Tunables) -> Option<Command> {
        let Active::Mission { t0, steps, .. } = &self.active else { return None };
        let (t0, steps) = (*t0, *steps);
        let p = self.setup.params;
        let m = l.m;
        let tm = m.t - t0;
        let k = (tm / p.control_dt).round() as usize;
        self.score_last_row(&m, tm, k >= steps);
        if k >= steps {
            self.say(Severity::Info, format!("mission complete at t={tm:.1}s ({steps} steps)"));
            if self.setup.lockstep {
                self.disarm(l.t_us);
            } else {
                self.enter_hold(&m);
                self.tick(l, tun);
            }
            return None;
        }
        let reference = self.setup.mission.reference.sample(tm);
        let err = (m.state.p - reference.p).norm();
        if let Some(why) = divergence(&m, err, tun) {
            self.say(Severity::Critical, why);
            self.enter_hold(&m);
            self.tick(l, tun);
            return None;
        }
        let mm = Measurement { t: tm, ..m };
        let Active::Mission { pilot, said, .. } = &mut self.active else { return None };
        let tick = pilot.tick(&mm);
        let status = pilot.status();
        let news = (status != *said).then(|| std::mem::replace(said, status.clone()));
        if let (Some(_), Some(text)) = (news, status) {
            self.say(Severity::Notice, text);
        }
        let tick = match tick {
            Ok(t) => t,
            Err(fault) => {
                self.report.withheld += 1;
                self.say(Severity::Critical, format!("controller {fault}: withheld, recovery"));
                self.enter_hold(&m);
                self.tick(l, tun);
                return None;
            }
        };
        let mut cmd = tick.cmd;
        self.arms.limit(&mut cmd.arm_setpoints, tun.arm_rate, p.control_dt);
        let row = LogRow::new(tm, &m.state, &tick.reference, &cmd, m.arms, f64::NAN);
        self.report.log.push(row.timed(m.ages.state, self.age.offset()));
        if let Some(text) = self.arms.sent(&cmd.arm_setpoints, tm, &self.setup.mission) {
            self.say(Severity::Info, text);
        }
        Some(cmd)
    }

    /// The reward of the previous log row (eq. 20b), from the state measured now: the
    /// companion's own record of the flight (the vehicle scores the true state).
    fn score_last_row(&mut self, m: &Measurement, tm: f64, last: bool) {
        let Some(row) = self.report.log.last_mut().filter(|r| r.reward.is_nan()) else { return };
        let rw = ccdrl_sitl::reward::RewardParams::default();
        let obs = ccdrl_sitl::observation::observe(&m.state, &self.setup.mission.reference.sample(tm));
        row.reward = rw.reward(&obs, &row.rotors, ccdrl_sitl::reward::StepKind::of(rw.is_crash(&obs), last));
    }

    /// The recovery controller's command in Hold (position) or Land (descent to touchdown).
    fn recovery_cmd(&mut self, l: Latest) -> Option<Command> {
        let m = l.m;
        let lockstep_over = match &self.active {
            Active::Hold { t0, .. } => self.setup.lockstep && m.t - *t0 >= self.setup.mission.duration - 1e-9,
            _ => false,
        };
        if lockstep_over {
            // Lockstep: a run never continues past the mission; the vehicle stops there.
            self.say(Severity::Info, "mission time over: motors off".into());
            self.disarm(l.t_us);
            return None;
        }
        let (rec, r, arms) = match &mut self.active {
            Active::Hold { rec, at, arms, .. } => (rec, RefPoint::new(*at, Vector3::zeros(), Vector3::zeros()), *arms),
            Active::Land { rec, from, t0, arms } => (rec, descent(*from, m.t - *t0, LAND_RATE), *arms),
            _ => return None,
        };
        let rotors = rec.update(&m, &r);
        if let Err(fault) = check_output(&rotors, self.setup.params.n_max) {
            // The recovery controller itself failed: nothing better to hand over to.
            self.report.withheld += 1;
            self.say(Severity::Critical, format!("recovery {fault}: withheld"));
            return None;
        }
        Some(Command { rotors, arm_setpoints: arms })
    }

    /// Motors off and idle.
    pub(super) fn disarm(&mut self, t_us: u64) {
        let p = self.setup.params;
        let cmd = Command { rotors: [0.0; 4], arm_setpoints: self.arms.last().unwrap_or([p.l_min; 4]) };
        let controls = command_wire::encode_command(&cmd, &p);
        let out = Out::Actuate { t_us, cmd, controls, armed: false };
        self.sent_for = Some((t_us, out.clone()));
        self.out.push(out);
        self.mode = FlightMode::Idle;
        self.set_active(Active::None);
    }

    /// Hands over to the recovery controller holding the current position.
    pub(super) fn enter_hold(&mut self, m: &Measurement) {
        let arms = self.arms.last().unwrap_or(m.arms);
        let mut rec = Box::new(Recovery::new(self.setup.params, RecoveryGains::default()));
        Controller::reset(rec.as_mut());
        let t0 = match self.active {
            Active::Mission { t0, .. } | Active::Hold { t0, .. } | Active::Land { t0, .. } => t0,
            Active::None => m.t,
        };
        self.set_active(Active::Hold { rec, at: m.state.p, arms, t0 });
        self.mode = FlightMode::Hold;
    }
}
