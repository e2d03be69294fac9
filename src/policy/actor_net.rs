//! The actor-critic pair of Section III-B and the allocation-free f64 inference network.

use super::batched_mlp::{Mlp, HIDDEN, IN};
use super::beta;
use super::float::Float;
use super::obs_norm::{ObsNorm, RunningMeanStd};
use rand::Rng;

/// Rotors / action dimensions.
pub const ACT: usize = 4;

/// Actor (12 -> 64 -> 64 -> 8), critic (12 -> 64 -> 64 -> 1) and observation statistics.
#[derive(Clone, Debug)]
pub struct ActorCritic<F: Float> {
    /// Policy network; head = `[z_alpha1..4, z_beta1..4]`, alpha = softplus(z) + 1.
    pub actor: Mlp<F>,
    /// Value network.
    pub critic: Mlp<F>,
    /// Running observation statistics.
    pub obs_rms: RunningMeanStd<IN>,
}

impl<F: Float> ActorCritic<F> {
    /// Orthogonal initialisation (paper trick 1) with the given gains and zero biases, for the
    /// paper's 12 inputs.
    pub fn orthogonal<R: Rng>(rng: &mut R, hidden_gain: f64, actor_head: f64, critic_head: f64) -> Self {
        Self::orthogonal_in(rng, ccdrl_sitl::observation::OBS_DIM, hidden_gain, actor_head, critic_head)
    }

    /// As [`ActorCritic::orthogonal`] for `dim` inputs (an observation variant's width).
    pub fn orthogonal_in<R: Rng>(rng: &mut R, dim: usize, hidden_gain: f64, actor_head: f64, critic_head: f64) -> Self {
        Self {
            actor: Mlp::orthogonal_in(rng, 2 * ACT, dim, hidden_gain, actor_head),
            critic: Mlp::orthogonal_in(rng, 1, dim, hidden_gain, critic_head),
            obs_rms: RunningMeanStd::default(),
        }
    }

    /// Sets the actor head bias so that rotor i's Beta has mean `mean[i]` and alpha + beta = `conc`
    /// (spec/PITFALLS.md: "hover head").
    pub fn set_hover_head(&mut self, mean: [f64; ACT], conc: f64) {
        let b = self.actor.head_bias_mut();
        for r in 0..ACT {
            let m = mean[r].clamp(0.05, 0.95);
            let a = (m * conc).max(1.0 + 1e-3);
            let be = ((1.0 - m) * conc).max(1.0 + 1e-3);
            b[r] = F::from_f64(beta::raw_from_param(a));
            b[ACT + r] = F::from_f64(beta::raw_from_param(be));
        }
    }

    /// The frozen normaliser (identity when normalisation is off).
    pub fn obs_norm(&self, enabled: bool, clip: f64) -> ObsNorm {
        if enabled {
            ObsNorm::from_running(&self.obs_rms, clip)
        } else {
            ObsNorm::identity()
        }
    }
}

/// The deterministic policy network in f64 with fixed-size storage: observation -> normalise ->
/// actor -> Beta mean alpha / (alpha + beta) per rotor (Section III-A).
///
/// Hand-written rather than a tensor framework: at 12 -> 64 -> 64 -> 8 the per-call overhead
/// of a general library dominates (PITFALLS.md, "Speed"). The weights are stored transposed
/// (input-major), so each layer is `h += x_k * W[k, :]` over contiguous 64-wide rows: the
/// 64 accumulators are independent and the compiler vectorises the loop, where the row-major
/// dot product is one serial dependency chain per neuron. Measured with `ccdrl bench tick`
/// (README, "cc-DRL").
#[derive(Clone, Debug)]
pub struct PolicyNet {
    w1: Box<[[f64; HIDDEN]; IN]>,
    b1: [f64; HIDDEN],
    w2: Box<[[f64; HIDDEN]; HIDDEN]>,
    b2: [f64; HIDDEN],
    w3: Box<[[f64; 2 * ACT]; HIDDEN]>,
    b3: [f64; 2 * ACT],
    /// Frozen observation normaliser.
    pub norm: ObsNorm,
}

