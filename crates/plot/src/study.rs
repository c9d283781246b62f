//! Figures of parametric studies: heat maps of a metric over two axes (one
//! panel per value of a third), and lines of metrics over one axis.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::draw::{
    fmt_sig, render, text, title_band, viridis, DrawResult, Figure, FONT, INK, TAB10, TITLE_H,
};
use crate::{OutputFormat, PlotError};

/// The two axes of a heat map.
#[derive(Debug, Clone, PartialEq)]
pub struct HeatmapAxes {
    /// Label of the x axis, with its unit.
    pub x_label: String,
    /// Grid values along x, increasing.
    pub x_values: Vec<f64>,
    /// Whether x is drawn on a log scale.
    pub x_log: bool,
    /// Label of the y axis, with its unit.
    pub y_label: String,
    /// Grid values along y, increasing.
    pub y_values: Vec<f64>,
    /// Whether y is drawn on a log scale.
    pub y_log: bool,
    /// Label of the colour scale (the metric and its unit).
    pub z_label: String,
    /// Whether the colour scale is logarithmic (every finite value must
    /// then be positive).
    pub z_log: bool,
}

/// One panel: `z[iy][ix]` at `(x_values[ix], y_values[iy])`; NaN is a
/// missing or failed run (drawn grey).
#[derive(Debug, Clone, PartialEq)]
pub struct HeatmapPanel {
    /// Panel title (e.g. the value of the third axis).
    pub title: String,
    /// The metric, `z[iy][ix]`.
    pub z: Vec<Vec<f64>>,
}

/// The axes of a line plot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineAxes<'a> {
    /// Label of the x axis, with its unit.
    pub x_label: &'a str,
    /// The x values, increasing.
    pub x_values: &'a [f64],
    /// Whether x is drawn on a log scale.
    pub x_log: bool,
    /// Label of the y axis, with its unit.
    pub y_label: &'a str,
}

/// One line of a line plot: `y` at the x values, and optionally the spread
/// (one standard deviation) of replicates, drawn as a band.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyLine {
    /// Legend label.
    pub label: String,
    /// Values at the x values (NaN: missing).
    pub y: Vec<f64>,
    /// One standard deviation of the replicates at each x.
    pub spread: Option<Vec<f64>>,
}

/// Axis numbers: plain in the usual range, `2.5e7` style beyond it.
fn fmt_num(v: f64) -> String {
    let a = v.abs();
    if v != 0.0 && !(1e-3..1e5).contains(&a) {
        let s = format!("{v:.2e}");
        // 1.00e6 -> 1e6, 2.50e7 -> 2.5e7
        match s.split_once('e') {
            Some((m, e)) => {
                let m = m.trim_end_matches('0').trim_end_matches('.');
                format!("{m}e{e}")
            }
            None => s,
        }
    } else {
        fmt_sig(v, 3)
    }
}

/// Round values to label a scale from `lo` to `hi`: on a linear scale 4 to
/// 8 multiples of 1, 2 or 5 times a power of ten; on a log scale the powers
/// of ten inside it, with 2 and 5 times them when fewer than three powers
/// fit (`lo` > 0). A scale that is one value gets that value.
pub(crate) fn scale_ticks(lo: f64, hi: f64, log: bool) -> Vec<f64> {
    if hi <= lo || !lo.is_finite() || !hi.is_finite() {
        return vec![lo];
    }
    let inside = |v: f64| v >= lo * (1.0 - 1e-9) - 1e-300 && v <= hi * (1.0 + 1e-9) + 1e-300;
    if log && lo > 0.0 {
        let (e0, e1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
        let decades: Vec<f64> = (e0..=e1)
            .map(|e| 10f64.powi(e))
            .filter(|&v| inside(v))
            .collect();
        if decades.len() >= 3 {
            return decades;
        }
        let mut v: Vec<f64> = (e0..=e1)
            .flat_map(|e| [1.0, 2.0, 5.0].map(|m| m * 10f64.powi(e)))
            .filter(|&v| inside(v))
            .collect();
        if v.len() < 2 {
            v = vec![lo, hi];
        }
        return v;
    }
    let raw = (hi - lo) / 5.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| (hi - lo) / s <= 8.0)
        .unwrap_or(10.0 * mag);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    let mut v: Vec<f64> = (first..=last)
        .map(|k| {
            let x = k as f64 * step;
            // Clean the rounding of k * step (0.30000000000000004).
            let digits = (-(step.log10().floor()) as i32).clamp(0, 12);
            let p = 10f64.powi(digits);
            (x * p).round() / p
        })
        .collect();
    if v.len() < 2 {
        v = vec![lo, hi];
    }
    v
}

