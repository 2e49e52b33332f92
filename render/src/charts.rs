//! Charts with plotters: residuals, states against references, fault signature tables.
//!
//! Every chart function returns an [`Image`]; write it with [`Image::write_png`] (temporary
//! name + rename). Text is drawn with the shipped DejaVu Sans (no system fonts needed).

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::Color as _;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::chart_backend::ChartBackend;
use crate::color::Color;
use crate::error::{RenderError, Result};
use crate::image::Image;

/// How a series is stroked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SeriesStyle {
    /// Continuous line.
    Solid,
    /// Dashed line (e.g. the reference).
    Dashed,
    /// Dotted line.
    Dotted,
}

/// One named series of values sampled at the chart's time axis.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend name.
    pub name: String,
    /// One value per time sample; non-finite values are skipped.
    pub values: Vec<f64>,
    /// Line colour.
    pub color: Color,
    /// Stroke style.
    pub style: SeriesStyle,
    /// Stroke width (px) (default 2).
    pub width: u32,
}

impl Series {
    /// A solid 2 px series.
    pub fn new(name: impl Into<String>, values: Vec<f64>, color: Color) -> Self {
        Self {
            name: name.into(),
            values,
            color,
            style: SeriesStyle::Solid,
            width: 2,
        }
    }

    /// This series with another style.
    pub fn with_style(mut self, style: SeriesStyle) -> Self {
        self.style = style;
        self
    }

    /// The reference look: black, dashed.
    pub fn reference(name: impl Into<String>, values: Vec<f64>) -> Self {
        Self::new(name, values, Color::srgb(30, 30, 30)).with_style(SeriesStyle::Dashed)
    }
}

/// One panel of a [`StateChart`].
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// Panel title (e.g. "x position").
    pub title: String,
    /// Y axis label with unit (e.g. "x (m)").
    pub y_label: String,
    /// Series drawn in this panel, in order (later on top).
    pub series: Vec<Series>,
}

/// Normalised residuals, one panel per residual, with the ±threshold band shaded.
#[derive(Debug, Clone, PartialEq)]
pub struct ResidualChart<'a> {
    /// Figure title.
    pub title: String,
    /// Time samples (s).
    pub time: &'a [f64],
    /// Time axis label (default "t (s)").
    pub time_label: String,
    /// One residual per panel (its `name` is the panel title, e.g. "r1x_alpha").
    pub residuals: Vec<Series>,
    /// Threshold of the normalised residuals (default 1).
    pub threshold: f64,
    /// Time of the fault onset (s), drawn as a dashed orange line.
    pub fault_onset: Option<f64>,
    /// Time of the detection (s), drawn as a solid red line.
    pub detection: Option<f64>,
}

impl<'a> ResidualChart<'a> {
    /// A chart of `residuals` over `time` with threshold 1 and no event lines.
    pub fn new(title: impl Into<String>, time: &'a [f64], residuals: Vec<Series>) -> Self {
        Self {
            title: title.into(),
            time,
            time_label: "t [s]".into(),
            residuals,
            threshold: 1.0,
            fault_onset: None,
            detection: None,
        }
    }
}

/// States against references, one panel per state.
#[derive(Debug, Clone, PartialEq)]
pub struct StateChart<'a> {
    /// Figure title.
    pub title: String,
    /// Time samples (s).
    pub time: &'a [f64],
    /// Time axis label (default "t (s)").
    pub time_label: String,
    /// Panels top to bottom.
    pub panels: Vec<Panel>,
    /// Optional event lines as in [`ResidualChart`].
    pub fault_onset: Option<f64>,
    /// Optional detection time (s).
    pub detection: Option<f64>,
}

impl<'a> StateChart<'a> {
    /// A chart of `panels` over `time`.
    pub fn new(title: impl Into<String>, time: &'a [f64], panels: Vec<Panel>) -> Self {
        Self {
            title: title.into(),
            time,
            time_label: "t [s]".into(),
            panels,
            fault_onset: None,
            detection: None,
        }
    }
}

