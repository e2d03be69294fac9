//! The cc-DRL controller (paper Algorithm 3): the 16 mode policies blended online with convex
//! weights of the *measured* arm lengths.
//!
//! Per tick: `chi = weights(l)` (Algorithm 2, recomputed only when `l` changes, as in lines 3-6
//! of Algorithm 3), then `u = sum_{chi_i != 0} chi_i * a_mean,i(s) * n_max` (lines 8-16). Only the
//! modes with nonzero weight are evaluated: at most 5 for `maxnorm`/`simplex`/`slsqp`, 1 for
//! `nearest`, up to 16 for `multilinear`. Allocation-free per tick.
use super::file::PolicyError;
use super::single::Policy;
use crate::weights::{BlendMethod, Weights, N_MODES};
use ccdrl_sitl::controller::{Controller, Measurement};
use ccdrl_sitl::observation::{ObsVariant, PolicyInput};
use ccdrl_sitl::trajectory::RefPoint;
use ccdrl_sitl::VehicleParams;
use std::path::{Path, PathBuf};

/// Why a set of mode policies cannot make a cc-DRL controller.
#[derive(Debug, thiserror::Error)]
pub enum BlendError {
    /// A policy file failed to load.
    #[error(transparent)]
    Policy(#[from] PolicyError),
    /// A file holds a different mode or arm lengths than its name and the vehicle say.
    #[error("{file}: {why}")]
    Mismatch {
        /// The policy file.
        file: PathBuf,
        /// What does not match.
        why: String,
    },
}

/// The file of mode `k` in a policy directory: `modeKK.safetensors`.
pub fn mode_file(dir: &Path, k: usize) -> PathBuf {
    dir.join(format!("mode{k:02}.safetensors"))
}

/// Loads mode `k`'s policy from `dir` and checks that the file holds mode `k` with its arm
/// lengths of Table IV for `params` (within 1e-9 m) and the vehicle's n_max.
///
/// # Errors
/// [`BlendError`] naming the file if it is missing, corrupt or mismatched.
pub fn load_mode(dir: &Path, k: usize, params: &VehicleParams) -> Result<Policy, BlendError> {
    let file = mode_file(dir, k);
    let p = Policy::load(&file)?;
    let want = params.mode_arms(k);
    let bad = |why: String| BlendError::Mismatch { file: file.clone(), why };
    if p.meta.mode != k {
        return Err(bad(format!("holds mode {}, expected mode {k}", p.meta.mode)));
    }
    if p.meta.arms.iter().zip(&want).any(|(a, b)| (a - b).abs() > 1e-9) {
        return Err(bad(format!("arm lengths {:?} m, but mode {k} of this vehicle is {want:?} m", p.meta.arms)));
    }
    if (p.meta.n_max - params.n_max).abs() > 1e-9 {
        return Err(bad(format!("n_max {} rad/s, but the vehicle's is {} rad/s", p.meta.n_max, params.n_max)));
    }
    Ok(p)
}

/// cc-DRL: 16 mode policies and a blend method.
#[derive(Clone, Debug)]
pub struct CcDrl {
    modes: Vec<Policy>,
    method: BlendMethod,
    name: String,
    l_min: f64,
    l_max: f64,
    n_max: f64,
    /// Arm lengths the cached weights are for (NaN: none yet).
    last_l: [f64; 4],
    chi: Weights,
    /// The one input builder of the modes' shared variant (its memory is the blended command).
    input: PolicyInput,
}

impl CcDrl {
    /// Loads `mode01.safetensors` .. `mode16.safetensors` from `dir`, each checked by [`load_mode`].
    ///
    /// # Errors
    /// [`BlendError`] naming the first file that is missing, corrupt or mismatched.
    pub fn load(dir: &Path, params: &VehicleParams, method: BlendMethod) -> Result<Self, BlendError> {
        let modes = (1..=N_MODES).map(|k| load_mode(dir, k, params)).collect::<Result<Vec<_>, _>>()?;
        let v = modes[0].variant();
        if let Some(p) = modes.iter().find(|p| p.variant() != v) {
            return Err(BlendError::Mismatch {
                file: mode_file(dir, p.meta.mode),
                why: format!(
                    "observes `{}`, but mode 1 observes `{}`: the blend needs one variant",
                    p.variant().name(),
                    v.name()
                ),
            });
        }
        Ok(Self::new(modes, params, method))
    }