/// A tick label of a linear scale with ticks `step` apart: as many
/// decimals as the step needs (101.3, 101.4, ...), in the usual range;
/// [`fmt_num`] beyond it and on a log scale (`step` none).
fn tick_label(v: f64, step: Option<f64>) -> String {
    match step {
        Some(step) if step > 0.0 && (1e-3..1e5).contains(&step) && v.abs() < 1e5 => {
            let decimals = (-step.log10().floor()).clamp(0.0, 6.0) as usize;
            let s = format!("{v:.decimals$}");
            if s.trim_start_matches('-')
                .chars()
                .all(|c| c == '0' || c == '.')
            {
                "0".to_string()
            } else {
                s
            }
        }
        _ => fmt_num(v),
    }
}

const PANEL_W: u32 = 620;
const PANEL_H: u32 = 520;
const BAR_W: u32 = 130;
const MISSING: RGBColor = RGBColor(200, 200, 200);

fn bad(path: &Path, message: String) -> PlotError {
    PlotError::BadData {
        path: path.to_path_buf(),
        message,
    }
}

/// Cell edges: midpoints between values (geometric for a log axis), the end
/// cells as wide as their neighbours.
fn edges(v: &[f64], log: bool) -> Vec<f64> {
    let f = |x: f64| if log { x.ln() } else { x };
    let g = |x: f64| if log { x.exp() } else { x };
    let t: Vec<f64> = v.iter().map(|&x| f(x)).collect();
    if t.len() == 1 {
        let h = if log { 0.5 } else { 0.5 * t[0].abs().max(1.0) };
        return vec![g(t[0] - h), g(t[0] + h)];
    }
    let mut e = Vec::with_capacity(t.len() + 1);
    e.push(t[0] - 0.5 * (t[1] - t[0]));
    for w in t.windows(2) {
        e.push(0.5 * (w[0] + w[1]));
    }
    let n = t.len();
    e.push(t[n - 1] + 0.5 * (t[n - 1] - t[n - 2]));
    e.into_iter().map(g).collect()
}

fn check_axis(path: &Path, name: &str, v: &[f64], log: bool) -> Result<(), PlotError> {
    if v.is_empty() {
        return Err(bad(path, format!("axis {name} has no values")));
    }
    if v.iter().any(|x| !x.is_finite() || (log && *x <= 0.0)) {
        return Err(bad(
            path,
            format!(
                "axis {name} has a value that cannot be plotted{}",
                if log { " on a log axis" } else { "" }
            ),
        ));
    }
    if v.windows(2).any(|w| w[1] <= w[0]) {
        return Err(bad(path, format!("axis {name}: values must increase")));
    }
    Ok(())
}

