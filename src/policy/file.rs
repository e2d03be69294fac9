//! Policy files: safetensors with named tensors and metadata (readable by Python's `safetensors`).
//!
//! Tensors (little-endian, weights row-major `[out, in]` as PyTorch `nn.Linear`):
//!
//! | name | dtype | shape |
//! |---|---|---|
//! | `actor.l1.weight` / `actor.l1.bias` | F32 | `[64, 12]` / `[64]` |
//! | `actor.l2.weight` / `actor.l2.bias` | F32 | `[64, 64]` / `[64]` |
//! | `actor.head.weight` / `actor.head.bias` | F32 | `[8, 64]` / `[8]` (rows: alpha1..4, beta1..4) |
//! | `critic.l1.weight` ... `critic.head.bias` | F32 | as the actor, head `[1, 64]` / `[1]` |
//! | `obs_norm.mean` / `obs_norm.var` | F64 | `[12]` / `[12]` |
//!
//! A policy of another observation variant (metadata `obs_variant`, e.g. `rotors20`) has its
//! width `d` in place of 12. Files without the key are `paper12`.
//!
//! Checkpoints (`--resume`) add `adam.actor.m`, `adam.actor.v`, `adam.critic.m`, `adam.critic.v`
//! (F32, flat). Metadata keys (all strings): `format` (= `ccdrl-policy/1`), `mode`, `arms`
//! (JSON array, m), `n_max` (rad/s), `obs_clip`, `obs_count`, `head_layout`, `steps_trained`,
//! `eval_reward`, `source_revision`, `seed`, `warm_start_from`, `hyperparameters` (JSON of
//! `config/ppo.toml`), `obs_variant`, and for checkpoints `adam_t`, `ret_rms` (JSON [mean, var, count]).

use super::actor_net::{ActorCritic, ACT};
use super::batched_mlp::{layout, n_params, pad_columns, Mlp, IN};
use super::obs_norm::RunningMeanStd;
use ccdrl_sitl::observation::ObsVariant;
use safetensors::tensor::TensorView;
use safetensors::{Dtype, SafeTensors};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Value of the `format` metadata key.
pub const FORMAT: &str = "ccdrl-policy/1";

