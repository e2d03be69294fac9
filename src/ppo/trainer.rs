//! The PPO trainer of Algorithm 1: rollout collection from a [`VecEnv`], GAE, and K epochs of
//! minibatch Adam updates of the actor (eq. 23) and the critic (eq. 21).
//!
//! All buffers are allocated in [`Trainer::new`]; [`Trainer::update`] does not allocate.
//! The networks run in `f32` ([`Real`]); the Beta math and the losses are evaluated in `f64`.

use super::adam::Adam;
use super::config::{HeadInit, PpoConfig};
use super::gae::gae;
use super::loss::{actor_loss_grad, clip_grad_norm, critic_loss_grad, HEAD};
pub use super::update::{derive_seed, mean_action_of, LrSchedule, Real, UpdateStats};
use super::vec_env::{EnvStep, Outcome, VecEnv, ACT};
use crate::policy::actor_net::ActorCritic;
use crate::policy::batched_mlp::{Workspace, IN};
use crate::policy::beta;
use crate::policy::float::Float;
use crate::policy::obs_norm::{ObsNorm, RunningMeanStd};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The PPO learner bound to a batch of environments.
pub struct Trainer<E: VecEnv> {
    /// Hyperparameters.
    pub cfg: PpoConfig,
    /// Learning-rate schedule.
    pub schedule: LrSchedule,
    env: E,
    /// Actor, critic and observation statistics.
    pub ac: ActorCritic<Real>,
    /// Actor optimiser state.
    pub adam_actor: Adam<Real>,
    /// Critic optimiser state.
    pub adam_critic: Adam<Real>,
    /// Running statistics of the discounted return (reward scaling).
    pub ret_rms: RunningMeanStd<1>,
    ret_acc: Vec<f64>,
    ret_batch: Vec<[f64; 1]>,
    rng: ChaCha8Rng,
    /// Env steps trained.
    pub steps_done: u64,
    n: usize,
    t_len: usize,
    cur_obs: Vec<[f64; IN]>,
    buf_obs: Vec<Real>,
    buf_act: Vec<[(f64, f64); ACT]>,
    buf_logp: Vec<f64>,
    buf_val: Vec<f64>,
    buf_rew: Vec<f64>,
    buf_next: Vec<f64>,
    buf_cont: Vec<bool>,
    buf_adv: Vec<f64>,
    buf_ret: Vec<f64>,
    g_r: Vec<f64>,
    g_v: Vec<f64>,
    g_n: Vec<f64>,
    g_c: Vec<bool>,
    g_a: Vec<f64>,
    actions: Vec<[f64; ACT]>,
    out: Vec<EnvStep>,
    roll_x: Vec<Real>,
    ws_roll_a: Workspace<Real>,
    ws_roll_c: Workspace<Real>,
    trunc_x: Vec<Real>,
    trunc_idx: Vec<usize>,
    last_val: Vec<f64>,
    perm: Vec<usize>,
    mb_x: Vec<Real>,
    mb_act: Vec<[(f64, f64); ACT]>,
    mb_logp: Vec<f64>,
    mb_adv: Vec<f64>,
    mb_ret: Vec<f64>,
    ws_a: Workspace<Real>,
    ws_c: Workspace<Real>,
    dz: Vec<Real>,
    dv: Vec<Real>,
    grad_a: Vec<Real>,
    grad_c: Vec<Real>,
    recent: [f64; 20],
    recent_len: usize,
    recent_pos: usize,
}

