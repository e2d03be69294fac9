//! The pick of the shipped policy among a run's candidates ([`super::run`]'s module docs give the
//! rules): the snapshots kept while training, and the final scoring of every candidate by the
//! same deterministic episodes.
use super::config::{PpoConfig, Selection, SENSING_FLOOR};
use super::eval::{nominal_reward, random_starts, robust_score, RandomStarts, RobustScore};
use super::job::RunError;
use super::trainer::Real;
use crate::policy::actor_net::{ActorCritic, PolicyNet};
use ccdrl_sitl::env::EnvConfig;

/// Seed of the 20 random evaluation starts (fixed, so every report uses the same starts).
pub const EVAL_SEED: u64 = 2024;
/// Number of seeded random evaluation starts.
pub const EVAL_STARTS: usize = 20;
/// Seeds of each random robustness cell (noise, gusts) in the selection.
pub const ROBUST_SEEDS: u64 = 3;

pub(super) fn deterministic(ac: &ActorCritic<Real>, cfg: &PpoConfig) -> PolicyNet {
    PolicyNet::new(&ac.actor, ac.obs_norm(cfg.obs_norm, cfg.obs_clip))
}

/// Snapshots kept per ranking for the final pick.
const TOP_K: usize = 3;

/// Offers a snapshot to a list of the [`TOP_K`] best, kept best first by `order` (`Less`: the
/// first key is better); the networks are copied only when they enter.
fn offer<K>(
    top: &mut Vec<(K, ActorCritic<Real>)>,
    key: K,
    ac: &ActorCritic<Real>,
    order: impl Fn(&K, &K) -> std::cmp::Ordering,
) {
    if top.len() < TOP_K || top.iter().any(|(b, _)| order(&key, b).is_lt()) {
        top.push((key, ac.clone()));
        top.sort_by(|x, y| order(&x.0, &y.0));
        top.truncate(TOP_K);
    }
}

/// Evaluations between two robustness (and rescore) scorings of a snapshot (~25 ms each).
const ROBUST_EVERY: usize = 5;

/// The snapshots kept for the final pick (the module doc says how it picks).
pub(super) struct Snapshots {
    /// The TOP_K best snapshots by deterministic nominal reward.
    best: Vec<(f64, ActorCritic<Real>)>,
    /// With robust selection, also the TOP_K best by (crashes in the robustness cells, nominal
    /// reward), scored every ROBUST_EVERY-th evaluation: the snapshots that survive the cells are
    /// rarely the ones with the best nominal reward, so the nominal top-K alone would hand the
    /// final pick only policies that crash.
    robust_best: Vec<((usize, f64), ActorCritic<Real>)>,
    /// With a rescore, the TOP_K best snapshots by it, scored every ROBUST_EVERY-th evaluation.
    rescored_best: Vec<(f64, ActorCritic<Real>)>,
    evals: usize,
}

/// A candidate's rescore (the job's [`Rescore`], if it has one) from its networks and nominal reward.
pub(super) type RescoreFn<'a> = dyn Fn(&ActorCritic<Real>, f64) -> Option<f64> + 'a;

impl Snapshots {
    pub(super) fn new() -> Self {
        let n = TOP_K + 1;
        Snapshots {
            best: Vec::with_capacity(n),
            robust_best: Vec::with_capacity(n),
            rescored_best: Vec::with_capacity(n),
            evals: 0,
        }
    }

    /// Scores `ac`'s deterministic policy on the nominal episode (and every ROBUST_EVERY-th time
    /// in the robustness cells and by the rescore) and offers it to each list; returns the
    /// nominal reward.
    pub(super) fn evaluate(
        &mut self,
        ac: &ActorCritic<Real>,
        cfg: &PpoConfig,
        env_cfg: &EnvConfig,
        rescore: &RescoreFn,
    ) -> f64 {
        let net = deterministic(ac, cfg);
        let r = nominal_reward(env_cfg, |o| net.mean_action(o));
        offer(&mut self.best, r, ac, |a, b| b.total_cmp(a));
        self.evals += 1;
        if cfg.selection != Selection::Nominal && self.evals.is_multiple_of(ROBUST_EVERY) {
            let rob = robust_score(env_cfg, ROBUST_SEEDS, |o| net.mean_action(o));
            // Sensing: the floor, then the cells' mean reward (as the final pick ranks).
            let key = match cfg.selection {
                Selection::Sensing => (rob.crashes + usize::from(r < SENSING_FLOOR), rob.mean_reward),
                _ => (rob.crashes, r),
            };
            offer(&mut self.robust_best, key, ac, |a, b| a.0.cmp(&b.0).then(b.1.total_cmp(&a.1)));
        }
        if self.evals.is_multiple_of(ROBUST_EVERY) {
            if let Some(x) = rescore(ac, r) {
                offer(&mut self.rescored_best, x, ac, |a, b| b.total_cmp(a));
            }
        }
        r
    }

    /// The final networks then every kept snapshot, none of them the existing file.
    pub(super) fn candidates(self, last: &ActorCritic<Real>) -> Candidates {
        let mut cands = vec![(last.clone(), false)];
        cands.extend(self.best.into_iter().map(|(_, b)| (b, false)));
        cands.extend(self.robust_best.into_iter().map(|(_, b)| (b, false)));
        cands.extend(self.rescored_best.into_iter().map(|(_, b)| (b, false)));
        cands
    }
}

/// Candidate networks, each marked when it is the existing policy file.
pub(super) type Candidates = Vec<(ActorCritic<Real>, bool)>;

/// The picked candidate: (rank key: lower is better, nominal, random starts, robustness,
/// (candidate, is the existing file), rescore, the score that ranks equal keys).
pub(super) type Pick = (usize, f64, RandomStarts, RobustScore, (ActorCritic<Real>, bool), Option<f64>, f64);

/// The shipped policy among `cands`, every one scored by the same deterministic episodes.
pub(super) fn pick(
    cands: Candidates,
    cfg: &PpoConfig,
    env_cfg: &EnvConfig,
    rescore: &RescoreFn,
) -> Result<Pick, RunError> {
    let mut pick: Option<Pick> = None;
    for ac in cands {
        let net = deterministic(&ac.0, cfg);
        let nom = nominal_reward(env_cfg, |o| net.mean_action(o));
        let rs = random_starts(env_cfg, EVAL_STARTS, EVAL_SEED, |o| net.mean_action(o));
        let rob = robust_score(env_cfg, ROBUST_SEEDS, |o| net.mean_action(o));
        let key = match cfg.selection {
            Selection::Nominal => usize::from(rs.crashes > 0),
            Selection::Robust => rs.crashes + rob.crashes,
            // Below the floor ranks after every crash count above it.
            Selection::Sensing => (rs.crashes + rob.crashes) * 2 + usize::from(nom < SENSING_FLOOR),
        };
        // Equal keys: the rescore if there is one, else (sensing) the cells' mean reward, else
        // the nominal reward.
        let score = if cfg.selection == Selection::Sensing { rob.mean_reward } else { nom };
        let x = rescore(&ac.0, nom);
        let better = match &pick {
            None => true,
            Some((pk, .., px, ps)) => key < *pk || (key == *pk && x.zip(*px).map_or(score > *ps, |(a, b)| a > b)),
        };
        if better {
            pick = Some((key, nom, rs, rob, ac, x, score));
        }
    }
    pick.ok_or_else(|| RunError::Output("no candidate policy".into()))
}
