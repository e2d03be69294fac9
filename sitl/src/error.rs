//! The one error type of the simulator crate: configuration and input files (loaded by
//! [`crate::config_file`]).
use std::path::PathBuf;

/// Anything that can go wrong while reading a vehicle profile or a mission.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("{file}: cannot read: {source}")]
    Io {
        file: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The file is not valid TOML or has an unknown or mistyped key (the message names it).
    #[error("{file}: {message}")]
    Parse { file: PathBuf, message: String },
    /// A key parsed but its value is out of range or inconsistent.
    #[error("{file}: key `{key}`: {reason}")]
    Invalid { file: PathBuf, key: String, reason: String },
}

impl ConfigError {
    /// Builds an [`ConfigError::Invalid`] for `key` in `file`.
    pub fn invalid(file: &std::path::Path, key: impl Into<String>, reason: impl Into<String>) -> Self {
        ConfigError::Invalid { file: file.to_path_buf(), key: key.into(), reason: reason.into() }
    }
}

/// `v` must be finite and > 0: the error names `key` in `file`.
pub fn check_positive(file: &std::path::Path, key: &str, v: f64) -> Result<(), ConfigError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(ConfigError::invalid(file, key, format!("must be a finite number > 0, got {v}")))
    }
}

/// `v` must be finite and >= 0: the error names `key` in `file`.
pub fn check_nonneg(file: &std::path::Path, key: &str, v: f64) -> Result<(), ConfigError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(ConfigError::invalid(file, key, format!("must be a finite number >= 0, got {v}")))
    }
}
