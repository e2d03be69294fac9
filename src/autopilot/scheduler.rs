//! The arm-length scheduler: from a mission (reference, channels, vehicle limits, margins,
//! stagger) it plans each arm's setpoints over time — take off short, expand for flight (partly
//! where the next channel comes too soon), retract before each channel pass in time under the
//! arm rate limit, expand after it; with no channel, go to cruise from any takeoff length — and
//! checks its own plan against the predicted footprint before anything flies. Its laws are
//! tested from outside in `tests/scheduler_laws.rs`.
//!
//! The prediction flies the reference exactly: position p_ref(t), body z along a_ref + g e_z,
//! zero yaw (what a tracking controller converges to). `margin` absorbs the tracking error.
use ccdrl_sitl::mass::{hub_inertia, mass_props};
use ccdrl_sitl::mission::{ArmEvent, ArmPlan, Mission, ScheduleSpec};
use ccdrl_sitl::world::{airframe_spheres, Channel, Footprint};
use ccdrl_sitl::VehicleParams;
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

/// Sampling step of the prediction, s.
pub const SAMPLE_DT: f64 = 0.01;

/// Why a mission cannot be flown. Every variant names the channel (1-based, file order).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScheduleError {
    #[error("channel {channel}: slot too narrow even with the arms at {length:.3} m: clearance {clearance:.4} m < margin {margin:.4} m at t = {t:.2} s (slot width {width:.3} m)")]
    TooNarrow { channel: usize, length: f64, clearance: f64, margin: f64, t: f64, width: f64 },
    #[error("channel {channel}: too little time to retract: the footprint reaches the wall at t = {t_in:.2} s, but retracting from {from:.3} m to {to:.3} m (with stagger and lead) needs {needed:.2} s and only {available:.2} s are left")]
    NoTimeToRetract { channel: usize, t_in: f64, from: f64, to: f64, needed: f64, available: f64 },
    #[error("channel {channel}: the plan's own check failed: clearance {clearance:.4} m < margin {margin:.4} m at t = {t:.2} s")]
    CheckFailed { channel: usize, t: f64, clearance: f64, margin: f64 },
}

/// A time span in which the cruise-length footprint would come closer than the margin.
#[derive(Debug, Clone, PartialEq)]
pub struct Window {
    /// 0-based channel indices involved.
    pub channels: Vec<usize>,
    pub t_in: f64,
    pub t_out: f64,
}

/// The plan's check at one channel pass: predicted clearance at entry and exit and the minimum.
#[derive(Debug, Clone, PartialEq)]
pub struct PassCheck {
    /// 0-based channel index.
    pub channel: usize,
    pub t_entry: f64,
    pub t_exit: f64,
    pub clearance_entry: f64,
    pub clearance_exit: f64,
    pub min_clearance: f64,
}

/// A planned mission event, for STATUSTEXT and logs.
#[derive(Debug, Clone, PartialEq)]
pub struct Note {
    pub t: f64,
    pub text: String,
}

/// The scheduler's output: a timeline plan plus what it checked.
#[derive(Debug, Clone, PartialEq)]
pub struct Schedule {
    pub plan: ArmPlan,
    pub windows: Vec<Window>,
    pub checks: Vec<PassCheck>,
    pub notes: Vec<Note>,
}

/// The arm plan the pilot follows: fixed, timeline and sinusoid plans as written; a scheduled
/// plan is planned from the channels.
///
/// # Errors
/// A scheduled mission that cannot be flown (names the channel and why).
pub fn plan_arms(mission: &Mission, params: &VehicleParams) -> Result<ArmPlan, ScheduleError> {
    Ok(schedule(mission, params)?.map_or_else(|| mission.arms.clone(), |s| s.plan))
}

/// The scheduler's full output for a scheduled mission, `None` for other arm plans.
///
/// # Errors
/// As [`plan_arms`].
pub fn schedule(mission: &Mission, params: &VehicleParams) -> Result<Option<Schedule>, ScheduleError> {
    match &mission.arms {
        ArmPlan::Scheduled(spec) => plan(mission, spec, params).map(Some),
        _ => Ok(None),
    }
}

