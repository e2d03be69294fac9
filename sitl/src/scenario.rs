//! Scenarios (MODEL.md "The ground, uncertainty and disturbances"): how the simulated plant
//! differs from the nominal profile the controller believes, sensor noise and latency, wind with
//! gusts, the initial condition and the ground. One [`Scenario`] is one seeded set of these; the
//! in-process flight and `ccdrl-sitl` read the same TOML (`--scenario FILE`).
use crate::config_file::{load, ConfigFile};
use crate::error::{check_nonneg, check_positive, ConfigError};
use crate::params::VehicleParams;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The shortest motor lag a scenario may set (other than 0, ideal motors), s: the lag's
/// eigenvalue -1/tau must stay well inside RK4's stability region at the 2 ms physics step
/// (h/tau <= 0.4; RK4 diverges beyond h/tau = 2.79, which made a 0.5 ms lag blow up).
pub const MIN_MOTOR_TAU: f64 = 0.005;

/// The motor lag a model is stepped with for an estimate `tau` (s): none below [`MIN_MOTOR_TAU`].
pub fn steppable_tau(tau: f64) -> f64 {
    if tau >= MIN_MOTOR_TAU {
        tau
    } else {
        0.0
    }
}

/// The plant's deviation from the nominal profile. Factors multiply the nominal value; the
/// absolute values replace it when set.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlantSpec {
    /// Factor on the body mass (total minus the four tips; the tips keep `m_tip`).
    pub mass: f64,
    /// Factor on `inertia_min` (all three axes).
    pub inertia: f64,
    /// Factor on the thrust coefficient k_f.
    pub k_f: f64,
    /// Factor on the reaction-torque coefficient k_m.
    pub k_m: f64,
    /// Motor time constant, s (first-order lag n' = (n_cmd - n) / tau); `None` keeps the profile's.
    pub motor_tau: Option<f64>,
    /// Arm actuator rate, m/s; `None` keeps the profile's.
    pub arm_rate: Option<f64>,
}

impl Default for PlantSpec {
    fn default() -> Self {
        PlantSpec { mass: 1.0, inertia: 1.0, k_f: 1.0, k_m: 1.0, motor_tau: None, arm_rate: None }
    }
}

/// The largest latency of a signal a scenario may set, s.
pub const MAX_SIGNAL_LATENCY: f64 = 0.5;

/// Zero-mean Gaussian noise on the measured state, drawn per sample, its latency, and the rotor
/// telemetry's noise and resolution (MODEL.md "Sensor noise", "Latency", "Rotor telemetry").
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorSpec {
    /// Position sigma, m.
    pub sigma_p: f64,
    /// Velocity sigma, m/s.
    pub sigma_v: f64,
    /// Attitude: a rotation by a random vector with this sigma per axis, rad.
    pub sigma_att: f64,
    /// Body-rate sigma, rad/s.
    pub sigma_w: f64,
    /// The whole measurement (state and feedback) reaches the controller this many control steps
    /// late (0, 1, 2), stamped on arrival: the companion is not told (MODEL.md's special case).
    pub latency: usize,
    /// The state estimate reaches the controller this late, s (rounded to physics steps), stamped
    /// with the time it was taken.
    pub state_latency: f64,
    /// The rotor speeds and arm lengths reach the controller this late, s (rounded to physics
    /// steps), stamped with the time they were taken.
    pub feedback_latency: f64,
    /// Relative Gaussian noise on each reported rotor speed (a fraction of the speed).
    pub sigma_n: f64,
    /// Resolution of the reported rotor speeds, rad/s (0: exact).
    pub rotor_resolution: f64,
}

impl SensorSpec {
    /// Immediate Gaussian noise of these sigmas on position (m), velocity (m/s), attitude (rad)
    /// and body rates (rad/s); exact rotor telemetry.
    pub fn gaussian(sigma_p: f64, sigma_v: f64, sigma_att: f64, sigma_w: f64) -> Self {
        SensorSpec { sigma_p, sigma_v, sigma_att, sigma_w, ..Default::default() }
    }