impl<E: VecEnv> Trainer<E> {
    /// A trainer with freshly initialised networks. `hover_mean[i]` is rotor i's hover speed /
    /// n_max, used when `cfg.head_init` is `Hover`.
    pub fn new(cfg: PpoConfig, env: E, seed: u64, hover_mean: [f64; ACT]) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let dim = cfg.obs_variant.dim();
        let mut ac = ActorCritic::<Real>::orthogonal_in(
            &mut rng,
            dim,
            cfg.hidden_gain,
            cfg.actor_head_gain,
            cfg.critic_head_gain,
        );
        if cfg.head_init == HeadInit::Hover {
            ac.set_hover_head(hover_mean, cfg.hover_concentration);
        }
        let schedule = LrSchedule { lr_actor: cfg.lr_actor, lr_critic: cfg.lr_critic, decay_steps: cfg.steps };
        Self::with_agent(cfg, env, rng, ac, schedule)
    }

    /// A trainer continuing from given networks (warm start or resume) with a fresh optimiser.
    pub fn from_agent(cfg: PpoConfig, env: E, seed: u64, ac: ActorCritic<Real>, schedule: LrSchedule) -> Self {
        Self::with_agent(cfg, env, ChaCha8Rng::seed_from_u64(seed), ac, schedule)
    }

    fn with_agent(cfg: PpoConfig, mut env: E, rng: ChaCha8Rng, ac: ActorCritic<Real>, schedule: LrSchedule) -> Self {
        let n = env.num_envs();
        assert_eq!(n, cfg.n_envs, "VecEnv size must equal n_envs");
        let t_len = cfg.n_steps;
        let nb = n * t_len;
        let mb = cfg.minibatch;
        let mut cur_obs = vec![[0.0; IN]; n];
        env.reset_all(&mut cur_obs);
        let na = ac.actor.params.len();
        let nc = ac.critic.params.len();
        Self {
            adam_actor: Adam::new(na, cfg.adam_eps),
            adam_critic: Adam::new(nc, cfg.adam_eps),
            schedule,
            ac,
            env,
            ret_rms: RunningMeanStd::default(),
            ret_acc: vec![0.0; n],
            ret_batch: vec![[0.0]; n],
            rng,
            steps_done: 0,
            n,
            t_len,
            cur_obs,
            buf_obs: vec![0.0; nb * IN],
            buf_act: vec![[(0.0, 0.0); ACT]; nb],
            buf_logp: vec![0.0; nb],
            buf_val: vec![0.0; nb],
            buf_rew: vec![0.0; nb],
            buf_next: vec![0.0; nb],
            buf_cont: vec![false; nb],
            buf_adv: vec![0.0; nb],
            buf_ret: vec![0.0; nb],
            g_r: vec![0.0; t_len],
            g_v: vec![0.0; t_len],
            g_n: vec![0.0; t_len],
            g_c: vec![false; t_len],
            g_a: vec![0.0; t_len],
            actions: vec![[0.5; ACT]; n],
            out: vec![EnvStep::default(); n],
            roll_x: vec![0.0; n * IN],
            ws_roll_a: Workspace::new(n, HEAD),
            ws_roll_c: Workspace::new(n, 1),
            trunc_x: vec![0.0; n * IN],
            trunc_idx: Vec::with_capacity(n),
            last_val: vec![0.0; n],
            perm: (0..nb).collect(),
            mb_x: vec![0.0; mb * IN],
            mb_act: vec![[(0.0, 0.0); ACT]; mb],
            mb_logp: vec![0.0; mb],
            mb_adv: vec![0.0; mb],
            mb_ret: vec![0.0; mb],
            ws_a: Workspace::new(mb, HEAD),
            ws_c: Workspace::new(mb, 1),
            dz: vec![0.0; mb * HEAD],
            dv: vec![0.0; mb],
            grad_a: vec![0.0; na],
            grad_c: vec![0.0; nc],
            recent: [0.0; 20],
            recent_len: 0,
            recent_pos: 0,
            cfg,
        }
    }

    /// The environments.
    pub fn env_mut(&mut self) -> &mut E {
        &mut self.env
    }

    /// Mean undiscounted return of the last (up to) 20 finished episodes.
    pub fn mean_recent_return(&self) -> Option<f64> {
        (self.recent_len > 0).then(|| self.recent[..self.recent_len].iter().sum::<f64>() / self.recent_len as f64)
    }

    /// The current observation normaliser.
    pub fn obs_norm(&self) -> ObsNorm {
        self.ac.obs_norm(self.cfg.obs_norm, self.cfg.obs_clip)
    }

    fn normalise_into(norm: &ObsNorm, s: &[f64; IN], out: &mut [Real]) {
        let x = norm.apply(s);
        for k in 0..IN {
            out[k] = Real::from_f64(x[k]);
        }
    }

    /// Collects one rollout of N = n_envs * n_steps steps and learns from it (K epochs).
    pub fn update(&mut self) -> UpdateStats {
        let frac = self.schedule.frac(self.steps_done);
        let lr_a = self.schedule.lr_actor * frac;
        let lr_c = self.schedule.lr_critic * frac;
        let mut stats = UpdateStats { lr_actor: lr_a, ..Default::default() };
        self.env.set_progress(self.steps_done as f64 / self.schedule.decay_steps.max(1) as f64);
        self.collect(&mut stats);
        self.advantages();
        self.learn(lr_a, lr_c, &mut stats);
        self.steps_done += (self.n * self.t_len) as u64;
        stats.steps = self.steps_done;
        stats.mean_return = self.mean_recent_return();
        stats
    }

    /// Samples every env's action from the actor's Beta heads just computed and records it, its
    /// log-probability and the critic's value at rollout row `base`.
    fn sample_actions(&mut self, base: usize) {
        for i in 0..self.n {
            let z = &self.ws_roll_a.out[i * HEAD..(i + 1) * HEAD];
            let mut logp = 0.0;
            for r in 0..ACT {
                let (a, _) = beta::param_from_raw(z[r].to_f64());
                let (b, _) = beta::param_from_raw(z[ACT + r].to_f64());
                let x = beta::sample(&mut self.rng, a, b);
                self.actions[i][r] = x;
                let (lx, l1x) = beta::log_pair(x);
                self.buf_act[base + i][r] = (lx, l1x);
                logp += (a - 1.0) * lx + (b - 1.0) * l1x - beta::ln_beta(a, b);
            }
            self.buf_logp[base + i] = logp;
            self.buf_val[base + i] = self.ws_roll_c.out[i].to_f64();
        }
    }

    fn collect(&mut self, stats: &mut UpdateStats) {
        let n = self.n;
        for t in 0..self.t_len {
            if self.cfg.obs_norm {
                self.ac.obs_rms.update(&self.cur_obs);
            }
            let norm = self.obs_norm();
            for i in 0..n {
                Self::normalise_into(&norm, &self.cur_obs[i], &mut self.roll_x[i * IN..(i + 1) * IN]);
            }
            let base = t * n;
            self.buf_obs[base * IN..(base + n) * IN].copy_from_slice(&self.roll_x);
            // Actor and critic are independent: one core each (same arithmetic as in sequence).
            let (ac, x) = (&self.ac, &self.roll_x);
            let (wa, wc) = (&mut self.ws_roll_a, &mut self.ws_roll_c);
            rayon::join(|| ac.actor.forward(x, n, wa), || ac.critic.forward(x, n, wc));
            self.sample_actions(base);
            self.env.step_all(&self.actions, &mut self.out);
            for i in 0..n {
                self.ret_acc[i] = self.cfg.gamma * self.ret_acc[i] + self.out[i].reward;
                self.ret_batch[i] = [self.ret_acc[i]];
            }
            let scale = if self.cfg.reward_scaling {
                self.ret_rms.update(&self.ret_batch);
                1.0 / (self.ret_rms.var[0] + 1e-8).sqrt()
            } else {
                1.0
            };
            self.trunc_idx.clear();
            for i in 0..n {
                let o = &self.out[i];
                let k = base + i;
                self.buf_rew[k] = o.reward * scale;
                self.buf_cont[k] = o.outcome == Outcome::Running;
                self.buf_next[k] = 0.0;
                if o.outcome != Outcome::Running {
                    self.ret_acc[i] = 0.0;
                    stats.episodes += 1;
                    if o.outcome == Outcome::Terminal {
                        stats.crashes += 1;
                    } else {
                        let j = self.trunc_idx.len();
                        Self::normalise_into(&norm, &o.final_obs, &mut self.trunc_x[j * IN..(j + 1) * IN]);
                        self.trunc_idx.push(i);
                    }
                }
                if let Some(ret) = o.episode_return {
                    self.recent[self.recent_pos] = ret;
                    self.recent_pos = (self.recent_pos + 1) % self.recent.len();
                    self.recent_len = (self.recent_len + 1).min(self.recent.len());
                }
                self.cur_obs[i] = o.obs;
            }
            if !self.trunc_idx.is_empty() {
                let m = self.trunc_idx.len();
                self.ac.critic.forward(&self.trunc_x, m, &mut self.ws_roll_c);
                for (j, &i) in self.trunc_idx.iter().enumerate() {
                    self.buf_next[base + i] = self.ws_roll_c.out[j].to_f64();
                }
            }
        }
        // Bootstrap values of the observations after the rollout.
        let norm = self.obs_norm();
        for i in 0..n {
            Self::normalise_into(&norm, &self.cur_obs[i], &mut self.roll_x[i * IN..(i + 1) * IN]);
        }
        self.ac.critic.forward(&self.roll_x, n, &mut self.ws_roll_c);
        for i in 0..n {
            self.last_val[i] = self.ws_roll_c.out[i].to_f64();
        }
    }

    fn advantages(&mut self) {
        let (n, tl) = (self.n, self.t_len);
        for t in 0..tl {
            for i in 0..n {
                let k = t * n + i;
                if self.buf_cont[k] {
                    self.buf_next[k] = if t + 1 < tl { self.buf_val[k + n] } else { self.last_val[i] };
                }
            }
        }
        for i in 0..n {
            for t in 0..tl {
                let k = t * n + i;
                self.g_r[t] = self.buf_rew[k];
                self.g_v[t] = self.buf_val[k];
                self.g_n[t] = self.buf_next[k];
                self.g_c[t] = self.buf_cont[k];
            }
            gae(&self.g_r, &self.g_v, &self.g_n, &self.g_c, self.cfg.gamma, self.cfg.lambda, &mut self.g_a);
            for t in 0..tl {
                let k = t * n + i;
                self.buf_adv[k] = self.g_a[t];
                self.buf_ret[k] = self.g_a[t] + self.buf_val[k];
            }
        }
        if self.cfg.adv_norm {
            let nb = self.buf_adv.len() as f64;
            let mean = self.buf_adv.iter().sum::<f64>() / nb;
            let var = self.buf_adv.iter().map(|a| (a - mean).powi(2)).sum::<f64>() / nb;
            let inv = 1.0 / (var.sqrt() + 1e-8);
            for a in &mut self.buf_adv {
                *a = (*a - mean) * inv;
            }
        }
    }

    fn learn(&mut self, lr_a: f64, lr_c: f64, stats: &mut UpdateStats) {
        let mb = self.cfg.minibatch;
        let nb = self.buf_adv.len();
        let mut count = 0usize;
        for _ in 0..self.cfg.epochs {
            // Fisher-Yates shuffle.
            for i in (1..nb).rev() {
                let j = self.rng.gen_range(0..=i);
                self.perm.swap(i, j);
            }
            for chunk in 0..nb / mb {
                for j in 0..mb {
                    let k = self.perm[chunk * mb + j];
                    self.mb_x[j * IN..(j + 1) * IN].copy_from_slice(&self.buf_obs[k * IN..(k + 1) * IN]);
                    self.mb_act[j] = self.buf_act[k];
                    self.mb_logp[j] = self.buf_logp[k];
                    self.mb_adv[j] = self.buf_adv[k];
                    self.mb_ret[j] = self.buf_ret[k];
                }
                // Actor (eq. 23) and critic (eq. 21) learn from the same minibatch and share no
                // state, so they run on one core each (the same arithmetic as in sequence, so the
                // run is bit-identical to a sequential one).
                let cfg = &self.cfg;
                let (x, act, logp, adv, ret) = (&self.mb_x, &self.mb_act, &self.mb_logp, &self.mb_adv, &self.mb_ret);
                let (actor, critic) = (&mut self.ac.actor, &mut self.ac.critic);
                let (ws_a, dz, grad_a, adam_a) = (&mut self.ws_a, &mut self.dz, &mut self.grad_a, &mut self.adam_actor);
                let (ws_c, dv, grad_c, adam_c) =
                    (&mut self.ws_c, &mut self.dv, &mut self.grad_c, &mut self.adam_critic);
                let (st, vl) = rayon::join(
                    || {
                        actor.forward(x, mb, ws_a);
                        let st = actor_loss_grad(&ws_a.out, act, logp, adv, cfg.clip, cfg.ent_coef, dz);
                        actor.backward(x, mb, ws_a, dz, grad_a);
                        clip_grad_norm(grad_a, cfg.max_grad_norm);
                        adam_a.step(&mut actor.params, grad_a, lr_a);
                        st
                    },
                    || {
                        critic.forward(x, mb, ws_c);
                        let vl = critic_loss_grad(&ws_c.out, ret, dv);
                        critic.backward(x, mb, ws_c, dv, grad_c);
                        clip_grad_norm(grad_c, cfg.max_grad_norm);
                        adam_c.step(&mut critic.params, grad_c, lr_c);
                        vl
                    },
                );
                stats.actor.loss += st.loss;
                stats.actor.entropy += st.entropy;
                stats.actor.approx_kl += st.approx_kl;
                stats.actor.clip_frac += st.clip_frac;
                stats.value_loss += vl;
                count += 1;
            }
        }
        let c = count.max(1) as f64;
        stats.actor.loss /= c;
        stats.actor.entropy /= c;
        stats.actor.approx_kl /= c;
        stats.actor.clip_frac /= c;
        stats.value_loss /= c;
    }
}
