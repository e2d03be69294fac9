//! The cascade's tuning ([`CascadeGains`], one typed struct with its units and defaults) and the
//! three-pole placement of a PID under zero-order hold ([`zoh3_gains`]).
use crate::config_file::{load, ConfigFile};
use crate::error::ConfigError;
use crate::hover_thrust::{ThrustEffectiveness, ThrustScale};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Gains of the translational PID on a double integrator x'' = u, u held for `t`: the control
/// u_k = kp e_k + kd e'_k + ki s_k with s_{k+1} = s_k + t e_k puts the three closed-loop poles
/// at `z` (real, in (-1, 1)). Returns (kp, kd, ki).
///
/// The discrete loop is x+ = x + t v + t^2/2 u, v+ = v + t u, s+ = s + t x (regulating x to 0,
/// e = -x). Its characteristic polynomial z^3 + c2 z^2 + c1 z + c0 is affine in the gains (a
/// single input), so the gains solve one 3x3 linear system (the same derivation as
/// `pid::zoh_gains` for two poles, one state more).
pub fn zoh3_gains(z: [f64; 3], t: f64) -> (f64, f64, f64) {
    let coeffs = |kp: f64, kd: f64, ki: f64| -> [f64; 3] {
        let h = t * t / 2.0;
        let a = nalgebra::Matrix3::new(1.0 - h * kp, t - h * kd, -h * ki, -t * kp, 1.0 - t * kd, -t * ki, t, 0.0, 1.0);
        let minors = (a[(0, 0)] * a[(1, 1)] - a[(0, 1)] * a[(1, 0)])
            + (a[(0, 0)] * a[(2, 2)] - a[(0, 2)] * a[(2, 0)])
            + (a[(1, 1)] * a[(2, 2)] - a[(1, 2)] * a[(2, 1)]);
        [-a.trace(), minors, -a.determinant()]
    };
    let c0 = coeffs(0.0, 0.0, 0.0);
    let cols = [coeffs(1.0, 0.0, 0.0), coeffs(0.0, 1.0, 0.0), coeffs(0.0, 0.0, 1.0)];
    let m = nalgebra::Matrix3::from_fn(|r, c| cols[c][r] - c0[r]);
    let target = [-(z[0] + z[1] + z[2]), z[0] * z[1] + z[0] * z[2] + z[1] * z[2], -(z[0] * z[1] * z[2])];
    let rhs = nalgebra::Vector3::from_fn(|r, _| target[r] - c0[r]);
    // The system is regular for t > 0 (kp, kd, ki reach the three coefficients independently).
    let k = m.lu().solve(&rhs).unwrap_or_else(nalgebra::Vector3::zeros);
    (k[0], k[1], k[2])
}

/// Tuning of [`super::Cascade`]. Poles are per control interval (0 < z < 1, smaller = faster).
/// TOML: any subset of the keys (the rest keep their defaults); an unknown key is an error.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CascadeGains {
    /// Closed-loop poles of the horizontal (x, y) position PID (default 0.82, 0.82, 0.95: the
    /// `pid`'s double pole and an integral pole with a 2 s time constant, -T / ln 0.95).
    pub xy_poles: [f64; 3],
    /// Closed-loop poles of the vertical position PID (default 0.82, 0.82, 0.95).
    pub z_poles: [f64; 3],
    /// Bound on each axis's integral term, m/s^2 (default 3.0; k_f -10 % alone needs 1.09).
    pub i_limit: f64,
    /// Double pole of the roll/pitch attitude loop (default 0.45, as `pid`).
    pub att_pole: f64,
    /// Yaw weight in the attitude error, PX4's MC_YAW_P / MC_ROLL_P (2.8 / 6.5, default 0.43).
    pub yaw_weight: f64,
    /// Largest commanded tilt, rad (default 0.6).
    pub max_tilt: f64,
    /// Collective thrust bounds as fractions of the largest (4 k_f n_max^2): (default 0.05, 0.9).
    pub thrust_min: f64,
    /// See `thrust_min`.
    pub thrust_max: f64,
    /// Hover-thrust estimator: the vertical acceleration's measurement sigma, m/s^2 (default 0.5).
    pub ht_acc_sigma: f64,
    /// Hover-thrust estimator: process noise of the effectiveness, 1/sqrt(s) (default 0.01).
    pub ht_process_sigma: f64,
    /// Hover-thrust estimator: innovation gate, in innovation sigmas (PX4's HTE_..._GATE, 3).
    pub ht_gate: f64,
    /// Largest change of the thrust effectiveness the thrust follows per second (default 0.5).
    pub ht_slew: f64,
}

