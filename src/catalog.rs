//! Builds a controller from its name, the names used by `--controller`, `--compare` and the
//! service's TOML:
//!
//! | name | controller |
//! |---|---|
//! | `pid` | the geometry-aware cascaded PID of the simulator crate |
//! | `cascade` | the PX4-grade cascade (`ccdrl_sitl::cascade`), gains from [`ControllerOpts::gains`] |
//! | `cascade:noff` | the same without the reference's acceleration and jerk feedforward |
//! | `geometric` | geometric tracking control on SE(3) with integral terms (`ccdrl_sitl::geometric`) |
//! | `geometric:noff` | the same without the acceleration and body-rate feedforward |
//! | `recovery` | the attitude-first recovery controller (the failsafe), flown as a controller |
//! | `single:K` | the mode-K policy alone (`single:1` is the paper's "RL" baseline) |
//! | `ccdrl` | cc-DRL (Algorithm 3) with the default blend ([`ControllerOpts::blend`]) |
//! | `maxnorm`, `simplex`, `multilinear`, `nearest`, `slsqp` | cc-DRL with that blend method |
//!
//! A policy controller may name its policy directory after an `@`: `ccdrl@config/policies/robust`
//! or `single:1@out/train` fly that set instead of [`ControllerOpts::policies`] (so one sweep can
//! compare two sets). The cascade names its gains file the same way:
//! `cascade@config/gains/cascade.toml` ([`TUNED`]: the shipped tuned gains, `ccdrl tune`), and
//! `geometric` likewise (`geometric@config/gains/geometric.toml`). `ff:` before a cascade or
//! geometric name flies the companion's disturbance estimate as its feedforward
//! (`ccdrl_sitl::feedforward`; `ff:cascade@config/gains/cascade.toml`).
use crate::policy::blend::{load_mode, BlendError, CcDrl};
use crate::weights::BlendMethod;
use ccdrl_sitl::cascade::{Cascade, CascadeGains};
use ccdrl_sitl::controller::Controller;
use ccdrl_sitl::error::ConfigError;
use ccdrl_sitl::geometric::{Geometric, GeometricGains};
use ccdrl_sitl::pid::{GeometricPid, PidGains};
use ccdrl_sitl::recovery::{Recovery, RecoveryGains};
use ccdrl_sitl::scenario::SensorSpec;
use ccdrl_sitl::VehicleParams;
use std::path::{Path, PathBuf};
use std::time::SystemTime;

/// Why a controller could not be built; each names the controller.
#[derive(Debug, thiserror::Error)]
pub enum CatalogError {
    /// A name no controller has.
    #[error("unknown controller `{spec}`; known: {KNOWN}")]
    Unknown {
        /// The name.
        spec: String,
    },
    /// A known name with a part it does not take (a bad mode, `@` where none goes, another
    /// family's gains).
    #[error("controller `{spec}`: {why}")]
    Invalid {
        /// The name.
        spec: String,
        /// What is wrong.
        why: String,
    },
    /// Its gains file did not load (the loader's error names the file and the key).
    #[error("controller `{spec}`: gains: {cause}")]
    Gains {
        /// The name.
        spec: String,
        /// The loader's error.
        cause: ConfigError,
    },
    /// Its policy files are missing, corrupt or do not match the vehicle.
    #[error("controller `{spec}`: {cause}")]
    Policies {
        /// The name.
        spec: String,
        /// The first file's problem.
        cause: BlendError,
    },
    /// The gains did not serialise.
    #[error("serialising the gains: {0}")]
    Serialise(#[from] toml::ser::Error),
}

fn invalid(spec: &str, why: impl Into<String>) -> CatalogError {
    CatalogError::Invalid { spec: spec.to_string(), why: why.into() }
}

/// Where the shipped policies are, relative to the repository root.
pub const DEFAULT_POLICIES: &str = "config/policies";

/// The blend `ccdrl` means unless configured otherwise. Chosen on `morph_sweep.toml` by the
/// largest rotor-command step between ticks and the reward (README, "Weight switching").
pub const DEFAULT_BLEND: BlendMethod = BlendMethod::Simplex;

/// What a controller name needs besides the vehicle.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerOpts {
    /// Directory holding `mode01.safetensors` .. `mode16.safetensors`.
    pub policies: PathBuf,
    /// The blend method of `ccdrl`.
    pub blend: BlendMethod,
    /// Latency and motor-lag compensation, estimated online, around `pid` and the policy
    /// controllers (`ccdrl_sitl::compensate`; the inner controller itself on the nominal plant).
    /// `recovery` has its own lag handling.
    pub compensation: bool,
    /// The sensor noise the compensation's observer is told (`ccdrl_sitl::state_filter`; its
    /// `latency` is not used, the compensation estimates that). All sigmas 0, the default: an
    /// exact sensor, no observer.
    pub sensor_noise: SensorSpec,
    /// A gains TOML for the classical controllers that take one (`cascade`, `geometric`, `:noff`;
    /// `ccdrl tune` writes them); `None`: their built-in, hand-placed gains.
    pub gains: Option<PathBuf>,
}

