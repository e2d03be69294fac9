//! The Markdown table of a grid sweep (rows = cells, the controllers side by side, one table
//! per mission) and its per-cell summary for a README. Both are computed from the JSON lines
//! alone, so a run and a merge of its shards give the same tables.
use super::lines::Record;

/// Names in order of first appearance (the lines are in flight-index order, so this is the
/// sweep file's order).
pub fn order<'a>(records: &'a [Record], key: impl Fn(&'a Record) -> &'a str) -> Vec<&'a str> {
    let mut v: Vec<&str> = Vec::new();
    for r in records {
        let k = key(r);
        if !v.contains(&k) {
            v.push(k);
        }
    }
    v
}

/// Aggregates over the flights of one group (seeds of a cell, or more).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Agg {
    pub flights: usize,
    pub crashes: usize,
    pub collisions: usize,
    pub passes: usize,
    /// Flights with an abort or fault STATUSTEXT.
    pub aborts: usize,
    reward_sum: f64,
    reward_min: f64,
}

impl Agg {
    /// The aggregate of `records`.
    pub fn of<'a>(records: impl IntoIterator<Item = &'a Record>) -> Agg {
        let mut a = Agg { reward_min: f64::INFINITY, ..Agg::default() };
        for r in records {
            let reward = r.report.reward.unwrap_or(f64::NAN);
            a.flights += 1;
            a.crashes += usize::from(r.report.crashed);
            a.collisions += r.report.collisions;
            a.passes += r.report.channel_passes;
            a.aborts += usize::from(!r.events.is_empty());
            a.reward_sum += reward;
            a.reward_min = if reward.is_nan() { f64::NAN } else { a.reward_min.min(reward) };
        }
        a
    }

    /// Mean reward (NaN without flights).
    pub fn mean_reward(&self) -> f64 {
        self.reward_sum / self.flights as f64
    }

    /// Smallest reward over the flights.
    pub fn min_reward(&self) -> f64 {
        self.reward_min
    }

    /// Mean channel passes.
    pub fn mean_passes(&self) -> f64 {
        self.passes as f64 / self.flights as f64
    }
}

/// The records of (mission, controller, cell); `None` matches any.
pub fn select<'a>(
    records: &'a [Record],
    mission: Option<&'a str>,
    controller: Option<&'a str>,
    cell: Option<&'a str>,
) -> impl Iterator<Item = &'a Record> + 'a {
    let is = |want: Option<&str>, v: &str| want.is_none_or(|w| w == v);
    records.iter().filter(move |r| is(mission, &r.mission) && is(controller, &r.controller) && is(cell, &r.cell))
}

fn reward_text(a: &Agg) -> String {
    if a.flights > 1 {
        format!("{:.2} ({:.2})", a.mean_reward(), a.min_reward())
    } else {
        format!("{:.2}", a.mean_reward())
    }
}

/// The grid table: a heading per mission, rows = cells, for each controller: crashes/flights,
/// collisions (total), mean channel passes, mean reward (minimum over the seeds), flights with
/// an abort.
pub fn grid_table(title: &str, records: &[Record]) -> String {
    let missions = order(records, |r| &r.mission);
    let controllers = order(records, |r| &r.controller);
    let cells = order(records, |r| &r.cell);
    let mut s = format!("# Scenario sweep `{title}`: {} flights\n\n", records.len());
    s += "Per controller: crashes/flights, collisions (total), mean channel passes, mean reward ";
    s += "(minimum over the seeds when a cell is flown with several), flights the companion aborted ";
    s += "(divergence, fault: its STATUSTEXTs are in the JSON lines).\n";
    for m in &missions {
        s += &format!("\n## Mission `{m}`\n\n| cell | seeds |");
        let mut rule = String::from("|---|---|");
        for c in &controllers {
            s += &format!(" {c} crashed | {c} collisions | {c} passes | {c} reward (min) | {c} aborts |");
            rule += "---|---|---|---|---|";
        }
        s += &format!("\n{rule}\n");
        for cell in &cells {
            let mut runs: Vec<usize> = select(records, Some(m), None, Some(cell)).map(|r| r.run).collect();
            runs.sort_unstable();
            runs.dedup();
            let seeds = runs.len();
            s += &format!("| {cell} | {seeds} |");
            for c in &controllers {
                let a = Agg::of(select(records, Some(m), Some(c), Some(cell)));
                s += &format!(
                    " {}/{} | {} | {:.1} | {} | {} |",
                    a.crashes,
                    a.flights,
                    a.collisions,
                    a.mean_passes(),
                    reward_text(&a),
                    a.aborts
                );
            }
            s += "\n";
        }
    }
    s
}

/// The per-cell summary: one row per cell, per controller over every mission and seed:
/// crashes/flights, collisions, mean reward (worst flight).
pub fn grid_summary(title: &str, records: &[Record]) -> String {
    let missions = order(records, |r| &r.mission);
    let controllers = order(records, |r| &r.controller);
    let cells = order(records, |r| &r.cell);
    let mut s = format!(
        "Scenario sweep `{title}` on {}: per controller over all missions and seeds, crashes/flights, \
         collisions, mean reward (worst flight).\n\n| cell |",
        missions.iter().map(|m| format!("`{m}`")).collect::<Vec<_>>().join(", ")
    );
    for c in &controllers {
        s += &format!(" {c} |");
    }
    s += &format!("\n|---|{}\n", "---|".repeat(controllers.len()));
    for cell in &cells {
        s += &format!("| {cell} |");
        for c in &controllers {
            let a = Agg::of(select(records, None, Some(c), Some(cell)));
            s += &format!(
                " {}/{} crashed, {} coll., {:.1} ({:.1}) |",
                a.crashes,
                a.flights,
                a.collisions,
                a.mean_reward(),
                a.min_reward()
            );
        }
        s += "\n";
    }
    let worst: Vec<String> = controllers
        .iter()
        .map(|c| {
            let by_cell = cells.iter().map(|cell| (cell, Agg::of(select(records, None, Some(c), Some(cell)))));
            match by_cell.min_by(|a, b| a.1.mean_reward().total_cmp(&b.1.mean_reward())) {
                Some((cell, a)) => format!("{c}: `{cell}` ({:.1})", a.mean_reward()),
                None => format!("{c}: -"),
            }
        })
        .collect();
    s += &format!("\nLowest mean reward per controller: {}.\n", worst.join("; "));
    s
}
