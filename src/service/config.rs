//! `config/service.toml`: what the companion flies, with which controller, over which links.
//! Parsed and validated in one place; an unknown key or a bad value is an error that names
//! the file and the key. Relative paths are relative to the config file.
use serde::Deserialize;
use std::collections::BTreeMap;
use std::net::SocketAddr;

use crate::autopilot::limits::{failsafe_section, Param};
use ccdrl_sitl::config_file::{load, parse_with, resolve, ConfigFile};
use ccdrl_sitl::error::ConfigError;
use std::path::{Path, PathBuf};

/// Why a service configuration was refused.
#[derive(Debug, thiserror::Error)]
pub enum ServiceError {
    /// The file: unreadable ([`ConfigError::Io`]), bad TOML or an unknown key
    /// ([`ConfigError::Parse`]), or a value out of range ([`ConfigError::Invalid`]).
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A socket could not be bound.
    #[error("cannot bind {what} socket at {addr}: {source}")]
    Bind {
        /// Which link.
        what: &'static str,
        /// Address.
        addr: SocketAddr,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// The signing key file is unusable.
    #[error("signing key {file}: {reason}")]
    Key {
        /// The file.
        file: PathBuf,
        /// Why.
        reason: String,
    },
}

impl ServiceError {
    /// A [`ConfigError::Invalid`] for `key` in `file`.
    pub fn invalid(file: &Path, key: &str, reason: impl Into<String>) -> Self {
        ServiceError::Config(ConfigError::invalid(file, key, reason))
    }
}

/// How a UDP link finds its peer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LinkMode {
    /// Send to `address` (mavlink-router's "udp client", `udpout:`); replies come back to `bind`.
    Client,
    /// Listen on `bind` and reply to whoever sent last (`udpin:`).
    Server,
}

/// The vehicle link (the simulator or autopilot).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VehicleLink {
    /// Simulator address, default 127.0.0.1:14560 (MAVLINK.md).
    pub address: SocketAddr,
    /// Local bind address, default 127.0.0.1:0.
    pub bind: SocketAddr,
    /// The simulator runs in lockstep: tick on every new state instead of on a 0.1 s timer.
    pub lockstep: bool,
}

impl Default for VehicleLink {
    fn default() -> Self {
        VehicleLink {
            address: "127.0.0.1:14560".parse().expect("literal"),
            bind: "127.0.0.1:0".parse().expect("literal"),
            lockstep: true,
        }
    }
}

/// The ground-station link.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GcsLink {
    /// Where the ground station listens, default 127.0.0.1:14550 (QGroundControl's port).
    pub address: SocketAddr,
    /// Local bind address, default 127.0.0.1:14555.
    pub bind: SocketAddr,
    /// `client` (send to `address`, default) or `server` (listen on `bind`).
    pub mode: LinkMode,
}

impl Default for GcsLink {
    fn default() -> Self {
        GcsLink {
            address: "127.0.0.1:14550".parse().expect("literal"),
            bind: "127.0.0.1:14555".parse().expect("literal"),
            mode: LinkMode::Client,
        }
    }
}

/// MAVLink 2 signing on the ground-station link.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SigningConfig {
    /// Key file: 64 hex digits (the 32-byte key) or a passphrase (key = SHA-256 of it, as
    /// MAVProxy's `signing setup` and QGroundControl do).
    pub key_file: PathBuf,
    /// Our link id in signatures.
    #[serde(default)]
    pub link_id: u8,
}

/// Logging: per-flight logs under `dir` with a size policy, and optionally the whole session
/// in one .tlog and the last mission in one CSV (the pre-flight-log form, idle included).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LogConfig {
    /// One folder per flight (`YYYYMMDDTHHMMSSZ_<mission>`) with its .tlog, CSV and report
    /// (None = no flight logs).
    pub dir: Option<PathBuf>,
    /// Write the per-tick CSV into each flight's folder.
    pub flight_csv: bool,
    /// Also record the traffic between flights (as `..._idle` folders, under the same caps).
    pub idle: bool,
    /// A flight's log continues this long after it ends (disarm, mode idle), s.
    pub tail: f64,
    /// A flight's .tlog or CSV that reaches this continues in a next part, MB.
    pub max_file_mb: f64,
    /// All flights together; beyond it the oldest flights are removed, MB.
    pub max_total_mb: f64,
    /// The whole session's traffic in one .tlog, idle included, no cap (None = none).
    pub tlog: Option<PathBuf>,
    /// The last mission's per-step CSV, written at shutdown (None = none).
    pub csv: Option<PathBuf>,
}