impl ControllerOpts {
    /// These options with the observer told of `sensor`'s noise.
    pub fn told(&self, sensor: &SensorSpec) -> Self {
        ControllerOpts { sensor_noise: SensorSpec { latency: 0, ..*sensor }, ..self.clone() }
    }
}

impl Default for ControllerOpts {
    fn default() -> Self {
        Self {
            policies: PathBuf::from(DEFAULT_POLICIES),
            blend: DEFAULT_BLEND,
            compensation: true,
            sensor_noise: SensorSpec::default(),
            gains: None,
        }
    }
}

/// The shipped tuned cascades and geometric controllers (`config/gains/`, written by `ccdrl tune`; the file headers have the
/// commands), relative to the repository root.
pub const TUNED: [&str; 4] = [
    "cascade@config/gains/cascade.toml",
    "cascade:noff@config/gains/cascade_noff.toml",
    "geometric@config/gains/geometric.toml",
    "geometric:noff@config/gains/geometric_noff.toml",
];

/// The controller names `--compare` flies, in table order.
pub fn compare_names() -> Vec<String> {
    let mut v = ["ccdrl", "single:1", "pid", "cascade", "cascade:noff", TUNED[0], TUNED[1], TUNED[2], TUNED[3]]
        .map(String::from)
        .to_vec();
    v.extend(BlendMethod::ALL.iter().map(|m| m.name().to_string()));
    v
}

/// Every accepted name pattern, for error messages.
const KNOWN: &str =
    "pid, cascade, cascade:noff, geometric, geometric:noff, ff:cascade, ff:geometric, recovery, single:K (K = 1..16), ccdrl, maxnorm, simplex, multilinear, nearest, slsqp";

/// The prefix of a classical controller that flies the disturbance estimate as feedforward.
pub const FF: &str = "ff:";

/// The controller named `spec` for vehicle `params`.
///
/// # Errors
/// An unknown name, or policy files that are missing, corrupt or do not match the vehicle.
pub fn build(spec: &str, params: &VehicleParams, opts: &ControllerOpts) -> Result<Box<dyn Controller>, CatalogError> {
    Ok(compensated(spec, build_law(spec, params, opts)?, params, opts, None))
}

/// What a built controller depends on: its name, options, vehicle and the files it loaded (size
/// and modification time). Equal keys build equal controllers, so a service that flies mission
/// after mission builds its controller once and reloads it only when a policy file changes.
#[derive(Debug, Clone, PartialEq)]
pub struct BuildKey {
    spec: String,
    params: VehicleParams,
    opts: ControllerOpts,
    files: Vec<(PathBuf, Option<(u64, SystemTime)>)>,
}

impl BuildKey {
    /// The key of `build(spec, params, opts)` as the files are now (a missing file is part of
    /// the key, so its return is noticed too).
    pub fn of(spec: &str, params: &VehicleParams, opts: &ControllerOpts) -> Self {
        let files = policy_dir(spec, opts)
            .map(|dir| {
                (1..=16)
                    .map(|k| {
                        let f = crate::policy::blend::mode_file(&dir, k);
                        let stamp = std::fs::metadata(&f).ok().and_then(|m| Some((m.len(), m.modified().ok()?)));
                        (f, stamp)
                    })
                    .collect()
            })
            .unwrap_or_default();
        BuildKey { spec: spec.to_string(), params: *params, opts: opts.clone(), files }
    }
}

