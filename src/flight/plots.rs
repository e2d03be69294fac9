//! Flight plots, the analogues of the paper's Figs. 4 and 9-12, as SVG: the x-z path with the
//! channel walls, position errors, attitude, motor speeds and arm lengths. One or several
//! flights (named logs) of the same mission per chart.
use super::log::LogRow;
use crate::plot::{line_chart, Series};
use anyhow::{Context, Result};
use ccdrl_sitl::mission::Mission;
use std::path::{Path, PathBuf};

/// A named flight log.
pub type Flight<'a> = (&'a str, &'a [LogRow]);

fn series<'a>(name: &'a str, rows: &[LogRow], f: impl Fn(&LogRow) -> (f64, f64)) -> Series<'a> {
    Series { name, points: rows.iter().map(f).collect(), dashed: false }
}

/// Euclidean position error of a row, m.
pub fn position_error(r: &LogRow) -> f64 {
    (0..3).map(|i| (r.p[i] - r.p_ref[i]).powi(2)).sum::<f64>().sqrt()
}

/// The side view (x-z) of each channel's walls as closed outlines.
fn walls(mission: &Mission) -> Vec<Series<'static>> {
    mission
        .channels
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let (x, z, hl, hh) = (c.center[0], c.center[2], c.length / 2.0, c.height / 2.0);
            Series {
                name: if i == 0 { "channel walls" } else { "" },
                points: vec![(x - hl, z - hh), (x + hl, z - hh), (x + hl, z + hh), (x - hl, z + hh), (x - hl, z - hh)],
                dashed: false,
            }
        })
        .collect()
}

/// Writes the charts for `flights` of `mission` into `out` as `<stem>_<chart>.svg` and returns
/// the files written. Motor-speed charts are one per flight (`<stem>_rotors_<name>.svg`).
///
/// # Errors
/// A file that cannot be written, named.
pub fn write_all(out: &Path, stem: &str, mission: &Mission, flights: &[Flight]) -> Result<Vec<PathBuf>> {
    let mut charts: Vec<(String, String)> = Vec::new();
    let Some(&(_, first)) = flights.first() else { return Ok(Vec::new()) };

    let mut path = vec![Series {
        name: "reference",
        points: first.iter().map(|r| (r.p_ref[0], r.p_ref[2])).collect(),
        dashed: true,
    }];
    path.extend(flights.iter().map(|(n, rows)| series(n, rows, |r| (r.p[0], r.p[2]))));
    path.extend(walls(mission));
    charts.push(("xz".into(), line_chart(&format!("{stem}: path in the x-z plane"), "x (m)", "z (m)", &path, true)));

    let err: Vec<_> = flights.iter().map(|(n, rows)| series(n, rows, |r| (r.t, position_error(r)))).collect();
    charts.push((
        "error".into(),
        line_chart(&format!("{stem}: position error"), "t (s)", "|p - p_ref| (m)", &err, false),
    ));

    for (i, axis) in ["x", "y", "z"].iter().enumerate() {
        let s: Vec<_> = flights.iter().map(|(n, rows)| series(n, rows, |r| (r.t, r.p[i] - r.p_ref[i]))).collect();
        let title = format!("{stem}: {axis} error");
        charts.push((
            format!("error_{axis}"),
            line_chart(&title, "t (s)", &format!("{axis} - {axis}_ref (m)"), &s, false),
        ));
    }

    for (i, angle) in ["roll", "pitch", "yaw"].iter().enumerate() {
        let s: Vec<_> = flights.iter().map(|(n, rows)| series(n, rows, |r| (r.t, r.euler[i].to_degrees()))).collect();
        charts.push((angle.to_string(), line_chart(&format!("{stem}: {angle}"), "t (s)", "deg", &s, false)));
    }

    for (name, rows) in flights {
        let s: Vec<_> = (0..4).map(|i| series(["n1", "n2", "n3", "n4"][i], rows, |r| (r.t, r.rotors[i]))).collect();
        let title = format!("{stem}: motor speed commands, {name}");
        charts.push((format!("rotors_{}", name.replace(':', "")), line_chart(&title, "t (s)", "rad/s", &s, false)));
    }

    let mut arms: Vec<_> = (0..4).map(|i| series(["l1", "l2", "l3", "l4"][i], first, |r| (r.t, r.arms[i]))).collect();
    arms.extend((0..4).map(|i| Series {
        name: ["l1 setpoint", "l2 setpoint", "l3 setpoint", "l4 setpoint"][i],
        points: first.iter().map(|r| (r.t, r.arm_sp[i])).collect(),
        dashed: true,
    }));
    charts.push(("arms".into(), line_chart(&format!("{stem}: arm lengths"), "t (s)", "m", &arms, false)));

    let mut files = Vec::with_capacity(charts.len());
    for (chart, svg) in charts {
        let f = out.join(format!("{stem}_{chart}.svg"));
        std::fs::write(&f, svg).with_context(|| format!("writing {}", f.display()))?;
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
