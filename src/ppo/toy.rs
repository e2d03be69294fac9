//! A synthetic point-mass environment with the quadrotor task's shapes, for testing the learner.
//!
//! State: position p and velocity v in R^3, double-integrator dynamics at dt = 0.1 s with
//! acceleration `GAIN * (a1 - a2, a3 - a4, mean(a) - HOVER)`. Observation (12):
//! `[p, 0, 0, 0, v, 0, 0, 0]`. Reward per step `1 - 0.4 |p| - 0.03 |v|` (the shape of eq. 11),
//! a crash at |p| > 5 adds -150 and ends (terminal), and the 200th step ends by time limit
//! (truncation). Starts are uniform in [-1, 1]^3 at rest. Not a model of the vehicle.

use super::vec_env::{EnvStep, Outcome, VecEnv, ACT};
use crate::policy::batched_mlp::IN;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Action value that gives zero vertical acceleration.
pub const HOVER: f64 = 0.374;
/// Acceleration per unit of action difference (m/s^2).
pub const GAIN: f64 = 4.0;
const DT: f64 = 0.1;
const MAX_STEPS: usize = 200;

/// `n` point-mass environments.
pub struct ToyEnv {
    p: Vec<[f64; 3]>,
    v: Vec<[f64; 3]>,
    k: Vec<usize>,
    ret: Vec<f64>,
    rng: ChaCha8Rng,
    /// Fixed start for every episode (else random in [-1, 1]^3).
    pub fixed_start: Option<[f64; 3]>,
}

impl ToyEnv {
    /// `n` environments seeded by `seed`.
    pub fn new(n: usize, seed: u64) -> Self {
        Self {
            p: vec![[0.0; 3]; n],
            v: vec![[0.0; 3]; n],
            k: vec![0; n],
            ret: vec![0.0; n],
            rng: ChaCha8Rng::seed_from_u64(seed),
            fixed_start: None,
        }
    }

    fn obs(&self, i: usize) -> [f64; IN] {
        let mut o = [0.0; IN];
        o[..3].copy_from_slice(&self.p[i]);
        o[6..9].copy_from_slice(&self.v[i]);
        o
    }

    fn reset(&mut self, i: usize) {
        self.p[i] = match self.fixed_start {
            Some(p) => p,
            None => std::array::from_fn(|_| self.rng.gen_range(-1.0..1.0)),
        };
        self.v[i] = [0.0; 3];
        self.k[i] = 0;
        self.ret[i] = 0.0;
    }

    /// Undiscounted return of one episode from `start` under `policy` (deterministic).
    pub fn episode(start: [f64; 3], mut policy: impl FnMut(&[f64; IN]) -> [f64; ACT]) -> f64 {
        let mut e = Self::new(1, 0);
        e.fixed_start = Some(start);
        let mut obs = [[0.0; IN]];
        e.reset_all(&mut obs);
        let mut out = [EnvStep::default()];
        loop {
            let a = policy(&obs[0]);
            e.step_all(&[a], &mut out);
            obs[0] = out[0].obs;
            if let Some(r) = out[0].episode_return {
                return r;
            }
        }
    }
}

impl VecEnv for ToyEnv {
    fn num_envs(&self) -> usize {
        self.p.len()
    }

    fn reset_all(&mut self, obs: &mut [[f64; IN]]) {
        for (i, o) in obs.iter_mut().enumerate().take(self.p.len()) {
            self.reset(i);
            *o = self.obs(i);
        }
    }

    fn step_all(&mut self, actions: &[[f64; ACT]], out: &mut [EnvStep]) {
        for i in 0..self.p.len() {
            let a = actions[i];
            let acc = [GAIN * (a[0] - a[1]), GAIN * (a[2] - a[3]), GAIN * ((a[0] + a[1] + a[2] + a[3]) / 4.0 - HOVER)];
            for (d, ad) in acc.iter().enumerate() {
                self.v[i][d] += ad * DT;
                self.p[i][d] += self.v[i][d] * DT;
            }
            self.k[i] += 1;
            let pn = self.p[i].iter().map(|x| x * x).sum::<f64>().sqrt();
            let vn = self.v[i].iter().map(|x| x * x).sum::<f64>().sqrt();
            let mut r = 1.0 - 0.4 * pn - 0.03 * vn;
            let outcome = if pn > 5.0 {
                r -= 150.0;
                Outcome::Terminal
            } else if self.k[i] >= MAX_STEPS {
                Outcome::Truncated
            } else {
                Outcome::Running
            };
            self.ret[i] += r;
            let mut s = EnvStep { reward: r, outcome, obs: self.obs(i), ..Default::default() };
            if outcome != Outcome::Running {
                s.final_obs = s.obs;
                s.episode_return = Some(self.ret[i]);
                self.reset(i);
                s.obs = self.obs(i);
            }
            out[i] = s;
        }
    }
}