    /// From 16 loaded policies in mode order.
    ///
    /// # Panics
    /// If `modes.len() != 16` or the policies observe different variants.
    pub fn new(modes: Vec<Policy>, params: &VehicleParams, method: BlendMethod) -> Self {
        assert_eq!(modes.len(), N_MODES, "cc-DRL needs the 16 mode policies");
        let v: ObsVariant = modes[0].variant();
        assert!(modes.iter().all(|p| p.variant() == v), "cc-DRL needs one observation variant");
        Self {
            input: PolicyInput::new(v, params.n_max),
            modes,
            method,
            name: "ccdrl".into(),
            l_min: params.l_min,
            l_max: params.l_max,
            n_max: params.n_max,
            last_l: [f64::NAN; 4],
            chi: [0.0; N_MODES],
        }
    }

    /// Renames the controller (tables and logs), e.g. to the blend method's name.
    pub fn named(mut self, name: impl Into<String>) -> Self {
        self.name = name.into();
        self
    }

    /// The blend method.
    pub fn method(&self) -> BlendMethod {
        self.method
    }

    /// The weights in use (those of the last tick's arm lengths).
    pub fn weights(&self) -> &Weights {
        &self.chi
    }

    /// Updates the cached weights for measured arm lengths `l` (Algorithm 3, lines 3-6).
    /// Lengths are clamped into `[l_min, l_max]`: the wire's f32 rounding and actuator overshoot
    /// can put a measurement a hair outside. A failed solve (SLSQP only) keeps the old weights,
    /// or falls back to the exact max-norm weights if there are none yet.
    fn refresh(&mut self, l: &[f64; 4]) {
        let l = l.map(|x| x.clamp(self.l_min, self.l_max));
        if l == self.last_l {
            return;
        }
        match self.method.weights(&l, self.l_min, self.l_max) {
            Ok(w) => self.chi = w,
            Err(e) => {
                tracing::warn!("cc-DRL weights ({}) failed at l = {l:?}: {e}", self.method.name());
                if self.last_l[0].is_nan() {
                    self.chi = BlendMethod::Maxnorm.weights(&l, self.l_min, self.l_max).unwrap_or(self.chi);
                }
            }
        }
        self.last_l = l;
    }
}

impl Controller for CcDrl {
    fn name(&self) -> String {
        self.name.clone()
    }

    /// Every policy variant: the eq.-6 errors (and an `ff15` policy's reference acceleration)
    /// shown in the frame where the disturbance estimate is part of gravity.
    fn sees_disturbance_as_gravity(&self) -> bool {
        true
    }

    fn reset(&mut self) {
        self.last_l = [f64::NAN; 4];
        self.chi = [0.0; N_MODES];
        self.input.reset();
    }

    fn update(&mut self, m: &Measurement, r: &RefPoint) -> [f64; 4] {
        if !m.state.is_finite() || m.arms.iter().any(|x| !x.is_finite()) {
            return [f64::NAN; 4]; // a fault: the autopilot withholds it and reports
        }
        self.refresh(&m.arms);
        let s = self.input.build(m, r);
        let mut a = [0.0; 4];
        for (chi, p) in self.chi.iter().zip(&self.modes) {
            if *chi != 0.0 {
                let am = p.mean_action(&s);
                for (ai, x) in a.iter_mut().zip(am) {
                    *ai += chi * x;
                }
            }
        }
        let n = self.n_max;
        let u = a.map(|x| (x * n).clamp(0.0, n));
        self.input.sent(&u);
        u
    }
}
