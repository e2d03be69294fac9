//! The companion's parameters (served over the parameter protocol), each declared once with
//! unit, default and range. Changes take effect at the next control tick.
use ccdrl_mav::param_protocol::ParamDef;

/// Controller at the next MISSION_START: 0 = the configured `controller.kind`, 1 = PID.
pub const CTRL_KIND: &str = "CC_CTRL";
/// How the cc-DRL policies are blended (for the cc-DRL controller; 0 = convex weights from
/// the measured arm lengths).
pub const BLEND: &str = "CC_BLEND";
/// Arm setpoint rate limit, m/s (0 = only the actuator's own limit).
pub const ARM_RATE: &str = "CC_ARM_RATE";
/// Stale-state timeout, s.
pub const STATE_TMO: &str = "FS_STATE_TMO";
/// Largest accepted forward jump of the state time, s.
pub const TJUMP: &str = "FS_TJUMP";
/// Tracking error that aborts to the recovery controller, m.
pub const CRASH_DIST: &str = "FS_CRASH_DIST";
/// Tilt that aborts to the recovery controller (divergence test), deg.
pub const MAX_TILT: &str = "FS_MAX_TILT";
/// Body rate that aborts to the recovery controller (divergence test), rad/s.
pub const MAX_RATE: &str = "FS_MAX_RATE";
/// SYS_STATUS rate, Hz.
pub const SYS_RATE: &str = "TEL_SYS_HZ";

/// The table (defaults of the FS_* entries are replaced from `service.toml` at start).
pub static SERVICE_PARAMS: &[ParamDef] = &[
    ParamDef {
        id: CTRL_KIND,
        default: 0.0,
        min: 0.0,
        max: 1.0,
        integer: true,
        unit: "",
        doc: "controller at the next MISSION_START: 0 = configured controller.kind, 1 = PID baseline",
    },
    ParamDef {
        id: BLEND,
        default: 0.0,
        min: 0.0,
        max: 5.0,
        integer: true,
        unit: "",
        doc: "cc-DRL blend at the next MISSION_START: 0 = controller.blend, 1 maxnorm, 2 simplex, 3 multilinear, 4 nearest, 5 slsqp",
    },
    ParamDef {
        id: ARM_RATE,
        default: 0.0,
        min: 0.0,
        max: 1.0,
        integer: false,
        unit: "m/s",
        doc: "arm setpoint rate limit; 0 = off (actuator limit only)",
    },
    ParamDef {
        id: STATE_TMO,
        default: 0.3,
        min: 0.05,
        max: 10.0,
        integer: false,
        unit: "s",
        doc: "no new state for this long while flying: stop commanding",
    },
    ParamDef {
        id: TJUMP,
        default: 0.5,
        min: 0.05,
        max: 10.0,
        integer: false,
        unit: "s",
        doc: "state time jumping forward by more than this: stop commanding",
    },
    ParamDef {
        id: CRASH_DIST,
        default: 5.0,
        min: 0.05,
        max: 100.0,
        integer: false,
        unit: "m",
        doc: "tracking error beyond this: abort to the recovery controller (eq. 12 D)",
    },
    ParamDef {
        id: MAX_TILT,
        default: 45.0,
        min: 5.0,
        max: 180.0,
        integer: false,
        unit: "deg",
        doc: "tilt beyond this during a mission: abort to the recovery controller",
    },
    ParamDef {
        id: MAX_RATE,
        default: 4.0,
        min: 0.5,
        max: 50.0,
        integer: false,
        unit: "rad/s",
        doc: "any body rate beyond this during a mission: abort to the recovery controller",
    },
    ParamDef { id: SYS_RATE, default: 1.0, min: 0.1, max: 10.0, integer: false, unit: "Hz", doc: "SYS_STATUS rate" },
];

/// The values the control task reads.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tunables {
    /// See [`CTRL_KIND`].
    pub force_pid: bool,
    /// See [`BLEND`].
    pub blend: u8,
    /// See [`ARM_RATE`], m/s.
    pub arm_rate: f64,
    /// See [`STATE_TMO`], s.
    pub state_timeout: f64,
    /// See [`TJUMP`], s.
    pub max_time_jump: f64,
    /// See [`CRASH_DIST`], m.
    pub crash_distance: f64,
    /// See [`MAX_TILT`], rad.
    pub max_tilt: f64,
    /// See [`MAX_RATE`], rad/s.
    pub max_rate: f64,
}

impl Tunables {
    /// The blend method CC_BLEND selects (`None`: the configured one).
    pub fn blend_method(&self) -> Option<crate::weights::BlendMethod> {
        use crate::weights::BlendMethod::*;
        [Maxnorm, Simplex, Multilinear, Nearest, Slsqp].get((self.blend as usize).checked_sub(1)?).copied()
    }

    /// The defaults of the table.
    pub fn defaults() -> Self {
        Self::from_table(&ccdrl_mav::param_protocol::ParamTable::new(SERVICE_PARAMS))
    }

    /// Reads the table.
    pub fn from_table(t: &ccdrl_mav::param_protocol::ParamTable) -> Self {
        Tunables {
            force_pid: t.get(CTRL_KIND) == 1.0,
            blend: t.get(BLEND) as u8,
            arm_rate: t.get(ARM_RATE) as f64,
            state_timeout: t.get(STATE_TMO) as f64,
            max_time_jump: t.get(TJUMP) as f64,
            crash_distance: t.get(CRASH_DIST) as f64,
            max_tilt: (t.get(MAX_TILT) as f64).to_radians(),
            max_rate: t.get(MAX_RATE) as f64,
        }
    }
}

#[cfg(test)]
mod blend_tests {
    use super::*;
    use crate::weights::BlendMethod;

    #[test]
    fn cc_blend_selects_the_blend_method_and_zero_keeps_the_configured_one() {
        let mut t = Tunables::from_table(&ccdrl_mav::param_protocol::ParamTable::new(SERVICE_PARAMS));
        assert_eq!(t.blend_method(), None);
        let want = [
            BlendMethod::Maxnorm,
            BlendMethod::Simplex,
            BlendMethod::Multilinear,
            BlendMethod::Nearest,
            BlendMethod::Slsqp,
        ];
        for (i, m) in want.iter().enumerate() {
            t.blend = i as u8 + 1;
            assert_eq!(t.blend_method(), Some(*m));
        }
        t.blend = 6;
        assert_eq!(t.blend_method(), None);
    }
}
