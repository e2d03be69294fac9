//! The PPO losses of eqs. 21 and 23 on a minibatch, with their gradients w.r.t. the network heads.
//!
//! Actor head layout (8 outputs per row): `[z_alpha1..z_alpha4, z_beta1..z_beta4]`, with
//! alpha = softplus(z) + 1 (eq. 10). The joint log-density is the sum over the 4 rotors (eq. pi).

use crate::policy::beta;
use crate::policy::float::Float;

/// Number of rotors (action dimensions).
pub const ACT: usize = 4;
/// Actor head width: alpha and beta per rotor.
pub const HEAD: usize = 2 * ACT;

/// Diagnostics of one actor minibatch.
#[derive(Clone, Copy, Debug, Default)]
pub struct ActorStats {
    /// Value of L_Actor (eq. 23) including the entropy term.
    pub loss: f64,
    /// Mean joint entropy of the policy.
    pub entropy: f64,
    /// Mean of (ratio - 1) - ln ratio, an estimate of KL(old || new).
    pub approx_kl: f64,
    /// Fraction of samples whose ratio was clipped.
    pub clip_frac: f64,
}

/// Alpha and beta of rotor `r` from one head row, with d(param)/dz.
#[inline]
pub fn head_params<F: Float>(z: &[F], r: usize) -> ((f64, f64), (f64, f64)) {
    let (a, da) = beta::param_from_raw(z[r].to_f64());
    let (b, db) = beta::param_from_raw(z[ACT + r].to_f64());
    ((a, b), (da, db))
}

/// L_Actor of eq. 23, averaged over the `n` rows of `z` (`[n, 8]`), and dL/dz into `dz`.
///
/// `log_actions[i][r]` is `beta::log_pair` of the sampled a0 (ln x, ln(1-x)), `logp_old` their
/// joint log-density under the rollout policy, `adv` the (normalised) advantages.
#[allow(clippy::too_many_arguments)]
pub fn actor_loss_grad<F: Float>(
    z: &[F],
    log_actions: &[[(f64, f64); ACT]],
    logp_old: &[f64],
    adv: &[f64],
    clip: f64,
    ent_coef: f64,
    dz: &mut [F],
) -> ActorStats {
    let n = log_actions.len();
    let inv_n = 1.0 / n as f64;
    let mut st = ActorStats::default();
    for i in 0..n {
        let zr = &z[i * HEAD..(i + 1) * HEAD];
        let mut logp = 0.0;
        let mut ent = 0.0;
        let mut terms = [None; ACT];
        let mut dps = [(0.0, 0.0); ACT];
        for r in 0..ACT {
            let ((a, b), d) = head_params(zr, r);
            let (lx, l1x) = log_actions[i][r];
            let tm = beta::Terms::new(lx, l1x, a, b);
            logp += tm.log_prob;
            ent += tm.entropy;
            terms[r] = Some(tm);
            dps[r] = d;
        }
        let lr = logp - logp_old[i];
        let ratio = lr.exp();
        let a_i = adv[i];
        let surr1 = ratio * a_i;
        let surr2 = ratio.clamp(1.0 - clip, 1.0 + clip) * a_i;
        // min(surr1, surr2): the gradient flows only through the unclipped branch.
        let (obj, dobj_dlogp) = if surr1 <= surr2 { (surr1, surr1) } else { (surr2, 0.0) };
        if surr2 < surr1 {
            st.clip_frac += inv_n;
        }
        st.loss += (-obj - ent_coef * ent) * inv_n;
        st.entropy += ent * inv_n;
        st.approx_kl += ((ratio - 1.0) - lr) * inv_n;
        let g_logp = -dobj_dlogp * inv_n;
        let g_ent = -ent_coef * inv_n;
        let dzr = &mut dz[i * HEAD..(i + 1) * HEAD];
        for r in 0..ACT {
            let tm = terms[r].expect("filled above");
            let (la, lb) = tm.d_log_prob;
            let (ea, eb) = tm.d_entropy;
            dzr[r] = F::from_f64((g_logp * la + g_ent * ea) * dps[r].0);
            dzr[ACT + r] = F::from_f64((g_logp * lb + g_ent * eb) * dps[r].1);
        }
    }
    st
}

/// L_Critic of eq. 21 as the mean squared error over the `n` rows, and dL/dV into `dv`.
pub fn critic_loss_grad<F: Float>(v: &[F], targets: &[f64], dv: &mut [F]) -> f64 {
    let n = targets.len();
    let inv_n = 1.0 / n as f64;
    let mut loss = 0.0;
    for i in 0..n {
        let e = v[i].to_f64() - targets[i];
        loss += e * e * inv_n;
        dv[i] = F::from_f64(2.0 * e * inv_n);
    }
    loss
}

/// Scales `g` so that its Euclidean norm is at most `max_norm`; returns the norm before clipping.
pub fn clip_grad_norm<F: Float>(g: &mut [F], max_norm: f64) -> f64 {
    let norm = g.iter().map(|x| x.to_f64() * x.to_f64()).sum::<f64>().sqrt();
    if norm > max_norm {
        let s = F::from_f64(max_norm / (norm + 1e-6));
        for x in g.iter_mut() {
            *x *= s;
        }
    }
    norm
}