/// One cell of a fault signature table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Signature {
    /// The residual does not react to the fault ("0").
    Zero,
    /// The residual reacts to the fault ("1").
    One,
    /// Undetermined / don't care ("·").
    Undetermined,
}

/// A fault signature matrix: rows = faults, columns = residuals.
#[derive(Debug, Clone, PartialEq)]
pub struct SignatureTable {
    /// Figure title.
    pub title: String,
    /// Row names (faults).
    pub faults: Vec<String>,
    /// Column names (residuals).
    pub residuals: Vec<String>,
    /// `cells[fault][residual]`.
    pub cells: Vec<Vec<Signature>>,
    /// Optional second matrix of peak normalised residuals, same shape as `cells`; drawn
    /// to the right, cells ≥ 1 (above threshold) in orange.
    pub peaks: Option<Vec<Vec<f64>>>,
}

fn rgb(c: Color) -> RGBColor {
    let [r, g, b, _] = c.to_srgba8();
    RGBColor(r, g, b)
}

fn chart_err<E: std::fmt::Display>(e: E) -> RenderError {
    RenderError::Chart(e.to_string())
}

/// Draws with plotters into an RGB buffer of `size` and returns it as an [`Image`].
fn draw_image(
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<ChartBackend<'_>, Shift>) -> Result<()>,
) -> Result<Image> {
    let (w, h) = size;
    if w < 64 || h < 64 {
        return Err(RenderError::InvalidInput(format!(
            "chart size {w}×{h} is too small (min 64×64)"
        )));
    }
    let mut rgb = vec![255u8; w as usize * h as usize * 3];
    {
        let root = ChartBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(chart_err)?;
        draw(&root)?;
        root.present().map_err(chart_err)?;
    }
    let mut rgba = Vec::with_capacity(w as usize * h as usize * 4);
    for p in rgb.chunks_exact(3) {
        rgba.extend_from_slice(&[p[0], p[1], p[2], 255]);
    }
    Ok(Image {
        width: w,
        height: h,
        rgba,
    })
}

fn check_len(time: &[f64], s: &Series) -> Result<()> {
    if s.values.len() != time.len() {
        return Err(RenderError::InvalidInput(format!(
            "series {:?} has {} values but the time axis has {}",
            s.name,
            s.values.len(),
            time.len()
        )));
    }
    Ok(())
}

fn time_range(time: &[f64]) -> Result<(f64, f64)> {
    let mut it = time.iter().copied().filter(|t| t.is_finite());
    let first = it
        .next()
        .ok_or_else(|| RenderError::InvalidInput("empty time axis".into()))?;
    let (lo, hi) = it.fold((first, first), |(l, h), t| (l.min(t), h.max(t)));
    Ok(if hi > lo { (lo, hi) } else { (lo, lo + 1.0) })
}

fn value_range<'s>(series: impl Iterator<Item = &'s Series>) -> (f64, f64) {
    let (lo, hi) = series
        .flat_map(|s| s.values.iter().copied())
        .filter(|v| v.is_finite())
        .fold((f64::MAX, f64::MIN), |(l, h), v| (l.min(v), h.max(v)));
    if lo > hi {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.08).max(1e-9);
    let pad = if hi - lo < 1e-9 {
        lo.abs().max(1.0) * 0.1
    } else {
        pad
    };
    (lo - pad, hi + pad)
}

const ONSET: RGBColor = RGBColor(255, 127, 14);
const DETECT: RGBColor = RGBColor(200, 20, 30);

type Chart2d<'a, 'b> = ChartContext<
    'a,
    ChartBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

