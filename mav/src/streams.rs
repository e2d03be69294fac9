//! Per-link message rates (MAVLINK.md "Rates"): each link has its own stream set, as PX4's
//! mavlink instances do, so the ground-station link never sees the controller's stream.
//!
//! - [`StreamSet::due`] schedules messages a source emits at their rates (the vehicle's
//!   ground-station set, on its boot clock).
//! - [`StreamSet::pass`] limits messages that arrive faster than their rate (the companion's
//!   forwarding of the vehicle's state messages to the ground station).
//! - [`LinkClock`]: the clock those rates count in: the vehicle's simulated time while it runs
//!   (so a lockstep flight at 1000x real time does not flood a ground station), wall time while it
//!   stands still (so a ground station attached before the flight still sees telemetry).
//!
//! The defaults are PX4's SITL ground-station link in Normal mode.

/// A rate setting, as SET_MESSAGE_INTERVAL carries it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rate {
    /// The link's default for the message.
    Default,
    /// Not sent.
    Off,
    /// Once per this many microseconds.
    Every(u64),
}

/// SET_MESSAGE_INTERVAL's param2 (µs; -1 off, 0 default, 1000 to 60 s) as a [`Rate`].
pub fn rate_of_param(interval_us: f32) -> Option<Rate> {
    if interval_us == -1.0 {
        Some(Rate::Off)
    } else if interval_us == 0.0 {
        Some(Rate::Default)
    } else if (1000.0..=60e6).contains(&interval_us) {
        Some(Rate::Every(interval_us as u64))
    } else {
        None
    }
}

/// Message ids (the dialect's: a test checks each against `MavMessage::message_id`).
pub mod id {
    pub const HEARTBEAT: u32 = 0;
    pub const SYS_STATUS: u32 = 1;
    pub const GPS_RAW_INT: u32 = 24;
    pub const ATTITUDE: u32 = 30;
    pub const ATTITUDE_QUATERNION: u32 = 31;
    pub const LOCAL_POSITION_NED: u32 = 32;
    pub const GLOBAL_POSITION_INT: u32 = 33;
    pub const VFR_HUD: u32 = 74;
    pub const AUTOPILOT_VERSION: u32 = 148;
    pub const HOME_POSITION: u32 = 242;
    pub const MESSAGE_INTERVAL: u32 = 244;
    pub const EXTENDED_SYS_STATE: u32 = 245;
    pub const ODOMETRY: u32 = 331;
    pub const ACTUATOR_OUTPUT_STATUS: u32 = 375;
}

/// What the vehicle streams for ground stations, in Hz (PX4 Normal mode): ATTITUDE 15,
/// GLOBAL_POSITION_INT 5, VFR_HUD 4, GPS_RAW_INT, SYS_STATUS and EXTENDED_SYS_STATE 1,
/// HOME_POSITION 0.5. The controller's link does not carry them.
pub const VEHICLE_GCS_SET: [(u32, f64); 7] = [
    (id::ATTITUDE, 15.0),
    (id::GLOBAL_POSITION_INT, 5.0),
    (id::VFR_HUD, 4.0),
    (id::GPS_RAW_INT, 1.0),
    (id::SYS_STATUS, 1.0),
    (id::EXTENDED_SYS_STATE, 1.0),
    (id::HOME_POSITION, 0.5),
];

/// The vehicle's state messages (its controller stream: every control step) as the companion
/// forwards them to the ground station, in Hz: ATTITUDE_QUATERNION 10, LOCAL_POSITION_NED 1
/// (PX4 Normal mode), ODOMETRY and ACTUATOR_OUTPUT_STATUS 2 (this project's extras).
pub const FORWARDED_STATE_SET: [(u32, f64); 4] = [
    (id::ATTITUDE_QUATERNION, 10.0),
    (id::LOCAL_POSITION_NED, 1.0),
    (id::ODOMETRY, 2.0),
    (id::ACTUATOR_OUTPUT_STATUS, 2.0),
];

#[derive(Debug, Clone, Copy, PartialEq)]
struct Stream {
    id: u32,
    default_us: u64,
    rate: Rate,
    next_us: u64,
}