/// Heat maps of one metric, one panel per entry of `panels`, sharing one
/// colour scale so that panels compare.
pub fn heatmap_plot(
    path: &Path,
    title: &str,
    axes: &HeatmapAxes,
    panels: &[HeatmapPanel],
) -> Result<(), PlotError> {
    let format = OutputFormat::from_path(path)?;
    check_axis(path, &axes.x_label, &axes.x_values, axes.x_log)?;
    check_axis(path, &axes.y_label, &axes.y_values, axes.y_log)?;
    if panels.is_empty() {
        return Err(PlotError::NoTraces {
            path: path.to_path_buf(),
        });
    }
    for p in panels {
        if p.z.len() != axes.y_values.len() || p.z.iter().any(|r| r.len() != axes.x_values.len()) {
            return Err(bad(
                path,
                format!(
                    "panel {:?}: z must be {} rows of {} values",
                    p.title,
                    axes.y_values.len(),
                    axes.x_values.len()
                ),
            ));
        }
    }
    let finite = panels
        .iter()
        .flat_map(|p| p.z.iter().flatten())
        .filter(|z| z.is_finite());
    let (lo, hi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &z| {
        (a.min(z), b.max(z))
    });
    if !lo.is_finite() {
        return Err(bad(
            path,
            "no finite value to plot (every run failed?)".into(),
        ));
    }
    if axes.z_log && lo <= 0.0 {
        return Err(bad(
            path,
            format!(
                "{}: a value of {} cannot be drawn on a log colour scale",
                axes.z_label,
                fmt_num(lo)
            ),
        ));
    }
    let cols = panels.len().min(3) as u32;
    let rows = panels.len().div_ceil(3) as u32;
    let size = (cols * PANEL_W + BAR_W, TITLE_H + rows * PANEL_H);
    let fig = HeatmapFigure {
        title,
        axes,
        panels,
        lo,
        hi,
        cols,
        rows,
    };
    render(path, format, size, &fig)
}

struct HeatmapFigure<'a> {
    title: &'a str,
    axes: &'a HeatmapAxes,
    panels: &'a [HeatmapPanel],
    lo: f64,
    hi: f64,
    cols: u32,
    rows: u32,
}