fn draw_series(chart: &mut Chart2d<'_, '_>, time: &[f64], s: &Series, legend: bool) -> Result<()> {
    let color = rgb(s.color);
    let style = ShapeStyle::from(color).stroke_width(s.width.max(1));
    let pts: Vec<(f64, f64)> = time
        .iter()
        .zip(&s.values)
        .filter(|(t, v)| t.is_finite() && v.is_finite())
        .map(|(t, v)| (*t, *v))
        .collect();
    let w = s.width.max(1);
    let anno = match s.style {
        SeriesStyle::Solid => chart.draw_series(LineSeries::new(pts, style)),
        SeriesStyle::Dashed => chart.draw_series(DashedLineSeries::new(pts, 10, 6, style)),
        SeriesStyle::Dotted => chart.draw_series(DashedLineSeries::new(pts, 2, 4, style)),
    }
    .map_err(chart_err)?;
    if legend {
        let dashed = s.style != SeriesStyle::Solid;
        anno.label(s.name.clone()).legend(move |(x, y)| {
            let st = ShapeStyle::from(color).stroke_width(w);
            if dashed {
                PathElement::new(vec![(x, y), (x + 8, y)], st)
            } else {
                PathElement::new(vec![(x, y), (x + 22, y)], st)
            }
        });
    }
    Ok(())
}

fn draw_events(
    chart: &mut Chart2d<'_, '_>,
    (y0, y1): (f64, f64),
    onset: Option<f64>,
    detection: Option<f64>,
    legend: bool,
) -> Result<()> {
    for (t, color, name, dashed) in [
        (onset, ONSET, "fault onset", true),
        (detection, DETECT, "detection", false),
    ] {
        let Some(t) = t.filter(|t| t.is_finite()) else {
            continue;
        };
        let style = ShapeStyle::from(color).stroke_width(2);
        let anno = if dashed {
            chart.draw_series(DashedLineSeries::new(vec![(t, y0), (t, y1)], 8, 5, style))
        } else {
            chart.draw_series(LineSeries::new(vec![(t, y0), (t, y1)], style))
        }
        .map_err(chart_err)?;
        if legend {
            anno.label(name).legend(move |(x, y)| {
                PathElement::new(vec![(x + 11, y - 7), (x + 11, y + 7)], style)
            });
        }
    }
    Ok(())
}

fn legend<'a, 'b: 'a>(chart: &mut Chart2d<'a, 'b>) -> Result<()> {
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(160, 160, 160))
        .label_font(("sans-serif", 15))
        .draw()
        .map_err(chart_err)
}

/// Draws normalised residuals, one panel per residual, sharing the time axis, with the
/// ±threshold band shaded and optional fault-onset / detection lines.
pub fn residual_chart(c: &ResidualChart<'_>, size: (u32, u32)) -> Result<Image> {
    for s in &c.residuals {
        check_len(c.time, s)?;
    }
    if c.residuals.is_empty() {
        return Err(RenderError::InvalidInput("no residuals to draw".into()));
    }
    let (t0, t1) = time_range(c.time)?;
    let thr = if c.threshold.is_finite() && c.threshold > 0.0 {
        c.threshold
    } else {
        1.0
    };
    draw_image(size, |root| {
        let root = root
            .titled(&c.title, ("sans-serif", 22))
            .map_err(chart_err)?;
        let panels = root.split_evenly((c.residuals.len(), 1));
        let n = panels.len();
        for (i, (area, s)) in panels.iter().zip(&c.residuals).enumerate() {
            let last = i + 1 == n;
            let (lo, hi) = value_range(std::iter::once(s));
            let m = lo.abs().max(hi.abs()).max(1.6 * thr);
            let (y0, y1) = (-m, m);
            let mut chart = ChartBuilder::on(area)
                .margin(8)
                .margin_right(16)
                .x_label_area_size(if last { 42 } else { 22 })
                .y_label_area_size(62)
                .build_cartesian_2d(t0..t1, y0..y1)
                .map_err(chart_err)?;
            let mut mesh = chart.configure_mesh();
            mesh.light_line_style(RGBColor(236, 236, 236))
                .bold_line_style(RGBColor(215, 215, 215))
                .y_desc(&s.name)
                .label_style(("sans-serif", 14))
                .axis_desc_style(("sans-serif", 16))
                .y_labels(5);
            if last {
                mesh.x_desc(&c.time_label);
            }
            mesh.draw().map_err(chart_err)?;
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(t0, -thr), (t1, thr)],
                    RGBColor(44, 160, 44).mix(0.13).filled(),
                )))
                .map_err(chart_err)?
                .label(format!("|r| ≤ {thr}"))
                .legend(|(x, y)| {
                    Rectangle::new(
                        [(x, y - 6), (x + 22, y + 6)],
                        RGBColor(44, 160, 44).mix(0.3).filled(),
                    )
                });
            for yv in [-thr, thr] {
                chart
                    .draw_series(DashedLineSeries::new(
                        vec![(t0, yv), (t1, yv)],
                        6,
                        4,
                        ShapeStyle::from(RGBColor(44, 140, 44)).stroke_width(1),
                    ))
                    .map_err(chart_err)?;
            }
            draw_events(&mut chart, (y0, y1), c.fault_onset, c.detection, i == 0)?;
            draw_series(&mut chart, c.time, s, true)?;
            legend(&mut chart)?;
        }
        Ok(())
    })
}

