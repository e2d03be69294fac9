//! What one PPO update reports ([`UpdateStats`]), the learning-rate schedule it follows
//! ([`LrSchedule`]), seeds for sub-components ([`derive_seed`]) and the deterministic action
//! of the f32 training actor ([`mean_action_of`]).
use super::loss::ActorStats;
use super::vec_env::ACT;
use crate::policy::batched_mlp::{Mlp, Workspace, IN};
use crate::policy::beta;
use crate::policy::float::Float;
use crate::policy::obs_norm::ObsNorm;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Element type of the networks during training: f32 halves the memory traffic of the batched
/// matrix products; the Beta log-densities and the losses stay in f64.
pub type Real = f32;

/// Diagnostics of one update (one rollout of N steps plus K epochs).
#[derive(Clone, Copy, Debug, Default)]
pub struct UpdateStats {
    /// Env steps trained so far (after this update).
    pub steps: u64,
    /// Actor learning rate used.
    pub lr_actor: f64,
    /// Mean actor loss over the minibatches.
    pub actor: ActorStats,
    /// Mean critic loss.
    pub value_loss: f64,
    /// Episodes that ended during this rollout.
    pub episodes: usize,
    /// Crashes during this rollout.
    pub crashes: usize,
    /// Mean undiscounted return of the last (up to) 20 episodes, if any ended yet.
    pub mean_return: Option<f64>,
}

/// Learning-rate schedule: linear decay from `lr0` to 0 at `decay_steps`, counted from `start`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LrSchedule {
    /// Initial actor lr.
    pub lr_actor: f64,
    /// Initial critic lr.
    pub lr_critic: f64,
    /// Steps over which the lr decays to 0.
    pub decay_steps: u64,
}

impl LrSchedule {
    /// Factor at `steps`.
    pub fn frac(&self, steps: u64) -> f64 {
        (1.0 - steps as f64 / self.decay_steps as f64).clamp(0.0, 1.0)
    }
}

/// Deterministic mean action of an f32 actor for one raw observation (used by quick evaluations).
pub fn mean_action_of(actor: &Mlp<Real>, norm: &ObsNorm, s: &[f64; IN], ws: &mut Workspace<Real>) -> [f64; ACT] {
    let x = norm.apply(s);
    let mut xr = [0.0 as Real; IN];
    for k in 0..IN {
        xr[k] = Real::from_f64(x[k]);
    }
    actor.forward(&xr, 1, ws);
    let mut a = [0.0; ACT];
    for (r, ar) in a.iter_mut().enumerate() {
        let (al, _) = beta::param_from_raw(ws.out[r].to_f64());
        let (be, _) = beta::param_from_raw(ws.out[ACT + r].to_f64());
        *ar = beta::mean(al, be);
    }
    a
}

/// Draws a seed for sub-components from a trainer-independent RNG (deterministic helpers).
pub fn derive_seed(seed: u64, salt: u64) -> u64 {
    let mut r = ChaCha8Rng::seed_from_u64(seed ^ salt.wrapping_mul(0x9E37_79B9_7F4A_7C15));
    r.gen()
}
