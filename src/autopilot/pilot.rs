//! The per-tick flight logic of a mission: reference, controller and arm plan ([`Pilot::tick`],
//! which the autopilot calls on every mission tick).
use ccdrl_sitl::controller::{Controller, Measurement};
use ccdrl_sitl::mission::ArmPlan;
use ccdrl_sitl::trajectory::{RefPoint, Reference};
use ccdrl_sitl::{Command, VehicleParams};

/// A controller output that must not fly: it is withheld and reported, and the autopilot hands
/// over to the recovery controller (docs/mavlink.md "Failsafes").
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Fault {
    /// A rotor command was NaN or infinite.
    NonFinite([f64; 4]),
    /// A rotor command was outside [0, n_max].
    OutOfRange([f64; 4]),
}

impl std::fmt::Display for Fault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Fault::NonFinite(_) => write!(f, "non-finite output"),
            Fault::OutOfRange(u) => {
                let worst = u.iter().copied().fold(0.0f64, |a, x| if x.abs() > a.abs() { x } else { a });
                write!(f, "output {worst:.0} rad/s out of range")
            }
        }
    }
}

/// One tick's output: the command and the reference it tracked.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tick {
    pub cmd: Command,
    pub reference: RefPoint,
}

/// A controller plus an arm plan for one mission.
pub struct Pilot {
    pub params: VehicleParams,
    pub reference: Reference,
    /// The arm plan; a `Scheduled` plan must already be planned into a timeline.
    pub plan: ArmPlan,
    pub controller: Box<dyn Controller>,
}

impl Pilot {
    /// A pilot flying `reference` with `controller` and arm `plan`.
    pub fn new(params: VehicleParams, reference: Reference, plan: ArmPlan, controller: Box<dyn Controller>) -> Self {
        Pilot { params, reference, plan, controller }
    }

    /// Commands for the interval starting at `m.t`, or the fault if the controller's output
    /// is non-finite or outside [0, n_max] (nothing is clamped into a silent "motors off").
    ///
    /// # Errors
    /// [`Fault`] with the raw output.
    pub fn tick(&mut self, m: &Measurement) -> Result<Tick, Fault> {
        let reference = self.reference.sample(m.t);
        let raw = self.controller.update(m, &reference);
        check_output(&raw, self.params.n_max)?;
        let arm_setpoints =
            self.plan.setpoints(m.t, self.params.l_min).map(|l| l.clamp(self.params.l_min, self.params.l_max));
        Ok(Tick { cmd: Command { rotors: raw, arm_setpoints }, reference })
    }

    /// What the controller reports of the vehicle ([`Controller::status`]).
    pub fn status(&self) -> Option<String> {
        self.controller.status()
    }

    /// Resets the controller before a new flight.
    pub fn reset(&mut self) {
        self.controller.reset();
    }
}

/// Checks a rotor command: finite and within [0, n_max] (1e-9 relative tolerance).
///
/// # Errors
/// The [`Fault`].
pub fn check_output(u: &[f64; 4], n_max: f64) -> Result<(), Fault> {
    if u.iter().any(|x| !x.is_finite()) {
        return Err(Fault::NonFinite(*u));
    }
    let tol = 1e-9 * n_max;
    if u.iter().any(|x| *x < -tol || *x > n_max + tol) {
        return Err(Fault::OutOfRange(*u));
    }
    Ok(())
}
