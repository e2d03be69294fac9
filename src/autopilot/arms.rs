//! The arm setpoints the autopilot sends: the CC_ARM_RATE limiter, and one STATUSTEXT per arm
//! movement ("arms retracting for channel 1 at t=3.2s"), not one per ramp step.
use ccdrl_sitl::mission::Mission;
use ccdrl_sitl::world::Channel;
use nalgebra::Vector3;

/// The last arm setpoints sent and the movement in progress.
#[derive(Debug, Clone, Default)]
pub struct ArmAnnouncer {
    last: Option<[f64; 4]>,
    motion: Option<&'static str>,
}

impl ArmAnnouncer {
    /// The last setpoints sent, if any.
    pub fn last(&self) -> Option<[f64; 4]> {
        self.last
    }

    /// Limits `sp` to move at most `rate * dt` from the last setpoints (`rate` 0: no limit).
    pub fn limit(&self, sp: &mut [f64; 4], rate: f64, dt: f64) {
        if rate <= 0.0 {
            return;
        }
        if let Some(last) = self.last {
            let d = rate * dt;
            for (s, l) in sp.iter_mut().zip(last) {
                *s = s.clamp(l - d, l + d);
            }
        }
    }

    /// Records `sp` as sent at time `t` (s since mission start); the text to say when a new
    /// movement begins.
    pub fn sent(&mut self, sp: &[f64; 4], t: f64, mission: &Mission) -> Option<String> {
        let prev = self.last.replace(*sp)?;
        if prev == *sp {
            self.motion = None;
            return None;
        }
        let dir = if sp.iter().sum::<f64>() < prev.iter().sum::<f64>() { "retracting" } else { "extending" };
        if self.motion.replace(dir) == Some(dir) {
            return None; // the same movement, one more step of its ramp
        }
        // The arms retract for the channel the reference enters next.
        Some(match next_channel(mission, t) {
            // STATUSTEXT holds 50 characters: the lengths are in ACTUATOR_OUTPUT_STATUS.
            Some(i) if dir == "retracting" => format!("arms retracting for channel {i} at t={t:.1}s"),
            _ => format!("arms {dir}: {:.2} {:.2} {:.2} {:.2} m t={t:.1}s", sp[0], sp[1], sp[2], sp[3]),
        })
    }
}

/// The 1-based number of the channel whose slot the mission's reference enters first after
/// time `t` (looking 10 s ahead in 0.02 s steps), if any.
pub fn next_channel(mission: &Mission, t: f64) -> Option<usize> {
    (0..500)
        .map(|k| t + 0.02 * k as f64)
        .find_map(|tk| {
            let p = mission.reference.sample(tk).p;
            mission.channels.iter().position(|c| in_slot_span(c, &p))
        })
        .map(|i| i + 1)
}

/// True when `p` is between `c`'s wall faces in x and within its wall height in z (across the
/// slot in y is not asked: the reference flies through the slot's middle).
fn in_slot_span(c: &Channel, p: &Vector3<f64>) -> bool {
    (p.x - c.center[0]).abs() <= c.length / 2.0 && (p.z - c.center[2]).abs() <= c.height / 2.0
}

#[cfg(test)]
mod tests {
    use super::{in_slot_span, next_channel, ArmAnnouncer};
    use ccdrl_sitl::mission::Mission;
    use ccdrl_sitl::VehicleParams;

    fn mission(name: &str) -> Mission {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        Mission::load(&root.join(format!("config/missions/{name}.toml")), &VehicleParams::paper()).unwrap()
    }

