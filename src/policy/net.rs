//! The actor-critic pair of Section III-B and the allocation-free f64 inference network.

use super::beta;
use super::float::Float;
use super::mlp::{Mlp, HIDDEN, IN};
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
    /// Orthogonal initialisation (paper trick 1) with the given gains and zero biases.
    pub fn orthogonal<R: Rng>(rng: &mut R, hidden_gain: f64, actor_head: f64, critic_head: f64) -> Self {
        Self {
            actor: Mlp::orthogonal(rng, 2 * ACT, hidden_gain, actor_head),
            critic: Mlp::orthogonal(rng, 1, hidden_gain, critic_head),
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
#[derive(Clone, Debug)]
pub struct PolicyNet {
    w1: Box<[[f64; IN]; HIDDEN]>,
    b1: [f64; HIDDEN],
    w2: Box<[[f64; HIDDEN]; HIDDEN]>,
    b2: [f64; HIDDEN],
    w3: Box<[[f64; HIDDEN]; 2 * ACT]>,
    b3: [f64; 2 * ACT],
    /// Frozen observation normaliser.
    pub norm: ObsNorm,
}

impl PolicyNet {
    /// From an actor network (any float type) and a normaliser.
    pub fn new<F: Float>(actor: &Mlp<F>, norm: ObsNorm) -> Self {
        assert_eq!(actor.out, 2 * ACT);
        let p: Vec<f64> = actor.params.iter().map(|x| x.to_f64()).collect();
        let mut w1 = Box::new([[0.0; IN]; HIDDEN]);
        let mut w2 = Box::new([[0.0; HIDDEN]; HIDDEN]);
        let mut w3 = Box::new([[0.0; HIDDEN]; 2 * ACT]);
        let mut b1 = [0.0; HIDDEN];
        let mut b2 = [0.0; HIDDEN];
        let mut b3 = [0.0; 2 * ACT];
        let mut it = p.into_iter();
        for row in w1.iter_mut() {
            row.iter_mut().for_each(|x| *x = it.next().unwrap_or(0.0));
        }
        b1.iter_mut().for_each(|x| *x = it.next().unwrap_or(0.0));
        for row in w2.iter_mut() {
            row.iter_mut().for_each(|x| *x = it.next().unwrap_or(0.0));
        }
        b2.iter_mut().for_each(|x| *x = it.next().unwrap_or(0.0));
        for row in w3.iter_mut() {
            row.iter_mut().for_each(|x| *x = it.next().unwrap_or(0.0));
        }
        b3.iter_mut().for_each(|x| *x = it.next().unwrap_or(0.0));
        Self { w1, b1, w2, b2, w3, b3, norm }
    }

    /// Head output z (8 values) for a raw observation.
    #[inline]
    pub fn head(&self, s: &[f64; IN]) -> [f64; 2 * ACT] {
        let x = self.norm.apply(s);
        let mut h1 = self.b1;
        for (j, h) in h1.iter_mut().enumerate() {
            let w = &self.w1[j];
            let mut acc = 0.0;
            for k in 0..IN {
                acc += w[k] * x[k];
            }
            *h = (*h + acc).tanh();
        }
        let mut h2 = self.b2;
        for (j, h) in h2.iter_mut().enumerate() {
            let w = &self.w2[j];
            let mut acc = 0.0;
            for k in 0..HIDDEN {
                acc += w[k] * h1[k];
            }
            *h = (*h + acc).tanh();
        }
        let mut z = self.b3;
        for (j, o) in z.iter_mut().enumerate() {
            let w = &self.w3[j];
            let mut acc = 0.0;
            for k in 0..HIDDEN {
                acc += w[k] * h2[k];
            }
            *o += acc;
        }
        z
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::policy::mlp::Workspace;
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
    fn inference_network_equals_the_batched_training_network() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let ac = ActorCritic::<f64>::orthogonal(&mut rng, 2f64.sqrt(), 1.0, 1.0);
        let net = PolicyNet::new(&ac.actor, ObsNorm::identity());
        let s: [f64; IN] = std::array::from_fn(|k| (k as f64 * 0.7).cos());
        let mut ws = Workspace::new(1, 8);
        ac.actor.forward(&s, 1, &mut ws);
        let z = net.head(&s);
        for k in 0..8 {
            assert!((z[k] - ws.out[k]).abs() < 1e-12);
        }
    }
}
