//! Training plans (issue 9): the whole pipeline that builds a set of 16 mode policies, as one
//! file (`config/train_plan.toml`) and one command (`ccdrl train --plan FILE`).
//!
//! A plan is a list of stages. Each stage trains some modes, each mode from one of:
//! - `scratch`: fresh networks;
//! - `neighbour`: a warm start from a mode at Hamming distance 1 trained in an earlier stage or
//!   earlier in this stage. The source is fixed by the plan, never by which job finishes first:
//!   the `from` table if it names the mode, else the lowest-numbered such neighbour in the order
//!   the plan visits modes (stage by stage, breadth first from the stage's already-trained modes);
//! - `self`: a refinement of the mode's own policy from the previous stage that trained it. The
//!   starting policy is one of the candidates, so a refinement never ships a worse policy
//!   (`--keep-better`);
//! - `file`: a warm start from a policy file already in the output folder when the run starts:
//!   the mode's own, or the `from` table's mode (`ccdrl train --all` plans: `--refine`, `--from`).
//!
//! Each stage-mode is one [`Unit`]; units run in plan order, two at a time on 2 cores, a unit
//! starting once its source is done. Its seed is `plan.seed + 100 * stage index + mode`. With
//! a fixed seed and one thread per unit the policy files are bit-identical from run to run.
//! This module is pure: parsing, checking and ordering; `cli::train_plan` runs the units.
use super::config::{PpoConfig, PpoError};
use ccdrl_sitl::config_file::{load, resolve, ConfigFile};
use ccdrl_sitl::error::ConfigError;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

mod layout;
use layout::{check_stage, stage_from, stage_modes, Layout};

/// How a stage's modes begin.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StageInit {
    /// Fresh networks.
    Scratch,
    /// A warm start from a trained neighbour (Hamming distance 1).
    Neighbour,
    /// A refinement of the mode's own policy from an earlier stage.
    #[serde(rename = "self")]
    Refine,
    /// A warm start from a policy file in the output folder (the mode's own, or `from`'s).
    File,
}

/// Which modes a stage trains.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
#[serde(untagged)]
pub enum ModeSet {
    /// `"all"` or `"rest"` (the modes no earlier stage trained).
    Named(String),
    /// Explicit modes.
    List(Vec<usize>),
}

/// One stage as written in the plan file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StageSpec {
    /// Name (its outputs go to `<out>/stages/<name>/`).
    pub name: String,
    /// Modes.
    pub modes: ModeSet,
    /// Initialisation.
    pub init: StageInit,
    /// Env steps per mode.
    pub steps: u64,
    /// Initial learning rate (decaying linearly to 0 over the stage); default: the PPO config's
    /// `lr_actor` from scratch, `warm_start.lr` otherwise.
    pub lr: Option<f64>,
    /// Explicit warm-start sources of `neighbour` stages: mode -> source mode (TOML keys are strings).
    #[serde(default)]
    pub from: BTreeMap<String, usize>,
    /// `false`: this stage trains in the nominal world even if the PPO config randomises it.
    #[serde(default = "crate::yes")]
    pub randomise: bool,
    /// Overrides the PPO config's `randomise.curriculum` for this stage (default: the config's
    /// from scratch, 0 = full ranges at once for warm starts and refinements).
    pub curriculum: Option<f64>,
    /// Missions (files relative to the plan file) that rank this stage's candidates by the
    /// blended controller's reward instead of the mode's own figure-8: cc-DRL flies each with
    /// the candidate in its mode's slot and the set as the earlier stages left it in the others
    /// ([`Unit::blend_set`]). Crashes still rank first. Empty: the mode's own nominal reward.
    #[serde(default)]
    pub select_missions: Vec<PathBuf>,
    /// A PPO config for this stage alone (relative to the plan file; default: the plan's), e.g.
    /// another observation variant or world. A unit may warm-start from a narrower input
    /// ([`crate::ppo::run`] widens it with zero weights), never from a wider one.
    pub ppo: Option<PathBuf>,
}

/// A plan file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanSpec {
    /// Name of the set it builds.
    pub name: String,
    /// One line on what it is for.
    #[serde(default)]
    pub description: String,
    /// The PPO config, relative to the plan file.
    pub ppo: PathBuf,
    /// Base seed.
    pub seed: u64,
    /// Stages, in order.
    #[serde(rename = "stage")]
    pub stages: Vec<StageSpec>,
}

/// Plan files load through the one loader; a plan's checks need its PPO config ([`Plan::new`]).
impl ConfigFile for PlanSpec {
    type Context = ();
    fn validate(&self, _: &Path, _: &()) -> Result<(), ConfigError> {
        Ok(())
    }
    fn resolve_paths(&mut self, dir: &Path) {
        resolve(dir, &mut self.ppo);
        for st in &mut self.stages {
            st.select_missions.iter_mut().for_each(|m| resolve(dir, m));
            if let Some(p) = &mut st.ppo {
                resolve(dir, p);
            }
        }
    }
}