/// The policy directory `spec` loads from, if it loads any.
fn policy_dir(spec: &str, opts: &ControllerOpts) -> Option<PathBuf> {
    let spec = spec.strip_prefix(FF).unwrap_or(spec);
    match spec.split_once('@') {
        Some((name, _)) if is_classical(name) => None,
        Some((_, dir)) => Some(Path::new(dir).to_path_buf()),
        None if is_classical(spec) => None,
        None => Some(opts.policies.clone()),
    }
}

/// A classical controller's gains: what a gains file holds and `ccdrl tune` varies.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Gains {
    Cascade(CascadeGains),
    Geometric(GeometricGains),
}

impl From<&CascadeGains> for Gains {
    fn from(g: &CascadeGains) -> Self {
        Gains::Cascade(*g)
    }
}

impl From<&Gains> for Gains {
    fn from(g: &Gains) -> Self {
        *g
    }
}

impl From<&GeometricGains> for Gains {
    fn from(g: &GeometricGains) -> Self {
        Gains::Geometric(*g)
    }
}

impl Gains {
    /// The built-in (hand-placed) gains of the family `spec` names (`cascade`, `cascade:noff`,
    /// `geometric`, `geometric:noff`), or `None` for a controller without a gains file.
    pub fn built_in(spec: &str) -> Option<Self> {
        match spec {
            "cascade" | "cascade:noff" => Some(Gains::Cascade(CascadeGains::default())),
            "geometric" | "geometric:noff" => Some(Gains::Geometric(GeometricGains::default())),
            _ => None,
        }
    }

    /// The family `spec`'s gains from `file` (its error names the file and the key).
    ///
    /// # Errors
    /// `spec` takes no gains file, or the file does not load.
    pub fn load(spec: &str, file: &Path) -> Result<Self, CatalogError> {
        let what = |cause| CatalogError::Gains { spec: spec.to_string(), cause };
        match Gains::built_in(spec) {
            Some(Gains::Cascade(_)) => Ok(Gains::Cascade(CascadeGains::load(file).map_err(what)?)),
            Some(Gains::Geometric(_)) => Ok(Gains::Geometric(GeometricGains::load(file).map_err(what)?)),
            None => Err(invalid(spec, "only cascade and geometric (and their :noff) take gains files")),
        }
    }

    /// The gains as a gains TOML's body.
    ///
    /// # Errors
    /// They do not serialise (never for finite values).
    pub fn to_toml(&self) -> Result<String, CatalogError> {
        Ok(match self {
            Gains::Cascade(g) => toml::to_string(g),
            Gains::Geometric(g) => toml::to_string(g),
        }?)
    }
}

/// The classical controller `spec` (`cascade`, `geometric` or their `:noff`) with `gains`,
/// without the compensation.
fn classical_law(spec: &str, params: &VehicleParams, gains: &Gains) -> Result<Box<dyn Controller>, CatalogError> {
    let ff = !spec.ends_with(":noff");
    match (Gains::built_in(spec), gains) {
        (Some(Gains::Cascade(_)), Gains::Cascade(g)) => Ok(Box::new(Cascade::new(*params, *g, ff))),
        (Some(Gains::Geometric(_)), Gains::Geometric(g)) => Ok(Box::new(Geometric::new(*params, *g, ff))),
        _ => Err(invalid(spec, "these gains are not its family's")),
    }
}

/// `spec` with these `gains` (not a file), inside the compensation as [`build`] puts it: what
/// `ccdrl tune` flies for each candidate.
///
/// # Errors
/// `spec` is not `cascade`, `geometric` or their `:noff`, or the gains are another family's.
pub fn build_tuned(
    spec: &str,
    params: &VehicleParams,
    opts: &ControllerOpts,
    gains: &Gains,
) -> Result<Box<dyn Controller>, CatalogError> {
    Ok(compensated(spec, classical_law(spec, params, gains)?, params, opts, None))
}

