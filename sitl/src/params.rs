//! Vehicle parameters (MODEL.md "Vehicle", the paper's Table I) and profile loading.
use crate::config_file::{from_toml, read_text};
use crate::error::ConfigError;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// Physical and timing parameters of the morphing quadrotor. `Default` is the "paper" profile.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VehicleParams {
    /// Total mass, kg (Table I: 1.732).
    pub mass: f64,
    /// Principal inertia about the CoM with all arms at `l_min`, kg m^2 (Table I: 0.0375, 0.0375, 0.0749).
    pub inertia_min: [f64; 3],
    /// Thrust coefficient, N/(rad/s)^2: T_i = k_f n_i^2 (Table I: 3.03e-5).
    pub k_f: f64,
    /// Reaction-torque coefficient, N m/(rad/s)^2: Q_i = k_m n_i^2 (Table I: 5.5e-5).
    pub k_m: f64,
    /// Maximum rotor speed, rad/s (Table I says 1000 rpm; MODEL.md explains why it is rad/s).
    pub n_max: f64,
    /// Shortest arm, m (0.15).
    pub l_min: f64,
    /// Longest arm, m (0.25).
    pub l_max: f64,
    /// Arm actuator rate limit, m/s (the paper's 0.1).
    pub arm_rate: f64,
    /// Point mass at each arm tip, kg (0.15; chosen in MODEL.md, not in the paper).
    pub m_tip: f64,
    /// Rotor disk radius for collisions, m (0.0635, 5-inch props).
    pub r_prop: f64,
    /// Hub sphere radius for collisions, m (0.05, MODEL.md "Mission world").
    pub hub_radius: f64,
    /// First-order motor time constant, s (0 = ideal, as the paper).
    pub motor_tau: f64,
    /// Gravity, m/s^2 (9.81).
    pub gravity: f64,
    /// Fixed RK4 physics step, s (2e-3).
    pub physics_dt: f64,
    /// Control interval over which the input is held, s (the paper's Delta T = 0.1).
    pub control_dt: f64,
}

impl Default for VehicleParams {
    fn default() -> Self {
        Self::paper()
    }
}

impl VehicleParams {
    /// The paper's vehicle (Table I with MODEL.md's corrections and additions).
    pub const fn paper() -> Self {
        VehicleParams {
            mass: 1.732,
            inertia_min: [0.0375, 0.0375, 0.0749],
            k_f: 3.03e-5,
            k_m: 5.5e-5,
            n_max: 1000.0,
            l_min: 0.15,
            l_max: 0.25,
            arm_rate: 0.1,
            m_tip: 0.15,
            r_prop: 0.0635,
            hub_radius: 0.05,
            motor_tau: 0.0,
            gravity: 9.81,
            physics_dt: 2e-3,
            control_dt: 0.1,
        }
    }

    /// Number of physics steps per control interval (control_dt / physics_dt, rounded).
    pub fn substeps(&self) -> usize {
        (self.control_dt / self.physics_dt).round().max(1.0) as usize
    }

    /// Arm lengths of mode `k` in 1..=16 (Table IV: bits (k-1) = L1 L2 L3 L4, L1 most significant).
    pub fn mode_arms(&self, k: usize) -> [f64; 4] {
        assert!((1..=16).contains(&k), "mode must be in 1..=16, got {k}");
        let bits = k - 1;
        std::array::from_fn(|i| if bits >> (3 - i) & 1 == 1 { self.l_max } else { self.l_min })
    }

