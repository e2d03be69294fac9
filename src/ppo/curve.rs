//! The reward curve of a training run (the paper's Fig. 5): a CSV and a PNG plot (drawn by
//! [`crate::plot`]).

use crate::plot::{self, Chart, Series, Style};
use std::io::Write;
use std::path::Path;

/// One row of the curve, written at every deterministic evaluation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CurvePoint {
    /// Env steps trained.
    pub steps: u64,
    /// Wall time since the run started, s.
    pub wall_s: f64,
    /// Mean undiscounted return of the last 20 training episodes (stochastic policy).
    pub mean_return: f64,
    /// Deterministic nominal reward.
    pub eval_nominal: f64,
    /// Actor learning rate.
    pub lr: f64,
    /// Mean policy entropy.
    pub entropy: f64,
    /// Approximate KL of the last update.
    pub approx_kl: f64,
    /// Clip fraction of the last update.
    pub clip_frac: f64,
    /// Critic loss of the last update.
    pub value_loss: f64,
}

const HEADER: &str = "steps,wall_s,mean_return,eval_nominal,lr,entropy,approx_kl,clip_frac,value_loss";

/// Writes the CSV.
///
/// # Errors
/// I/O errors.
pub fn write_csv(path: &Path, pts: &[CurvePoint]) -> std::io::Result<()> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(f, "{HEADER}")?;
    for p in pts {
        writeln!(
            f,
            "{},{:.2},{:.4},{:.4},{:.3e},{:.4},{:.5},{:.4},{:.5}",
            p.steps, p.wall_s, p.mean_return, p.eval_nominal, p.lr, p.entropy, p.approx_kl, p.clip_frac, p.value_loss
        )?;
    }
    Ok(())
}

/// Reads a CSV written by [`write_csv`] (for `--resume`); unparsable rows are skipped.
pub fn read_csv(path: &Path) -> Vec<CurvePoint> {
    let Ok(text) = std::fs::read_to_string(path) else {
        return Vec::new();
    };
    text.lines()
        .skip(1)
        .filter_map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().ok()).collect::<Option<_>>()?;
            (v.len() == 9).then(|| CurvePoint {
                steps: v[0] as u64,
                wall_s: v[1],
                mean_return: v[2],
                eval_nominal: v[3],
                lr: v[4],
                entropy: v[5],
                approx_kl: v[6],
                clip_frac: v[7],
                value_loss: v[8],
            })
        })
        .collect()
}

/// Plots training return (faint) and deterministic reward against steps, one colour per run,
/// with a legend for up to 4 runs. The image format follows `path`'s extension (PNG or SVG).
///
/// # Errors
/// A message if drawing fails.
pub fn plot_png(path: &Path, title: &str, runs: &[(String, &[CurvePoint])]) -> Result<(), String> {
    let x_max = runs.iter().flat_map(|(_, p)| p.iter().map(|q| q.steps as f64 / 1e6)).fold(0.1, f64::max);
    let chart = Chart {
        x_range: Some((0.0, x_max)),
        y_range: Some((-200.0, 200.0)),
        legend: runs.len() <= 4,
        size: (900, 560),
        ..Chart::new(title, "training steps (millions)", "episode reward")
    };
    let curve = |pts: &[CurvePoint], f: fn(&CurvePoint) -> f64| -> Vec<(f64, f64)> {
        pts.iter().map(|p| (p.steps as f64 / 1e6, f(p).clamp(-200.0, 200.0))).collect()
    };
    let series: Vec<Series> = runs
        .iter()
        .enumerate()
        .flat_map(|(i, (name, pts))| {
            [
                Series::new(format!("{name} training (stochastic)"), curve(pts, |p| p.mean_return))
                    .style(Style::Faint)
                    .color(i),
                Series::new(format!("{name} deterministic nominal"), curve(pts, |p| p.eval_nominal)).color(i),
            ]
        })
        .collect();
    plot::write(path, &chart, &series).map_err(|e| e.to_string())
}