impl PolicyNet {
    /// From an actor network (any float type) and a normaliser.
    pub fn new<F: Float>(actor: &Mlp<F>, norm: ObsNorm) -> Self {
        assert_eq!(actor.out, 2 * ACT);
        let p: Vec<f64> = actor.params.iter().map(|x| x.to_f64()).collect();
        // The parameter vector holds each layer row-major (out x in), then its bias.
        let mut w1 = Box::new([[0.0; HIDDEN]; IN]);
        let mut w2 = Box::new([[0.0; HIDDEN]; HIDDEN]);
        let mut w3 = Box::new([[0.0; 2 * ACT]; HIDDEN]);
        let mut b1 = [0.0; HIDDEN];
        let mut b2 = [0.0; HIDDEN];
        let mut b3 = [0.0; 2 * ACT];
        let mut it = p.into_iter();
        for j in 0..HIDDEN {
            (0..IN).for_each(|k| w1[k][j] = it.next().unwrap_or(0.0));
        }
        b1.iter_mut().for_each(|x| *x = it.next().unwrap_or(0.0));
        for j in 0..HIDDEN {
            (0..HIDDEN).for_each(|k| w2[k][j] = it.next().unwrap_or(0.0));
        }
        b2.iter_mut().for_each(|x| *x = it.next().unwrap_or(0.0));
        for j in 0..2 * ACT {
            (0..HIDDEN).for_each(|k| w3[k][j] = it.next().unwrap_or(0.0));
        }
        b3.iter_mut().for_each(|x| *x = it.next().unwrap_or(0.0));
        Self { w1, b1, w2, b2, w3, b3, norm }
    }

    /// Head output z (8 values) for a raw observation.
    #[inline]
    pub fn head(&self, s: &[f64; IN]) -> [f64; 2 * ACT] {
        let x = self.norm.apply(s);
        let h1 = layer(&self.w1, &x, &self.b1).map(tanh);
        let h2 = layer(&self.w2, &h1, &self.b2).map(tanh);
        layer(&self.w3, &h2, &self.b3)
    }

    /// The deterministic action a0 in (0,1)^4: the Beta mean of each rotor.
    #[inline]
    pub fn mean_action(&self, s: &[f64; IN]) -> [f64; ACT] {
        let z = self.head(s);
        let mut a = [0.0; ACT];
        for r in 0..ACT {
            let (al, _) = beta::param_from_raw(z[r]);
            let (be, _) = beta::param_from_raw(z[ACT + r]);
            a[r] = beta::mean(al, be);
        }
        a
    }
}

/// tanh through one `exp`: `1 - 2 / (e^{2x} + 1)`. libm's `tanh` was the largest cost of a
/// policy evaluation (128 calls); this form is about twice as fast and within a few 1e-16 of it
/// (absolute), which `tests::fast_tanh_matches_libm` checks. Saturates to +-1, passes NaN.
#[inline(always)]
fn tanh(x: f64) -> f64 {
    1.0 - 2.0 / ((2.0 * x).exp() + 1.0)
}

/// `W^T x + b` with `W` stored input-major (`w[k]` is input k's row over the outputs).
#[inline(always)]
fn layer<const I: usize, const O: usize>(w: &[[f64; O]; I], x: &[f64; I], b: &[f64; O]) -> [f64; O] {
    let mut acc = [0.0; O];
    for (row, &xk) in w.iter().zip(x) {
        for (a, &wkj) in acc.iter_mut().zip(row) {
            *a += wkj * xk;
        }
    }
    for (a, &bj) in acc.iter_mut().zip(b) {
        *a += bj;
    }
    acc
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::policy::batched_mlp::Workspace;
    use rand::SeedableRng;

    #[test]
    fn hover_head_gives_the_hover_mean_at_the_zero_observation_with_small_head_gain() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut ac = ActorCritic::<f64>::orthogonal(&mut rng, 2f64.sqrt(), 0.0001, 1.0);
        ac.set_hover_head([0.374, 0.40, 0.34, 0.374], 20.0);
        let net = PolicyNet::new(&ac.actor, ObsNorm::identity());
        let a = net.mean_action(&[0.0; IN]);
        for (got, want) in a.iter().zip([0.374, 0.40, 0.34, 0.374]) {
            assert!((got - want).abs() < 1e-3, "{got} vs {want}");
        }
    }

    #[test]
    fn fast_tanh_matches_libm() {
        let mut worst: f64 = 0.0;
        for i in -200_000..=200_000 {
            let x = i as f64 * 1e-4;
            worst = worst.max((tanh(x) - x.tanh()).abs());
        }
        assert!(worst < 1e-15, "{worst}");
        assert_eq!(tanh(1e3), 1.0);
        assert_eq!(tanh(-1e3), -1.0);
        assert!(tanh(f64::NAN).is_nan());
    }

    #[test]
    fn inference_network_equals_the_batched_training_network() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let ac = ActorCritic::<f64>::orthogonal(&mut rng, 2f64.sqrt(), 1.0, 1.0);
        let net = PolicyNet::new(&ac.actor, ObsNorm::identity());
        let s: [f64; IN] = std::array::from_fn(|k| (k as f64 * 0.7).cos());
        let mut ws = Workspace::new(1, 8);
        ac.actor.forward(&s, 1, &mut ws);
        let z = net.head(&s);
        for (zk, ok) in z.iter().zip(&ws.out) {
            assert!((zk - ok).abs() < 1e-12);
        }
    }
}