/// Draws states against references: one panel per [`Panel`], several series each.
pub fn state_chart(c: &StateChart<'_>, size: (u32, u32)) -> Result<Image> {
    for p in &c.panels {
        for s in &p.series {
            check_len(c.time, s)?;
        }
    }
    if c.panels.is_empty() {
        return Err(RenderError::InvalidInput("no panels to draw".into()));
    }
    let (t0, t1) = time_range(c.time)?;
    draw_image(size, |root| {
        let root = root
            .titled(&c.title, ("sans-serif", 22))
            .map_err(chart_err)?;
        let panels = root.split_evenly((c.panels.len(), 1));
        let n = panels.len();
        for (i, (area, p)) in panels.iter().zip(&c.panels).enumerate() {
            let last = i + 1 == n;
            let (y0, y1) = value_range(p.series.iter());
            let mut chart = ChartBuilder::on(area)
                .margin(8)
                .margin_right(16)
                .caption(&p.title, ("sans-serif", 16))
                .x_label_area_size(if last { 42 } else { 22 })
                .y_label_area_size(62)
                .build_cartesian_2d(t0..t1, y0..y1)
                .map_err(chart_err)?;
            let mut mesh = chart.configure_mesh();
            mesh.light_line_style(RGBColor(236, 236, 236))
                .bold_line_style(RGBColor(215, 215, 215))
                .y_desc(&p.y_label)
                .label_style(("sans-serif", 14))
                .axis_desc_style(("sans-serif", 16))
                .y_labels(5);
            if last {
                mesh.x_desc(&c.time_label);
            }
            mesh.draw().map_err(chart_err)?;
            draw_events(&mut chart, (y0, y1), c.fault_onset, c.detection, i == 0)?;
            for s in &p.series {
                draw_series(&mut chart, c.time, s, true)?;
            }
            legend(&mut chart)?;
        }
        Ok(())
    })
}

/// A drawn table cell: text, background, text colour.
type Cell = (String, RGBColor, RGBColor);

