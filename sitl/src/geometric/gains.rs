//! The geometric controller's tuning ([`GeometricGains`], one typed struct with its units and
//! defaults), read from a gains TOML as the cascade's.
use crate::cascade::gains::{pole, range};
use crate::config_file::{load, ConfigFile};
use crate::error::ConfigError;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Tuning of [`super::Geometric`]. Poles are per control interval (0 < z < 1, smaller = faster),
/// each set placed under zero-order hold by [`crate::cascade::gains::zoh3_gains`].
/// TOML: any subset of the keys (the rest keep their defaults); an unknown key is an error.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GeometricGains {
    /// Poles of the horizontal position loop with its integral (k_x, k_v, k_i; default 0.82,
    /// 0.82, 0.95: the cascade's hand-placed set).
    pub xy_poles: [f64; 3],
    /// Poles of the vertical position loop (default 0.82, 0.82, 0.95).
    pub z_poles: [f64; 3],
    /// Poles of the attitude loop on SO(3) with its integral (k_R, k_Omega, k_I per unit
    /// inertia; default 0.45, 0.45, 0.9: the cascade's double pole and a 1 s integral).
    pub att_poles: [f64; 3],
    /// Bound on each position integral term, m/s^2 (default 3.0, as the cascade).
    pub i_limit: f64,
    /// Bound on each attitude integral term, rad/s^2 (default 2.0).
    pub att_i_limit: f64,
    /// Largest commanded tilt, rad (default 0.6).
    pub max_tilt: f64,
    /// Collective thrust bounds as fractions of the largest (4 k_f n_max^2): (default 0.05, 0.9).
    pub thrust_min: f64,
    /// See `thrust_min`.
    pub thrust_max: f64,
    /// Largest change of the thrust effectiveness the thrust follows per second (default 0.5;
    /// the estimator's other constants are the cascade's defaults).
    pub ht_slew: f64,
}

impl Default for GeometricGains {
    fn default() -> Self {
        GeometricGains {
            xy_poles: [0.82, 0.82, 0.95],
            z_poles: [0.82, 0.82, 0.95],
            att_poles: [0.45, 0.45, 0.9],
            i_limit: 3.0,
            att_i_limit: 2.0,
            max_tilt: 0.6,
            thrust_min: 0.05,
            thrust_max: 0.9,
            ht_slew: 0.5,
        }
    }
}

impl ConfigFile for GeometricGains {
    type Context = ();
    fn validate(&self, file: &Path, _: &()) -> Result<(), ConfigError> {
        GeometricGains::validate(self).map_err(|(key, reason)| ConfigError::invalid(file, key, reason))
    }
}

impl GeometricGains {
    /// Reads a gains TOML (`ccdrl tune` writes them), every error naming the file and the key.
    ///
    /// # Errors
    /// Unreadable file, bad TOML, an unknown key, or a value out of range ([`Self::validate`]).
    pub fn load(file: &Path) -> Result<Self, ConfigError> {
        load(file)
    }

    /// Checks every value's range: `Err((key, reason))`.
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        for (key, poles) in [("xy_poles", self.xy_poles), ("z_poles", self.z_poles), ("att_poles", self.att_poles)] {
            for z in poles {
                pole(key, z)?;
            }
        }
        range("i_limit", self.i_limit, 0.0, 9.81)?;
        range("att_i_limit", self.att_i_limit, 0.0, 100.0)?;
        range("max_tilt", self.max_tilt, 0.05, 1.4)?;
        range("thrust_min", self.thrust_min, 0.0, 0.5)?;
        range("thrust_max", self.thrust_max, 0.5, 1.0)?;
        range("ht_slew", self.ht_slew, 0.0, 100.0)?;
        Ok(())
    }
}
