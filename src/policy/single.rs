//! A trained mode policy as a flight controller: the input of its file's observation variant
//! ([`PolicyInput`]) -> normalise -> actor -> Beta mean -> times n_max (the deterministic action
//! of Section III-A). Allocation-free per tick.

use super::actor_net::{PolicyNet, ACT};
use super::file::{PolicyError, PolicyFile, PolicyMeta};
use super::obs_norm::ObsNorm;
use ccdrl_sitl::controller::{Controller, Measurement};
use ccdrl_sitl::observation::{ObsVariant, PolicyInput, OBS_MAX};
use ccdrl_sitl::trajectory::RefPoint;
use std::path::Path;

/// A deterministic single-mode policy.
#[derive(Clone, Debug)]
pub struct Policy {
    net: PolicyNet,
    input: PolicyInput,
    /// Metadata from the file.
    pub meta: PolicyMeta,
}

impl Policy {
    /// Loads a policy file.
    ///
    /// # Errors
    /// [`PolicyError`] naming the file if it is unreadable, corrupt or mismatched.
    pub fn load(path: &Path) -> Result<Self, PolicyError> {
        Ok(Self::from_file(&PolicyFile::load(path)?))
    }

    /// From loaded file contents.
    pub fn from_file(f: &PolicyFile) -> Self {
        let norm = ObsNorm::from_running(&f.ac.obs_rms, f.meta.obs_clip);
        Self {
            net: PolicyNet::new(&f.ac.actor, norm),
            input: PolicyInput::new(f.meta.variant, f.meta.n_max),
            meta: f.meta.clone(),
        }
    }

    /// The observation variant the policy was trained on.
    pub fn variant(&self) -> ObsVariant {
        self.meta.variant
    }

    /// The deterministic action a0 in (0,1)^4 (Beta means) for a policy input of its variant.
    #[inline]
    pub fn mean_action(&self, obs: &[f64; OBS_MAX]) -> [f64; ACT] {
        self.net.mean_action(obs)
    }

    /// Rotor speed commands (rad/s) for a policy input: mean action * n_max.
    #[inline]
    pub fn rotor_speeds(&self, obs: &[f64; OBS_MAX]) -> [f64; ACT] {
        let n = self.meta.n_max;
        self.mean_action(obs).map(|a| (a * n).clamp(0.0, n))
    }
}

impl Controller for Policy {
    fn name(&self) -> String {
        format!("single:{}", self.meta.mode)
    }

    fn reset(&mut self) {
        self.input.reset();
    }

    fn update(&mut self, m: &Measurement, r: &RefPoint) -> [f64; 4] {
        if !m.state.is_finite() {
            return [f64::NAN; 4]; // a fault: the autopilot withholds it and reports
        }
        let u = self.rotor_speeds(&self.input.build(m, r));
        self.input.sent(&u);
        u
    }

    /// Every policy variant: the eq.-6 errors (and an `ff15` policy's reference acceleration)
    /// shown in the frame where the disturbance estimate is part of gravity.
    fn sees_disturbance_as_gravity(&self) -> bool {
        true
    }
}
