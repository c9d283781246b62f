//! Drawing helpers shared by the figures: backend dispatch, colours, text
//! styles, legends and number formatting.

use std::error::Error;
use std::path::Path;

use plotters::chart::MeshStyle;
use plotters::coord::ranged1d::ValueFormatter;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::glyphs::TextFix;
use crate::{register_embedded_font, DropEvent, DropEventKind, OutputFormat, PlotError};

/// A drawing failure, carried as the backend's message until it is turned
/// into [`PlotError::Draw`] with the path.
#[derive(Debug)]
pub(crate) struct DrawFail(pub(crate) String);

impl<E: Error + Send + Sync> From<DrawingAreaErrorKind<E>> for DrawFail {
    fn from(e: DrawingAreaErrorKind<E>) -> Self {
        Self(e.to_string())
    }
}

/// Result of a drawing step.
pub(crate) type DrawResult<T = ()> = Result<T, DrawFail>;

/// A figure that can be drawn on any plotters backend.
pub(crate) trait Figure {
    /// Draws the whole figure on `root` (the full canvas).
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult;
}

/// Draws `figure` on a canvas of `size` pixels and writes it to `path` in
/// the format its extension names.
pub(crate) fn render<F: Figure>(
    path: &Path,
    format: OutputFormat,
    size: (u32, u32),
    figure: &F,
) -> Result<(), PlotError> {
    register_embedded_font()?;
    let result = match format {
        OutputFormat::Png => {
            let backend =
                TextFix::new(BitMapBackend::new(path, size)).ok_or_else(|| PlotError::Font {
                    message: "the embedded font data cannot be parsed".to_string(),
                })?;
            let root = backend.into_drawing_area();
            figure
                .draw(&root)
                .and_then(|()| root.present().map_err(DrawFail::from))
        }
        OutputFormat::Svg => {
            let root = SVGBackend::new(path, size).into_drawing_area();
            figure
                .draw(&root)
                .and_then(|()| root.present().map_err(DrawFail::from))
        }
    };
    result.map_err(|DrawFail(message)| PlotError::Draw {
        path: path.to_path_buf(),
        message,
    })
}

/// The font family of all text (registered by [`register_embedded_font`]).
pub(crate) const FONT: &str = "sans-serif";

/// Height of the figure title band, px.
pub(crate) const TITLE_H: u32 = 56;

/// Fills the canvas white, writes `title` centred in the top band and returns
/// the area below it.
pub(crate) fn title_band<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
) -> DrawResult<DrawingArea<DB, Shift>> {
    root.fill(&WHITE)?;
    let (title_area, body) = root.split_vertically(TITLE_H);
    let (w, h) = title_area.dim_in_pixel();
    title_area.draw_text(
        title,
        &TextStyle::from((FONT, 26).into_font())
            .color(&INK)
            .pos(Pos::new(HPos::Center, VPos::Center)),
        (w as i32 / 2, h as i32 / 2),
    )?;
    Ok(body)
}

/// A text style of the embedded font at `size` pixels, anchored at its
/// left edge and vertical centre.
pub(crate) fn text(size: f64, color: RGBColor) -> TextStyle<'static> {
    TextStyle {
        font: (FONT, size).into_font(),
        color: color.to_backend_color(),
        pos: Pos::new(HPos::Left, VPos::Center),
    }
}

/// Dark grey used for text and frames.
pub(crate) const INK: RGBColor = RGBColor(30, 30, 30);
/// Light grey for legend frames.
pub(crate) const FRAME: RGBColor = RGBColor(150, 150, 150);
/// Colour of the start marker.
pub(crate) const START_GREEN: RGBColor = RGBColor(0, 175, 0);
/// Colour of the end marker.
pub(crate) const END_RED: RGBColor = RGBColor(220, 20, 20);
/// Colour of the sliding Vval line.
pub(crate) const SLIDING_BLUE: RGBColor = RGBColor(31, 119, 180);
/// Colour of the tumbling-window bars.
pub(crate) const TUMBLING_ORANGE: RGBColor = RGBColor(255, 127, 14);
/// Colour of the setpoint line.
pub(crate) const SETPOINT_RED: RGBColor = RGBColor(214, 39, 40);

