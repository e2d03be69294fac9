//! The one plotting module: line charts drawn with `plotters`, written as SVG or PNG by the
//! file's extension. Flight charts (`flight::plots`) and training curves (`ppo::curve`) both
//! draw through [`write`](fn@write): a [`Chart`] (titles, ranges, size) and a few [`Series`]. Heat maps
//! (the scenario sweeps) draw through [`write_heatmap`].
use plotters::coord::ranged1d::{KeyPointHint, NoDefaultFormatting, Ranged, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::ops::Range;
use std::path::{Path, PathBuf};

mod heatmap;
pub use heatmap::{viridis, write_heatmap, HeatMap};

/// How a series is stroked.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Style {
    /// A solid 2 px line.
    #[default]
    Solid,
    /// A dashed 2 px line (references, setpoints).
    Dashed,
    /// A thin, half-transparent line (noisy data under a cleaner one).
    Faint,
}

/// One series of (x, y) points; non-finite points are skipped.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Series {
    /// Legend label. An empty name gets no legend entry and continues the previous series'
    /// colour (several outlines drawn as one thing).
    pub name: String,
    /// Points.
    pub points: Vec<(f64, f64)>,
    /// Stroke.
    pub style: Style,
    /// Palette index; `None`: the next colour for a named series, the previous one otherwise.
    pub color: Option<usize>,
}

impl Series {
    /// A solid series with an automatic colour.
    pub fn new(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self { name: name.into(), points, style: Style::Solid, color: None }
    }

    /// The same series with stroke `style`.
    #[must_use]
    pub fn style(self, style: Style) -> Self {
        Self { style, ..self }
    }

    /// The same series in palette colour `i`.
    #[must_use]
    pub fn color(self, i: usize) -> Self {
        Self { color: Some(i), ..self }
    }
}

/// What a chart looks like apart from its series.
#[derive(Clone, Debug, PartialEq)]
pub struct Chart {
    /// Caption above the chart.
    pub title: String,
    /// X-axis description.
    pub xlabel: String,
    /// Y-axis description.
    pub ylabel: String,
    /// Keep x and y at the same scale (trajectory plots).
    pub equal: bool,
    /// Fixed x range; `None`: the data's range plus 5 % on each side.
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range; `None`: as for x.
    pub y_range: Option<(f64, f64)>,
    /// Draw a legend (right of the plot, one entry per named series).
    pub legend: bool,
    /// Image size, px.
    pub size: (u32, u32),
}

impl Chart {
    /// An 800 x 480 chart with data ranges and a legend.
    pub fn new(title: impl Into<String>, xlabel: impl Into<String>, ylabel: impl Into<String>) -> Self {
        Self {
            title: title.into(),
            xlabel: xlabel.into(),
            ylabel: ylabel.into(),
            equal: false,
            x_range: None,
            y_range: None,
            legend: true,
            size: (800, 480),
        }
    }
}

/// Why a chart could not be written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The file name ends neither in `.svg` nor in `.png`.
    #[error("plot {0}: unknown image format (use .svg or .png)")]
    Format(PathBuf),
    /// Drawing or writing failed.
    #[error("plot {0}: {1}")]
    Draw(PathBuf, String),
}