impl HeatmapFigure<'_> {
    fn colour(&self, z: f64) -> RGBColor {
        if !z.is_finite() {
            return MISSING;
        }
        viridis(self.fraction(z).unwrap_or(0.5))
    }

    /// Position of `z` on the colour scale in [0, 1] (linear or log);
    /// `None` when the scale is a single value.
    fn fraction(&self, z: f64) -> Option<f64> {
        let f = |v: f64| if self.axes.z_log { v.ln() } else { v };
        let span = f(self.hi) - f(self.lo);
        (span > 0.0).then(|| (f(z) - f(self.lo)) / span)
    }

    fn panel<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        p: &HeatmapPanel,
    ) -> DrawResult {
        let a = self.axes;
        let xe = edges(&a.x_values, a.x_log);
        let ye = edges(&a.y_values, a.y_log);
        let (x0, x1) = (xe[0], xe[xe.len() - 1]);
        let (y0, y1) = (ye[0], ye[ye.len() - 1]);
        let mut b = ChartBuilder::on(area);
        b.margin(12)
            .margin_right(30)
            .caption(&p.title, (FONT, 18).into_font().color(&INK))
            .x_label_area_size(50)
            .y_label_area_size(80);
        macro_rules! body {
            ($chart:expr) => {{
                let mut chart = $chart;
                chart
                    .configure_mesh()
                    .disable_mesh()
                    .x_desc(a.x_label.as_str())
                    .y_desc(a.y_label.as_str())
                    .x_label_formatter(&|v| fmt_num(*v))
                    .y_label_formatter(&|v| fmt_num(*v))
                    .label_style(text(13.0, INK))
                    .axis_desc_style(text(15.0, INK))
                    .draw()?;
                for (iy, row) in p.z.iter().enumerate() {
                    for (ix, &z) in row.iter().enumerate() {
                        chart.draw_series(std::iter::once(Rectangle::new(
                            [(xe[ix], ye[iy]), (xe[ix + 1], ye[iy + 1])],
                            self.colour(z).filled(),
                        )))?;
                    }
                }
            }};
        }
        match (a.x_log, a.y_log) {
            (false, false) => body!(b.build_cartesian_2d(x0..x1, y0..y1)?),
            (true, false) => body!(b.build_cartesian_2d((x0..x1).log_scale(), y0..y1)?),
            (false, true) => body!(b.build_cartesian_2d(x0..x1, (y0..y1).log_scale())?),
            (true, true) => {
                body!(b.build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())?)
            }
        }
        Ok(())
    }

    fn colour_bar<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> DrawResult {
        let (_, h) = area.dim_in_pixel();
        let (top, bottom) = (60i32, h as i32 - 80);
        // The metric's name runs up the bar's left side (a long name such as
        // `bb_left.backward_whirl_s` would not fit across the bar's width).
        let (left, right) = (30i32, 56i32);
        let steps = 100;
        for k in 0..steps {
            let u0 = k as f64 / steps as f64;
            let yk = |u: f64| bottom - ((bottom - top) as f64 * u) as i32;
            area.draw(&Rectangle::new(
                [(left, yk(u0 + 1.0 / steps as f64)), (right, yk(u0))],
                viridis(u0 + 0.5 / steps as f64).filled(),
            ))?;
        }
        area.draw(&Rectangle::new(
            [(left, top), (right, bottom)],
            INK.stroke_width(1),
        ))?;
        // Ticks: round values across the scale, labelled to its right.
        let ticks = scale_ticks(self.lo, self.hi, self.axes.z_log);
        let step = match ticks.as_slice() {
            [a, b, ..] if !self.axes.z_log => Some(b - a),
            _ => None,
        };
        for &v in &ticks {
            let u = self.fraction(v).unwrap_or(0.5);
            let y = bottom - ((bottom - top) as f64 * u).round() as i32;
            area.draw(&PathElement::new(
                vec![(right, y), (right + 5, y)],
                INK.stroke_width(1),
            ))?;
            area.draw_text(&tick_label(v, step), &text(13.0, INK), (right + 8, y))?;
        }
        let z_style = text(14.0, INK)
            .transform(FontTransform::Rotate270)
            .pos(Pos::new(HPos::Center, VPos::Center));
        area.draw_text(&self.axes.z_label, &z_style, (12, (top + bottom) / 2))?;
        area.draw(&Rectangle::new(
            [(left, bottom + 20), (right, bottom + 34)],
            MISSING.filled(),
        ))?;
        area.draw_text("failed", &text(12.0, INK), (right + 4, bottom + 27))?;
        Ok(())
    }
}

impl Figure for HeatmapFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let body = title_band(root, self.title)?;
        let (bw, _) = body.dim_in_pixel();
        let (grid, bar) = body.split_horizontally(bw - BAR_W);
        let areas = grid.split_evenly((self.rows as usize, self.cols as usize));
        for (p, area) in self.panels.iter().zip(&areas) {
            self.panel(area, p)?;
        }
        self.colour_bar(&bar)
    }
}

/// Lines of metrics over one axis, with bands for the spread of replicates
/// (the legend calls a band "shaded: ± 1 standard deviation").
pub fn line_plot(
    path: &Path,
    title: &str,
    x_label: &str,
    x_values: &[f64],
    x_log: bool,
    y_label: &str,
    series: &[StudyLine],
) -> Result<(), PlotError> {
    line_plot_with_band(
        path,
        title,
        &LineAxes {
            x_label,
            x_values,
            x_log,
            y_label,
        },
        series,
        "shaded: \u{b1} 1 standard deviation",
    )
}

