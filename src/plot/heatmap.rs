//! Heat maps: a grid of labelled rows and columns, each cell filled by its value on a viridis
//! scale with an optional text, and a colour bar. SVG or PNG by the file's extension, as
//! [`super::write`].
use super::{PlotError, FONT, TEXT_SIZE, TITLE_SIZE};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

/// A heat map: `values[row][column]`, NaN for a cell without data.
#[derive(Clone, Debug, PartialEq)]
pub struct HeatMap {
    /// Caption above the map.
    pub title: String,
    /// Caption under the column labels.
    pub xlabel: String,
    /// Caption above the row labels.
    pub ylabel: String,
    /// Column labels, left to right.
    pub columns: Vec<String>,
    /// Row labels, top to bottom.
    pub rows: Vec<String>,
    /// One value per row and column.
    pub values: Vec<Vec<f64>>,
    /// Text written in each cell (empty: none); same shape as `values` or empty.
    pub text: Vec<Vec<String>>,
    /// Values mapped to the ends of the colour scale (clamped beyond).
    pub range: (f64, f64),
    /// Caption of the colour bar.
    pub scale: String,
}

/// Viridis at 9 stops.
const VIRIDIS: [(u8, u8, u8); 9] = [
    (68, 1, 84),
    (71, 45, 123),
    (59, 82, 139),
    (44, 114, 142),
    (33, 145, 140),
    (39, 173, 129),
    (92, 200, 99),
    (170, 220, 50),
    (253, 231, 37),
];

