//! The in-process flight: the bundled vehicle ([`Stepper`], the plant under a scenario), its
//! [`Sensor`] and the companion's [`Autopilot`] in one loop, optionally with the state and
//! commands quantised exactly as on MAVLink (`ccdrl_sitl::wire`, `command_wire`). It is the MAVLink lockstep
//! flight without the sockets: the same start rule, the same stepper, the same sensor draws,
//! the same autopilot decisions (aborts, recovery), so the two agree bit for bit.
use super::log::LogRow;
use crate::autopilot::{Autopilot, ControlReport, ControlSetup, Out, Tunables};
use ccdrl_sitl::controller::Controller;
use ccdrl_sitl::metrics::FlightReport;
use ccdrl_sitl::mission::{ArmPlan, Mission};
use ccdrl_sitl::scenario::Scenario;
use ccdrl_sitl::sensor::Sensor;
use ccdrl_sitl::stepper::Stepper;
use ccdrl_sitl::{command_wire, wire, State, VehicleParams};

/// Options of an in-process flight (default: exact, the default scenario and tunables).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FlyOptions {
    /// Pass state and commands through the f32 wire encoding, as a MAVLink flight does.
    pub quantise: bool,
    /// The world: plant, sensor, wind, initial condition, ground.
    pub scenario: Scenario,
    /// The companion's failsafe thresholds and tunables (the service's parameters).
    pub tunables: Tunables,
}

/// A flown mission: metrics, the per-step log and what the companion said.
#[derive(Debug, Clone)]
pub struct FlightResult {
    /// The flight metrics of the true state.
    pub report: FlightReport,
    /// Per control step: the true state at its start, reference, command, reward.
    pub log: Vec<LogRow>,
    /// The vehicle at the end (for equivalence checks).
    pub final_state: State,
    /// The companion's report (its STATUSTEXTs, withheld outputs, measured log).
    pub companion: ControlReport,
}

/// Flies `mission` with `controller` and arm `plan` (a scheduled plan already planned) on the
/// bundled model under `opts.scenario`; `params` is the nominal profile the controller believes.
pub fn fly(
    mission: &Mission,
    params: &VehicleParams,
    plan: &ArmPlan,
    controller: Box<dyn Controller>,
    opts: &FlyOptions,
) -> FlightResult {
    let sc = &opts.scenario;
    let plant = sc.plant_params(params);
    let mut st = Stepper::for_mission(mission, &plant, sc);
    let mut sensor = Sensor::new(sc.sensor, sc.seed);
    let setup =
        ControlSetup { params: *params, mission: mission.clone(), plan: plan.clone(), lockstep: true, autostart: true };
    let mut ap = Autopilot::new(setup).with_controller(controller);
    let mut log = Vec::with_capacity(mission.steps(params));
    st.keep_history(sc.sensor.history_span());
    let mut meas = sensor.read(&st, 0.0);
    loop {
        let m = if opts.quantise { wire::quantise_state(&meas) } else { meas };
        let valid = m.state.is_finite();
        let outs = ap.on_state(valid.then_some(m), wire::time_to_usec(m.t), m.t, &opts.tunables);
        let act = outs.into_iter().rev().find_map(|o| match o {
            Out::Actuate { cmd, controls, armed, .. } => Some((cmd, controls, armed)),
            Out::Say(..) | Out::Note(_) => None,
        });
        // No command (withheld) or motors off: the lockstep vehicle would not step either.
        let Some((cmd, controls, true)) = act else { break };
        let cmd = if opts.quantise { command_wire::decode_command(&controls, params).unwrap_or(cmd) } else { cmd };
        ap.count_command();
        let (t, s0, arms0) = (st.t(), st.vehicle.state, st.vehicle.arms);
        let r = mission.reference.sample(t);
        let out = st.step(&cmd);
        log.push(LogRow::new(t, &s0, &r, &cmd, arms0, out.reward));
        meas = sensor.read(&st, st.t());
        if out.end.is_over() {
            // As over MAVLink: the vehicle publishes its last state, the companion sees it (at
            // the mission's end it says "mission complete" and disarms), and nothing steps on.
            let m = if opts.quantise { wire::quantise_state(&meas) } else { meas };
            let valid = m.state.is_finite();
            let _ = ap.on_state(valid.then_some(m), wire::time_to_usec(m.t), m.t, &opts.tunables);
            break;
        }
    }
    let (companion, _) = ap.finish();
    FlightResult { report: st.report(), log, final_state: st.vehicle.state, companion }
}