/// As [`line_plot`], the legend naming what a shaded band is with `band`
/// (e.g. "shaded: ± 1 std over 4 replicates"); the entry is drawn when a
/// series has a spread.
pub fn line_plot_with_band(
    path: &Path,
    title: &str,
    axes: &LineAxes<'_>,
    series: &[StudyLine],
    band: &str,
) -> Result<(), PlotError> {
    let LineAxes {
        x_label,
        x_values,
        x_log,
        y_label,
    } = *axes;
    let format = OutputFormat::from_path(path)?;
    check_axis(path, x_label, x_values, x_log)?;
    if series.is_empty() {
        return Err(PlotError::NoTraces {
            path: path.to_path_buf(),
        });
    }
    for s in series {
        if s.y.len() != x_values.len()
            || s.spread.as_ref().is_some_and(|e| e.len() != x_values.len())
        {
            return Err(bad(
                path,
                format!(
                    "series {:?}: {} values for {} x values",
                    s.label,
                    s.y.len(),
                    x_values.len()
                ),
            ));
        }
    }
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for s in series {
        for (i, &y) in s.y.iter().enumerate() {
            let e = s.spread.as_ref().map_or(0.0, |e| e[i]);
            if y.is_finite() {
                lo = lo.min(y - e.max(0.0));
                hi = hi.max(y + e.max(0.0));
            }
        }
    }
    if !lo.is_finite() {
        return Err(bad(
            path,
            "no finite value to plot (every run failed?)".into(),
        ));
    }
    let pad = 0.05 * (hi - lo).max(hi.abs() * 1e-3).max(1e-12);
    let fig = LineFigure {
        title,
        x_label,
        x_values,
        x_log,
        y_label,
        series,
        y: (lo - pad, hi + pad),
        band,
    };
    render(path, format, (1000, 620), &fig)
}

struct LineFigure<'a> {
    title: &'a str,
    x_label: &'a str,
    x_values: &'a [f64],
    x_log: bool,
    y_label: &'a str,
    series: &'a [StudyLine],
    y: (f64, f64),
    band: &'a str,
}

/// A palette for lines: the first six of tab10.
const LINES: [RGBColor; 6] = [TAB10[0], TAB10[1], TAB10[2], TAB10[3], TAB10[4], TAB10[5]];

