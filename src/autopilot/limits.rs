//! The failsafe limits and tunables: each parameter declared once ([`PARAMS`]: MAVLink id,
//! unit, default, range, doc and the `[failsafe]` key), read by the MAVLink parameter table
//! (FS_*, CC_*, TEL_*), by `service.toml`'s and the scenario files' `[failsafe]` sections
//! ([`failsafe_section`]) and by the autopilot ([`Tunables`]). Changes take effect at the next
//! control tick (CC_CTRL, CC_BLEND: at the next MISSION_START).
use std::collections::BTreeMap;

use ccdrl_sitl::param_def::{ParamDef, ParamId};

/// The companion's parameters, in [`PARAMS`] order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Param {
    /// CC_CTRL: 0 = the configured controller, 1 = PID.
    CtrlKind,
    /// CC_BLEND: the cc-DRL blend method (0 = the configured one).
    Blend,
    /// CC_ARM_RATE: arm setpoint rate limit, m/s (0 = off).
    ArmRate,
    /// FS_STATE_TMO: stale-state timeout, s.
    StateTimeout,
    /// FS_TJUMP: largest accepted forward jump of the state time, s.
    TimeJump,
    /// FS_CRASH_DIST: tracking error that aborts to recovery, m.
    CrashDistance,
    /// FS_MAX_TILT: tilt that aborts to recovery, deg.
    MaxTilt,
    /// FS_MAX_RATE: body rate that aborts to recovery, rad/s.
    MaxRate,
    /// TEL_SYS_HZ: SYS_STATUS rate, Hz.
    SysRate,
    /// FS_STATE_AGE: oldest state flown on, ms.
    StateAge,
}

impl Param {
    /// Every parameter, in table order.
    pub const ALL: [Param; 10] = [
        Param::CtrlKind,
        Param::Blend,
        Param::ArmRate,
        Param::StateTimeout,
        Param::TimeJump,
        Param::CrashDistance,
        Param::MaxTilt,
        Param::MaxRate,
        Param::SysRate,
        Param::StateAge,
    ];
}

impl ParamId for Param {
    fn defs() -> &'static [ParamDef] {
        &PARAMS
    }
    fn index(self) -> usize {
        self as usize
    }
}

const fn def(id: &'static str, default: f32, range: (f32, f32), unit: &'static str, doc: &'static str) -> ParamDef {
    ParamDef { id, default, min: range.0, max: range.1, integer: false, unit, doc, key: None }
}

const fn keyed(d: ParamDef, key: &'static str) -> ParamDef {
    ParamDef { key: Some(key), ..d }
}

/// The declarations (MAVLINK.md "Parameters"), in [`Param`] order.
pub static PARAMS: [ParamDef; 10] = [
    ParamDef {
        integer: true,
        ..def("CC_CTRL", 0.0, (0.0, 1.0), "", "controller at the next MISSION_START: 0 = configured controller.kind, 1 = PID baseline")
    },
    ParamDef {
        integer: true,
        ..def("CC_BLEND", 0.0, (0.0, 5.0), "", "cc-DRL blend at the next MISSION_START: 0 = controller.blend, 1 maxnorm, 2 simplex, 3 multilinear, 4 nearest, 5 slsqp")
    },
    def("CC_ARM_RATE", 0.0, (0.0, 1.0), "m/s", "arm setpoint rate limit; 0 = off (actuator limit only)"),
    keyed(def("FS_STATE_TMO", 0.3, (0.05, 10.0), "s", "no new state for this long while flying: stop commanding"), "state_timeout"),
    keyed(def("FS_TJUMP", 0.5, (0.05, 10.0), "s", "state time jumping forward by more than this: stop commanding"), "max_time_jump"),
    keyed(def("FS_CRASH_DIST", 5.0, (0.05, 100.0), "m", "tracking error beyond this: abort to the recovery controller (eq. 12 D)"), "crash_distance"),
    keyed(def("FS_MAX_TILT", 45.0, (5.0, 180.0), "deg", "tilt beyond this during a mission: abort to the recovery controller"), "max_tilt_deg"),
    keyed(def("FS_MAX_RATE", 4.0, (0.5, 50.0), "rad/s", "any body rate beyond this during a mission: abort to the recovery controller"), "max_rate"),
    def("TEL_SYS_HZ", 1.0, (0.1, 10.0), "Hz", "SYS_STATUS rate"),
    keyed(def("FS_STATE_AGE", 250.0, (20.0, 2000.0), "ms", "a state older than this (its age at actuation) is not flown on; after 3 such ticks: stop commanding"), "state_age_ms"),
];