/// One mode's training in one stage.
#[derive(Debug, Clone, PartialEq)]
pub struct Unit {
    /// Stage index.
    pub stage: usize,
    /// Stage name.
    pub stage_name: String,
    /// Mode 1..=16.
    pub mode: usize,
    /// Where it starts.
    pub init: UnitInit,
    /// Env steps.
    pub steps: u64,
    /// Initial learning rate.
    pub lr: f64,
    /// Seed.
    pub seed: u64,
    /// Whether the unit trains in the PPO config's randomised world.
    pub randomise: bool,
    /// Its curriculum share, if overridden.
    pub curriculum: Option<f64>,
    /// With the stage's `select_missions`: for every mode, the unit whose policy flies beside
    /// the candidate (the latest before this stage; this unit's own mode is the candidate).
    pub blend_set: Option<[usize; 16]>,
    /// The stage's `select_missions` ([`Plan::load`] resolves them against the plan's folder).
    pub select_missions: Vec<PathBuf>,
}

/// A unit's start, resolved to the unit it depends on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UnitInit {
    /// Fresh networks.
    Scratch,
    /// From the output of unit `unit` (mode `mode`): a neighbour, or the mode itself (refine).
    From {
        /// Index of the source unit in [`Plan::units`].
        unit: usize,
        /// Its mode.
        mode: usize,
    },
    /// From mode `mode`'s policy file in the output folder as the run finds it.
    File {
        /// The file's mode.
        mode: usize,
    },
}

/// A checked plan: its PPO config and its units in run order.
#[derive(Debug, Clone)]
pub struct Plan {
    /// The file's contents.
    pub spec: PlanSpec,
    /// Each stage's PPO config (the one the plan names, or the stage's own `ppo`).
    pub stage_ppo: Vec<PpoConfig>,
    /// Units in plan order.
    pub units: Vec<Unit>,
    /// For each mode, the unit whose policy is the set's (the last unit that trained it); `None`
    /// if no stage trains the mode (a partial plan, e.g. a test's; its set is incomplete).
    pub final_unit: [Option<usize>; 16],
}

/// Hamming distance of two modes' bit patterns.
pub fn hamming(a: usize, b: usize) -> u32 {
    ((a - 1) ^ (b - 1)).count_ones()
}

impl Plan {
    /// Reads a plan file and the PPO config it names (both paths relative to the plan's folder).
    ///
    /// # Errors
    /// [`PpoError::Plan`] naming the plan file (and key `stage` for a stage [`Plan::new`]
    /// refuses), or [`PpoError::Config`] naming the PPO config.
    pub fn load(path: &Path) -> Result<Self, PpoError> {
        let spec: PlanSpec = load(path).map_err(PpoError::Plan)?;
        let ppo = PpoConfig::load(&spec.ppo)?;
        let own = spec
            .stages
            .iter()
            .map(|st| st.ppo.as_deref().map(PpoConfig::load).transpose())
            .collect::<Result<_, _>>()?;
        Self::with_stage_configs(spec, ppo, own)
            .map_err(|reason| PpoError::Plan(ConfigError::invalid(path, "stage", reason)))
    }

    /// Checks a plan whose stages all train with `ppo` and resolves every unit's source.
    ///
    /// # Errors
    /// A message naming the stage and the problem (also for a stage that names its own `ppo`
    /// file: only [`Plan::load`] reads those).
    pub fn new(spec: PlanSpec, ppo: PpoConfig) -> Result<Self, String> {
        let own = vec![None; spec.stages.len()];
        Self::with_stage_configs(spec, ppo, own)
    }