    /// One text per movement: none for the first setpoints or a hold, one when the arms start
    /// retracting or extending, none for the further steps of the same ramp.
    #[test]
    fn each_arm_movement_is_said_once_when_it_begins() {
        let hover = mission("hover");
        let mut a = ArmAnnouncer::default();
        assert_eq!(a.sent(&[0.25; 4], 0.0, &hover), None, "the first setpoints are no movement");
        assert_eq!(a.sent(&[0.25; 4], 0.1, &hover), None);
        let r1 = [0.24, 0.25, 0.25, 0.25];
        assert_eq!(a.sent(&r1, 0.2, &hover).as_deref(), Some("arms retracting: 0.24 0.25 0.25 0.25 m t=0.2s"));
        assert_eq!(a.sent(&[0.23, 0.24, 0.25, 0.25], 0.3, &hover), None, "the same ramp");
        let e = a.sent(&[0.24, 0.24, 0.25, 0.25], 0.4, &hover);
        assert_eq!(e.as_deref(), Some("arms extending: 0.24 0.24 0.25 0.25 m t=0.4s"));
        assert_eq!(a.sent(&[0.24, 0.24, 0.25, 0.25], 0.5, &hover), None, "a hold");
        assert!(a.sent(&[0.25, 0.24, 0.25, 0.25], 0.6, &hover).is_some(), "a new movement after a hold");
        assert_eq!(a.last(), Some([0.25, 0.24, 0.25, 0.25]));
        // With channels ahead a retraction names the next one; an extension never does.
        // (Broken by the guard's `dir == "retracting"` made `true`: the extension names it.)
        let paper = mission("paper_asym");
        let mut a = ArmAnnouncer::default();
        assert_eq!(a.sent(&[0.25; 4], 2.0, &paper), None);
        let r = a.sent(&[0.24, 0.25, 0.25, 0.25], 2.1, &paper);
        assert_eq!(r.as_deref(), Some("arms retracting for channel 1 at t=2.1s"));
        let e = a.sent(&[0.25; 4], 2.2, &paper);
        assert_eq!(e.as_deref(), Some("arms extending: 0.25 0.25 0.25 0.25 m t=2.2s"));
    }

    /// The channel named is the one whose slot the reference enters first from then on, found
    /// here by a finer scan of the reference than `next_channel`'s own.
    #[test]
    fn the_next_channel_is_the_one_the_reference_enters_first() {
        let m = mission("paper_asym");
        let inside = |t: f64| {
            let p = m.reference.sample(t).p;
            m.channels.iter().position(|c| in_slot_span(c, &p))
        };
        let entries: Vec<(f64, usize)> = (0..20_000)
            .map(|k| k as f64 * 1e-3)
            .filter_map(|t| inside(t).map(|c| (t, c + 1)))
            .filter(|&(t, _)| inside(t - 1e-3).is_none())
            .collect();
        assert!(entries.len() >= 4, "the figure-8 enters the slots four times: {entries:?}");
        for w in entries.windows(2) {
            let (t0, c0) = w[0];
            let (t1, c1) = w[1];
            let mid = (t0 + t1) / 2.0;
            if inside(mid).is_none() {
                assert_eq!(next_channel(&m, mid), Some(c1), "between entries at {t0} and {t1}");
            }
            assert_eq!(next_channel(&m, t0 - 0.05), Some(c0), "just before {t0}");
        }
        assert_eq!(next_channel(&mission("hover"), 0.0), None, "no channels");
    }

    /// CC_ARM_RATE bounds each step both ways and passes a step within the bound unchanged.
    /// (The mutation sample's `l + d` for `l - d`, which drives the arms out at the full rate
    /// whatever is asked, passed every autopilot test without this.)
    #[test]
    fn the_rate_limit_bounds_each_step_both_ways() {
        let a = ArmAnnouncer { last: Some([0.20; 4]), motion: None };
        let mut sp = [0.15, 0.25, 0.201, 0.20];
        a.limit(&mut sp, 0.05, 0.1);
        let want = [0.195, 0.205, 0.201, 0.20];
        assert!(sp.iter().zip(want).all(|(s, w)| (s - w).abs() < 1e-12), "{sp:?}");
        let mut free = [0.15; 4];
        a.limit(&mut free, 0.0, 0.1);
        assert_eq!(free, [0.15; 4], "rate 0: no limit");
    }
}
