//! The companion's estimate of the vehicle's clock from MAVLink TIMESYNC (111), as PX4's
//! `Timesync` (src/modules/mavlink/mavlink_timesync.cpp, src/lib/timesync) and MAVROS's sys_time
//! plugin do it. The companion sends a request (tc1 = 0, ts1 = its own clock, ns); the vehicle
//! answers with tc1 = its clock and ts1 echoed. With the answer back at local time `now`:
//!
//! - round trip rtt = now - ts1;
//! - offset sample (vehicle - local) = tc1 - (ts1 + now) / 2, exact when both legs take equally
//!   long, off by at most rtt / 2 otherwise.
//!
//! Samples with rtt above [`MAX_RTT`] are dropped. The first sample sets the offset; later ones
//! move it by an exponential filter whose gain falls from [`ALPHA_INITIAL`] to [`ALPHA_FINAL`]
//! over [`CONVERGENCE_WINDOW`] samples (PX4's constants). A sample more than
//! [`MAX_DEVIATION`] from the estimate is an outlier; [`MAX_HIGH_DEVIATION`] of them in a row
//! mean the vehicle's clock jumped (a reboot), and the estimate restarts from the next sample.
//! Pure: the caller supplies every time.

/// Largest round trip a sample may take, ns (PX4: 10 ms).
pub const MAX_RTT: i64 = 10_000_000;
/// A sample this far from the estimate is an outlier, ns (PX4: 100 ms).
pub const MAX_DEVIATION: f64 = 100e6;
/// This many outliers in a row restart the estimate (PX4: 5).
pub const MAX_HIGH_DEVIATION: u32 = 5;
/// The filter's gain on the first samples and after convergence (PX4: 0.05, 0.003).
pub const ALPHA_INITIAL: f64 = 0.05;
pub const ALPHA_FINAL: f64 = 0.003;
/// Samples over which the gain falls (PX4: 500).
pub const CONVERGENCE_WINDOW: u32 = 500;

/// What one answer did to the estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Sample {
    /// Used: the offset sample (ns) and its round trip (ns).
    Used { offset: f64, rtt: i64 },
    /// Dropped: its round trip (ns) was too long, or it answered no request of ours.
    Dropped,
    /// An outlier, not used.
    Outlier,
    /// The clock jumped: the estimate was restarted.
    Reset,
}

/// The filtered offset of the vehicle's clock from the local one (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ClockOffset {
    offset: Option<f64>,
    samples: u32,
    high: u32,
    rtt: i64,
}

impl ClockOffset {
    /// An estimate with no sample yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// The answer (`tc1`, `ts1`) to one of our requests, back at local time `now` (ns).
    pub fn on_answer(&mut self, tc1: i64, ts1: i64, now: i64) -> Sample {
        let rtt = now - ts1;
        if tc1 <= 0 || !(0..=MAX_RTT).contains(&rtt) {
            return Sample::Dropped;
        }
        let sample = tc1 as f64 - (ts1 as f64 + now as f64) / 2.0;
        let Some(est) = self.offset else {
            self.offset = Some(sample);
            self.samples = 1;
            self.rtt = rtt;
            return Sample::Used { offset: sample, rtt };
        };
        if (sample - est).abs() > MAX_DEVIATION {
            self.high += 1;
            if self.high >= MAX_HIGH_DEVIATION {
                *self = ClockOffset::new();
                return Sample::Reset;
            }
            return Sample::Outlier;
        }
        self.high = 0;
        let progress = (self.samples.min(CONVERGENCE_WINDOW) as f64) / CONVERGENCE_WINDOW as f64;
        let alpha = ALPHA_INITIAL + (ALPHA_FINAL - ALPHA_INITIAL) * progress;
        self.offset = Some(est + alpha * (sample - est));
        self.samples = self.samples.saturating_add(1);
        self.rtt = rtt;
        Sample::Used { offset: sample, rtt }
    }

    /// The estimated offset (vehicle - local), ns; `None` before the first sample.
    pub fn offset_ns(&self) -> Option<f64> {
        self.offset
    }

