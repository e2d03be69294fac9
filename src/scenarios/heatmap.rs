//! The heat map of each controller. A grid sweep: rows = cells, columns = missions, colour =
//! mean reward on a scale shared by every controller (spanning the cells without a crash),
//! text = the mean and the crashes. A Monte Carlo sweep: rows = initial body-rate magnitude,
//! columns = initial tilt, colour and text = the recovered fraction.
use super::lines::Record;
use super::recovery::{initial_tilt_and_rate, recovered};
use super::table::{order, select, Agg};
use crate::plot::HeatMap;

/// The grid sweep's maps, one per controller.
pub fn grid_maps(title: &str, records: &[Record]) -> Vec<(String, HeatMap)> {
    let missions = order(records, |r| &r.mission);
    let cells = order(records, |r| &r.cell);
    let controllers = order(records, |r| &r.controller);
    let agg = |c, cell, m| Agg::of(select(records, Some(m), Some(c), Some(cell)));
    let mut means = Vec::new();
    for c in &controllers {
        for cell in &cells {
            let a = missions.iter().map(|m| agg(*c, *cell, *m));
            means.extend(a.filter(|a| a.crashes == 0).map(|a| a.mean_reward()).filter(|v| v.is_finite()));
        }
    }
    let lo = means.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = means.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    // The scale spans the cells without a crash, so that their differences show; a cell with
    // a crash clamps to the bottom (its text says so).
    let range = if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) };
    controllers
        .iter()
        .map(|c| {
            let grid: Vec<Vec<Agg>> =
                cells.iter().map(|cell| missions.iter().map(|m| agg(*c, *cell, *m)).collect()).collect();
            let text = grid
                .iter()
                .map(|row| {
                    row.iter()
                        .map(|a| match a.crashes {
                            0 => format!("{:.1}", a.mean_reward()),
                            n => format!("{:.1} ({n}/{} crashed)", a.mean_reward(), a.flights),
                        })
                        .collect()
                })
                .collect();
            let map = HeatMap {
                title: format!("{title}: {c}, mean reward per cell"),
                xlabel: "mission".into(),
                ylabel: "cell".into(),
                columns: missions.iter().map(|m| m.to_string()).collect(),
                rows: cells.iter().map(|m| m.to_string()).collect(),
                values: grid.iter().map(|row| row.iter().map(Agg::mean_reward).collect()).collect(),
                text,
                range,
                scale: "mean reward".into(),
            };
            (c.to_string(), map)
        })
        .collect()
}

/// Initial tilt bins, deg.
const TILT_BINS: [f64; 7] = [0.0, 30.0, 60.0, 90.0, 120.0, 150.0, 180.0];
/// Initial body-rate magnitude bins, rad/s (the last is open).
const RATE_BINS: [f64; 5] = [0.0, 2.0, 4.0, 6.0, f64::INFINITY];

fn bin_label(lo: f64, hi: f64) -> String {
    if hi.is_finite() {
        format!("{lo:.0}-{hi:.0}")
    } else {
        format!(">= {lo:.0}")
    }
}

fn bin(edges: &[f64], v: f64) -> usize {
    edges.windows(2).position(|w| v < w[1]).unwrap_or(edges.len() - 2)
}

/// The Monte Carlo sweep's maps, one per controller.
pub fn recovery_maps(title: &str, records: &[Record]) -> Vec<(String, HeatMap)> {
    order(records, |r| &r.controller)
        .into_iter()
        .map(|c| {
            let (nr, nt) = (RATE_BINS.len() - 1, TILT_BINS.len() - 1);
            let mut count = vec![vec![(0usize, 0usize); nt]; nr];
            for r in select(records, None, Some(c), None) {
                let (tilt, rate) = initial_tilt_and_rate(r);
                let cell = &mut count[bin(&RATE_BINS, rate)][bin(&TILT_BINS, tilt.to_degrees())];
                cell.0 += usize::from(recovered(r));
                cell.1 += 1;
            }
            let frac = |(k, n): (usize, usize)| if n == 0 { f64::NAN } else { k as f64 / n as f64 };
            let map = HeatMap {
                title: format!("{title}: {c}, recovered fraction"),
                xlabel: "initial tilt (deg)".into(),
                ylabel: "initial |rate| (rad/s)".into(),
                columns: TILT_BINS.windows(2).map(|w| bin_label(w[0], w[1])).collect(),
                rows: RATE_BINS.windows(2).map(|w| bin_label(w[0], w[1])).collect(),
                values: count.iter().map(|row| row.iter().map(|c| frac(*c)).collect()).collect(),
                text: count.iter().map(|row| row.iter().map(|(k, n)| format!("{k}/{n}")).collect()).collect(),
                range: (0.0, 1.0),
                scale: "recovered".into(),
            };
            (c.to_string(), map)
        })
        .collect()
}
