//! The reward curve of a training run (the paper's Fig. 5): a CSV and a PNG plot.

use plotters::prelude::*;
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

/// Plots training return and deterministic reward against steps (one or more runs).
///
/// # Errors
/// A message if drawing fails.
pub fn plot_png(path: &Path, title: &str, runs: &[(String, &[CurvePoint])]) -> Result<(), String> {
    let err = |e: &dyn std::fmt::Display| format!("plot {}: {e}", path.display());
    let root = BitMapBackend::new(path, (900, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let x_max = runs.iter().flat_map(|(_, p)| p.iter().map(|q| q.steps as f64 / 1e6)).fold(0.1, f64::max);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d(0.0..x_max, -200.0..200.0)
        .map_err(|e| err(&e))?;
    chart.configure_mesh().x_desc("training steps (millions)").y_desc("episode reward").draw().map_err(|e| err(&e))?;
    for (i, (name, pts)) in runs.iter().enumerate() {
        let c = Palette99::pick(i).to_rgba();
        let tr: Vec<(f64, f64)> =
            pts.iter().map(|p| (p.steps as f64 / 1e6, p.mean_return.clamp(-200.0, 200.0))).collect();
        let ev: Vec<(f64, f64)> =
            pts.iter().map(|p| (p.steps as f64 / 1e6, p.eval_nominal.clamp(-200.0, 200.0))).collect();
        chart
            .draw_series(LineSeries::new(tr, c.mix(0.45)))
            .map_err(|e| err(&e))?
            .label(format!("{name} training (stochastic)"))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.mix(0.45)));
        chart
            .draw_series(LineSeries::new(ev, c.stroke_width(2)))
            .map_err(|e| err(&e))?
            .label(format!("{name} deterministic nominal"))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
    }
    if runs.len() <= 4 {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|e| err(&e))?;
    }
    root.present().map_err(|e| err(&e))
}