/// Matplotlib's tab10 (in this project's order), then the lighter halves of tab20: 20
/// distinct colours, the first 10 the familiar ones.
const PALETTE: [RGBColor; 20] = [
    RGBColor(0x1f, 0x77, 0xb4),
    RGBColor(0xd6, 0x27, 0x28),
    RGBColor(0x2c, 0xa0, 0x2c),
    RGBColor(0xff, 0x7f, 0x0e),
    RGBColor(0x94, 0x67, 0xbd),
    RGBColor(0x7f, 0x7f, 0x7f),
    RGBColor(0x8c, 0x56, 0x4b),
    RGBColor(0xe3, 0x77, 0xc2),
    RGBColor(0xbc, 0xbd, 0x22),
    RGBColor(0x17, 0xbe, 0xcf),
    RGBColor(0xae, 0xc7, 0xe8),
    RGBColor(0xff, 0x98, 0x96),
    RGBColor(0x98, 0xdf, 0x8a),
    RGBColor(0xff, 0xbb, 0x78),
    RGBColor(0xc5, 0xb0, 0xd5),
    RGBColor(0xc7, 0xc7, 0xc7),
    RGBColor(0xc4, 0x9c, 0x94),
    RGBColor(0xf7, 0xb6, 0xd2),
    RGBColor(0xdb, 0xdb, 0x8d),
    RGBColor(0x9e, 0xda, 0xe5),
];

const FONT: &str = "sans-serif";
/// Font sizes; plotters draws a size-s font s / 1.24 px high: a 15 px title, 12 px text.
const TITLE_SIZE: u32 = 19;
const TEXT_SIZE: u32 = 15;

/// Writes `series` as `chart` to `path`, SVG or PNG by its extension.
///
/// # Errors
/// An unknown extension, or a drawing or I/O failure, with the path.
pub fn write(path: &Path, chart: &Chart, series: &[Series]) -> Result<(), PlotError> {
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    let fail = |e: String| PlotError::Draw(path.to_path_buf(), e);
    match ext.as_deref() {
        Some("svg") => {
            let mut svg = String::new();
            draw(SVGBackend::with_string(&mut svg, chart.size).into_drawing_area(), chart, series).map_err(fail)?;
            std::fs::write(path, svg).map_err(|e| fail(e.to_string()))
        }
        Some("png") => draw(BitMapBackend::new(path, chart.size).into_drawing_area(), chart, series).map_err(fail),
        _ => Err(PlotError::Format(path.to_path_buf())),
    }
}

/// A linear axis with its own ticks and a tick formatter with as many decimals as the step.
struct Axis {
    inner: RangedCoordf64,
    ticks: Vec<f64>,
    decimals: usize,
}

impl Axis {
    fn new(lo: f64, hi: f64) -> Self {
        let (ticks, step) = ticks(lo, hi);
        Self { inner: (lo..hi).into(), ticks, decimals: (-step.log10().floor()).max(0.0) as usize }
    }
}

impl Ranged for Axis {
    type FormatOption = NoDefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        self.inner.map(v, limit)
    }

    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            Vec::new()
        } else {
            self.ticks.clone()
        }
    }

    fn range(&self) -> Range<f64> {
        self.inner.range()
    }
}

impl ValueFormatter<f64> for Axis {
    fn format_ext(&self, v: &f64) -> String {
        format_tick(*v, self.decimals)
    }
}

/// A tick label: `decimals` places, never "-0".
fn format_tick(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$}");
    if s.trim_start_matches('-').chars().all(|c| c == '0' || c == '.') {
        s.trim_start_matches('-').to_string()
    } else {
        s
    }
}

/// Round ticks (steps of 1, 2 or 5 times a power of ten, 3 to 10 of them) in `[lo, hi]` and
/// their step.
fn ticks(lo: f64, hi: f64) -> (Vec<f64>, f64) {
    let span = (hi - lo).max(1e-12);
    let raw = span / 5.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0].iter().map(|m| m * mag).find(|s| *s >= raw).unwrap_or(10.0 * mag);
    let (k0, k1) = ((lo / step - 1e-9).ceil() as i64, (hi / step + 1e-9).floor() as i64);
    ((k0..=k1).map(|k| k as f64 * step).collect(), step)
}

/// The data's range of one coordinate plus 5 % on each side; (0, 1) without data.
fn data_range(series: &[Series], coord: impl Fn(&(f64, f64)) -> f64) -> (f64, f64) {
    let (lo, hi) = series
        .iter()
        .flat_map(|s| s.points.iter().filter(|p| p.0.is_finite() && p.1.is_finite()).map(&coord))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let d = ((hi - lo) * 0.05).max(1e-6);
    (lo - d, hi + d)
}

