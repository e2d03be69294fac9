//! Missions in TOML (`config/missions/*.toml`): reference, duration, channels and the arm plan.
use crate::config_file::{load_with, ConfigFile};
use crate::error::ConfigError;
use crate::params::VehicleParams;
use crate::trajectory::Reference;
use crate::world::{Channel, World};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// One arm moving to a new setpoint at time `t` (s). `arm` is 1..=4.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmEvent {
    pub t: f64,
    pub arm: usize,
    /// New setpoint, m.
    pub to: f64,
}

/// Settings for the arm-length scheduler (planned by `ccdrl::scheduler`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScheduleSpec {
    /// Clearance to keep from the walls at every channel entry and exit, m.
    pub margin: f64,
    /// Delay between consecutive arms starting to move, s (asymmetric motion; 0 = all at once).
    pub stagger: f64,
    /// Arm length used in free flight, m.
    pub cruise: f64,
    /// Arm length at take-off, m (the paper takes off short).
    pub takeoff: f64,
    /// Arm length while passing a channel, m (the paper retracts fully).
    pub retract_to: f64,
    /// Extra time to be fully retracted before the footprint reaches a wall, s.
    pub lead: f64,
    /// Order in which the arms move (1..=4).
    pub order: [usize; 4],
}

impl Default for ScheduleSpec {
    fn default() -> Self {
        ScheduleSpec {
            margin: 0.01,
            stagger: 0.15,
            cruise: 0.25,
            takeoff: 0.15,
            retract_to: 0.15,
            lead: 0.2,
            order: [1, 2, 3, 4],
        }
    }
}

/// How the arm setpoints evolve during a mission.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum ArmPlan {
    /// All arms held at `lengths`.
    Fixed { lengths: [f64; 4] },
    /// Start at `initial`; each event moves one arm's setpoint.
    Timeline { initial: [f64; 4], events: Vec<ArmEvent> },
    /// Arm i follows mean_i + amplitude_i sin(2 pi t / period_i + phase_i).
    Sinusoid { mean: [f64; 4], amplitude: [f64; 4], period: [f64; 4], phase: [f64; 4] },
    /// Planned by the scheduler from the channels (see `ccdrl::scheduler`).
    Scheduled(ScheduleSpec),
}

impl ArmPlan {
    /// Arm setpoints (m) at time `t`. A `Scheduled` plan must be planned first; it holds the
    /// take-off length here.
    pub fn setpoints(&self, t: f64, l_min: f64) -> [f64; 4] {
        match self {
            ArmPlan::Fixed { lengths } => *lengths,
            ArmPlan::Timeline { initial, events } => {
                let mut sp = *initial;
                for e in events.iter().filter(|e| e.t <= t + 1e-9) {
                    sp[e.arm - 1] = e.to;
                }
                sp
            }
            ArmPlan::Sinusoid { mean, amplitude, period, phase } => std::array::from_fn(|i| {
                mean[i] + amplitude[i] * (std::f64::consts::TAU * t / period[i] + phase[i]).sin()
            }),
            ArmPlan::Scheduled(s) => [s.takeoff.max(l_min); 4],
        }
    }

    /// Arm lengths at take-off.
    pub fn initial(&self, l_min: f64) -> [f64; 4] {
        self.setpoints(0.0, l_min)
    }

    fn validate(&self, file: &Path, p: &VehicleParams) -> Result<(), ConfigError> {
        let in_box = |key: &str, v: f64| arm_in_box(file, p, key, v);
        match self {
            ArmPlan::Fixed { lengths } => lengths.iter().try_for_each(|v| in_box("arms.lengths", *v)),
            ArmPlan::Timeline { initial, events } => {
                initial.iter().try_for_each(|v| in_box("arms.initial", *v))?;
                let mut last = 0.0;
                for (i, e) in events.iter().enumerate() {
                    let key = format!("arms.events[{i}]");
                    if !(1..=4).contains(&e.arm) {
                        return Err(ConfigError::invalid(
                            file,
                            format!("{key}.arm"),
                            format!("must be 1..=4, got {}", e.arm),
                        ));
                    }
                    if !(e.t.is_finite() && e.t >= last) {
                        return Err(ConfigError::invalid(
                            file,
                            format!("{key}.t"),
                            "events must be in time order, t >= 0".to_string(),
                        ));
                    }
                    last = e.t;
                    in_box(&format!("{key}.to"), e.to)?;
                }
                Ok(())
            }
            ArmPlan::Sinusoid { mean, amplitude, period, .. } => validate_sinusoid(file, p, mean, amplitude, period),
            ArmPlan::Scheduled(s) => s.validate(file, p),
        }
    }
}

