//! The pure per-tick flight logic: reference, controller and arm plan. Both the in-process
//! flight and the MAVLink service call [`Pilot::tick`], so they compute the same commands.
use ccdrl_sitl::controller::{Controller, Measurement};
use ccdrl_sitl::mission::ArmPlan;
use ccdrl_sitl::trajectory::{RefPoint, Reference};
use ccdrl_sitl::{Command, VehicleParams};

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

    /// Commands for the interval starting at `m.t`. Rotor commands are always finite and in
    /// [0, n_max]; a controller that returns a non-finite value gets that rotor set to 0 and the
    /// arms keep their plan.
    pub fn tick(&mut self, m: &Measurement) -> Tick {
        let reference = self.reference.sample(m.t);
        let raw = self.controller.update(m, &reference);
        let n_max = self.params.n_max;
        let rotors = raw.map(|n| if n.is_finite() { n.clamp(0.0, n_max) } else { 0.0 });
        let arm_setpoints =
            self.plan.setpoints(m.t, self.params.l_min).map(|l| l.clamp(self.params.l_min, self.params.l_max));
        Tick { cmd: Command { rotors, arm_setpoints }, reference }
    }

    /// Resets the controller before a new flight.
    pub fn reset(&mut self) {
        self.controller.reset();
    }
}