/// The attitude that tracks acceleration `a` with zero yaw: body z along a + g e_z.
pub fn predicted_attitude(a: &Vector3<f64>, g: f64) -> UnitQuaternion<f64> {
    let f = a + Vector3::new(0.0, 0.0, g);
    if f.norm() < 1e-9 {
        return UnitQuaternion::identity();
    }
    let b3 = f.normalize();
    let b2 = b3.cross(&Vector3::x()).normalize();
    let b1 = b2.cross(&b3);
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[b1, b2, b3])))
}

/// Clearance (m) of the rotor disks and hub to `c`'s walls with the vehicle's CoM at `p`,
/// attitude `q` and arm lengths `arms` (MODEL.md collision geometry).
pub fn footprint_clearance(
    prm: &VehicleParams,
    j_hub: &Matrix3<f64>,
    c: &Channel,
    p: &Vector3<f64>,
    q: &UnitQuaternion<f64>,
    arms: &[f64; 4],
) -> f64 {
    let (rotors, hub) = airframe_spheres(&mass_props(prm, j_hub, arms), p, q);
    Footprint::of(prm).clearance(c, &rotors, &hub)
}

/// The predicted flight of a scheduled mission: what every step of [`plan`] asks of it.
struct Predictor<'a> {
    prm: &'a VehicleParams,
    j_hub: Matrix3<f64>,
    mission: &'a Mission,
    spec: &'a ScheduleSpec,
}

impl Predictor<'_> {
    fn clearance(&self, ch: usize, t: f64, arms: &[f64; 4]) -> f64 {
        let r = self.mission.reference.sample(t);
        let q = predicted_attitude(&r.a, self.prm.gravity);
        footprint_clearance(self.prm, &self.j_hub, &self.mission.channels[ch], &r.p, &q, arms)
    }
}

/// Plans the arms of `mission` with `spec` for vehicle `prm`.
///
/// # Errors
/// A slot too narrow even retracted, too little time to retract, or a plan that fails its own
/// clearance check; each names the channel and the reason.
pub fn plan(mission: &Mission, spec: &ScheduleSpec, prm: &VehicleParams) -> Result<Schedule, ScheduleError> {
    let pred = Predictor { prm, j_hub: hub_inertia(prm), mission, spec };
    let n = (mission.duration / SAMPLE_DT).round() as usize;
    let times: Vec<f64> = (0..=n).map(|j| j as f64 * SAMPLE_DT).collect();
    // 1. Windows where the cruise footprint violates the margin, per channel, and the
    //    retracted footprint's fit inside them.
    let mut raw = pred.windows(&times);
    pred.check_retracted(&times, &raw)?;
    raw.sort_by(|a, b| a.t_in.total_cmp(&b.t_in));
    // 2. Merge windows too close to expand and retract in between.
    let windows = merge(raw, cycle(prm, spec));
    // 3. Events, 4. the plan's own check.
    let (plan, notes) = pred.events(&windows)?;
    let checks = pred.check_plan(&times, &plan, &windows)?;
    Ok(Schedule { plan, windows, checks, notes })
}

/// Step 2: windows (sorted by entry) closer than `cycle` s become one: the arms pass them
/// retracted. At exactly `cycle` apart there is just time to expand and retract in between.
pub fn merge(raw: Vec<Window>, cycle: f64) -> Vec<Window> {
    let mut windows: Vec<Window> = vec![];
    for w in raw {
        match windows.last_mut() {
            Some(last) if w.t_in - last.t_out < cycle => {
                last.t_out = last.t_out.max(w.t_out);
                if !last.channels.contains(&w.channels[0]) {
                    last.channels.push(w.channels[0]);
                }
            }
            _ => windows.push(w),
        }
    }
    windows
}

/// Time to move every arm from `from` to `to` at the rate limit, the last `3 stagger` after
/// the first, s.
pub fn move_time(prm: &VehicleParams, spec: &ScheduleSpec, from: f64, to: f64) -> f64 {
    (from - to).abs() / prm.arm_rate + 3.0 * spec.stagger
}

