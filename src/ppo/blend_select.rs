//! Ranking a plan stage's candidates by the blended controller (`select_missions`,
//! [`super::plan::StageSpec::select_missions`]): cc-DRL flies the stage's missions in process with
//! the candidate in its mode's slot.
use super::plan::{unit_dir, Plan, Unit};
use super::run::{policy_path, Rescore};
use crate::mission_setup::SetupError;
use crate::policy::blend::CcDrl;
use crate::policy::file::{PolicyError, PolicyFile};
use crate::policy::single::Policy;
use ccdrl_sitl::VehicleParams;
use std::path::Path;

/// Why a `select_missions` unit cannot be scored.
#[derive(Debug, thiserror::Error)]
pub enum SelectError {
    /// A policy of the set beside the candidate did not load.
    #[error("the set beside mode {mode}: {cause}")]
    Set {
        /// The candidate's mode.
        mode: usize,
        /// The policy file's error (it names the file).
        cause: PolicyError,
    },
    /// A mission did not load or cannot be planned.
    #[error(transparent)]
    Mission(#[from] SetupError),
}

/// A `select_missions` unit's score of a candidate: the mean reward of cc-DRL (the default
/// blend, no compensation: the plan's world is nominal) over the missions, with the candidate in
/// its mode's slot and the set of [`Unit::blend_set`] in the others. Each mission is flown on
/// its own scheduled arm plan, in process.
///
/// # Errors
/// [`SelectError`]: a policy of the set or a mission that does not load.
pub fn rescore_of(out: &Path, plan: &Plan, u: &Unit, params: &VehicleParams) -> Result<Option<Rescore>, SelectError> {
    let Some(set) = u.blend_set else { return Ok(None) };
    let params = *params;
    // The 15 policies beside the candidate, loaded once (its own slot is replaced per score).
    let mut modes: Vec<Policy> = Vec::with_capacity(16);
    for (k, &ui) in set.iter().enumerate() {
        let f = policy_path(&unit_dir(out, &plan.units[ui]), k + 1);
        modes.push(Policy::load(&f).map_err(|cause| SelectError::Set { mode: u.mode, cause })?);
    }
    let mut flights = Vec::new();
    for m in &u.select_missions {
        let mission = crate::mission_setup::load_mission(m, &params)?;
        let arms = crate::mission_setup::plan_arms(&mission, &params)?;
        flights.push((mission, arms));
    }
    let k = u.mode;
    let score = move |cand: &PolicyFile| {
        let mut policies = modes.clone();
        policies[k - 1] = Policy::from_file(cand);
        let c = CcDrl::new(policies, &params, crate::catalog::DEFAULT_BLEND);
        let total: f64 = flights
            .iter()
            .map(|(m, plan)| {
                crate::flight::fly(m, &params, plan, Box::new(c.clone()), &Default::default()).report.reward
            })
            .sum();
        total / flights.len().max(1) as f64
    };
    Ok(Some(Rescore(std::sync::Arc::new(score))))
}