impl Default for LogConfig {
    fn default() -> Self {
        LogConfig {
            dir: Some("out/flights".into()),
            flight_csv: true,
            idle: false,
            tail: 3.0,
            max_file_mb: 64.0,
            max_total_mb: 1024.0,
            tlog: None,
            csv: None,
        }
    }
}

impl LogConfig {
    /// The flight-log policy these keys give.
    pub fn policy(&self) -> crate::flightlog::Policy {
        crate::flightlog::Policy {
            idle: self.idle,
            tail_us: (self.tail * 1e6) as u64,
            max_file_bytes: (self.max_file_mb * 1048576.0) as u64,
            max_total_bytes: (self.max_total_mb * 1048576.0) as u64,
        }
    }
}

/// The controller.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerConfig {
    /// A name `ccdrl::catalog::build` knows (`pid`, `ccdrl`, `single:K`, ...).
    pub kind: String,
    /// Directory of the 16 mode policy files (relative to this file).
    pub policies: PathBuf,
    /// Blend method of `ccdrl` (`maxnorm`, `simplex`, `multilinear`, `nearest`, `slsqp`).
    pub blend: crate::weights::BlendMethod,
    /// Latency and motor-lag compensation, estimated online, around the controller
    /// (`ccdrl_sitl::compensate`; the controller itself on the nominal plant).
    pub compensation: bool,
    /// The sensor noise (sigma_p, sigma_v, sigma_att, sigma_w) the compensation's observer is
    /// told (`ccdrl_sitl::state_filter`); all 0, the default: an exact sensor, no observer.
    pub sensor_noise: ccdrl_sitl::scenario::SensorSpec,
    /// A gains TOML for `cascade` / `cascade:noff` (relative to this file; `ccdrl tune` writes
    /// them); absent: their built-in gains.
    pub gains: Option<PathBuf>,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        ControllerConfig {
            kind: "pid".into(),
            policies: "policies".into(),
            blend: crate::catalog::DEFAULT_BLEND,
            compensation: true,
            sensor_noise: Default::default(),
            gains: None,
        }
    }
}

impl ControllerConfig {
    /// The options `catalog::build` takes.
    pub fn opts(&self) -> crate::catalog::ControllerOpts {
        crate::catalog::ControllerOpts {
            policies: self.policies.clone(),
            blend: self.blend,
            compensation: self.compensation,
            sensor_noise: self.sensor_noise,
            gains: self.gains.clone(),
        }
    }
}

/// The whole service configuration.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServiceConfig {
    /// The mission file flown on MAV_CMD_MISSION_START.
    pub mission: PathBuf,
    /// Vehicle profiles file.
    #[serde(default = "default_vehicle")]
    pub vehicle: PathBuf,
    /// Profile name (default: the file's default).
    #[serde(default)]
    pub profile: Option<String>,
    /// Start the mission as soon as the vehicle's state arrives (no MISSION_START needed).
    #[serde(default)]
    pub autostart: bool,
    /// Controller.
    #[serde(default)]
    pub controller: ControllerConfig,
    /// Vehicle link.
    #[serde(default)]
    pub sim: VehicleLink,
    /// Ground-station link.
    #[serde(default)]
    pub gcs: GcsLink,
    /// Failsafes: start values of the FS_* parameters by their `[failsafe]` keys
    /// (`crate::autopilot::limits::PARAMS`: `state_timeout`, `max_time_jump`,
    /// `crash_distance`, `max_tilt_deg`, `max_rate`); the rest keep their defaults.
    #[serde(default)]
    pub failsafe: BTreeMap<String, f64>,
    /// Signing (absent = off).
    #[serde(default)]
    pub signing: Option<SigningConfig>,
    /// Logs.
    #[serde(default)]
    pub log: LogConfig,
    /// Lock the service's memory in RAM at start (`mlockall`, as real-time flight software
    /// does): every page resident from the start, so no page fault stalls a tick and the RSS
    /// does not step up when a code path first runs. Without the privilege (CAP_IPC_LOCK or
    /// RLIMIT_MEMLOCK) the service says so and runs on.
    #[serde(default = "crate::yes")]
    pub lock_memory: bool,
}