/// Errors of policy files; every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum PolicyError {
    /// Reading or writing failed.
    #[error("policy file {path}: {source}")]
    Io {
        /// File.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// The bytes are not a valid ccdrl policy (corrupt, wrong tensors, wrong metadata).
    #[error("policy file {path}: {reason}")]
    Format {
        /// File.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
}

/// Metadata of a trained policy.
#[derive(Clone, Debug, PartialEq)]
pub struct PolicyMeta {
    /// Mode 1..=16 (Table IV).
    pub mode: usize,
    /// Arm lengths the policy was trained at, m.
    pub arms: [f64; ACT],
    /// Maximum rotor speed, rad/s (u = a0 * n_max).
    pub n_max: f64,
    /// Clip of normalised observations.
    pub obs_clip: f64,
    /// Env steps of this policy's own training run (a warm start's source steps not included).
    pub steps_trained: u64,
    /// Deterministic nominal reward at save time.
    pub eval_reward: f64,
    /// `git describe` of the trainer's source.
    pub source_revision: String,
    /// Training seed.
    pub seed: u64,
    /// Mode this policy was warm-started from, if any.
    pub warm_start_from: Option<usize>,
    /// The PPO hyperparameters as JSON.
    pub hyperparameters: String,
    /// What the policy observes; a controller builds exactly this input.
    pub variant: ObsVariant,
}

/// Optimiser and scaler state stored in checkpoints.
#[derive(Clone, Debug, PartialEq)]
pub struct OptState {
    /// Adam m, v of the actor.
    pub actor_m: Vec<f32>,
    /// Adam v of the actor.
    pub actor_v: Vec<f32>,
    /// Adam m of the critic.
    pub critic_m: Vec<f32>,
    /// Adam v of the critic.
    pub critic_v: Vec<f32>,
    /// Adam step count.
    pub adam_t: u64,
    /// Return statistics for reward scaling: mean, var, count.
    pub ret_rms: [f64; 3],
}

/// The contents of a policy file or checkpoint.
#[derive(Clone, Debug)]
pub struct PolicyFile {
    /// Metadata.
    pub meta: PolicyMeta,
    /// Networks and observation statistics.
    pub ac: ActorCritic<f32>,
    /// Present in checkpoints.
    pub opt: Option<OptState>,
}

fn f32_bytes(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

fn f64_bytes(v: &[f64]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// The safetensors file with its JSON header's keys in sorted order. `safetensors::serialize`
/// writes the metadata from a `HashMap`, whose order changes from process to process, so two
/// identical policies would differ in bytes (and SHA-256). The sorted header has the same
/// length (compact JSON, same content), so the data offsets stay valid.
fn canonical_header(mut bytes: Vec<u8>) -> Result<Vec<u8>, String> {
    let n = bytes.get(..8).map(|b| u64::from_le_bytes(b.try_into().unwrap_or([0; 8])) as usize).unwrap_or(0);
    let header = bytes.get(8..8 + n).ok_or("safetensors header out of range")?;
    // serde_json's Map is a BTreeMap here (no preserve_order feature): parsing sorts the keys.
    let v: serde_json::Value = serde_json::from_slice(header).map_err(|e| format!("safetensors header: {e}"))?;
    let sorted = serde_json::to_vec(&v).map_err(|e| e.to_string())?;
    if sorted.len() > n {
        return Err("sorted safetensors header is longer than the original".into());
    }
    bytes[8..8 + sorted.len()].copy_from_slice(&sorted);
    bytes[8 + sorted.len()..8 + n].fill(b' ');
    Ok(bytes)
}

impl PolicyFile {
    /// Writes the file (atomically: a temporary file renamed into place).
    ///
    /// # Errors
    /// [`PolicyError`] naming the file.
    pub fn save(&self, path: &Path) -> Result<(), PolicyError> {
        let mut blobs: Vec<(String, Dtype, Vec<usize>, Vec<u8>)> = Vec::new();
        let d = self.meta.variant.dim();
        for (prefix, net) in [("actor", &self.ac.actor), ("critic", &self.ac.critic)] {
            let mut off = 0;
            for (name, shape) in layout(net.out) {
                let n = shape[0] * shape[1];
                let block = &net.params[off..off + n];
                if name == "l1.weight" {
                    // Only the variant's columns: the padding is not part of the policy.
                    if block.chunks_exact(IN).any(|row| row[d..].iter().any(|w| *w != 0.0)) {
                        return Err(PolicyError::Format {
                            path: path.to_path_buf(),
                            reason: format!("{prefix}.l1.weight has weights beyond the {d} inputs of its variant"),
                        });
                    }
                    let w = pad_columns(block, IN, d);
                    blobs.push((format!("{prefix}.{name}"), Dtype::F32, vec![shape[0], d], f32_bytes(&w)));
                } else {
                    let sh = if shape[1] == 1 { vec![shape[0]] } else { shape.to_vec() };
                    blobs.push((format!("{prefix}.{name}"), Dtype::F32, sh, f32_bytes(block)));
                }
                off += n;
            }
        }
        blobs.push(("obs_norm.mean".into(), Dtype::F64, vec![d], f64_bytes(&self.ac.obs_rms.mean[..d])));
        blobs.push(("obs_norm.var".into(), Dtype::F64, vec![d], f64_bytes(&self.ac.obs_rms.var[..d])));
        let m = &self.meta;
        let mut md: HashMap<String, String> = HashMap::new();
        md.insert("format".into(), FORMAT.into());
        md.insert("mode".into(), m.mode.to_string());
        md.insert("arms".into(), serde_json::to_string(&m.arms).unwrap_or_default());
        md.insert("n_max".into(), m.n_max.to_string());
        md.insert("obs_clip".into(), m.obs_clip.to_string());
        md.insert("obs_count".into(), self.ac.obs_rms.count.to_string());
        md.insert(
            "head_layout".into(),
            "alpha1,alpha2,alpha3,alpha4,beta1,beta2,beta3,beta4; alpha=softplus(z)+1".into(),
        );
        md.insert("steps_trained".into(), m.steps_trained.to_string());
        md.insert("eval_reward".into(), m.eval_reward.to_string());
        md.insert("source_revision".into(), m.source_revision.clone());
        md.insert("seed".into(), m.seed.to_string());
        md.insert("warm_start_from".into(), m.warm_start_from.map(|k| k.to_string()).unwrap_or_else(|| "none".into()));
        md.insert("hyperparameters".into(), m.hyperparameters.clone());
        md.insert("obs_variant".into(), m.variant.name().into());
        if let Some(o) = &self.opt {
            for (name, v) in [
                ("adam.actor.m", &o.actor_m),
                ("adam.actor.v", &o.actor_v),
                ("adam.critic.m", &o.critic_m),
                ("adam.critic.v", &o.critic_v),
            ] {
                blobs.push((name.into(), Dtype::F32, vec![v.len()], f32_bytes(v)));
            }
            md.insert("adam_t".into(), o.adam_t.to_string());
            md.insert("ret_rms".into(), serde_json::to_string(&o.ret_rms).unwrap_or_default());
        }
        let views: Vec<(String, TensorView<'_>)> = blobs
            .iter()
            .map(|(n, d, s, b)| {
                let v = TensorView::new(*d, s.clone(), b).map_err(|e| PolicyError::Format {
                    path: path.to_path_buf(),
                    reason: format!("tensor {n}: {e}"),
                })?;
                Ok((n.clone(), v))
            })
            .collect::<Result<_, PolicyError>>()?;
        let bytes = safetensors::serialize(views, &Some(md))
            .map_err(|e| PolicyError::Format { path: path.to_path_buf(), reason: e.to_string() })?;
        let bytes =
            canonical_header(bytes).map_err(|reason| PolicyError::Format { path: path.to_path_buf(), reason })?;
        let tmp = path.with_extension("safetensors.tmp");
        let io = |source| PolicyError::Io { path: path.to_path_buf(), source };
        std::fs::write(&tmp, bytes).map_err(io)?;
        std::fs::rename(&tmp, path).map_err(io)
    }

    /// Reads and checks a file.
    ///
    /// # Errors
    /// [`PolicyError::Io`] if unreadable, [`PolicyError::Format`] if corrupt or mismatched.
    pub fn load(path: &Path) -> Result<Self, PolicyError> {
        let bytes = std::fs::read(path).map_err(|source| PolicyError::Io { path: path.to_path_buf(), source })?;
        Self::from_bytes(&bytes, path)
    }

    /// Parses file contents; `path` labels errors.
    ///
    /// # Errors
    /// [`PolicyError::Format`].
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Self, PolicyError> {
        let bad = |reason: String| PolicyError::Format { path: path.to_path_buf(), reason };
        let st = SafeTensors::deserialize(bytes).map_err(|e| bad(format!("not a safetensors file: {e}")))?;
        let (_, header) = SafeTensors::read_metadata(bytes).map_err(|e| bad(format!("bad header: {e}")))?;
        let r = Reader { st, md: header.metadata().clone().unwrap_or_default(), path };
        let fmt = r.get("format")?;
        if fmt != FORMAT {
            return Err(r.bad(format!("format is `{fmt}`, expected `{FORMAT}`")));
        }
        let mode: usize = r.num("mode")?;
        if !(1..=16).contains(&mode) {
            return Err(r.bad(format!("mode {mode} is not in 1..=16")));
        }
        let arms: [f64; ACT] =
            serde_json::from_str(&r.get("arms")?).map_err(|e| r.bad(format!("metadata `arms`: {e}")))?;
        let variant = match r.md.get("obs_variant") {
            None => ObsVariant::Paper12,
            Some(v) => ObsVariant::parse(v).ok_or_else(|| r.bad(format!("unknown obs_variant `{v}`")))?,
        };
        let d = variant.dim();
        let actor = r.net("actor", 2 * ACT, d)?;
        let critic = r.net("critic", 1, d)?;
        let mean = f64s(r.tensor("obs_norm.mean", Dtype::F64, &[d])?);
        let var = f64s(r.tensor("obs_norm.var", Dtype::F64, &[d])?);
        if var.iter().any(|v| !(v.is_finite() && *v >= 0.0)) || mean.iter().any(|m| !m.is_finite()) {
            return Err(r.bad("obs_norm statistics are not finite / non-negative".into()));
        }
        let mut obs_rms = RunningMeanStd::<IN>::default();
        obs_rms.mean[..d].copy_from_slice(&mean);
        obs_rms.var[..d].copy_from_slice(&var);
        obs_rms.count = r.num("obs_count")?;
        let warm = r.get("warm_start_from")?;
        let meta = PolicyMeta {
            mode,
            arms,
            n_max: r.num("n_max")?,
            obs_clip: r.num("obs_clip")?,
            steps_trained: r.num("steps_trained")?,
            eval_reward: r.num("eval_reward")?,
            source_revision: r.get("source_revision")?,
            seed: r.num("seed")?,
            warm_start_from: if warm == "none" { None } else { Some(r.num("warm_start_from")?) },
            hyperparameters: r.get("hyperparameters")?,
            variant,
        };
        let opt = if r.st.tensor("adam.actor.m").is_ok() { Some(r.opt_state()?) } else { None };
        Ok(Self { meta, ac: ActorCritic { actor, critic, obs_rms }, opt })
    }
}

/// A parsed safetensors file being read as a policy: its tensors, its metadata and the path
/// that labels every error.
struct Reader<'a> {
    st: SafeTensors<'a>,
    md: HashMap<String, String>,
    path: &'a Path,
}

impl Reader<'_> {
    fn bad(&self, reason: String) -> PolicyError {
        PolicyError::Format { path: self.path.to_path_buf(), reason }
    }

    /// The metadata value under `k`.
    fn get(&self, k: &str) -> Result<String, PolicyError> {
        self.md.get(k).cloned().ok_or_else(|| self.bad(format!("metadata key `{k}` missing")))
    }

    /// The metadata value under `k`, parsed as a number.
    fn num<T: std::str::FromStr>(&self, k: &str) -> Result<T, PolicyError> {
        let v = self.get(k)?;
        v.parse().map_err(|_| self.bad(format!("metadata key `{k}` is not a number: `{v}`")))
    }

    /// The bytes of tensor `name`, checked to be `dtype` of `shape`.
    fn tensor(&self, name: &str, dtype: Dtype, shape: &[usize]) -> Result<Vec<u8>, PolicyError> {
        let t = self.st.tensor(name).map_err(|_| self.bad(format!("tensor `{name}` missing")))?;
        if t.dtype() != dtype || t.shape() != shape {
            return Err(self.bad(format!(
                "tensor `{name}` is {:?} {:?}, expected {dtype:?} {shape:?}",
                t.dtype(),
                t.shape()
            )));
        }
        Ok(t.data().to_vec())
    }

    /// The network `prefix` (`actor` or `critic`) with `out` outputs, its first layer `d` wide
    /// in the file and padded to [`IN`] columns.
    fn net(&self, prefix: &str, out: usize, d: usize) -> Result<Mlp<f32>, PolicyError> {
        let mut params = Vec::with_capacity(n_params(out));
        for (name, shape) in layout(out) {
            if name == "l1.weight" {
                let w = f32s(self.tensor(&format!("{prefix}.{name}"), Dtype::F32, &[shape[0], d])?);
                params.extend(pad_columns(&w, d, IN));
                continue;
            }
            let sh: Vec<usize> = if shape[1] == 1 { vec![shape[0]] } else { shape.to_vec() };
            params.extend(f32s(self.tensor(&format!("{prefix}.{name}"), Dtype::F32, &sh)?));
        }
        if params.iter().any(|x| !x.is_finite()) {
            return Err(self.bad(format!("{prefix} has non-finite weights")));
        }
        Mlp::from_params(out, params).ok_or_else(|| self.bad(format!("{prefix}: wrong size")))
    }

    /// A checkpoint's optimiser state (Adam moments, step, return statistics).
    fn opt_state(&self) -> Result<OptState, PolicyError> {
        let na = [n_params(2 * ACT)];
        let nc = [n_params(1)];
        let ret: [f64; 3] =
            serde_json::from_str(&self.get("ret_rms")?).map_err(|e| self.bad(format!("metadata `ret_rms`: {e}")))?;
        Ok(OptState {
            actor_m: f32s(self.tensor("adam.actor.m", Dtype::F32, &na)?),
            actor_v: f32s(self.tensor("adam.actor.v", Dtype::F32, &na)?),
            critic_m: f32s(self.tensor("adam.critic.m", Dtype::F32, &nc)?),
            critic_v: f32s(self.tensor("adam.critic.v", Dtype::F32, &nc)?),
            adam_t: self.num("adam_t")?,
            ret_rms: ret,
        })
    }
}

fn f32s(b: Vec<u8>) -> Vec<f32> {
    b.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()
}

fn f64s(b: Vec<u8>) -> Vec<f64> {
    b.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8]))).collect()
}