/// Widens one of the ranges so that a data unit is as many pixels on x as on y.
fn equalize(x: (f64, f64), y: (f64, f64), (pw, ph): (u32, u32)) -> ((f64, f64), (f64, f64)) {
    let (pw, ph) = (f64::from(pw.max(1)), f64::from(ph.max(1)));
    let s = ((x.1 - x.0) / pw).max((y.1 - y.0) / ph);
    let (cx, cy) = ((x.0 + x.1) / 2.0, (y.0 + y.1) / 2.0);
    ((cx - s * pw / 2.0, cx + s * pw / 2.0), (cy - s * ph / 2.0, cy + s * ph / 2.0))
}

/// The colour index and stroke of each series.
fn styles(series: &[Series]) -> Vec<(RGBColor, ShapeStyle)> {
    let mut cur = 0usize;
    series
        .iter()
        .enumerate()
        .map(|(k, s)| {
            match s.color {
                Some(i) => cur = i,
                None if k > 0 && !s.name.is_empty() => cur += 1,
                None => {}
            }
            let c = PALETTE[cur % PALETTE.len()];
            let st = match s.style {
                Style::Solid | Style::Dashed => c.stroke_width(2),
                Style::Faint => c.mix(0.45).stroke_width(1),
            };
            (c, st)
        })
        .collect()
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, chart: &Chart, series: &[Series]) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let area = root.titled(&chart.title, (FONT, TITLE_SIZE)).map_err(e)?;
    let styles = styles(series);
    let label = TextStyle::from((FONT, TEXT_SIZE)).pos(Pos::new(HPos::Left, VPos::Center));
    let named: Vec<usize> = (0..series.len()).filter(|&i| chart.legend && !series[i].name.is_empty()).collect();
    let mut legend_w = 0;
    for &i in &named {
        legend_w = legend_w.max(area.estimate_text_size(&series[i].name, &label).map_err(e)?.0 + 56);
    }
    let (plot_area, legend_area) = area.split_horizontally(area.dim_in_pixel().0.saturating_sub(legend_w));

    let mut x = chart.x_range.unwrap_or_else(|| data_range(series, |p| p.0));
    let mut y = chart.y_range.unwrap_or_else(|| data_range(series, |p| p.1));
    let tick_font = TextStyle::from((FONT, TEXT_SIZE));
    let (y_axis, mut label_w) = (Axis::new(y.0, y.1), 0);
    for t in &y_axis.ticks {
        label_w = label_w.max(plot_area.estimate_text_size(&y_axis.format_ext(t), &tick_font).map_err(e)?.0);
    }
    let mut builder = ChartBuilder::on(&plot_area);
    builder.margin(10).margin_right(16).x_label_area_size(46).y_label_area_size(label_w + 38);
    if chart.equal {
        let dims = builder.build_cartesian_2d(Axis::new(x.0, x.1), Axis::new(y.0, y.1)).map_err(e)?;
        (x, y) = equalize(x, y, dims.plotting_area().dim_in_pixel());
    }
    let mut ctx = builder.build_cartesian_2d(Axis::new(x.0, x.1), Axis::new(y.0, y.1)).map_err(e)?;
    ctx.configure_mesh()
        .x_desc(&chart.xlabel)
        .y_desc(&chart.ylabel)
        .label_style(tick_font)
        .axis_desc_style((FONT, TEXT_SIZE))
        .bold_line_style(RGBColor(0xe8, 0xe8, 0xe8))
        .draw()
        .map_err(e)?;
    for (s, &(_, st)) in series.iter().zip(&styles) {
        let pts = s.points.iter().copied().filter(|p| p.0.is_finite() && p.1.is_finite());
        match s.style {
            Style::Dashed => ctx.draw_series(DashedLineSeries::new(pts, 7, 5, st)).map(|_| ()),
            _ => ctx.draw_series(LineSeries::new(pts, st)).map(|_| ()),
        }
        .map_err(e)?;
    }

    for (row, &i) in named.iter().enumerate() {
        let (ly, st) = (20 + 20 * row as i32, styles[i].1);
        let sample = [(6, ly), (34, ly)];
        if series[i].style == Style::Dashed {
            legend_area.draw(&DashedPathElement::new(sample, 7, 5, st)).map_err(e)?;
        } else {
            legend_area.draw(&PathElement::new(sample, st)).map_err(e)?;
        }
        legend_area.draw(&Text::new(series[i].name.as_str(), (40, ly), label.clone())).map_err(e)?;
    }
    root.present().map_err(e)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Arm lengths between 0.1 and 0.2 m: ticks every 0.05, where 3 * 0.05 is
    /// 0.15000000000000002 in f64.
    #[test]
    fn svg_and_png_charts_have_round_tick_labels() {
        let dir = std::env::temp_dir().join(format!("ccdrl-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let t: Vec<f64> = (0..=100).map(|i| f64::from(i) * 0.1).collect();
        let series = [
            Series::new("l1", t.iter().map(|&t| (t, 0.1 + 0.01 * t)).collect()),
            Series::new("l1 setpoint", vec![(0.0, 0.2), (10.0, 0.2)]).style(Style::Dashed),
            Series::new("", vec![(0.0, f64::NAN), (5.0, 0.15)]),
        ];
        let chart = Chart::new("arm lengths", "t (s)", "m");
        let (svg, png) = (dir.join("arms.svg"), dir.join("arms.png"));
        write(&svg, &chart, &series).unwrap();
        write(&png, &chart, &series).unwrap();
        assert!(matches!(write(&dir.join("arms.pdf"), &chart, &series), Err(PlotError::Format(_))));

        let text = std::fs::read_to_string(&svg).unwrap();
        assert!(text.starts_with("<svg") && text.trim_end().ends_with("</svg>"));
        // The contents of the <text> elements, which plotters writes on lines of their own: the
        // captions, the ticks with as many decimals as their step and one entry per named series.
        let mut labels: Vec<&str> = text.split("</text>").filter_map(|t| t.rsplit('>').next()).map(str::trim).collect();
        labels.pop(); // what follows the last </text>
        labels.sort_unstable();
        let mut expected = ["arm lengths", "t (s)", "m", "0.10", "0.15", "0.20", "0", "5", "10", "l1", "l1 setpoint"];
        expected.sort_unstable();
        assert!(labels.contains(&"0.15") && !text.contains("0.15000000000000002"), "{labels:?}");
        assert_eq!(labels, expected);
        let bytes = std::fs::read(&png).unwrap();
        assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n"));
        assert!(bytes.len() > 5_000, "PNG of {} bytes", bytes.len());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn ticks_are_round_steps_with_matching_decimals() {
        assert_eq!(ticks(0.0, 10.0), (vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0], 2.0));
        let a = Axis::new(-0.12, 0.07);
        let labels: Vec<String> = a.ticks.iter().map(|t| a.format_ext(t)).collect();
        assert_eq!(labels, ["-0.10", "-0.05", "0.00", "0.05"]);
        assert_eq!(format_tick(-0.0001, 2), "0.00");
        assert_eq!(Axis::new(0.0, 1200.0).format_ext(&600.0), "600");
    }

    #[test]
    fn unnamed_series_continue_the_previous_colour() {
        let s = [
            Series::new("a", vec![]),
            Series::new("", vec![]),
            Series::new("b", vec![]),
            Series::new("c", vec![]).color(7),
        ];
        let c: Vec<RGBColor> = styles(&s).into_iter().map(|(c, _)| c).collect();
        assert_eq!(c, [PALETTE[0], PALETTE[0], PALETTE[1], PALETTE[7]]);
    }
}