    /// The vehicle's clock at local time `local` (ns), if known, ns.
    pub fn vehicle_time(&self, local: i64) -> Option<f64> {
        self.offset.map(|o| local as f64 + o)
    }

    /// Samples used since the last restart.
    pub fn samples(&self) -> u32 {
        self.samples
    }

    /// The last used sample's round trip, ns.
    pub fn rtt_ns(&self) -> i64 {
        self.rtt
    }
}

/// A sample this far (ns) from the estimate is inconsistent for [`VehicleClock`]: a clock
/// that stands still while the vehicle is idle (the bundled SITL's) or has just started moves
/// each 0.1 s sample by 0.1 s; a running clock read at 10 ms resolution over a loaded
/// localhost moves it by at most about 15 ms.
pub const CONSISTENT_NS: f64 = 20e6;
/// Consecutive consistent samples after which the offset counts as converged.
pub const CONVERGED_AFTER: u32 = 5;
/// Consecutive inconsistent samples that restart the estimate.
pub const RESTART_AFTER: u32 = 5;

/// The companion's view of the vehicle's clock: a [`ClockOffset`] plus when to trust it. The
/// offset is converged after [`CONVERGED_AFTER`] consecutive answers within [`CONSISTENT_NS`]
/// of the estimate, and stays so until the estimate restarts: [`RESTART_AFTER`] consecutive
/// answers outside it (a clock that stood still and now runs, or jumped by less than PX4's
/// 100 ms outlier gate), or PX4's restart after its outliers.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VehicleClock {
    offset: ClockOffset,
    consistent: u32,
    inconsistent: u32,
    converged: bool,
}

impl VehicleClock {
    /// Nothing known yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// The answer (`tc1`, `ts1`) to one of our requests, back at local time `now` (ns).
    pub fn on_answer(&mut self, tc1: i64, ts1: i64, now: i64) -> Sample {
        let before = self.offset.offset_ns();
        let s = self.offset.on_answer(tc1, ts1, now);
        match (s, before) {
            (Sample::Used { offset, .. }, Some(est)) if (offset - est).abs() > CONSISTENT_NS => {
                self.consistent = 0;
                self.inconsistent += 1;
                if self.inconsistent >= RESTART_AFTER {
                    *self = VehicleClock::new();
                    return Sample::Reset;
                }
            }
            (Sample::Used { .. }, _) => {
                self.inconsistent = 0;
                self.consistent = self.consistent.saturating_add(1);
                self.converged |= self.consistent >= CONVERGED_AFTER;
            }
            (Sample::Reset, _) => *self = VehicleClock::new(),
            (Sample::Outlier, _) => self.consistent = 0,
            (Sample::Dropped, _) => {}
        }
        s
    }

    /// The map from the local clock onto the vehicle's, once converged.
    pub fn map(&self) -> Option<ClockMap> {
        let offset = self.offset.offset_ns()?;
        self.converged.then(|| ClockMap { offset_s: offset * 1e-9, one_way_s: self.offset.rtt_ns() as f64 * 0.5e-9 })
    }

    /// The estimate itself (converged or not).
    pub fn estimate(&self) -> &ClockOffset {
        &self.offset
    }
}

/// The local clock mapped onto the vehicle's (from a converged [`VehicleClock`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClockMap {
    /// Vehicle clock - local clock, s.
    pub offset_s: f64,
    /// The one-way link time, half the last round trip, s.
    pub one_way_s: f64,
}