    /// True when the sensor is exact and immediate.
    pub fn is_ideal(&self) -> bool {
        self.sigma_p == 0.0
            && self.sigma_v == 0.0
            && self.sigma_att == 0.0
            && self.sigma_w == 0.0
            && self.latency == 0
            && self.is_whole_step()
    }

    /// True when the signals are neither separately late nor the rotor telemetry noisy or
    /// quantised: the sensor of issue 8 (noise on the state, the whole-step `latency`).
    pub fn is_whole_step(&self) -> bool {
        self.state_latency == 0.0 && self.feedback_latency == 0.0 && self.sigma_n == 0.0 && self.rotor_resolution == 0.0
    }

    /// How far back the sensor reaches into the vehicle's past, s.
    pub fn history_span(&self) -> f64 {
        self.state_latency.max(self.feedback_latency)
    }
}

/// Wind: F = F_const + F_gust(t), each gust axis a first-order Gauss-Markov process.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WindSpec {
    /// Constant world-frame force (ENU), N.
    pub force: [f64; 3],
    /// Stationary standard deviation of each gust axis, N.
    pub sigma_g: f64,
    /// Gust correlation time, s (MODEL.md default 1 s).
    pub tau_g: f64,
}

impl Default for WindSpec {
    fn default() -> Self {
        WindSpec { force: [0.0; 3], sigma_g: 0.0, tau_g: 1.0 }
    }
}

/// The state at t = 0 relative to the mission's nominal start (p_ref(0), level, at rest).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InitialSpec {
    /// Position offset (ENU), m.
    pub position: [f64; 3],
    /// Velocity (ENU), m/s.
    pub velocity: [f64; 3],
    /// Roll, pitch, yaw (ZYX), rad. Ignored when `quaternion` is set.
    pub attitude: [f64; 3],
    /// Attitude as a unit quaternion [w, x, y, z] (body -> world), for attitudes drawn on SO(3).
    pub quaternion: Option<[f64; 4]>,
    /// Body rates (FLU), rad/s.
    pub rates: [f64; 3],
}

/// The ground plane.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GroundSpec {
    /// Height of the plane (ENU z), m.
    pub z: f64,
    /// Largest touchdown sink rate that is a landing, m/s.
    pub max_landing_speed: f64,
    /// Largest tilt at touchdown that is a landing, rad.
    pub max_landing_tilt: f64,
}

impl Default for GroundSpec {
    fn default() -> Self {
        GroundSpec { z: -1.5, max_landing_speed: 0.5, max_landing_tilt: 15f64.to_radians() }
    }
}

/// One scenario: everything that makes a flight differ from the nominal world. `Default` is the
/// nominal world (the ground is always there).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Scenario {
    /// Seed of the sensor noise and the gusts.
    pub seed: u64,
    pub plant: PlantSpec,
    pub sensor: SensorSpec,
    pub wind: WindSpec,
    pub initial: InitialSpec,
    pub ground: GroundSpec,
}

/// Scenarios load through the one loader.
impl ConfigFile for Scenario {
    type Context = ();
    fn validate(&self, file: &Path, _: &()) -> Result<(), ConfigError> {
        Scenario::validate(self, file)
    }
}