/// Draws a fault signature table (and optionally the peak matrix beside it).
pub fn signature_table(t: &SignatureTable, size: (u32, u32)) -> Result<Image> {
    let (nr, nc) = (t.faults.len(), t.residuals.len());
    if nr == 0 || nc == 0 {
        return Err(RenderError::InvalidInput("empty signature table".into()));
    }
    let shape_ok =
        |m: usize, rows: &[Vec<_>]| rows.len() == nr && rows.iter().all(|r| r.len() == m);
    if !shape_ok(nc, &t.cells) {
        return Err(RenderError::InvalidInput(format!(
            "signature cells must be {nr}×{nc} (faults × residuals)"
        )));
    }
    if let Some(p) = &t.peaks
        && !(p.len() == nr && p.iter().all(|r| r.len() == nc))
    {
        return Err(RenderError::InvalidInput(format!(
            "peak matrix must be {nr}×{nc} (faults × residuals)"
        )));
    }
    draw_image(size, |root| {
        let root = root
            .titled(&t.title, ("sans-serif", 22))
            .map_err(chart_err)?;
        let areas = if t.peaks.is_some() {
            root.split_evenly((1, 2))
        } else {
            vec![root]
        };
        let mut matrices: Vec<(&str, Vec<Vec<Cell>>)> = Vec::new();
        let sig = t
            .cells
            .iter()
            .map(|row| {
                row.iter()
                    .map(|c| match c {
                        Signature::One => ("1".to_string(), RGBColor(214, 39, 40), WHITE),
                        Signature::Zero => (
                            "0".to_string(),
                            RGBColor(214, 234, 214),
                            RGBColor(30, 30, 30),
                        ),
                        Signature::Undetermined => (
                            "·".to_string(),
                            RGBColor(236, 236, 240),
                            RGBColor(110, 110, 110),
                        ),
                    })
                    .collect()
            })
            .collect();
        matrices.push(("signature", sig));
        if let Some(p) = &t.peaks {
            let vals = p
                .iter()
                .map(|row| {
                    row.iter()
                        .map(|v| {
                            let txt = if v.is_finite() {
                                format!("{v:.2}")
                            } else {
                                "–".into()
                            };
                            let a = if v.is_finite() {
                                (v.abs() / 2.0).clamp(0.0, 1.0)
                            } else {
                                0.0
                            };
                            let over = v.is_finite() && v.abs() >= 1.0;
                            let base = if over {
                                (255.0, 127.0, 14.0)
                            } else {
                                (31.0, 119.0, 180.0)
                            };
                            let mix = |c: f64| (255.0 + (c - 255.0) * (0.15 + 0.75 * a)) as u8;
                            let bg = RGBColor(mix(base.0), mix(base.1), mix(base.2));
                            let fg = if a > 0.6 { WHITE } else { RGBColor(30, 30, 30) };
                            (txt, bg, fg)
                        })
                        .collect()
                })
                .collect();
            matrices.push(("peak |r| (threshold 1)", vals));
        }
        for (area, (label, cells)) in areas.iter().zip(&matrices) {
            draw_matrix(area, label, &t.residuals, &t.faults, cells)?;
        }
        Ok(())
    })
}

/// Draws one labelled matrix into `area`: `label` above, `cols` as column heads, `rows` as row
/// heads, `cells[row][col]` as (text, background, foreground).
fn draw_matrix(
    area: &DrawingArea<ChartBackend<'_>, Shift>,
    label: &str,
    cols: &[String],
    rows: &[String],
    cells: &[Vec<Cell>],
) -> Result<()> {
    let (nr, nc) = (rows.len().max(1), cols.len().max(1));
    let (w, h) = area.dim_in_pixel();
    let (w, h) = (w as i32, h as i32);
    let left = (w / 4).clamp(60, 200);
    let top = 64;
    let cw = ((w - left - 16) / nc as i32).max(8);
    let ch = ((h - top - 16) / nr as i32).clamp(8, 90);
    let font = (ch.min(cw) / 2).clamp(10, 26);
    area.draw(&Text::new(
        label.to_string(),
        (left, 8),
        ("sans-serif", 18).into_font().color(&BLACK),
    ))
    .map_err(chart_err)?;
    let center = Pos::new(HPos::Center, VPos::Center);
    for (j, name) in cols.iter().enumerate() {
        let x = left + j as i32 * cw + cw / 2;
        area.draw(&Text::new(
            name.clone(),
            (x, top - 16),
            ("sans-serif", 15).into_font().color(&BLACK).pos(center),
        ))
        .map_err(chart_err)?;
    }
    for (i, (name, row)) in rows.iter().zip(cells).enumerate() {
        let y = top + i as i32 * ch;
        area.draw(&Text::new(
            name.clone(),
            (left - 10, y + ch / 2),
            ("sans-serif", 15)
                .into_font()
                .color(&BLACK)
                .pos(Pos::new(HPos::Right, VPos::Center)),
        ))
        .map_err(chart_err)?;
        for (j, (txt, bg, fg)) in row.iter().enumerate() {
            let x = left + j as i32 * cw;
            area.draw(&Rectangle::new([(x, y), (x + cw, y + ch)], bg.filled()))
                .map_err(chart_err)?;
            area.draw(&Rectangle::new(
                [(x, y), (x + cw, y + ch)],
                ShapeStyle::from(WHITE).stroke_width(2),
            ))
            .map_err(chart_err)?;
            area.draw(&Text::new(
                txt.clone(),
                (x + cw / 2, y + ch / 2),
                ("sans-serif", font).into_font().color(fg).pos(center),
            ))
            .map_err(chart_err)?;
        }
    }
    Ok(())
}