impl ClockMap {
    /// When a command sent after `processing_s` of work from local time `local_s` acts on the
    /// vehicle, on the vehicle's clock, s: local + processing + one-way link time + offset.
    pub fn actuation_time(&self, local_s: f64, processing_s: f64) -> f64 {
        local_s + processing_s + self.one_way_s + self.offset_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// Exchanges with a vehicle whose clock runs `offset` ns ahead, each leg taking a random
    /// 50 µs to `max_leg` ns; returns the estimate after `n` exchanges 100 ms apart.
    fn exchange(offset: i64, max_leg: i64, n: usize, seed: u64) -> ClockOffset {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut c = ClockOffset::new();
        for k in 0..n {
            let ts1 = 1_000_000_000 + k as i64 * 100_000_000;
            let up = rng.gen_range(50_000..max_leg);
            let tc1 = ts1 + up + offset;
            let now = ts1 + up + rng.gen_range(50_000..max_leg);
            c.on_answer(tc1, ts1, now);
        }
        c
    }

    /// Broken by using tc1 - now as the sample (no half round trip): the estimate is off by a
    /// leg, about 2.5 ms here, and the 0.5 ms bound fails.
    #[test]
    fn the_offset_converges_to_the_vehicle_clock_offset_the_test_sets() {
        for offset in [5_000_000_000i64, -123_456_789, 0] {
            let c = exchange(offset, 5_000_000, 200, 3);
            let err = (c.offset_ns().unwrap() - offset as f64).abs();
            assert!(err < 0.5e6, "offset {offset}: error {err} ns");
        }
    }

    #[test]
    fn slow_round_trips_are_dropped_and_a_jumped_clock_restarts_the_estimate() {
        let mut c = ClockOffset::new();
        assert_eq!(c.on_answer(5_000, 0, MAX_RTT + 1), Sample::Dropped);
        assert_eq!(c.offset_ns(), None);
        assert!(matches!(c.on_answer(2_000_000, 1_000_000, 1_000_200), Sample::Used { .. }));
        let before = c.offset_ns().unwrap();
        for k in 0..MAX_HIGH_DEVIATION - 1 {
            assert_eq!(c.on_answer(10_000_000_000, 2_000_000 + k as i64, 2_000_200 + k as i64), Sample::Outlier);
        }
        assert_eq!(c.offset_ns(), Some(before), "outliers do not move it");
        assert_eq!(c.on_answer(10_000_000_000, 3_000_000, 3_000_200), Sample::Reset);
        c.on_answer(10_000_000_000, 4_000_000, 4_000_200);
        assert!((c.offset_ns().unwrap() - (10_000_000_000.0 - 4_000_100.0)).abs() < 1.0);
    }

    /// A vehicle clock that stands still (idle), then runs `offset` ns ahead of ours, then
    /// falls 50 ms behind (a stalled SITL; less than PX4's 100 ms outlier gate): the map is not
    /// given while it stands, converges to the offset once it runs, and to the new offset
    /// within [`RESTART_AFTER`] + [`CONVERGED_AFTER`] answers of the fall.
    /// Broken by treating every used answer as consistent (`CONSISTENT_NS * 1e9` in
    /// `on_answer`): after the fall the map is 31 ms off (the last assertion).
    #[test]
    fn the_vehicle_clock_converges_once_it_runs_and_again_after_it_falls_behind() {
        let offset = 7_000_000_000i64;
        let fall = 50_000_000i64;
        let mut c = VehicleClock::new();
        let leg = 200_000;
        let ts = |k: i64| 1_000_000_000 + k * 100_000_000;
        for k in 0..30 {
            c.on_answer(offset, ts(k), ts(k) + 2 * leg); // the vehicle clock stands at `offset`
            assert_eq!(c.map(), None, "sample {k}: a clock standing still is not converged");
        }
        for k in 30..60 {
            c.on_answer(ts(k) + leg + offset, ts(k), ts(k) + 2 * leg);
        }
        let m = c.map().expect("converged");
        assert!((m.offset_s - offset as f64 * 1e-9).abs() < 1e-6, "{m:?}");
        assert!((m.one_way_s - leg as f64 * 1e-9).abs() < 1e-9, "{m:?}");
        let n = (RESTART_AFTER + CONVERGED_AFTER) as i64;
        for k in 60..60 + n {
            c.on_answer(ts(k) + leg + offset - fall, ts(k), ts(k) + 2 * leg);
        }
        let m = c.map().expect("converged again");
        assert!((m.offset_s - (offset - fall) as f64 * 1e-9).abs() < 1e-3, "{m:?}");
    }
}