    /// Checks every range; `file` only labels the error.
    pub fn validate(&self, file: &Path) -> Result<(), ConfigError> {
        let pos = |key: &str, v: f64| crate::error::check_positive(file, key, v);
        pos("mass", self.mass)?;
        for (i, v) in self.inertia_min.iter().enumerate() {
            pos(&format!("inertia_min[{i}]"), *v)?;
        }
        pos("k_f", self.k_f)?;
        pos("k_m", self.k_m)?;
        pos("n_max", self.n_max)?;
        pos("l_min", self.l_min)?;
        pos("l_max", self.l_max)?;
        pos("arm_rate", self.arm_rate)?;
        pos("r_prop", self.r_prop)?;
        pos("hub_radius", self.hub_radius)?;
        pos("gravity", self.gravity)?;
        pos("physics_dt", self.physics_dt)?;
        pos("control_dt", self.control_dt)?;
        if self.motor_tau != 0.0 && (self.motor_tau.is_nan() || self.motor_tau < 2.5 * self.physics_dt) {
            return Err(ConfigError::invalid(
                file,
                "motor_tau",
                format!(
                    "must be 0 (ideal motors) or at least 2.5 physics_dt = {} s (stiff for RK4), got {}",
                    2.5 * self.physics_dt,
                    self.motor_tau
                ),
            ));
        }
        if !(self.m_tip.is_finite() && self.m_tip >= 0.0 && 4.0 * self.m_tip < self.mass) {
            return Err(ConfigError::invalid(
                file,
                "m_tip",
                format!("must be >= 0 and 4*m_tip < mass, got {}", self.m_tip),
            ));
        }
        if !(self.motor_tau.is_finite() && self.motor_tau >= 0.0) {
            return Err(ConfigError::invalid(file, "motor_tau", format!("must be >= 0, got {}", self.motor_tau)));
        }
        if self.l_max <= self.l_min {
            return Err(ConfigError::invalid(
                file,
                "l_max",
                format!("must exceed l_min ({}), got {}", self.l_min, self.l_max),
            ));
        }
        let ratio = self.control_dt / self.physics_dt;
        if (ratio - ratio.round()).abs() > 1e-9 || ratio < 1.0 {
            return Err(ConfigError::invalid(
                file,
                "physics_dt",
                format!(
                    "must divide control_dt ({}) a whole number of times, got {}",
                    self.control_dt, self.physics_dt
                ),
            ));
        }
        if 4.0 * self.k_f * self.n_max * self.n_max <= self.mass * self.gravity {
            return Err(ConfigError::invalid(file, "n_max", "the rotors cannot lift the vehicle at n_max".to_string()));
        }
        // The hub's own inertia must stay positive after removing the tips (MODEL.md mass model).
        let tips = 4.0 * self.m_tip * self.l_min * self.l_min;
        let hub = [self.inertia_min[0] - tips / 2.0, self.inertia_min[1] - tips / 2.0, self.inertia_min[2] - tips];
        if hub.iter().any(|v| *v <= 0.0) {
            return Err(ConfigError::invalid(
                file,
                "inertia_min",
                "too small for the tip masses at l_min: hub inertia would be <= 0".to_string(),
            ));
        }
        Ok(())
    }
}

/// The layout of `config/vehicle.toml`: a default profile name and named profiles.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ProfileFile {
    default: String,
    profiles: BTreeMap<String, VehicleParams>,
}

/// Loads profile `name` (or the file's `default` when `name` is `None`) from a vehicle TOML file.
///
/// # Errors
/// Unreadable file, bad TOML, an unknown key, a missing profile or an out-of-range value; the
/// error names the file, the key and the reason.
pub fn load_profile(file: &Path, name: Option<&str>) -> Result<VehicleParams, ConfigError> {
    // Each profile is checked when chosen (below), so a file's other profiles may be drafts.
    let pf: ProfileFile = from_toml(&read_text(file)?, file)?;
    let name = name.unwrap_or(&pf.default);
    let p = pf.profiles.get(name).copied().ok_or_else(|| {
        ConfigError::invalid(
            file,
            format!("profiles.{name}"),
            format!("no such profile; have {:?}", pf.profiles.keys().collect::<Vec<_>>()),
        )
    })?;
    p.validate(file).map_err(|e| match e {
        ConfigError::Invalid { file, key, reason } => {
            ConfigError::Invalid { file, key: format!("profiles.{name}.{key}"), reason }
        }
        other => other,
    })?;
    Ok(p)
}
