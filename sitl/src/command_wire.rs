//! The rotor and arm command's f32 form exactly as it crosses MAVLink (MAVLINK.md):
//! HIL_ACTUATOR_CONTROLS.controls[0..8]. The companion encodes with it, the SITL decodes with it
//! and the in-process flight with quantisation does both, so the three fly the same numbers. (The
//! state's way in is [`crate::wire`]: one file per direction, so the state's path through the
//! companion enters each once; docs/architecture.md.)
use crate::params::VehicleParams;
use crate::vehicle::Command;

/// HIL_ACTUATOR_CONTROLS.controls[0..8]: rotors n_i / n_max in [0, 1], arm setpoints mapped
/// linearly from [l_min, l_max] to [-1, 1]. Non-finite inputs become 0 rotor speed / l_min... they
/// never reach the wire: every value is clamped into range.
pub fn encode_command(c: &Command, p: &VehicleParams) -> [f32; 8] {
    let mut out = [0.0f32; 8];
    for i in 0..4 {
        let n = c.rotors[i] / p.n_max;
        out[i] = if n.is_finite() { n.clamp(0.0, 1.0) as f32 } else { 0.0 };
        let a = 2.0 * (c.arm_setpoints[i] - p.l_min) / (p.l_max - p.l_min) - 1.0;
        out[4 + i] = if a.is_finite() { a.clamp(-1.0, 1.0) as f32 } else { -1.0 };
    }
    out
}

/// Every control is finite, rotors in [0, 1] and arms in [-1, 1] (MAVLINK.md), the eight of
/// HIL_ACTUATOR_CONTROLS (false when fewer are given).
pub fn controls_in_range(c: &[f32]) -> bool {
    c.len() >= 8
        && c[..4].iter().all(|x| x.is_finite() && (0.0..=1.0).contains(x))
        && c[4..8].iter().all(|x| x.is_finite() && (-1.0..=1.0).contains(x))
}

/// Decodes HIL_ACTUATOR_CONTROLS.controls back to a command. `None` if a value is not finite
/// or outside its range ([`controls_in_range`]).
pub fn decode_command(controls: &[f32], p: &VehicleParams) -> Option<Command> {
    if !controls_in_range(controls) {
        return None;
    }
    let mut rotors = [0.0; 4];
    let mut arms = [0.0; 4];
    for i in 0..4 {
        let (n, a) = (controls[i] as f64, controls[4 + i] as f64);
        rotors[i] = n * p.n_max;
        arms[i] = p.l_min + (a + 1.0) / 2.0 * (p.l_max - p.l_min);
    }
    Some(Command { rotors, arm_setpoints: arms })
}