/// Anchor colours of the viridis colour map at 0, 0.1, ..., 1.
const VIRIDIS: [(u8, u8, u8); 11] = [
    (68, 1, 84),
    (72, 36, 117),
    (65, 68, 135),
    (53, 95, 141),
    (42, 120, 142),
    (33, 145, 140),
    (34, 168, 132),
    (68, 191, 112),
    (122, 209, 81),
    (189, 223, 38),
    (253, 231, 37),
];

/// The viridis colour at `u` in [0, 1] (clamped; NaN maps to 0).
pub(crate) fn viridis(u: f64) -> RGBColor {
    let u = if u.is_nan() { 0.0 } else { u.clamp(0.0, 1.0) };
    let pos = u * (VIRIDIS.len() - 1) as f64;
    let i = (pos.floor() as usize).min(VIRIDIS.len() - 2);
    let f = pos - i as f64;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    let mix = |p: u8, q: u8| (f64::from(p) + (f64::from(q) - f64::from(p)) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// The sample drawn in front of a legend entry.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Swatch {
    /// A solid line.
    Line(RGBColor, u32),
    /// A dashed line.
    Dashed(RGBColor),
    /// A filled bar with a solid top edge.
    Bar(RGBColor),
    /// An open circle.
    Ring(RGBColor),
    /// A filled circle with a dark outline.
    Dot(RGBColor),
    /// A cross.
    Cross(RGBColor),
    /// A short vertical line (an instant on a time axis).
    Vertical(RGBColor),
    /// A filled triangle pointing down with a dark outline.
    Triangle(RGBColor),
    /// A filled triangle pointing up with a dark outline.
    TriangleUp(RGBColor),
    /// Nothing (a second row of the entry above).
    Blank,
    /// A filled square with a dark outline.
    Square(RGBColor),
}

/// The legend font size in pixels.
pub(crate) const LEGEND_FONT: f64 = 15.0;
const LEGEND_ROW: i32 = 24;
const LEGEND_PAD: i32 = 8;
const SWATCH_W: i32 = 28;

/// The width in pixels of the legend [`draw_legend`] draws of `entries`.
pub(crate) fn legend_width<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[(Swatch, String)],
) -> DrawResult<i32> {
    let style = text(LEGEND_FONT, INK);
    let mut text_w = 0;
    for (_, label) in entries {
        let (w, _) = area.estimate_text_size(label, &style)?;
        text_w = text_w.max(w as i32);
    }
    Ok(LEGEND_PAD * 3 + SWATCH_W + text_w)
}

/// Draws a framed legend with its top-left corner at `(x, y)` of `area` and
/// returns its height in pixels.
pub(crate) fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    (x, y): (i32, i32),
    entries: &[(Swatch, String)],
) -> DrawResult<i32> {
    if entries.is_empty() {
        return Ok(0);
    }
    let style = text(LEGEND_FONT, INK);
    let width = legend_width(area, entries)?;
    let height = LEGEND_PAD * 2 + LEGEND_ROW * entries.len() as i32;
    area.draw(&Rectangle::new(
        [(x, y), (x + width, y + height)],
        WHITE.filled(),
    ))?;
    area.draw(&Rectangle::new(
        [(x, y), (x + width, y + height)],
        FRAME.stroke_width(1),
    ))?;
    for (row, (swatch, label)) in entries.iter().enumerate() {
        let cy = y + LEGEND_PAD + LEGEND_ROW * row as i32 + LEGEND_ROW / 2;
        let x0 = x + LEGEND_PAD;
        let x1 = x0 + SWATCH_W;
        let cx = (x0 + x1) / 2;
        draw_swatch(area, *swatch, (x0, x1, cx, cy))?;
        area.draw_text(label, &style, (x1 + LEGEND_PAD, cy))?;
    }
    Ok(height)
}