/// A `[failsafe]` key or value refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("key `{key}`: {reason}")]
pub struct LimitError {
    /// The key, dotted (`failsafe.max_tilt_deg`).
    pub key: String,
    /// Why.
    pub reason: String,
}

/// The parameters a `[failsafe]` section (`key = value`, as written) sets, each checked against
/// its declaration's range.
///
/// # Errors
/// An unknown key (the known ones listed) or a value outside the range, naming the key.
pub fn failsafe_section(section: &BTreeMap<String, f64>) -> Result<Vec<(Param, f64)>, LimitError> {
    section
        .iter()
        .map(|(k, &v)| {
            let key = format!("failsafe.{k}");
            let Some(p) = Param::ALL.into_iter().find(|p| p.def().key == Some(k.as_str())) else {
                let known: Vec<_> = PARAMS.iter().filter_map(|d| d.key).collect();
                return Err(LimitError { key, reason: format!("unknown key; known: {}", known.join(", ")) });
            };
            let d = p.def();
            if !d.accepts(v) {
                return Err(LimitError {
                    key,
                    reason: format!("must be in [{}, {}] {}, got {v}", d.min, d.max, d.unit),
                });
            }
            Ok((p, v))
        })
        .collect()
}

/// The values the autopilot reads, in its own units (tilt in rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tunables {
    /// CC_CTRL = 1.
    pub force_pid: bool,
    /// CC_BLEND.
    pub blend: u8,
    /// CC_ARM_RATE, m/s.
    pub arm_rate: f64,
    /// FS_STATE_TMO, s.
    pub state_timeout: f64,
    /// FS_TJUMP, s.
    pub max_time_jump: f64,
    /// FS_CRASH_DIST, m.
    pub crash_distance: f64,
    /// FS_MAX_TILT, rad.
    pub max_tilt: f64,
    /// FS_MAX_RATE, rad/s.
    pub max_rate: f64,
    /// FS_STATE_AGE, s.
    pub max_state_age: f64,
}

impl Default for Tunables {
    fn default() -> Self {
        Self::defaults()
    }
}

impl Tunables {
    /// The declared defaults.
    pub fn defaults() -> Self {
        Self::from_values(|p| p.def().default)
    }

    /// From parameter values in the table's units (a parameter table's `get`).
    pub fn from_values(get: impl Fn(Param) -> f32) -> Self {
        let mut t = Tunables {
            force_pid: false,
            blend: 0,
            arm_rate: 0.0,
            state_timeout: 0.0,
            max_time_jump: 0.0,
            crash_distance: 0.0,
            max_tilt: 0.0,
            max_rate: 0.0,
            max_state_age: 0.0,
        };
        for p in Param::ALL {
            t.set(p, get(p) as f64);
        }
        t
    }

    /// Sets `p` from `v` in the table's units (FS_MAX_TILT in deg; TEL_SYS_HZ is not read here).
    pub fn set(&mut self, p: Param, v: f64) {
        match p {
            Param::CtrlKind => self.force_pid = v == 1.0,
            Param::Blend => self.blend = v as u8,
            Param::ArmRate => self.arm_rate = v,
            Param::StateTimeout => self.state_timeout = v,
            Param::TimeJump => self.max_time_jump = v,
            Param::CrashDistance => self.crash_distance = v,
            Param::MaxTilt => self.max_tilt = v.to_radians(),
            Param::MaxRate => self.max_rate = v,
            Param::SysRate => {}
            Param::StateAge => self.max_state_age = v * 1e-3,
        }
    }

