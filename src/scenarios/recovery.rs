//! The table of a Monte Carlo sweep (recovery from tumbling starts, MODEL.md "Initial
//! condition"): per controller the cases, the recovered fraction, the time to level and the
//! height lost (median and p99), ground contacts and crashes.
//!
//! A case is *recovered* when the vehicle is level (tilt < 10 deg, every rate < 0.5 rad/s,
//! MODEL.md) within [`LEVEL_WITHIN`] s, has lost at most [`MAX_HEIGHT_LOST`] m, never touched
//! the ground and did not crash.
use super::lines::Record;
use super::table::{order, select};
use crate::stats::quantile;
use nalgebra::{Quaternion, UnitQuaternion};

/// Level within this time, s.
pub const LEVEL_WITHIN: f64 = 2.0;
/// At most this height lost, m.
pub const MAX_HEIGHT_LOST: f64 = 1.5;

/// The case recovered (see the module docs).
pub fn recovered(r: &Record) -> bool {
    let rep = &r.report;
    rep.time_to_level.is_some_and(|t| t <= LEVEL_WITHIN)
        && rep.height_lost.is_some_and(|h| h <= MAX_HEIGHT_LOST)
        && rep.touchdown_speed.is_none()
        && !rep.crashed
}

/// Tilt (rad) and body-rate magnitude (rad/s) of the case's initial condition.
pub fn initial_tilt_and_rate(r: &Record) -> (f64, f64) {
    let i = &r.scenario.initial;
    let q = match i.quaternion {
        Some([w, x, y, z]) => UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)),
        None => ccdrl_sitl::frames::quat_from_euler(i.attitude[0], i.attitude[1], i.attitude[2]),
    };
    let rate = i.rates.iter().map(|w| w * w).sum::<f64>().sqrt();
    (ccdrl_sitl::metrics::tilt(&q), rate)
}

/// The statistics of one controller's cases.
#[derive(Debug, Clone, PartialEq)]
pub struct RecoveryStats {
    pub cases: usize,
    pub recovered: usize,
    /// Median and p99 time to level, s (infinite: not level by the end).
    pub level_median: f64,
    pub level_p99: f64,
    /// Median and p99 height lost, m.
    pub lost_median: f64,
    pub lost_p99: f64,
    pub ground_contacts: usize,
    pub crashes: usize,
}

impl RecoveryStats {
    /// The statistics of `records` (at least one).
    pub fn of<'a>(records: impl IntoIterator<Item = &'a Record>) -> RecoveryStats {
        let rs: Vec<&Record> = records.into_iter().collect();
        let sorted = |f: &dyn Fn(&Record) -> f64| {
            let mut v: Vec<f64> = rs.iter().map(|r| f(r)).collect();
            v.sort_by(f64::total_cmp);
            v
        };
        let level = sorted(&|r| r.report.time_to_level.unwrap_or(f64::INFINITY));
        let lost = sorted(&|r| r.report.height_lost.unwrap_or(f64::INFINITY));
        let q = |v: &[f64], p| if v.is_empty() { f64::NAN } else { quantile(v, p) };
        RecoveryStats {
            cases: rs.len(),
            recovered: rs.iter().filter(|r| recovered(r)).count(),
            level_median: q(&level, 0.5),
            level_p99: q(&level, 0.99),
            lost_median: q(&lost, 0.5),
            lost_p99: q(&lost, 0.99),
            ground_contacts: rs.iter().filter(|r| r.report.touchdown_speed.is_some()).count(),
            crashes: rs.iter().filter(|r| r.report.crashed).count(),
        }
    }

    /// Recovered fraction.
    pub fn fraction(&self) -> f64 {
        self.recovered as f64 / self.cases.max(1) as f64
    }
}

fn secs(t: f64) -> String {
    if t.is_finite() {
        format!("{t:.2}")
    } else {
        "never".into()
    }
}

fn with_unit(t: f64) -> String {
    if t.is_finite() {
        format!("{t:.2} s")
    } else {
        "never".into()
    }
}

/// The Monte Carlo table: a row per mission, cell and controller.
pub fn recovery_table(title: &str, records: &[Record]) -> String {
    let mut s = format!("# Monte Carlo sweep `{title}`: {} flights\n\n", records.len());
    s += &format!(
        "Recovered: level (tilt < 10 deg, rates < 0.5 rad/s) within {LEVEL_WITHIN} s, height lost <= \
         {MAX_HEIGHT_LOST} m, no ground contact, no crash. Time to level \"never\": not level by the end.\n\n"
    );
    s += "| mission | cell | controller | cases | recovered | time to level median (s) | p99 (s) | \
          height lost median (m) | p99 (m) | ground contacts | crashes |\n";
    s += "|---|---|---|---|---|---|---|---|---|---|---|\n";
    for m in order(records, |r| &r.mission) {
        for cell in order(records, |r| &r.cell) {
            for c in order(records, |r| &r.controller) {
                let st = RecoveryStats::of(select(records, Some(m), Some(c), Some(cell)));
                if st.cases == 0 {
                    continue;
                }
                s += &format!(
                    "| {m} | {cell} | {c} | {} | {:.1} % ({}) | {} | {} | {:.2} | {:.2} | {} | {} |\n",
                    st.cases,
                    100.0 * st.fraction(),
                    st.recovered,
                    secs(st.level_median),
                    secs(st.level_p99),
                    st.lost_median,
                    st.lost_p99,
                    st.ground_contacts,
                    st.crashes
                );
            }
        }
    }
    s
}

/// One sentence per controller, for a README.
pub fn recovery_summary(title: &str, records: &[Record]) -> String {
    let mut s = format!("Monte Carlo sweep `{title}`:\n\n");
    for c in order(records, |r| &r.controller) {
        let st = RecoveryStats::of(select(records, None, Some(c), None));
        s += &format!(
            "- **{c}**: {:.1} % of {} cases recovered (level within {LEVEL_WITHIN} s, <= {MAX_HEIGHT_LOST} m lost, \
             no ground contact); time to level median {}, p99 {}; height lost median {:.2} m, p99 {:.2} m; \
             {} ground contacts, {} crashes.\n",
            100.0 * st.fraction(),
            st.cases,
            with_unit(st.level_median),
            with_unit(st.level_p99),
            st.lost_median,
            st.lost_p99,
            st.ground_contacts,
            st.crashes
        );
    }
    s
}