impl Default for CascadeGains {
    fn default() -> Self {
        CascadeGains {
            xy_poles: [0.82, 0.82, 0.95],
            z_poles: [0.82, 0.82, 0.95],
            i_limit: 3.0,
            att_pole: 0.45,
            yaw_weight: 0.43,
            max_tilt: 0.6,
            thrust_min: 0.05,
            thrust_max: 0.9,
            ht_acc_sigma: 0.5,
            ht_process_sigma: 0.01,
            ht_gate: 3.0,
            ht_slew: 0.5,
        }
    }
}

/// Gains files load through the one loader.
impl ConfigFile for CascadeGains {
    type Context = ();
    fn validate(&self, file: &Path, _: &()) -> Result<(), ConfigError> {
        CascadeGains::validate(self).map_err(|(key, reason)| ConfigError::invalid(file, key, reason))
    }
}

impl CascadeGains {
    /// Reads a gains TOML (`ccdrl tune` writes them), every error naming the file and the key.
    ///
    /// # Errors
    /// Unreadable file, bad TOML, an unknown key, or a value out of range ([`Self::validate`]).
    pub fn load(file: &Path) -> Result<Self, ConfigError> {
        load(file)
    }

    /// The hover-thrust estimator these gains set, for updates `dt` apart.
    pub fn thrust_scale(&self, dt: f64) -> ThrustScale {
        let eff = ThrustEffectiveness::new(self.ht_acc_sigma, self.ht_process_sigma, self.ht_gate, dt);
        ThrustScale::new(eff, self.ht_slew)
    }

    /// Checks every value's range: `Err((key, reason))`.
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        for z in self.xy_poles {
            pole("xy_poles", z)?;
        }
        for z in self.z_poles {
            pole("z_poles", z)?;
        }
        pole("att_pole", self.att_pole)?;
        range("i_limit", self.i_limit, 0.0, 9.81)?;
        range("yaw_weight", self.yaw_weight, 0.0, 1.0)?;
        range("max_tilt", self.max_tilt, 0.05, 1.4)?;
        range("thrust_min", self.thrust_min, 0.0, 0.5)?;
        range("thrust_max", self.thrust_max, 0.5, 1.0)?;
        range("ht_acc_sigma", self.ht_acc_sigma, 1e-4, 100.0)?;
        range("ht_process_sigma", self.ht_process_sigma, 0.0, 10.0)?;
        range("ht_gate", self.ht_gate, 0.5, 100.0)?;
        range("ht_slew", self.ht_slew, 0.0, 100.0)?;
        Ok(())
    }
}

/// A gains file's pole `key` must be in (0, 1): `Err((key, reason))` otherwise.
pub fn pole(key: &'static str, z: f64) -> Result<(), (&'static str, String)> {
    if z.is_finite() && z > 0.0 && z < 1.0 {
        Ok(())
    } else {
        Err((key, format!("a pole must be in (0, 1), got {z}")))
    }
}

/// A gains file's value `key` must be in [lo, hi]: `Err((key, reason))` otherwise.
pub fn range(key: &'static str, v: f64, lo: f64, hi: f64) -> Result<(), (&'static str, String)> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err((key, format!("must be in [{lo}, {hi}], got {v}")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A bad gains file names the key: unknown, mistyped or out of range. Seen to fail by
    /// dropping `deny_unknown_fields` (the unknown key loads).
    #[test]
    fn a_bad_gains_file_names_the_key() {
        let dir = std::env::temp_dir().join(format!("ccdrl-gains-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for (text, key) in [
            ("xy_pole = [0.8, 0.8, 0.9]\n", "xy_pole"),
            ("att_pole = 1.2\n", "att_pole"),
            ("z_poles = 0.8\n", "z_poles"),
        ] {
            let f = dir.join("g.toml");
            std::fs::write(&f, text).unwrap();
            let e = CascadeGains::load(&f).unwrap_err().to_string();
            assert!(e.contains(key) && e.contains("g.toml"), "{text}: {e}");
        }
        std::fs::write(dir.join("ok.toml"), "att_pole = 0.3\n").unwrap();
        assert_eq!(CascadeGains::load(&dir.join("ok.toml")).unwrap().att_pole, 0.3);
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// Broken by swapping kd and ki in the return: the poles land elsewhere.
    #[test]
    fn zoh3_gains_place_the_three_poles() {
        let t = 0.1;
        for z in [[0.5, 0.6, 0.7], [0.8, 0.8, 0.8], [0.3, 0.75, 0.95]] {
            let (kp, kd, ki) = zoh3_gains(z, t);
            let h = t * t / 2.0;
            let a =
                nalgebra::Matrix3::new(1.0 - h * kp, t - h * kd, -h * ki, -t * kp, 1.0 - t * kd, -t * ki, t, 0.0, 1.0);
            for zi in z {
                let d = (nalgebra::Matrix3::identity() * zi - a).determinant();
                assert!(d.abs() < 1e-9, "{z:?}: det(zI - A) at {zi} = {d}");
            }
            assert!(kp > 0.0 && kd > 0.0 && ki > 0.0, "{z:?}: {kp} {kd} {ki}");
        }
    }
}