    /// [`Plan::new`] with the stages' own PPO configs `own` (one entry per stage, `None` for the
    /// plan's). Refuses a stage whose warm start would narrow a policy's input, and a plan whose
    /// set would mix observation variants (the blend needs one).
    ///
    /// # Errors
    /// A message naming the stage and the problem.
    pub fn with_stage_configs(spec: PlanSpec, ppo: PpoConfig, own: Vec<Option<PpoConfig>>) -> Result<Self, String> {
        if spec.stages.is_empty() {
            return Err("a plan needs at least one [[stage]]".into());
        }
        for (st, o) in spec.stages.iter().zip(&own) {
            if let (Some(file), None) = (&st.ppo, o) {
                return Err(format!("stage `{}`: its own ppo config {} was not loaded", st.name, file.display()));
            }
        }
        let stage_ppo: Vec<PpoConfig> = own.into_iter().map(|o| o.unwrap_or_else(|| ppo.clone())).collect();
        let mut lay = Layout { units: Vec::new(), latest: [None; 16] };
        let mut names = std::collections::HashSet::new();
        for (si, st) in spec.stages.iter().enumerate() {
            let at = |why: String| format!("stage `{}`: {why}", st.name);
            check_stage(st, &mut names).map_err(at)?;
            let modes = stage_modes(st, &lay.latest).map_err(at)?;
            let explicit = stage_from(st).map_err(at)?;
            let cfg = &stage_ppo[si];
            let lr = st.lr.unwrap_or(if st.init == StageInit::Scratch { cfg.lr_actor } else { cfg.warm_start.lr });
            let blend_set =
                match (st.select_missions.is_empty(), lay.latest.iter().copied().collect::<Option<Vec<usize>>>()) {
                    (true, _) => None,
                    (false, Some(v)) => Some(std::array::from_fn(|k| v[k])),
                    (false, None) => {
                        return Err(at("select_missions needs every mode trained by an earlier stage".into()))
                    }
                };
            let unit = |mode: usize, init: UnitInit| Unit {
                stage: si,
                stage_name: st.name.clone(),
                mode,
                init,
                steps: st.steps,
                lr,
                seed: spec.seed + 100 * si as u64 + mode as u64,
                randomise: st.randomise,
                curriculum: st.curriculum,
                blend_set,
                select_missions: st.select_missions.clone(),
            };
            match st.init {
                StageInit::Scratch => modes.iter().for_each(|&k| lay.push(unit(k, UnitInit::Scratch))),
                StageInit::Refine => {
                    for &k in &modes {
                        let src =
                            lay.latest[k - 1].ok_or_else(|| at(format!("mode {k} has no earlier policy to refine")))?;
                        lay.push(unit(k, UnitInit::From { unit: src, mode: k }));
                    }
                }
                StageInit::Neighbour => lay.neighbours(&modes, &explicit, &unit).map_err(at)?,
                StageInit::File => {
                    for &k in &modes {
                        let f = explicit.get(&k).copied().unwrap_or(k);
                        if !(1..=16).contains(&f) {
                            return Err(at(format!("from: mode {f} is out of 1..=16")));
                        }
                        lay.push(unit(k, UnitInit::File { mode: f }));
                    }
                }
            }
        }
        let plan = Plan { spec, stage_ppo, units: lay.units, final_unit: lay.latest };
        plan.check_variants()?;
        Ok(plan)
    }

    /// The units of shard `i` of `n` (`--shard I/N`): every n-th unit in plan order, from i.
    pub fn shard(&self, i: usize, n: usize) -> Vec<usize> {
        (0..self.units.len()).filter(|u| u % n.max(1) == i).collect()
    }

    /// The PPO config unit `u` trains with.
    pub fn unit_ppo(&self, u: &Unit) -> &PpoConfig {
        &self.stage_ppo[u.stage]
    }

    /// No unit starts from a wider input than its own, and the set is one variant.
    fn check_variants(&self) -> Result<(), String> {
        for u in &self.units {
            let to = self.unit_ppo(u).obs_variant;
            if let UnitInit::From { unit, .. } = u.init {
                let from = self.unit_ppo(&self.units[unit]).obs_variant;
                if from.dim() > to.dim() {
                    return Err(format!(
                        "stage `{}`: mode {} would start a `{}` policy from a `{}` one (wider input)",
                        u.stage_name,
                        u.mode,
                        to.name(),
                        from.name()
                    ));
                }
            }
        }
        let mut set = self.final_unit.iter().flatten().map(|&i| self.unit_ppo(&self.units[i]).obs_variant);
        match set.next() {
            Some(v) if set.any(|w| w != v) => {
                Err("the set would mix observation variants (the blend needs one)".into())
            }
            _ => Ok(()),
        }
    }

    /// True if the plan trains all 16 modes (a complete set).
    pub fn complete(&self) -> bool {
        self.final_unit.iter().all(Option::is_some)
    }

    /// Total env steps of the plan.
    pub fn total_steps(&self) -> u64 {
        self.units.iter().map(|u| u.steps).sum()
    }
}

/// Where a unit's outputs go: `<out>/stages/<stage>/`.
pub fn unit_dir(out: &Path, u: &Unit) -> PathBuf {
    out.join("stages").join(&u.stage_name)
}

/// The marker a finished unit leaves (its result as JSON), so a rerun skips it.
pub fn done_marker(out: &Path, u: &Unit) -> PathBuf {
    unit_dir(out, u).join(format!("mode{:02}.done.json", u.mode))
}

#[cfg(test)]
#[path = "plan_tests.rs"]
mod tests;