/// One panel of a [`Heatmap`]: `values[row][col]` over the map's `ys` × `xs` (NaN: no runs).
#[derive(Debug, Clone, PartialEq)]
pub struct HeatmapPanel {
    /// Panel title (e.g. the plant and fidelity).
    pub title: String,
    /// `values[row][col]`, in the map's unit.
    pub values: Vec<Vec<f64>>,
}

/// A statistic over a two-parameter grid, one panel per group, each cell printed and shaded
/// from white (0) to red (`max`).
#[derive(Debug, Clone, PartialEq)]
pub struct Heatmap {
    /// Figure title (names the statistic and its unit).
    pub title: String,
    /// Column axis name (the x parameter) and its values' labels.
    pub x_name: String,
    /// Column labels.
    pub xs: Vec<String>,
    /// Row axis name (the y parameter).
    pub y_name: String,
    /// Row labels.
    pub ys: Vec<String>,
    /// The panels, side by side.
    pub panels: Vec<HeatmapPanel>,
    /// Value shaded full red.
    pub max: f64,
}

/// Draws a [`Heatmap`].
pub fn heatmap(m: &Heatmap, size: (u32, u32)) -> Result<Image> {
    let (nr, nc) = (m.ys.len(), m.xs.len());
    if nr == 0 || nc == 0 || m.panels.is_empty() {
        return Err(RenderError::InvalidInput("empty heatmap".into()));
    }
    if m.panels
        .iter()
        .any(|p| p.values.len() != nr || p.values.iter().any(|r| r.len() != nc))
    {
        return Err(RenderError::InvalidInput(format!(
            "heatmap panels must be {nr}×{nc} ({} × {})",
            m.y_name, m.x_name
        )));
    }
    if !(m.max.is_finite() && m.max > 0.0) {
        return Err(RenderError::InvalidInput(format!(
            "heatmap scale must be positive, got {}",
            m.max
        )));
    }
    draw_image(size, |root| {
        let root = root
            .titled(&m.title, ("sans-serif", 22))
            .map_err(chart_err)?;
        let areas = root.split_evenly((1, m.panels.len()));
        let rows: Vec<String> = m.ys.iter().map(|y| format!("{} {y}", m.y_name)).collect();
        for (area, p) in areas.iter().zip(&m.panels) {
            let cells: Vec<Vec<Cell>> = p
                .values
                .iter()
                .map(|row| {
                    row.iter()
                        .map(|&v| {
                            if !v.is_finite() {
                                return (
                                    "–".into(),
                                    RGBColor(236, 236, 240),
                                    RGBColor(110, 110, 110),
                                );
                            }
                            let a = (v / m.max).clamp(0.0, 1.0);
                            let mix = |c: f64| (255.0 + (c - 255.0) * a) as u8;
                            let bg = RGBColor(mix(214.0), mix(39.0), mix(40.0));
                            let fg = if a > 0.55 {
                                WHITE
                            } else {
                                RGBColor(30, 30, 30)
                            };
                            (format!("{v:.0}"), bg, fg)
                        })
                        .collect()
                })
                .collect();
            let label = format!("{}   (columns: {})", p.title, m.x_name);
            draw_matrix(area, &label, &m.xs, &rows, &cells)?;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_by_two(values: Vec<Vec<f64>>) -> Heatmap {
        Heatmap {
            title: "FAR [%]".into(),
            x_name: "az1".into(),
            xs: vec!["-0.1".into(), "+0.1".into()],
            y_name: "az3".into(),
            ys: vec!["-0.1".into(), "+0.1".into()],
            panels: vec![HeatmapPanel {
                title: "three-tank".into(),
                values,
            }],
            max: 100.0,
        }
    }

    #[test]
    fn heatmap_cells_are_shaded_by_value_and_shapes_are_checked() {
        let img = heatmap(
            &two_by_two(vec![vec![100.0, 0.0], vec![0.0, f64::NAN]]),
            (600, 300),
        )
        .expect("draws");
        // Count strongly red pixels (the 100 % cell) and white ones: one of four cells is red.
        let red = img
            .rgba
            .chunks_exact(4)
            .filter(|p| p[0] > 190 && p[1] < 70 && p[2] < 70)
            .count();
        assert!(red > 2000, "the 100 % cell is red ({red} px)");
        let all_zero = heatmap(&two_by_two(vec![vec![0.0; 2]; 2]), (600, 300)).expect("draws");
        let red0 = all_zero
            .rgba
            .chunks_exact(4)
            .filter(|p| p[0] > 190 && p[1] < 70 && p[2] < 70)
            .count();
        assert_eq!(red0, 0, "0 % cells stay white");
        let err = heatmap(&two_by_two(vec![vec![0.0; 3]; 2]), (600, 300)).expect_err("shape");
        assert!(err.to_string().contains("2×2"), "{err}");
    }

    fn table(title: &str) -> SignatureTable {
        SignatureTable {
            title: title.into(),
            faults: vec!["f1".into()],
            residuals: vec!["r1".into(), "r2".into()],
            cells: vec![vec![Signature::One, Signature::Zero]],
            peaks: None,
        }
    }

    #[test]
    fn chart_titles_are_inked_with_the_shipped_font_metrics() {
        let title = "Residuals 0123 [m]";
        let with = signature_table(&table(title), (640, 200)).expect("chart");
        let without = signature_table(&table(""), (640, 200)).expect("chart");
        // The title is the only difference: find its ink.
        let (mut x0, mut x1, mut y0, mut y1, mut dark) = (u32::MAX, 0, u32::MAX, 0, 0);
        for y in 0..with.height {
            for x in 0..with.width {
                let (a, b) = (
                    with.pixel(x, y).expect("in"),
                    without.pixel(x, y).expect("in"),
                );
                if a != b {
                    (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
                    dark += usize::from(a[0] < 80 && a[1] < 80 && a[2] < 80);
                }
            }
        }
        assert!(dark > 150, "only {dark} dark title pixels");
        // Title font size 22: em 22 / 1.24 px. Ink spans the advance width (less the side
        // bearings of the first and last glyphs) and reaches from the cap height to the
        // bracket's descent.
        let em = 22.0 / 1.24;
        let width = crate::text::measure(title, em).width;
        let ink_w = (x1 - x0 + 1) as f32;
        assert!(
            ink_w <= width + 1.0 && ink_w >= width - 0.2 * em,
            "ink {ink_w} px wide, text advance {width} px"
        );
        let ink_h = (y1 - y0 + 1) as f32;
        assert!(
            (0.8 * em..=1.25 * em).contains(&ink_h),
            "ink {ink_h} px high"
        );
        // Centred over the chart.
        let centre = 0.5 * (x0 + x1) as f32;
        assert!((centre - 320.0).abs() < 6.0, "title centred at {centre}");
    }
}
