//! The autopilot's vocabulary: its modes, what it flies, what it tells its shell, and what it
//! reports.
use ccdrl_sitl::mission::{ArmPlan, Mission};
use ccdrl_sitl::node::Severity;
use ccdrl_sitl::VehicleParams;

use super::LogRow;

/// Flight modes of the companion (HEARTBEAT custom_mode, DO_SET_MODE param2).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum FlightMode {
    /// Not commanding (before a mission, after landing).
    Idle = 0,
    /// Flying the loaded mission.
    Mission = 1,
    /// Recovery controller: level, then hold the position (abort).
    Hold = 2,
    /// Recovery controller descending until touchdown, then motors off.
    Land = 3,
}

impl FlightMode {
    /// From DO_SET_MODE's custom mode.
    pub fn from_param(v: f32) -> Option<Self> {
        match v {
            0.0 => Some(FlightMode::Idle),
            1.0 => Some(FlightMode::Mission),
            2.0 => Some(FlightMode::Hold),
            3.0 => Some(FlightMode::Land),
            _ => None,
        }
    }
}

/// What the autopilot needs to fly.
#[derive(Debug, Clone)]
pub struct ControlSetup {
    /// Vehicle parameters (the nominal profile: what the controller believes).
    pub params: VehicleParams,
    /// The mission flown on MISSION_START.
    pub mission: Mission,
    /// Its arm plan (a scheduled plan already planned).
    pub plan: ArmPlan,
    /// Lockstep simulator.
    pub lockstep: bool,
    /// Start the mission on the first valid state.
    pub autostart: bool,
}

/// One thing the shell must do.
#[derive(Debug, Clone, PartialEq)]
pub enum Out {
    /// Send a STATUSTEXT (and log it).
    Say(Severity, String),
    /// Log a line (too long or too minor for a STATUSTEXT).
    Note(String),
    /// Send HIL_ACTUATOR_CONTROLS for the state stamped `t_us`.
    Actuate {
        /// The state's time stamp, µs.
        t_us: u64,
        /// The command in SI units (what the wire carries, before f32 encoding).
        cmd: ccdrl_sitl::Command,
        /// Its wire form (MAVLINK.md: rotors n/n_max in [0, 1], arms in [-1, 1]).
        controls: [f32; 8],
        /// SAFETY_ARMED.
        armed: bool,
    },
}

/// What the autopilot did, returned at shutdown.
#[derive(Debug, Clone, Default)]
pub struct ControlReport {
    /// Per-tick log of what the companion measured and commanded (mission ticks only).
    pub log: Vec<LogRow>,
    /// Commands sent (counted by the shell).
    pub commands: u64,
    /// The STATUSTEXTs the autopilot said (the latest, at most `EVENTS_KEPT`).
    pub events: Vec<String>,
    /// States refused as invalid (NaN, bad quaternion).
    pub invalid_states: u64,
    /// Controller outputs withheld (non-finite or out of range); each handed over to recovery.
    pub withheld: u64,
    /// Controllers the shell built by name for a mission start (a mission flies the last one
    /// again while its files and options are unchanged); counted by the shell.
    pub controller_builds: u64,
}

/// The system status the companion's HEARTBEAT reports (the shell maps it to MAV_STATE).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// Idle, no fault.
    Standby,
    /// Flying (mission, hold or land), no fault.
    Active,
    /// A failsafe holds the commands back.
    Critical,
}

/// What other tasks may read of the autopilot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlStatus {
    /// Current mode.
    pub mode: FlightMode,
    /// A failsafe is holding the commands back.
    pub fault: bool,
    /// Latest vehicle time, s.
    pub t: f64,
    /// Commands sent.
    pub commands: u64,
}

impl ControlStatus {
    /// The companion HEARTBEAT's (armed, system status, custom_mode): Critical on a fault,
    /// Standby when idle, Active otherwise.
    pub fn heartbeat(&self) -> (bool, Status, u32) {
        let st = match (self.mode, self.fault) {
            (_, true) => Status::Critical,
            (FlightMode::Idle, _) => Status::Standby,
            _ => Status::Active,
        };
        (self.mode != FlightMode::Idle, st, self.mode as u32)
    }
}