fn default_vehicle() -> PathBuf {
    "vehicle.toml".into()
}

impl ServiceConfig {
    /// Reads, validates, and resolves relative paths against the file's folder
    /// ([`ccdrl_sitl::config_file::load`]).
    ///
    /// # Errors
    /// [`ServiceError::Config`], naming the file (and the key).
    pub fn load(file: &Path) -> Result<ServiceConfig, ServiceError> {
        Ok(load(file)?)
    }

    /// Parses and validates TOML text; `file` labels errors. Paths stay as written.
    ///
    /// # Errors
    /// As [`ServiceConfig::load`].
    pub fn parse(text: &str, file: &Path) -> Result<ServiceConfig, ServiceError> {
        Ok(parse_with(text, file, &())?)
    }

    /// The FS_* parameters `[failsafe]` sets, checked against their declarations.
    ///
    /// # Errors
    /// [`ServiceError::Config`] naming the key.
    pub fn failsafe_values(&self, file: &Path) -> Result<Vec<(Param, f64)>, ServiceError> {
        failsafe_section(&self.failsafe).map_err(|e| ServiceError::invalid(file, &e.key, e.reason))
    }
}

/// `service.toml` loads through the one loader; every path in it is relative to the file.
impl ConfigFile for ServiceConfig {
    type Context = ();

    fn validate(&self, file: &Path, _: &()) -> Result<(), ConfigError> {
        let bad = |key: &str, reason: String| ConfigError::invalid(file, key, reason);
        let pos = |key: &str, v: f64, max: f64, unit: &str| {
            if v.is_finite() && v > 0.0 && v <= max {
                Ok(())
            } else {
                Err(bad(key, format!("must be in (0, {max}] {unit}, got {v}")))
            }
        };
        failsafe_section(&self.failsafe).map_err(|e| bad(&e.key, e.reason))?;
        if !(self.log.tail.is_finite() && (0.0..=600.0).contains(&self.log.tail)) {
            return Err(bad("log.tail", format!("must be in [0, 600] s, got {}", self.log.tail)));
        }
        pos("log.max_file_mb", self.log.max_file_mb, 1e6, "MB")?;
        pos("log.max_total_mb", self.log.max_total_mb, 1e7, "MB")?;
        let n = &self.controller.sensor_noise;
        for (key, v) in
            [("sigma_p", n.sigma_p), ("sigma_v", n.sigma_v), ("sigma_att", n.sigma_att), ("sigma_w", n.sigma_w)]
        {
            if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                return Err(bad(&format!("controller.sensor_noise.{key}"), format!("must be in [0, 1], got {v}")));
            }
        }
        if n.latency != 0 {
            return Err(bad("controller.sensor_noise.latency", "is estimated online, not configured".into()));
        }
        if self.controller.kind.trim().is_empty() {
            return Err(bad("controller.kind", "must name a controller (e.g. `pid`)".into()));
        }
        if self.gcs.mode == LinkMode::Server && self.gcs.bind.port() == 0 {
            return Err(bad("gcs.bind", "a server-mode link needs a fixed port".into()));
        }
        if self.gcs.bind == self.sim.bind && self.gcs.bind.port() != 0 {
            return Err(bad("gcs.bind", format!("same address as sim.bind ({})", self.sim.bind)));
        }
        Ok(())
    }

    fn resolve_paths(&mut self, dir: &Path) {
        let rel = |p: &mut PathBuf| resolve(dir, p);
        rel(&mut self.mission);
        rel(&mut self.vehicle);
        rel(&mut self.controller.policies);
        if let Some(g) = &mut self.controller.gains {
            rel(g);
        }
        // `kind = "ccdrl@DIR"`: DIR is a policy directory too, relative to this file.
        if let Some((name, set)) = self.controller.kind.split_once('@').filter(|(_, d)| !d.is_empty()) {
            let mut set = PathBuf::from(set);
            rel(&mut set);
            self.controller.kind = format!("{name}@{}", set.display());
        }
        if let Some(s) = &mut self.signing {
            rel(&mut s.key_file);
        }
        for p in [&mut self.log.tlog, &mut self.log.csv, &mut self.log.dir].into_iter().flatten() {
            rel(p);
        }
    }
}

#[cfg(test)]
#[path = "config_tests.rs"]
mod tests;