impl Scenario {
    /// Reads and validates a scenario file.
    ///
    /// # Errors
    /// Unreadable file, bad TOML, unknown keys or out-of-range values (named in the error).
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        load(path)
    }

    /// Checks every value; `file` names the source in the error.
    ///
    /// # Errors
    /// [`ConfigError::Invalid`] naming the key.
    pub fn validate(&self, file: &Path) -> Result<(), ConfigError> {
        let pos = |key: &str, v: f64| check_positive(file, key, v);
        let nonneg = |key: &str, v: f64| check_nonneg(file, key, v);
        let p = &self.plant;
        pos("plant.mass", p.mass)?;
        pos("plant.inertia", p.inertia)?;
        pos("plant.k_f", p.k_f)?;
        pos("plant.k_m", p.k_m)?;
        if let Some(t) = p.motor_tau {
            nonneg("plant.motor_tau", t)?;
            if t > 0.0 && t < MIN_MOTOR_TAU {
                return Err(ConfigError::invalid(
                    file,
                    "plant.motor_tau",
                    format!("must be 0 (ideal motors) or at least {MIN_MOTOR_TAU} s (stiff for the RK4 step), got {t}"),
                ));
            }
        }
        if let Some(r) = p.arm_rate {
            pos("plant.arm_rate", r)?;
        }
        let s = &self.sensor;
        nonneg("sensor.sigma_p", s.sigma_p)?;
        nonneg("sensor.sigma_v", s.sigma_v)?;
        nonneg("sensor.sigma_att", s.sigma_att)?;
        nonneg("sensor.sigma_w", s.sigma_w)?;
        if s.latency > 2 {
            return Err(ConfigError::invalid(file, "sensor.latency", format!("must be 0, 1 or 2, got {}", s.latency)));
        }
        for (key, v) in [("sensor.state_latency", s.state_latency), ("sensor.feedback_latency", s.feedback_latency)] {
            nonneg(key, v)?;
            if v > MAX_SIGNAL_LATENCY {
                return Err(ConfigError::invalid(
                    file,
                    key,
                    format!("must be at most {MAX_SIGNAL_LATENCY} s, got {v}"),
                ));
            }
        }
        if s.latency > 0 && (s.state_latency > 0.0 || s.feedback_latency > 0.0) {
            return Err(ConfigError::invalid(
                file,
                "sensor.latency",
                "set either the whole-step latency or state_latency / feedback_latency, not both",
            ));
        }
        nonneg("sensor.sigma_n", s.sigma_n)?;
        if s.sigma_n >= 0.5 {
            return Err(ConfigError::invalid(file, "sensor.sigma_n", format!("must be below 0.5, got {}", s.sigma_n)));
        }
        nonneg("sensor.rotor_resolution", s.rotor_resolution)?;
        nonneg("wind.sigma_g", self.wind.sigma_g)?;
        pos("wind.tau_g", self.wind.tau_g)?;
        if self.wind.force.iter().any(|f| !f.is_finite()) {
            return Err(ConfigError::invalid(file, "wind.force", "must be finite"));
        }
        let i = &self.initial;
        if i.position.iter().chain(&i.velocity).chain(&i.attitude).chain(&i.rates).any(|x| !x.is_finite()) {
            return Err(ConfigError::invalid(file, "initial", "every value must be finite"));
        }
        if let Some(q) = i.quaternion {
            let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
            if !(n.is_finite() && (n - 1.0).abs() < 1e-6) {
                return Err(ConfigError::invalid(
                    file,
                    "initial.quaternion",
                    format!("must be a unit quaternion, |q| = {n}"),
                ));
            }
        }
        if !self.ground.z.is_finite() {
            return Err(ConfigError::invalid(file, "ground.z", "must be finite"));
        }
        nonneg("ground.max_landing_speed", self.ground.max_landing_speed)?;
        nonneg("ground.max_landing_tilt", self.ground.max_landing_tilt)?;
        Ok(())
    }

    /// The simulated airframe: the nominal profile `nominal` with this scenario's plant changes.
    /// The controller keeps `nominal` (the plant/belief split).
    pub fn plant_params(&self, nominal: &VehicleParams) -> VehicleParams {
        let mut p = *nominal;
        let tips = 4.0 * p.m_tip;
        p.mass = tips + (nominal.mass - tips) * self.plant.mass;
        p.inertia_min = nominal.inertia_min.map(|i| i * self.plant.inertia);
        p.k_f *= self.plant.k_f;
        p.k_m *= self.plant.k_m;
        if let Some(t) = self.plant.motor_tau {
            p.motor_tau = t;
        }
        if let Some(r) = self.plant.arm_rate {
            p.arm_rate = r;
        }
        p
    }
}