/// The colour of `t` in [0, 1] on the viridis scale.
pub fn viridis(t: f64) -> RGBColor {
    let x = t.clamp(0.0, 1.0) * (VIRIDIS.len() - 1) as f64;
    let (k, f) = ((x.floor() as usize).min(VIRIDIS.len() - 2), x - x.floor().min((VIRIDIS.len() - 2) as f64));
    let (a, b) = (VIRIDIS[k], VIRIDIS[k + 1]);
    let mix = |a: u8, b: u8| (f64::from(a) + (f64::from(b) - f64::from(a)) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Writes `map` to `path`, SVG or PNG by its extension.
///
/// # Errors
/// An unknown extension, or a drawing or I/O failure, with the path.
pub fn write_heatmap(path: &Path, map: &HeatMap) -> Result<(), PlotError> {
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    let fail = |e: String| PlotError::Draw(path.to_path_buf(), e);
    let size = layout(map).size;
    match ext.as_deref() {
        Some("svg") => {
            let mut svg = String::new();
            draw(SVGBackend::with_string(&mut svg, size).into_drawing_area(), map).map_err(fail)?;
            std::fs::write(path, svg).map_err(|e| fail(e.to_string()))
        }
        Some("png") => draw(BitMapBackend::new(path, size).into_drawing_area(), map).map_err(fail),
        _ => Err(PlotError::Format(path.to_path_buf())),
    }
}

/// Pixel layout: left label column, cell size, image size.
struct Layout {
    left: i32,
    top: i32,
    cell: (i32, i32),
    size: (u32, u32),
}

/// A rough text width (plotters' estimate needs a backend; this is for the layout only).
fn text_w(s: &str) -> i32 {
    (s.chars().count() as i32 * TEXT_SIZE as i32 * 55) / 100
}

fn layout(map: &HeatMap) -> Layout {
    let widest = |v: &mut dyn Iterator<Item = &String>| v.map(|s| text_w(s)).max().unwrap_or(0);
    let left = 24 + widest(&mut map.rows.iter().chain(std::iter::once(&map.ylabel)));
    let cw = 16 + widest(&mut map.columns.iter().chain(map.text.iter().flatten())).max(48);
    let (top, ch) = (64, 30);
    let w = left + cw * map.columns.len() as i32 + 110;
    let h = top + ch * map.rows.len() as i32 + 64;
    let tw = text_w(&map.title) * TITLE_SIZE as i32 / TEXT_SIZE as i32 + 40;
    Layout { left, top, cell: (cw, ch), size: (w.max(tw).max(320) as u32, h.max(200) as u32) }
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, map: &HeatMap) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let l = layout(map);
    root.fill(&WHITE).map_err(e)?;
    let style = |h, v| TextStyle::from((FONT, TEXT_SIZE)).pos(Pos::new(h, v));
    let title = TextStyle::from((FONT, TITLE_SIZE)).pos(Pos::new(HPos::Left, VPos::Top));
    root.draw(&Text::new(map.title.as_str(), (16, 10), title)).map_err(e)?;
    root.draw(&Text::new(map.ylabel.as_str(), (12, l.top - 10), style(HPos::Left, VPos::Bottom))).map_err(e)?;
    let (lo, hi) = map.range;
    let span = if hi > lo { hi - lo } else { 1.0 };
    let (cw, ch) = l.cell;
    for (i, row) in map.rows.iter().enumerate() {
        let y = l.top + ch * i as i32;
        root.draw(&Text::new(row.as_str(), (l.left - 10, y + ch / 2), style(HPos::Right, VPos::Center))).map_err(e)?;
        for j in 0..map.columns.len() {
            let x = l.left + cw * j as i32;
            let v = map.values.get(i).and_then(|r| r.get(j)).copied().unwrap_or(f64::NAN);
            let fill = if v.is_finite() { viridis((v - lo) / span) } else { RGBColor(0xee, 0xee, 0xee) };
            root.draw(&Rectangle::new([(x, y), (x + cw - 1, y + ch - 1)], fill.filled())).map_err(e)?;
            let text = map.text.get(i).and_then(|r| r.get(j)).map_or("", String::as_str);
            let lum = 0.299 * f64::from(fill.0) + 0.587 * f64::from(fill.1) + 0.114 * f64::from(fill.2);
            let ink = if lum > 140.0 { BLACK } else { WHITE };
            let st = style(HPos::Center, VPos::Center).color(&ink);
            root.draw(&Text::new(text, (x + cw / 2, y + ch / 2), st)).map_err(e)?;
        }
    }
    let bottom = l.top + ch * map.rows.len() as i32;
    for (j, c) in map.columns.iter().enumerate() {
        let x = l.left + cw * j as i32 + cw / 2;
        root.draw(&Text::new(c.as_str(), (x, bottom + 8), style(HPos::Center, VPos::Top))).map_err(e)?;
    }
    let mid = l.left + cw * map.columns.len() as i32 / 2;
    root.draw(&Text::new(map.xlabel.as_str(), (mid, bottom + 34), style(HPos::Center, VPos::Top))).map_err(e)?;
    // The colour bar: 100 bands from hi (top) to lo, with three ticks.
    let (bx, bh) = (l.left + cw * map.columns.len() as i32 + 24, (ch * map.rows.len() as i32).max(90));
    for k in 0..100 {
        let (y0, y1) = (l.top + bh * k / 100, l.top + bh * (k + 1) / 100);
        let c = viridis(1.0 - f64::from(k) / 99.0);
        root.draw(&Rectangle::new([(bx, y0), (bx + 16, y1)], c.filled())).map_err(e)?;
    }
    for (k, v) in [(0, hi), (1, (lo + hi) / 2.0), (2, lo)] {
        let y = l.top + bh * k / 2;
        let t = format!("{v:.prec$}", prec = if span >= 10.0 { 0 } else { 2 });
        root.draw(&Text::new(t, (bx + 22, y), style(HPos::Left, VPos::Center))).map_err(e)?;
    }
    let cap = style(HPos::Left, VPos::Bottom);
    root.draw(&Text::new(map.scale.as_str(), (bx - 8, l.top - 10), cap)).map_err(e)?;
    root.present().map_err(e)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heat_maps_write_svg_and_png_with_their_labels() {
        let dir = std::env::temp_dir().join(format!("ccdrl-heatmap-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let map = HeatMap {
            title: "sweep: pid".into(),
            xlabel: "mission".into(),
            ylabel: "cell".into(),
            columns: vec!["paper_asym".into(), "morph_sweep".into()],
            rows: vec!["nominal".into(), "mass +10%".into()],
            values: vec![vec![182.0, 181.0], vec![f64::NAN, -150.0]],
            text: vec![vec!["182.0".into(), "181.0".into()], vec![String::new(), "-150.0 (1/1 crashed)".into()]],
            range: (170.0, 182.0),
            scale: "mean reward".into(),
        };
        let (svg, png) = (dir.join("h.svg"), dir.join("h.png"));
        write_heatmap(&svg, &map).unwrap();
        write_heatmap(&png, &map).unwrap();
        assert!(matches!(write_heatmap(&dir.join("h.pdf"), &map), Err(PlotError::Format(_))));
        let text = std::fs::read_to_string(&svg).unwrap();
        for label in ["sweep: pid", "paper_asym", "mass +10%", "-150.0 (1/1 crashed)", "mean reward", "182", "170"] {
            assert!(text.contains(label), "{label} missing");
        }
        assert!(std::fs::read(&png).unwrap().starts_with(b"\x89PNG\r\n\x1a\n"));
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(1.0), RGBColor(253, 231, 37));
        assert_eq!(viridis(-3.0), viridis(0.0));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
