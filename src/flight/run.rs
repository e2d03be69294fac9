//! The in-process flight: the bundled vehicle model and a [`Pilot`] in one loop, optionally
//! with the state and commands quantised exactly as on MAVLink (`ccdrl_sitl::wire`).
use super::log::LogRow;
use super::pilot::Pilot;
use ccdrl_sitl::controller::Measurement;
use ccdrl_sitl::frames::euler_zyx;
use ccdrl_sitl::metrics::{FlightReport, MetricsRecorder};
use ccdrl_sitl::mission::Mission;
use ccdrl_sitl::observation::observe;
use ccdrl_sitl::reward::RewardParams;
use ccdrl_sitl::world::Footprint;
use ccdrl_sitl::{wire, State, Vehicle, VehicleParams};

/// Options of an in-process flight.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FlyOptions {
    /// Pass state and commands through the f32 wire encoding, as a MAVLink flight does.
    pub quantise: bool,
}

/// A flown mission: metrics and the per-step log.
#[derive(Debug, Clone)]
pub struct FlightResult {
    pub report: FlightReport,
    pub log: Vec<LogRow>,
    /// The vehicle at the end (for equivalence checks).
    pub final_state: State,
}

/// The measurement the pilot sees of `v` at control step `k`.
pub fn measure(v: &Vehicle, k: usize, quantise: bool) -> Measurement {
    let m = Measurement { t: k as f64 * v.params.control_dt, state: v.state, arms: v.arms, rotors: v.rotors };
    if quantise {
        wire::quantise_state(&m)
    } else {
        m
    }
}

/// The vehicle at a mission's start: at the reference's first point, level, at rest, arms at the
/// plan's initial lengths.
pub fn start_vehicle(mission: &Mission, pilot: &Pilot, params: &VehicleParams) -> Vehicle {
    let arms = pilot.plan.initial(params.l_min);
    Vehicle::new(*params, State::at_rest(mission.reference.sample(0.0).p), arms)
}

/// Flies `mission` with `pilot` on the bundled model. Stops early on a crash (eq. 12).
pub fn fly(mission: &Mission, params: &VehicleParams, pilot: &mut Pilot, opts: FlyOptions) -> FlightResult {
    pilot.reset();
    let mut v = start_vehicle(mission, pilot, params);
    let fp = Footprint { r_prop: params.r_prop, hub_radius: params.hub_radius };
    let mut rec = MetricsRecorder::new(RewardParams::default(), mission.world(), fp, v.t);
    let steps = mission.steps(params);
    let mut log = Vec::with_capacity(steps);
    for k in 0..steps {
        let m = measure(&v, k, opts.quantise);
        let tick = pilot.tick(&m);
        let cmd = if opts.quantise { wire::quantise_command(&tick.cmd, params) } else { tick.cmd };
        let (s0, arms0) = (v.state, v.arms);
        v.step_with(&cmd, |veh| {
            rec.physics_step(veh);
        });
        let t1 = (k + 1) as f64 * params.control_dt;
        let obs = observe(&v.state, &mission.reference.sample(t1));
        let (reward, crashed) = rec.control_step(&obs, &cmd.rotors, k + 1 == steps);
        let e = euler_zyx(&s0.q);
        log.push(LogRow {
            t: m.t,
            p: s0.p.into(),
            v: s0.v.into(),
            euler: e,
            w: s0.w.into(),
            p_ref: tick.reference.p.into(),
            v_ref: tick.reference.v.into(),
            rotors: cmd.rotors,
            arms: arms0,
            arm_sp: cmd.arm_setpoints,
            reward,
        });
        if crashed {
            break;
        }
    }
    FlightResult { report: rec.report(), log, final_state: v.state }
}