/// An arm length `v` (m) at `key` within the vehicle's [l_min, l_max].
fn arm_in_box(file: &Path, p: &VehicleParams, key: &str, v: f64) -> Result<(), ConfigError> {
    if v.is_finite() && v >= p.l_min - 1e-12 && v <= p.l_max + 1e-12 {
        Ok(())
    } else {
        Err(ConfigError::invalid(file, key, format!("arm length {v} m is outside [{}, {}]", p.l_min, p.l_max)))
    }
}

/// A sinusoid plan's check: each arm's swing within [l_min, l_max], a positive period and a
/// peak speed within the actuator's `arm_rate`.
fn validate_sinusoid(
    file: &Path,
    p: &VehicleParams,
    mean: &[f64; 4],
    amplitude: &[f64; 4],
    period: &[f64; 4],
) -> Result<(), ConfigError> {
    for i in 0..4 {
        arm_in_box(file, p, "arms.mean", mean[i] - amplitude[i].abs())?;
        arm_in_box(file, p, "arms.mean", mean[i] + amplitude[i].abs())?;
        if !(period[i].is_finite() && period[i] > 0.0) {
            return Err(ConfigError::invalid(file, "arms.period", format!("must be > 0, got {}", period[i])));
        }
        let rate = amplitude[i].abs() * std::f64::consts::TAU / period[i];
        if rate > p.arm_rate + 1e-12 {
            return Err(ConfigError::invalid(
                file,
                "arms.amplitude",
                format!("arm {} would need {rate:.3} m/s, above the {} m/s actuator limit", i + 1, p.arm_rate),
            ));
        }
    }
    Ok(())
}

impl ScheduleSpec {
    /// The lengths within [l_min, l_max], `retract_to <= cruise`, non-negative margin, stagger
    /// and lead, and `order` a permutation of the four arms.
    fn validate(&self, file: &Path, p: &VehicleParams) -> Result<(), ConfigError> {
        let s = self;
        arm_in_box(file, p, "arms.cruise", s.cruise)?;
        arm_in_box(file, p, "arms.takeoff", s.takeoff)?;
        arm_in_box(file, p, "arms.retract_to", s.retract_to)?;
        if s.retract_to > s.cruise {
            return Err(ConfigError::invalid(file, "arms.retract_to", "must not exceed arms.cruise"));
        }
        if !(s.margin.is_finite() && s.margin >= 0.0) {
            return Err(ConfigError::invalid(file, "arms.margin", "must be >= 0"));
        }
        if !(s.stagger.is_finite() && s.stagger >= 0.0 && s.lead.is_finite() && s.lead >= 0.0) {
            return Err(ConfigError::invalid(file, "arms.stagger", "stagger and lead must be >= 0"));
        }
        let mut seen = [false; 4];
        for a in s.order {
            if !(1..=4).contains(&a) || seen[a - 1] {
                return Err(ConfigError::invalid(file, "arms.order", "must be a permutation of 1, 2, 3, 4"));
            }
            seen[a - 1] = true;
        }
        Ok(())
    }
}

/// The geodetic position of the local frame's origin (ENU (0, 0, 0)): where a ground station
/// draws the vehicle (GLOBAL_POSITION_INT, GPS_RAW_INT) and its home (HOME_POSITION), and how
/// the channels map to a geofence in lat/lon. TOML: `home = { lat = .., lon = .., alt = .. }`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Home {
    /// Latitude, degrees (WGS-84), in [-89, 89].
    pub lat: f64,
    /// Longitude, degrees, in [-180, 180].
    pub lon: f64,
    /// Altitude above mean sea level, m, in [-500, 9000].
    pub alt: f64,
}

impl Default for Home {
    /// PX4 SITL's default home (Zurich, 488 m AMSL).
    fn default() -> Self {
        Home { lat: 47.397742, lon: 8.545594, alt: 488.0 }
    }
}