impl Figure for LineFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let body = title_band(root, self.title)?;
        let xs = self.x_values;
        let (x0, x1) = if xs.len() == 1 {
            (
                xs[0] * 0.9,
                xs[0] * 1.1 + if self.x_log { 0.0 } else { 1.0 },
            )
        } else {
            (xs[0], xs[xs.len() - 1])
        };
        let mut b = ChartBuilder::on(&body);
        b.margin(16)
            .margin_right(40)
            .x_label_area_size(55)
            .y_label_area_size(90);
        macro_rules! body {
            ($chart:expr) => {{
                let mut chart = $chart;
                chart
                    .configure_mesh()
                    .x_desc(self.x_label)
                    .y_desc(self.y_label)
                    .x_label_formatter(&|v| fmt_num(*v))
                    .y_label_formatter(&|v| fmt_num(*v))
                    .label_style(text(14.0, INK))
                    .axis_desc_style(text(16.0, INK))
                    .light_line_style(RGBColor(235, 235, 235))
                    .draw()?;
                for (k, s) in self.series.iter().enumerate() {
                    let c = LINES[k % LINES.len()];
                    if let Some(e) = &s.spread {
                        let upper: Vec<(f64, f64)> = xs
                            .iter()
                            .zip(&s.y)
                            .zip(e)
                            .filter(|((_, y), _)| y.is_finite())
                            .map(|((&x, &y), &e)| (x, y + e))
                            .collect();
                        let lower: Vec<(f64, f64)> = xs
                            .iter()
                            .zip(&s.y)
                            .zip(e)
                            .filter(|((_, y), _)| y.is_finite())
                            .map(|((&x, &y), &e)| (x, y - e))
                            .rev()
                            .collect();
                        let band: Vec<(f64, f64)> = upper.into_iter().chain(lower).collect();
                        chart.draw_series(std::iter::once(Polygon::new(
                            band,
                            c.mix(0.2).filled(),
                        )))?;
                    }
                    let pts: Vec<(f64, f64)> = xs
                        .iter()
                        .zip(&s.y)
                        .filter(|(_, y)| y.is_finite())
                        .map(|(&x, &y)| (x, y))
                        .collect();
                    chart
                        .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))?
                        .label(s.label.as_str())
                        .legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 24, y)], c.stroke_width(2))
                        });
                    chart.draw_series(pts.iter().map(|&p| Circle::new(p, 3, c.filled())))?;
                }
                if self.series.iter().any(|s| s.spread.is_some()) {
                    let grey = RGBColor(120, 120, 120);
                    chart
                        .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())?
                        .label(self.band)
                        .legend(move |(x, y)| {
                            Rectangle::new([(x, y - 6), (x + 24, y + 6)], grey.mix(0.3).filled())
                        });
                }
                chart
                    .configure_series_labels()
                    .background_style(WHITE.mix(0.9))
                    .border_style(RGBColor(150, 150, 150))
                    .label_font(text(14.0, INK))
                    .position(SeriesLabelPosition::UpperRight)
                    .draw()?;
            }};
        }
        let (y0, y1) = self.y;
        if self.x_log {
            body!(b.build_cartesian_2d((x0..x1).log_scale(), y0..y1)?);
        } else {
            body!(b.build_cartesian_2d(x0..x1, y0..y1)?);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_and_labelled_to_their_step() {
        assert_eq!(
            scale_ticks(0.0, 10.0, false),
            [0.0, 2.0, 4.0, 6.0, 8.0, 10.0]
        );
        assert_eq!(scale_ticks(3.0, 2500.0, true), [10.0, 100.0, 1000.0]);
        assert_eq!(scale_ticks(3.0, 60.0, true), [5.0, 10.0, 20.0, 50.0]);
        let t = scale_ticks(101.23, 101.91, false);
        assert_eq!(t.first(), Some(&101.3));
        let labels: Vec<String> = t.iter().map(|&v| tick_label(v, Some(0.1))).collect();
        assert_eq!(labels[..2], ["101.3", "101.4"]);
        assert_eq!(tick_label(-0.0, Some(0.5)), "0");
        assert_eq!(tick_label(2e6, Some(5e5)), "2e6");
        assert_eq!(scale_ticks(5.0, 5.0, false), [5.0]);
    }

    #[test]
    fn numbers() {
        assert_eq!(fmt_num(1e6), "1e6");
        assert_eq!(fmt_num(2.5e7), "2.5e7");
        assert_eq!(fmt_num(4500.0), "4500");
        assert_eq!(fmt_num(0.25), "0.25");
        assert_eq!(fmt_num(2e-4), "2e-4");
    }

    /// A long metric name runs up the colour bar, inside the figure,
    /// instead of across the bar's width (where it was cut).
    #[test]
    fn a_long_metric_name_fits_along_the_colour_bar() {
        let dir = tempfile::tempdir().unwrap();
        let label = "bb_left.backward_whirl_s";
        let axes = HeatmapAxes {
            x_label: "x".into(),
            x_values: vec![1.0, 2.0, 3.0],
            x_log: false,
            y_label: "y".into(),
            y_values: vec![1.0, 2.0],
            y_log: false,
            z_label: label.into(),
            z_log: false,
        };
        let panel = HeatmapPanel {
            title: "p".into(),
            z: vec![vec![0.0, 1.0, 2.0], vec![3.0, 4.0, 5.0]],
        };
        let path = dir.path().join("h.svg");
        heatmap_plot(&path, "t", &axes, &[panel]).unwrap();
        let svg = std::fs::read_to_string(&path).unwrap();
        let attr = |tag: &str, name: &str| -> f64 {
            let k = tag.find(&format!(" {name}=\"")).unwrap() + name.len() + 3;
            tag[k..k + tag[k..].find('"').unwrap()].parse().unwrap()
        };
        let width = attr(&svg[..svg.find('>').unwrap()], "width");
        let height = attr(&svg[..svg.find('>').unwrap()], "height");
        let end = svg
            .find(&format!(">\n{label}\n</text>"))
            .expect("label drawn");
        let tag = &svg[svg[..end].rfind("<text").unwrap()..end];
        assert!(tag.contains("transform=\"rotate(270"), "{tag}");
        let (x, y, size) = (attr(tag, "x"), attr(tag, "y"), attr(tag, "font-size"));
        assert!(x > width - BAR_W as f64 && x < width, "{tag}");
        // Generous glyph width (0.65 em): the label's run stays on the figure.
        let half = 0.65 * size * label.len() as f64 / 2.0;
        assert!(y - half > 0.0 && y + half < height, "{tag}: {half}");
    }

    #[test]
    fn heatmap_and_lines_render_with_log_axes() {
        let dir = std::env::temp_dir().join(format!("touchdown-plot-study-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let xs: Vec<f64> = (0..20)
            .map(|i| 1e6 * 100f64.powf(i as f64 / 19.0))
            .collect();
        let ys: Vec<f64> = (0..20).map(|i| 100.0 + 4900.0 * i as f64 / 19.0).collect();
        let axes = HeatmapAxes {
            x_label: "support stiffness (N/m)".into(),
            x_values: xs.clone(),
            x_log: true,
            y_label: "support damping (N*s/m)".into(),
            y_values: ys.clone(),
            y_log: false,
            z_label: "Vval (1/s)".into(),
            z_log: false,
        };
        let panel = |speed: f64| HeatmapPanel {
            title: format!("{speed} rpm"),
            z: ys
                .iter()
                .map(|y| {
                    xs.iter()
                        .map(|x| {
                            if *x > 5e7 && *y < 300.0 {
                                f64::NAN
                            } else {
                                speed / 30.0 * (x.log10() - 5.0) + y / 1000.0
                            }
                        })
                        .collect()
                })
                .collect(),
        };
        let panels = [panel(2000.0), panel(4000.0), panel(6000.0)];
        for ext in ["png", "svg"] {
            let p = dir.join(format!("heat.{ext}"));
            heatmap_plot(&p, "Vval over stiffness and damping", &axes, &panels).unwrap();
            assert!(std::fs::metadata(&p).unwrap().len() > 5_000);
            let p = dir.join(format!("lines.{ext}"));
            let series = [
                StudyLine {
                    label: "bb_left Vval".into(),
                    y: xs.iter().map(|x| x.log10()).collect(),
                    spread: Some(vec![0.2; 20]),
                },
                StudyLine {
                    label: "bb_right Vval".into(),
                    y: xs.iter().map(|x| x.log10() + 1.0).collect(),
                    spread: None,
                },
            ];
            line_plot(
                &p,
                "Vval over stiffness",
                "support stiffness (N/m)",
                &xs,
                true,
                "Vval (1/s)",
                &series,
            )
            .unwrap();
        }
        let svg = std::fs::read_to_string(dir.join("heat.svg")).unwrap();
        for l in [
            "support stiffness (N/m)",
            "support damping (N*s/m)",
            "Vval (1/s)",
            "4000 rpm",
            "failed",
        ] {
            assert!(svg.contains(l), "{l}");
        }
        let bad = HeatmapPanel {
            title: "x".into(),
            z: vec![vec![1.0]],
        };
        assert!(heatmap_plot(&dir.join("b.png"), "t", &axes, &[bad]).is_err());
        let nan = HeatmapPanel {
            title: "x".into(),
            z: vec![vec![f64::NAN; 20]; 20],
        };
        assert!(heatmap_plot(&dir.join("b.png"), "t", &axes, &[nan])
            .unwrap_err()
            .to_string()
            .contains("no finite value"));
        if std::env::var_os("TOUCHDOWN_KEEP_PLOTS").is_none() {
            std::fs::remove_dir_all(&dir).ok();
        } else {
            eprintln!("plots kept in {}", dir.display());
        }
    }
}