/// Draws one legend swatch between `x0` and `x1` centred at `(cx, cy)`.
fn draw_swatch<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    swatch: Swatch,
    (x0, x1, cx, cy): (i32, i32, i32, i32),
) -> DrawResult {
    match swatch {
        Swatch::Line(c, w) => area.draw(&PathElement::new(
            vec![(x0, cy), (x1, cy)],
            c.stroke_width(w),
        ))?,
        Swatch::Dashed(c) => area.draw(&DashedPathElement::new(
            vec![(x0, cy), (x1, cy)],
            6,
            4,
            c.stroke_width(2),
        ))?,
        Swatch::Bar(c) => {
            area.draw(&Rectangle::new(
                [(x0, cy - 3), (x1, cy + 7)],
                c.mix(0.3).filled(),
            ))?;
            area.draw(&PathElement::new(
                vec![(x0, cy - 3), (x1, cy - 3)],
                c.stroke_width(2),
            ))?;
        }
        Swatch::Ring(c) => area.draw(&Circle::new((cx, cy), 8, c.stroke_width(2)))?,
        Swatch::Dot(c) => {
            area.draw(&Circle::new((cx, cy), 6, c.filled()))?;
            area.draw(&Circle::new((cx, cy), 6, INK.stroke_width(1)))?;
        }
        Swatch::Cross(c) => area.draw(&Cross::new((cx, cy), 6, c.stroke_width(3)))?,
        Swatch::Vertical(c) => area.draw(&PathElement::new(
            vec![(cx, cy - 9), (cx, cy + 9)],
            c.stroke_width(3),
        ))?,
        Swatch::Triangle(c) => draw_event_marker(area, DropEventKind::Delevitation, c, (cx, cy))?,
        Swatch::TriangleUp(c) => draw_event_marker(area, DropEventKind::Relevitation, c, (cx, cy))?,
        Swatch::Square(c) => draw_event_marker(area, DropEventKind::Trip, c, (cx, cy))?,
        Swatch::Blank => {}
    }
    Ok(())
}

/// Colour of a drop event's line and marker.
pub(crate) fn event_colour(kind: DropEventKind) -> RGBColor {
    match kind {
        DropEventKind::Delevitation => RGBColor(148, 103, 189),
        DropEventKind::Trip => RGBColor(197, 27, 125),
        DropEventKind::Relevitation => RGBColor(23, 190, 207),
    }
}

/// The legend entry of a drop event on a time axis (a vertical line) and
/// its words: "monitor trip (bb_right, danger), t = 1.2345 s".
pub(crate) fn event_entry(e: &DropEvent, span: f64) -> (Swatch, String) {
    let swatch = Swatch::Vertical(event_colour(e.kind));
    let detail = if e.detail.is_empty() {
        String::new()
    } else {
        format!(" ({})", e.detail)
    };
    (
        swatch,
        format!(
            "{}{detail}, t = {} s",
            e.kind.words(),
            fmt_time_fine(e.t_s, span)
        ),
    )
}

/// Draws the orbit marker of a drop event centred at `(cx, cy)` in pixels:
/// a triangle pointing down (delevitation), a square (trip), a triangle
/// pointing up (re-levitation), filled in `c` with a dark outline.
pub(crate) fn draw_event_marker<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    kind: DropEventKind,
    c: RGBColor,
    (cx, cy): (i32, i32),
) -> DrawResult {
    let r = 8;
    let points = match kind {
        DropEventKind::Delevitation => {
            vec![(cx - r, cy - r + 2), (cx + r, cy - r + 2), (cx, cy + r)]
        }
        DropEventKind::Relevitation => {
            vec![(cx - r, cy + r - 2), (cx + r, cy + r - 2), (cx, cy - r)]
        }
        DropEventKind::Trip => vec![
            (cx - r + 1, cy - r + 1),
            (cx + r - 1, cy - r + 1),
            (cx + r - 1, cy + r - 1),
            (cx - r + 1, cy + r - 1),
        ],
    };
    area.draw(&Polygon::new(points.clone(), c.filled()))?;
    let mut outline = points;
    if let Some(&first) = outline.first() {
        outline.push(first);
    }
    area.draw(&PathElement::new(outline, INK.stroke_width(1)))?;
    Ok(())
}

/// Draws each drop event inside `[t_lo, t_hi]` as a vertical line from
/// `y_lo` to `y_hi` on `chart`.
pub(crate) fn draw_event_lines<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    events: &[DropEvent],
    (t_lo, t_hi): (f64, f64),
    (y_lo, y_hi): (f64, f64),
) -> DrawResult {
    for e in events.iter().filter(|e| e.t_s >= t_lo && e.t_s <= t_hi) {
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(e.t_s, y_lo), (e.t_s, y_hi)],
            event_colour(e.kind).stroke_width(2),
        )))?;
    }
    Ok(())
}