impl Stream {
    fn interval(&self) -> Option<u64> {
        match self.rate {
            Rate::Default => Some(self.default_us),
            Rate::Off => None,
            Rate::Every(us) => Some(us),
        }
    }
}

/// One link's messages and their rates.
#[derive(Debug, Clone, PartialEq)]
pub struct StreamSet {
    streams: Vec<Stream>,
}

/// At most this many messages of one stream are emitted for one call of [`StreamSet::due`]
/// (a source that was paused does not burst).
const MAX_CATCH_UP: usize = 4;

impl StreamSet {
    /// A set with default rates `(id, Hz)`.
    pub fn new(defaults: &[(u32, f64)]) -> Self {
        let streams = defaults
            .iter()
            .map(|&(id, hz)| Stream { id, default_us: (1e6 / hz).round() as u64, rate: Rate::Default, next_us: 0 })
            .collect();
        StreamSet { streams }
    }

    /// True if the set has `id`.
    pub fn has(&self, id: u32) -> bool {
        self.streams.iter().any(|s| s.id == id)
    }

    /// Changes the rate of `id`; false if the set has no such stream.
    pub fn set(&mut self, id: u32, rate: Rate) -> bool {
        match self.streams.iter_mut().find(|s| s.id == id) {
            Some(s) => {
                s.rate = rate;
                true
            }
            None => false,
        }
    }

    /// The interval of `id` as MESSAGE_INTERVAL reports it (µs, -1 off); None if not in the set.
    pub fn interval_us(&self, id: u32) -> Option<i32> {
        let s = self.streams.iter().find(|s| s.id == id)?;
        Some(s.interval().map_or(-1, |us| us.min(i32::MAX as u64) as i32))
    }

    /// Emission: pushes `(id, at_us)` for every message due by `now_us`, in time order per
    /// stream, and schedules the next ones on the rate's grid.
    pub fn due(&mut self, now_us: u64, out: &mut Vec<(u32, u64)>) {
        for s in &mut self.streams {
            let Some(iv) = s.interval() else { continue };
            let mut k = 0;
            while s.next_us <= now_us && k < MAX_CATCH_UP {
                out.push((s.id, s.next_us));
                s.next_us += iv;
                k += 1;
            }
            if s.next_us <= now_us {
                s.next_us = now_us + iv;
            }
        }
    }

    /// Limiting: true if a message of `id` stamped `t_us` may go out now; ids not in the set
    /// always pass. A message up to a quarter interval early passes, and the grid holds, so a
    /// source at exactly the rate (with jitter) passes whole and a faster one is thinned to it.
    pub fn pass(&mut self, id: u32, t_us: u64) -> bool {
        let Some(s) = self.streams.iter_mut().find(|s| s.id == id) else { return true };
        let Some(iv) = s.interval() else { return false };
        if s.next_us > t_us + 2 * iv {
            s.next_us = t_us; // the clock went back (a new vehicle): start over
        }
        if t_us + iv / 4 < s.next_us {
            return false;
        }
        s.next_us = if t_us > s.next_us + iv { t_us + iv } else { s.next_us + iv };
        true
    }
}

/// A rate clock driven by a vehicle's time stamps: it advances with the vehicle's simulated
/// time, and with wall time once that has stood still for [`LinkClock::STALL`] (before and
/// after a flight, or a lockstep simulator that is waiting).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkClock {
    c_us: u64,
    sim_us: Option<u64>,
    last_wall: f64,
    last_advance: f64,
}

impl LinkClock {
    /// Simulated time standing still this long (wall, s) lets wall time drive the clock.
    pub const STALL: f64 = 0.25;

    /// A clock at 0 at wall time `wall` (s).
    pub fn new(wall: f64) -> Self {
        LinkClock { c_us: 0, sim_us: None, last_wall: wall, last_advance: wall }
    }

    /// A vehicle time stamp `sim_us` seen at wall time `wall` (s).
    pub fn on_sim(&mut self, sim_us: u64, wall: f64) {
        if let Some(s) = self.sim_us {
            if sim_us > s {
                self.c_us += sim_us - s;
                self.last_advance = wall;
            }
        }
        self.sim_us = Some(sim_us);
    }

