//! The one `Controller` interface, used by the in-process flight and by the MAVLink service.
use crate::state::State;
use crate::trajectory::RefPoint;

/// What a controller sees at a control tick: time, measured state and actuator feedback, and how
/// old they are.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// Time since mission start, s.
    pub t: f64,
    /// Measured rigid-body state (world ENU, body FLU).
    pub state: State,
    /// Measured arm lengths, m.
    pub arms: [f64; 4],
    /// Measured rotor speeds, rad/s.
    pub rotors: [f64; 4],
    /// How old the state and the feedback are at `t` (MODEL.md "Latency").
    pub ages: Ages,
}

/// How old each signal of a [`Measurement`] is when the controller gets it, s: its own time
/// stamp is `t - age` (MODEL.md "Latency": each signal is stamped with the time it was taken).
/// Zero for an immediate signal, and for the whole-step `latency` of the scenario world, which
/// is stamped on arrival (the companion infers it from the rotor feedback).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Ages {
    /// The state estimate (position, velocity, attitude, rates), s.
    pub state: f64,
    /// The rotor speeds and arm lengths, s.
    pub feedback: f64,
}

/// A flight controller: maps a measurement and the reference to rotor-speed commands.
/// Implementations are pure and synchronous; they never touch sockets or the wall clock.
pub trait Controller: Send {
    /// A short name for tables and logs (`pid`, `single:1`, `ccdrl`, ...).
    fn name(&self) -> String;
    /// Forgets internal state (integrators, filters) before a new flight.
    fn reset(&mut self) {}
    /// Rotor speed commands (rad/s, each in [0, n_max]) for this control interval.
    fn update(&mut self, m: &Measurement, r: &RefPoint) -> [f64; 4];
    /// What the controller has found out about the vehicle, for the operator (the companion
    /// says it in a STATUSTEXT whenever it changes), e.g. the compensation's estimates.
    fn status(&self) -> Option<String> {
        None
    }
    /// True when the controller flies the reference acceleration as a feedforward and wants the
    /// companion's disturbance estimate folded into it (issue 21; the `ff:` classical laws).
    fn feeds_forward_acceleration(&self) -> bool {
        false
    }
    /// True for a learned policy (any observation variant): the companion shows it the
    /// disturbance estimate as part of gravity ([`crate::gravity_frame`]; issue 21), its errors,
    /// attitude and (`ff15`) reference acceleration in that frame.
    fn sees_disturbance_as_gravity(&self) -> bool {
        false
    }
}

impl Controller for Box<dyn Controller> {
    fn name(&self) -> String {
        (**self).name()
    }
    fn reset(&mut self) {
        (**self).reset()
    }
    fn update(&mut self, m: &Measurement, r: &RefPoint) -> [f64; 4] {
        (**self).update(m, r)
    }
    fn feeds_forward_acceleration(&self) -> bool {
        (**self).feeds_forward_acceleration()
    }
    fn sees_disturbance_as_gravity(&self) -> bool {
        (**self).sees_disturbance_as_gravity()
    }
    fn status(&self) -> Option<String> {
        (**self).status()
    }
}