/// Formats `v` with `sig` significant digits, without exponent for the
/// magnitudes met here and without trailing zeros after the point.
pub(crate) fn fmt_sig(v: f64, sig: i32) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let magnitude = v.abs().log10().floor() as i32;
    let decimals = (sig - 1 - magnitude).clamp(0, 9) as usize;
    let s = format!("{v:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// Line colours, one per trace (matplotlib's tab10).
pub(crate) const TAB10: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

/// The mesh of a chart of the house style (orbits, Vval, Campbell and
/// unbalance response): ticks labelled in [`FONT`] at 15 px with
/// [`fmt_tick`], axis titles at 17 px, both in [`INK`]; at most 4 light grid
/// lines between bold ones, light and bold in two greys. The caller adds the
/// axis titles and tick counts, then draws it.
pub(crate) fn house_mesh<'a, 'b, X, Y, DB>(
    chart: &'b mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
) -> MeshStyle<'a, 'b, X, Y, DB>
where
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
    DB: DrawingBackend,
{
    let mut mesh = chart.configure_mesh();
    mesh.label_style((FONT, 15).into_font().color(&INK))
        .axis_desc_style((FONT, 17).into_font().color(&INK))
        .x_label_formatter(&fmt_tick)
        .y_label_formatter(&fmt_tick)
        .max_light_lines(4)
        .light_line_style(RGBColor(240, 240, 240))
        .bold_line_style(RGBColor(205, 205, 205));
    mesh
}

/// Formats an axis tick value: at most six decimals, trailing zeros and a
/// negative zero dropped ("200", "0.15", "-2.5").
pub(crate) fn fmt_tick(v: &f64) -> String {
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".to_string()
    } else {
        s.to_string()
    }
}

/// Formats an instant in seconds to 0.1 ms (a sample at 10 kHz), finer
/// on a time axis shorter than 10 ms.
pub(crate) fn fmt_time_fine(t: f64, span: f64) -> String {
    let decimals = if span > 0.0 && span.is_finite() {
        (2 - span.log10().floor() as i32).clamp(4, 7) as usize
    } else {
        4
    };
    format!("{t:.decimals$}")
}

/// Formats a time in seconds with a number of decimals suited to `span`.
pub(crate) fn fmt_time(t: f64, span: f64) -> String {
    let decimals = if span > 0.0 && span.is_finite() {
        (2 - span.log10().floor() as i32).clamp(0, 6) as usize
    } else {
        3
    };
    format!("{t:.decimals$}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn viridis_ends() {
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(1.0), RGBColor(253, 231, 37));
        assert_eq!(viridis(2.0), RGBColor(253, 231, 37));
        assert_eq!(viridis(f64::NAN), RGBColor(68, 1, 84));
        assert_eq!(viridis(0.5), RGBColor(33, 145, 140));
    }

    #[test]
    fn formatting() {
        assert_eq!(fmt_sig(250.0, 3), "250");
        assert_eq!(fmt_sig(0.000_25, 3), "0.00025");
        assert_eq!(fmt_sig(12.345, 3), "12.3");
        assert_eq!(fmt_sig(1234.7, 3), "1235");
        assert_eq!(fmt_tick(&200.0), "200");
        assert_eq!(fmt_tick(&0.150_000_000_000_000_02), "0.15");
        assert_eq!(fmt_tick(&-0.0), "0");
        assert_eq!(fmt_tick(&-2.5), "-2.5");
        assert_eq!(fmt_time(0.123_456, 0.6), "0.123");
        assert_eq!(fmt_time(5.0, 6.0), "5.00");
        assert_eq!(fmt_time(1.0, 0.0), "1.000");
        assert_eq!(fmt_time_fine(0.3125, 0.6), "0.3125");
        assert_eq!(fmt_time_fine(1.0, 6.0), "1.0000");
        assert_eq!(fmt_time_fine(0.001_25, 0.005), "0.00125");
    }
}