    /// The clock at wall time `wall` (s), µs.
    pub fn now(&mut self, wall: f64) -> u64 {
        let from = self.last_wall.max(self.last_advance + Self::STALL);
        if wall > from {
            self.c_us += ((wall - from) * 1e6) as u64;
        }
        self.last_wall = self.last_wall.max(wall);
        self.c_us
    }
}

/// The vehicle's boot clock (time_boot_ms of its ground-station messages): simulated time while
/// the simulation advances, wall time while the vehicle is not flying and its simulated time
/// stands still (on the stand, after the flight). A lockstep flight waiting for its command
/// holds the clock, as PX4's lockstep clock does.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BootClock {
    b_us: u64,
    sim_us: u64,
    wall: f64,
}

impl BootClock {
    /// A clock at 0 with the simulation at `sim_us` and the wall at `wall` (s).
    pub fn new(sim_us: u64, wall: f64) -> Self {
        BootClock { b_us: 0, sim_us, wall }
    }

    /// Advances to simulated time `sim_us` at wall time `wall`; `flying` holds a still
    /// simulation's clock. Returns the clock, µs.
    pub fn update(&mut self, sim_us: u64, wall: f64, flying: bool) -> u64 {
        if sim_us > self.sim_us {
            self.b_us += sim_us - self.sim_us;
        } else if !flying && wall > self.wall {
            self.b_us += ((wall - self.wall) * 1e6) as u64;
        }
        self.sim_us = sim_us;
        self.wall = self.wall.max(wall);
        self.b_us
    }

    /// The clock, µs.
    pub fn now(&self) -> u64 {
        self.b_us
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn due_emits_each_stream_at_its_rate_on_a_coarser_tick() {
        let mut s = StreamSet::new(&VEHICLE_GCS_SET);
        let mut out = Vec::new();
        // 20 s in 0.1 s ticks, as a lockstep vehicle steps.
        for k in 0..=200u64 {
            s.due(k * 100_000, &mut out);
        }
        let n = |id| out.iter().filter(|(i, _)| *i == id).count();
        assert!((300..=301).contains(&n(id::ATTITUDE))); // 15 Hz, t = 0 included
        assert_eq!(n(id::GLOBAL_POSITION_INT), 101);
        assert_eq!(n(id::HOME_POSITION), 11);
        assert!(out.windows(2).all(|w| w[0].0 != w[1].0 || w[0].1 < w[1].1));
    }

    #[test]
    fn pass_thins_a_fast_source_to_the_rate_and_keeps_one_at_the_rate_whole() {
        let mut s = StreamSet::new(&FORWARDED_STATE_SET);
        let fast = (0..=1000u64).filter(|k| s.pass(id::LOCAL_POSITION_NED, k * 10_000)).count();
        assert_eq!(fast, 11); // 10 s of a 100 Hz source at 1 Hz
        let exact = (0..100u64).filter(|k| s.pass(id::ATTITUDE_QUATERNION, k * 100_000 + k % 3 * 7_000)).count();
        assert_eq!(exact, 100);
        assert!(s.set(id::ODOMETRY, Rate::Off));
        assert!(!s.pass(id::ODOMETRY, 0));
        assert!(s.pass(id::ATTITUDE, 0), "not limited");
    }

    #[test]
    fn the_link_clock_follows_sim_time_and_wall_time_only_when_sim_time_stands_still() {
        let mut c = LinkClock::new(0.0);
        // A lockstep flight: 10 s of sim time in 10 ms of wall time.
        for k in 0..=100u64 {
            c.on_sim(k * 100_000, k as f64 * 1e-4);
        }
        assert_eq!(c.now(0.01), 10_000_000);
        // Then it stands still for 1.25 s: the clock runs 1 s of wall time after the stall.
        let t = c.now(1.26);
        assert!((t as i64 - 11_000_000).abs() < 20_000, "{t}");
    }

    #[test]
    fn the_boot_clock_holds_a_waiting_lockstep_flight_and_runs_on_the_stand() {
        let mut b = BootClock::new(0, 0.0);
        assert_eq!(b.update(0, 2.0, false), 2_000_000);
        assert_eq!(b.update(0, 3.0, true), 2_000_000);
        assert_eq!(b.update(100_000, 3.0001, true), 2_100_000);
    }
}
