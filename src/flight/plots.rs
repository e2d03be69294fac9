//! Flight plots, the analogues of the paper's Figs. 4 and 9-12, as SVG: the x-z path with the
//! channel walls, position errors, attitude, motor speeds and arm lengths. One or several
//! flights (named logs) of the same mission per chart.
use super::log::LogRow;
use crate::plot::{self, Chart, Series, Style};
use ccdrl_sitl::mission::Mission;
use std::path::{Path, PathBuf};

/// A named flight log.
pub type Flight<'a> = (&'a str, &'a [LogRow]);

fn series(name: &str, rows: &[LogRow], f: impl Fn(&LogRow) -> (f64, f64)) -> Series {
    Series::new(name, rows.iter().map(f).collect())
}

/// Euclidean position error of a row, m.
pub fn position_error(r: &LogRow) -> f64 {
    (0..3).map(|i| (r.p[i] - r.p_ref[i]).powi(2)).sum::<f64>().sqrt()
}

/// The side view (x-z) of each channel's walls as closed outlines.
fn walls(mission: &Mission) -> Vec<Series> {
    mission
        .channels
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let (x, z, hl, hh) = (c.center[0], c.center[2], c.length / 2.0, c.height / 2.0);
            Series::new(
                if i == 0 { "channel walls" } else { "" },
                vec![(x - hl, z - hh), (x + hl, z - hh), (x + hl, z + hh), (x - hl, z + hh), (x - hl, z - hh)],
            )
        })
        .collect()
}

/// Writes the charts for `flights` of `mission` into `out` as `<stem>_<chart>.svg` and returns
/// the files written. Motor-speed charts are one per flight (`<stem>_rotors_<name>.svg`).
///
/// # Errors
/// [`plot::PlotError`]: a file that cannot be written, named.
pub fn write_all(
    out: &Path,
    stem: &str,
    mission: &Mission,
    flights: &[Flight],
) -> Result<Vec<PathBuf>, plot::PlotError> {
    let mut charts: Vec<(String, Chart, Vec<Series>)> = Vec::new();
    let Some(&(_, first)) = flights.first() else { return Ok(Vec::new()) };
    let chart = |title: String, xlabel: &str, ylabel: &str| Chart::new(title, xlabel, ylabel);

    let mut path = vec![series("reference", first, |r| (r.p_ref[0], r.p_ref[2])).style(Style::Dashed)];
    path.extend(flights.iter().map(|(n, rows)| series(n, rows, |r| (r.p[0], r.p[2]))));
    path.extend(walls(mission));
    let xz = Chart { equal: true, ..chart(format!("{stem}: path in the x-z plane"), "x (m)", "z (m)") };
    charts.push(("xz".into(), xz, path));

    let err: Vec<_> = flights.iter().map(|(n, rows)| series(n, rows, |r| (r.t, position_error(r)))).collect();
    charts.push(("error".into(), chart(format!("{stem}: position error"), "t (s)", "|p - p_ref| (m)"), err));

    for (i, axis) in ["x", "y", "z"].iter().enumerate() {
        let s: Vec<_> = flights.iter().map(|(n, rows)| series(n, rows, |r| (r.t, r.p[i] - r.p_ref[i]))).collect();
        let c = chart(format!("{stem}: {axis} error"), "t (s)", &format!("{axis} - {axis}_ref (m)"));
        charts.push((format!("error_{axis}"), c, s));
    }

    for (i, angle) in ["roll", "pitch", "yaw"].iter().enumerate() {
        let s: Vec<_> = flights.iter().map(|(n, rows)| series(n, rows, |r| (r.t, r.euler[i].to_degrees()))).collect();
        charts.push((angle.to_string(), chart(format!("{stem}: {angle}"), "t (s)", "deg"), s));
    }

    for (name, rows) in flights {
        let s: Vec<_> = (0..4).map(|i| series(["n1", "n2", "n3", "n4"][i], rows, |r| (r.t, r.rotors[i]))).collect();
        let c = chart(format!("{stem}: motor speed commands, {name}"), "t (s)", "rad/s");
        charts.push((format!("rotors_{}", super::log::file_stem(name)), c, s));
    }

    let mut arms: Vec<_> = (0..4).map(|i| series(["l1", "l2", "l3", "l4"][i], first, |r| (r.t, r.arms[i]))).collect();
    arms.extend((0..4).map(|i| {
        let name = ["l1 setpoint", "l2 setpoint", "l3 setpoint", "l4 setpoint"][i];
        series(name, first, |r| (r.t, r.arm_sp[i])).style(Style::Dashed)
    }));
    charts.push(("arms".into(), chart(format!("{stem}: arm lengths"), "t (s)", "m"), arms));

    let mut files = Vec::with_capacity(charts.len());
    for (name, chart, series) in charts {
        let f = out.join(format!("{stem}_{name}.svg"));
        plot::write(&f, &chart, &series)?;
        files.push(f);
    }
    Ok(files)
}

/// The largest change of any rotor command between consecutive control ticks whose later tick
/// is at `t >= t_from`, rad/s: how hard the controller switches (the weight-switching measure
/// of issue 4). `t_from = 0` covers the whole flight, including the take-off transient.
pub fn max_command_step(rows: &[LogRow], t_from: f64) -> f64 {
    rows.windows(2)
        .filter(|w| w[1].t >= t_from)
        .flat_map(|w| (0..4).map(move |i| (w[1].rotors[i] - w[0].rotors[i]).abs()))
        .fold(0.0, f64::max)
}

/// Start of the "after take-off" window of the command-step measure, s: the first ticks pull
/// the vehicle from rest onto the reference and dominate the whole-flight maximum.
pub const AFTER_TAKEOFF: f64 = 2.0;