/// The shortest gap between two windows that leaves time to expand to cruise after the first
/// and be retracted again `lead` before the second, s.
pub fn cycle(prm: &VehicleParams, spec: &ScheduleSpec) -> f64 {
    move_time(prm, spec, spec.retract_to, spec.cruise) * 2.0 + 2.0 * spec.lead
}

impl Predictor<'_> {
    fn move_time(&self, from: f64, to: f64) -> f64 {
        move_time(self.prm, self.spec, from, to)
    }

    /// Step 1: per channel, the spans in which the cruise footprint comes closer than the margin.
    fn windows(&self, times: &[f64]) -> Vec<Window> {
        let cruise = [self.spec.cruise; 4];
        let mut raw: Vec<Window> = vec![];
        for ch in 0..self.mission.channels.len() {
            let mut start: Option<usize> = None;
            for (j, &t) in times.iter().enumerate() {
                let bad = self.clearance(ch, t, &cruise) < self.spec.margin;
                match (bad, start) {
                    (true, None) => start = Some(j),
                    (false, Some(s)) => {
                        raw.push(Window { channels: vec![ch], t_in: times[s], t_out: times[j - 1] });
                        start = None;
                    }
                    _ => {}
                }
            }
            if let Some(s) = start {
                raw.push(Window { channels: vec![ch], t_in: times[s], t_out: self.mission.duration });
            }
        }
        raw
    }

    /// Step 1's second half: the retracted footprint clears the margin inside every window.
    fn check_retracted(&self, times: &[f64], raw: &[Window]) -> Result<(), ScheduleError> {
        let (spec, short) = (self.spec, [self.spec.retract_to; 4]);
        for w in raw {
            let ch = w.channels[0];
            let (mut worst, mut at) = (f64::INFINITY, w.t_in);
            for &t in times.iter().filter(|t| **t >= w.t_in && **t <= w.t_out) {
                let c = self.clearance(ch, t, &short);
                if c < worst {
                    (worst, at) = (c, t);
                }
            }
            if worst < spec.margin {
                return Err(ScheduleError::TooNarrow {
                    channel: ch + 1,
                    length: spec.retract_to,
                    clearance: worst,
                    margin: spec.margin,
                    t: at,
                    width: self.mission.channels[ch].width,
                });
            }
        }
        Ok(())
    }

    /// Step 3: stagger the arms in `order`; every arm is at retract_to by t_in - lead and starts
    /// expanding at t_out + lead.
    fn events(&self, windows: &[Window]) -> Result<(ArmPlan, Vec<Note>), ScheduleError> {
        let (spec, rate, duration) = (self.spec, self.prm.arm_rate, self.mission.duration);
        let mut events: Vec<ArmEvent> = vec![];
        let mut notes: Vec<Note> = vec![];
        let names = |w: &Window| w.channels.iter().map(|c| (c + 1).to_string()).collect::<Vec<_>>().join(" and ");
        let mut length = spec.takeoff;
        let mut free_from = 0.0;
        let push_move = |events: &mut Vec<ArmEvent>, t0: f64, to: f64| {
            for (j, arm) in spec.order.iter().enumerate() {
                events.push(ArmEvent { t: round_ms(t0 + spec.stagger * j as f64), arm: *arm, to });
            }
        };
        for w in windows {
            let ch = w.channels[0];
            // Expand first, as far as there is time to expand and still retract before this
            // window (fully to cruise when the gap allows, else partly; not at all for < 1 cm).
            // From `length` up to `target` and back to retract_to fill the room exactly when
            // (target - length) / rate + (target - retract_to) / rate + 6 stagger = room, which
            // is `full`; capped at cruise the moves take less. Where `full` is below retract_to
            // (arms taking off shorter, little room) there is no way back: one move up to at
            // most retract_to, done within the room. So the expansion always ends before the
            // retraction starts, and the arms are no longer than retract_to `lead` before the
            // window (`tests/scheduler_laws.rs`).
            if length < spec.cruise {
                let room = w.t_in - spec.lead - free_from;
                let full = (rate * (room - 6.0 * spec.stagger) + length + spec.retract_to) / 2.0;
                let target = if full >= spec.retract_to {
                    full.min(spec.cruise)
                } else {
                    (length + rate * (room - 3.0 * spec.stagger)).min(spec.retract_to)
                };
                if target >= length + 0.01 {
                    push_move(&mut events, free_from, target);
                    notes.push(Note { t: free_from, text: format!("arms expanding to {target:.3} m") });
                    length = target;
                }
            }
            if length > spec.retract_to {
                let needed = self.move_time(length, spec.retract_to) + spec.lead;
                let start = w.t_in - needed;
                if start < free_from - 1e-9 {
                    return Err(ScheduleError::NoTimeToRetract {
                        channel: ch + 1,
                        t_in: w.t_in,
                        from: length,
                        to: spec.retract_to,
                        needed,
                        available: (w.t_in - free_from).max(0.0),
                    });
                }
                push_move(&mut events, start, spec.retract_to);
                notes.push(Note { t: start, text: format!("arms retracting for channel {}", names(w)) });
                length = spec.retract_to;
            }
            free_from = w.t_out + spec.lead;
            if free_from < duration {
                push_move(&mut events, free_from, spec.cruise);
                notes.push(Note { t: free_from, text: format!("channel {} passed, arms expanding", names(w)) });
                length = spec.cruise;
                free_from += self.move_time(spec.retract_to, spec.cruise);
            }
        }
        if windows.is_empty() && length != spec.cruise {
            push_move(&mut events, 0.0, spec.cruise);
            let verb = if length < spec.cruise { "expanding" } else { "retracting" };
            notes.push(Note { t: 0.0, text: format!("arms {verb} to cruise for flight") });
        }
        events.retain(|e| e.t < duration);
        notes.retain(|n| n.t < duration);
        events.sort_by(|a, b| a.t.total_cmp(&b.t));
        Ok((ArmPlan::Timeline { initial: [spec.takeoff; 4], events }, notes))
    }

    /// Step 4: follow the setpoints under the rate limit and require the predicted footprint to
    /// clear every wall by the margin at every sample, entries and exits included.
    fn check_plan(&self, times: &[f64], plan: &ArmPlan, windows: &[Window]) -> Result<Vec<PassCheck>, ScheduleError> {
        let (spec, prm) = (self.spec, self.prm);
        let mut arms = [spec.takeoff; 4];
        let mut checks: Vec<PassCheck> = vec![];
        let mut clear_log: Vec<Vec<f64>> = vec![vec![]; self.mission.channels.len()];
        for &t in times {
            for (ch, log) in clear_log.iter_mut().enumerate() {
                let c = self.clearance(ch, t, &arms);
                log.push(c);
                if c < spec.margin {
                    return Err(ScheduleError::CheckFailed { channel: ch + 1, t, clearance: c, margin: spec.margin });
                }
            }
            // The pilot reads the setpoints at control ticks and holds them for the interval.
            let tick = (t / prm.control_dt + 1e-9).floor() * prm.control_dt;
            let sp = plan.setpoints(tick, prm.l_min);
            for i in 0..4 {
                let step = prm.arm_rate * SAMPLE_DT;
                arms[i] += (sp[i] - arms[i]).clamp(-step, step);
            }
        }
        for w in windows {
            for &ch in &w.channels {
                let (a, b) = ((w.t_in / SAMPLE_DT).round() as usize, (w.t_out / SAMPLE_DT).round() as usize);
                let log = &clear_log[ch];
                let b = b.min(log.len() - 1);
                checks.push(PassCheck {
                    channel: ch,
                    t_entry: w.t_in,
                    t_exit: w.t_out,
                    clearance_entry: log[a],
                    clearance_exit: log[b],
                    min_clearance: log[a..=b].iter().copied().fold(f64::INFINITY, f64::min),
                });
            }
        }
        Ok(checks)
    }
}

fn round_ms(t: f64) -> f64 {
    (t * 1000.0).round() / 1000.0
}