    /// The value of `p` in the table's units (`None`: TEL_SYS_HZ, not held here).
    pub fn value(&self, p: Param) -> Option<f64> {
        Some(match p {
            Param::CtrlKind => f64::from(u8::from(self.force_pid)),
            Param::Blend => f64::from(self.blend),
            Param::ArmRate => self.arm_rate,
            Param::StateTimeout => self.state_timeout,
            Param::TimeJump => self.max_time_jump,
            Param::CrashDistance => self.crash_distance,
            Param::MaxTilt => self.max_tilt.to_degrees(),
            Param::MaxRate => self.max_rate,
            Param::SysRate => return None,
            Param::StateAge => self.max_state_age * 1e3,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_parameter_indexes_its_own_declaration() {
        let ids = [
            "CC_CTRL",
            "CC_BLEND",
            "CC_ARM_RATE",
            "FS_STATE_TMO",
            "FS_TJUMP",
            "FS_CRASH_DIST",
            "FS_MAX_TILT",
            "FS_MAX_RATE",
            "TEL_SYS_HZ",
            "FS_STATE_AGE",
        ];
        assert_eq!(Param::ALL.len(), PARAMS.len());
        for (p, id) in Param::ALL.into_iter().zip(ids) {
            assert_eq!(p.def().id, id);
        }
    }

    /// The two choice parameters are whole numbers (a ground station sends them as INT32 and a
    /// fraction is refused); the rest are real. (Seen to fail with CC_BLEND's `integer: true`
    /// left out, the fourth mutation sample's survivor.)
    #[test]
    fn the_choice_parameters_take_whole_numbers_only() {
        let whole: Vec<&str> = PARAMS.iter().filter(|d| d.integer).map(|d| d.id).collect();
        assert_eq!(whole, ["CC_CTRL", "CC_BLEND"]);
        let blend = Param::Blend.def();
        assert!(blend.accepts(2.0) && !blend.accepts(1.5) && !blend.accepts(6.0));
        assert!(Param::ArmRate.def().accepts(0.05), "a real parameter takes a fraction");
    }

    #[test]
    fn a_failsafe_section_is_checked_against_the_declared_ranges_and_keys() {
        let sec = |k: &str, v: f64| BTreeMap::from([(k.to_string(), v)]);
        assert_eq!(failsafe_section(&sec("max_tilt_deg", 60.0)), Ok(vec![(Param::MaxTilt, 60.0)]));
        // The range is the parameter's: 3 deg is below FS_MAX_TILT's minimum, as over MAVLink.
        let e = failsafe_section(&sec("max_tilt_deg", 3.0)).unwrap_err();
        assert_eq!(e.key, "failsafe.max_tilt_deg");
        assert!(e.reason.contains("[5, 180] deg"), "{e}");
        let e = failsafe_section(&sec("max_tilt", 30.0)).unwrap_err();
        assert!(e.reason.contains("unknown key") && e.reason.contains("max_tilt_deg"), "{e}");
    }

    #[test]
    fn tunables_read_back_the_values_they_were_set_from() {
        let mut t = Tunables::defaults();
        assert_eq!((t.state_timeout, t.crash_distance, t.max_rate), (0.3f32 as f64, 5.0, 4.0));
        t.set(Param::CtrlKind, 1.0);
        t.set(Param::MaxTilt, 30.0);
        assert!(t.force_pid);
        assert_eq!(t.value(Param::CtrlKind), Some(1.0));
        assert!((t.value(Param::MaxTilt).unwrap() - 30.0).abs() < 1e-12);
        // Every parameter in its declared unit both ways (FS_STATE_AGE is ms, the field s: the
        // mutation sample's `+ 1e3` for `* 1e3` passed the test above without this).
        for (p, v) in
            [(Param::StateAge, 50.0), (Param::ArmRate, 0.05), (Param::StateTimeout, 0.5), (Param::MaxRate, 6.0)]
        {
            t.set(p, v);
            assert!((t.value(p).unwrap() - v).abs() < 1e-9, "{p:?}: {:?}", t.value(p));
        }
        assert!((t.max_state_age - 0.05).abs() < 1e-12);
    }
}