impl Home {
    /// Checks the ranges; the error names the field.
    pub fn validate(&self) -> Result<(), (String, String)> {
        for (k, v, lo, hi) in
            [("lat", self.lat, -89.0, 89.0), ("lon", self.lon, -180.0, 180.0), ("alt", self.alt, -500.0, 9000.0)]
        {
            if !(v.is_finite() && (lo..=hi).contains(&v)) {
                return Err((k.into(), format!("must be in [{lo}, {hi}], got {v}")));
            }
        }
        Ok(())
    }
}

/// A mission: what to fly, for how long, through which channels, with which arm plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mission {
    pub name: String,
    #[serde(default)]
    pub description: String,
    /// Flight time, s (the paper: 20).
    pub duration: f64,
    /// The local frame's geodetic origin (default: PX4 SITL's home).
    #[serde(default)]
    pub home: Home,
    #[serde(default)]
    pub reference: Reference,
    #[serde(default)]
    pub channels: Vec<Channel>,
    pub arms: ArmPlan,
}

/// Missions load through the one loader, checked against the vehicle's arm limits.
impl ConfigFile for Mission {
    type Context = VehicleParams;
    fn validate(&self, file: &Path, p: &VehicleParams) -> Result<(), ConfigError> {
        Mission::validate(self, file, p)
    }
}

impl Mission {
    /// A mode's own task as a mission: the figure-8 (the default reference) for 20 s with the
    /// arms fixed at `lengths`, no channels (what `ccdrl eval` flies as the companion would).
    pub fn figure8(name: String, lengths: [f64; 4]) -> Mission {
        Mission {
            name,
            description: String::new(),
            duration: 20.0,
            home: Home::default(),
            reference: Reference::default(),
            channels: Vec::new(),
            arms: ArmPlan::Fixed { lengths },
        }
    }

    /// Reads and validates a mission file against the vehicle's limits.
    ///
    /// # Errors
    /// Unreadable file, bad TOML, unknown keys, or out-of-range values (named in the error).
    pub fn load(file: &Path, p: &VehicleParams) -> Result<Mission, ConfigError> {
        load_with(file, p)
    }

    /// Checks the mission against the vehicle; `file` labels errors.
    pub fn validate(&self, file: &Path, p: &VehicleParams) -> Result<(), ConfigError> {
        if !(self.duration.is_finite() && self.duration > 0.0 && self.duration <= 3600.0) {
            return Err(ConfigError::invalid(
                file,
                "duration",
                format!("must be in (0, 3600] s, got {}", self.duration),
            ));
        }
        self.reference.validate().map_err(|r| ConfigError::invalid(file, "reference", r))?;
        self.home.validate().map_err(|(k, r)| ConfigError::invalid(file, format!("home.{k}"), r))?;
        for (i, c) in self.channels.iter().enumerate() {
            c.validate().map_err(|(k, r)| ConfigError::invalid(file, format!("channels[{i}].{k}"), r))?;
        }
        self.arms.validate(file, p)
    }

    /// The mission's world.
    pub fn world(&self) -> World {
        World { channels: self.channels.clone() }
    }

    /// Number of control steps in the mission.
    pub fn steps(&self, p: &VehicleParams) -> usize {
        (self.duration / p.control_dt).round() as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const BASE: &str = "name = \"m\"\nduration = 5.0\n";

    fn parse(extra: &str) -> Result<Mission, ConfigError> {
        let m: Mission =
            toml::from_str(&format!("{BASE}{extra}\n[arms]\nkind = \"fixed\"\nlengths = [0.15, 0.15, 0.15, 0.15]\n"))
                .map_err(|e| ConfigError::Parse { file: "m.toml".into(), message: e.to_string() })?;
        m.validate(Path::new("m.toml"), &VehicleParams::paper())?;
        Ok(m)
    }

    #[test]
    fn a_mission_without_a_home_gets_the_default_and_a_given_one_is_kept() {
        assert_eq!(parse("").unwrap().home, Home::default());
        let m = parse("home = { lat = -33.9, lon = 151.2, alt = 20.0 }").unwrap();
        assert_eq!(m.home, Home { lat: -33.9, lon: 151.2, alt: 20.0 });
    }

    #[test]
    fn an_out_of_range_or_incomplete_home_is_an_error_naming_the_field() {
        let e = parse("home = { lat = 95.0, lon = 0.0, alt = 0.0 }").unwrap_err().to_string();
        assert!(e.contains("home.lat"), "{e}");
        let e = parse("home = { lat = 1.0, lon = 0.0 }").unwrap_err().to_string();
        assert!(e.contains("alt"), "{e}");
    }
}