/// True for the controllers that load no policy files.
fn is_classical(name: &str) -> bool {
    matches!(name, "pid" | "recovery") || Gains::built_in(name).is_some()
}

/// The controller named `spec`, without the compensation.
fn build_law(spec: &str, params: &VehicleParams, opts: &ControllerOpts) -> Result<Box<dyn Controller>, CatalogError> {
    if let Some(inner) = spec.strip_prefix(FF) {
        if Gains::built_in(inner.split_once('@').map_or(inner, |(n, _)| n)).is_none() {
            return Err(invalid(
                spec,
                "`ff:` takes cascade or geometric (the controllers that fly the reference acceleration)",
            ));
        }
        return Ok(Box::new(ccdrl_sitl::feedforward::EstimateFeedforward::new(build_law(inner, params, opts)?)));
    }
    if let Some((name, dir)) = spec.split_once('@') {
        if Gains::built_in(name).is_some() && !dir.is_empty() {
            let o = ControllerOpts { gains: Some(PathBuf::from(dir)), ..opts.clone() };
            return Ok(Box::new(Named { name: spec.to_string(), inner: build_law(name, params, &o)? }));
        }
        if is_classical(name) || dir.is_empty() {
            return Err(invalid(
                spec,
                "only policy controllers take `@DIR` (and cascade and geometric `@GAINS_FILE`), and it must not be empty",
            ));
        }
        let o = ControllerOpts { policies: PathBuf::from(dir), ..opts.clone() };
        return Ok(Box::new(Named { name: spec.to_string(), inner: build_law(name, params, &o)? }));
    }
    if spec == "pid" {
        return Ok(Box::new(GeometricPid::new(*params, PidGains::default())));
    }
    if spec == "recovery" {
        return Ok(Box::new(Recovery::new(*params, RecoveryGains::default())));
    }
    if let Some(built_in) = Gains::built_in(spec) {
        let gains = match &opts.gains {
            Some(file) => Gains::load(spec, file)?,
            None => built_in,
        };
        return classical_law(spec, params, &gains);
    }
    if let Some(k) = spec.strip_prefix("single:") {
        let k: usize = match k.parse() {
            Ok(k) if (1..=16).contains(&k) => k,
            _ => return Err(invalid(spec, "the mode after `single:` must be 1..16")),
        };
        let p = load_mode(&opts.policies, k, params).map_err(|cause| policies(spec, cause))?;
        return Ok(Box::new(p));
    }
    let method = match spec {
        "ccdrl" => opts.blend,
        other => match other.parse::<BlendMethod>() {
            Ok(m) => m,
            Err(_) => return Err(CatalogError::Unknown { spec: spec.to_string() }),
        },
    };
    let c = CcDrl::load(&opts.policies, params, method).map_err(|cause| policies(spec, cause))?;
    Ok(Box::new(c.named(spec)))
}

fn policies(spec: &str, cause: BlendError) -> CatalogError {
    CatalogError::Policies { spec: spec.to_string(), cause }
}

/// A controller under another name (`ccdrl@DIR`: tables say which set flew).
struct Named {
    name: String,
    inner: Box<dyn Controller>,
}

impl Controller for Named {
    fn name(&self) -> String {
        self.name.clone()
    }
    fn reset(&mut self) {
        self.inner.reset()
    }
    fn update(&mut self, m: &ccdrl_sitl::controller::Measurement, r: &ccdrl_sitl::trajectory::RefPoint) -> [f64; 4] {
        self.inner.update(m, r)
    }
    fn status(&self) -> Option<String> {
        self.inner.status()
    }
    fn feeds_forward_acceleration(&self) -> bool {
        self.inner.feeds_forward_acceleration()
    }
    fn sees_disturbance_as_gravity(&self) -> bool {
        self.inner.sees_disturbance_as_gravity()
    }
}

mod compensated;
pub use compensated::build_told_gusts;
use compensated::compensated;

#[cfg(test)]
mod tests;
