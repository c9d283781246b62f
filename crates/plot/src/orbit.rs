//! The orbit plot: rotor-centre orbits inside the clearance circles.

use std::f64::consts::TAU;
use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::draw::{
    draw_event_marker, draw_legend, event_colour, fmt_sig, fmt_time, fmt_time_fine, house_mesh,
    render, text, title_band, viridis, DrawResult, Figure, Swatch, END_RED, FONT, INK, START_GREEN,
    TITLE_H,
};
use crate::{DropEvent, DropEventKind, OrbitTrace, OrbitUnits, OutputFormat, PlotError};

/// How an orbit plot is drawn beyond its traces.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct OrbitOptions {
    /// Axis units.
    pub units: OrbitUnits,
    /// Instants marked on each orbit at the sample nearest to them, each
    /// with a legend entry (left out where the orbit has no sample then).
    pub events: Vec<DropEvent>,
    /// The traces are the rotor centre relative to the bearing's housing
    /// (the housing's own motion on its support taken out), so the
    /// clearance circle is the housing's and an orbit outside it is
    /// penetration: the headings, axis titles and legend say so.
    pub relative_to_housing: bool,
}

/// Width of one bearing panel in pixels.
const PANEL_W: u32 = 860;
/// Height of one bearing panel in pixels.
const PANEL_H: u32 = 610;
/// Margins and label areas inside a panel, in pixels.
const MARGIN: i32 = 10;
const Y_LABEL_AREA: i32 = 76;
const X_LABEL_AREA: i32 = 54;
const STRIP_GAP: i32 = 22;
const STRIP_W: i32 = 250;

/// Number of colours the orbit is drawn in.
const COLOUR_BINS: usize = 128;
/// Axis range beyond the larger of the clearance circle and the orbit.
const RANGE_PAD: f64 = 1.08;

/// The number of panel columns and rows for `n` bearings: side by side up to
/// two, a near-square grid beyond.
fn grid(n: usize) -> (u32, u32) {
    let n = n.max(1);
    let cols = if n <= 2 {
        n
    } else {
        (n as f64).sqrt().ceil() as usize
    };
    let rows = n.div_ceil(cols);
    (cols as u32, rows as u32)
}

/// The canvas size in pixels (width, height) of an orbit plot of
/// `n_traces` bearings.
pub fn orbit_canvas_size(n_traces: usize) -> (u32, u32) {
    let (cols, rows) = grid(n_traces);
    (cols * PANEL_W, TITLE_H + rows * PANEL_H)
}

/// Draws the rotor-centre orbit of each bearing inside its clearance circle
/// and writes it to `path` (`.png` or `.svg`, see
/// [`OutputFormat::from_path`]).
///
/// One square, equal-aspect panel per bearing, side by side (a grid for more
/// than two), each with the clearance circle, the orbit coloured by time
/// (viridis, first to last sample) with a colour bar in seconds, the start
/// (green dot) and end (red cross) marked, and a legend. Axes are in
/// micrometres or in clearance radii according to `units`. The canvas size
/// is [`orbit_canvas_size`].
///
/// # Errors
/// [`PlotError::UnknownFormat`] for an extension other than png/svg;
/// [`PlotError::NoTraces`], [`PlotError::EmptyTrace`],
/// [`PlotError::LengthMismatch`], [`PlotError::BadClearance`] or
/// [`PlotError::NonFinite`] for bad input; [`PlotError::Draw`] when drawing
/// or writing the file fails.
pub fn orbit_plot(
    path: &Path,
    title: &str,
    traces: &[OrbitTrace],
    units: OrbitUnits,
) -> Result<(), PlotError> {
    orbit_plot_with(
        path,
        title,
        traces,
        &OrbitOptions {
            units,
            ..OrbitOptions::default()
        },
    )
}

/// As [`orbit_plot`], with `options`: the units, the instants marked on
/// the orbits (a triangle pointing down at delevitation, a square at the
/// monitor's trip, a triangle pointing up at re-levitation, each with a
/// legend entry giving its time) and whether the traces are relative to
/// the housing.
///
/// # Errors
/// As [`orbit_plot`]; [`PlotError::BadData`] for an event at a time that
/// is not finite.
pub fn orbit_plot_with(
    path: &Path,
    title: &str,
    traces: &[OrbitTrace],
    options: &OrbitOptions,
) -> Result<(), PlotError> {
    let units = options.units;
    let format = OutputFormat::from_path(path)?;
    if traces.is_empty() {
        return Err(PlotError::NoTraces {
            path: path.to_path_buf(),
        });
    }
    let panels = traces
        .iter()
        .map(|t| Panel::new(path, t, units))
        .collect::<Result<Vec<_>, _>>()?;
    check_events(path, &options.events)?;
    let figure = OrbitFigure {
        title,
        units,
        panels,
        events: &options.events,
        relative: options.relative_to_housing,
    };
    render(path, format, orbit_canvas_size(traces.len()), &figure)
}

/// Checks that every event's time is finite.
pub(crate) fn check_events(path: &Path, events: &[DropEvent]) -> Result<(), PlotError> {
    match events.iter().find(|e| !e.t_s.is_finite()) {
        None => Ok(()),
        Some(e) => Err(PlotError::BadData {
            path: path.to_path_buf(),
            message: format!("the {} is at t = {} s", e.kind.words(), e.t_s),
        }),
    }
}

/// Checks that every value of `values` is finite.
pub(crate) fn check_finite(
    path: &Path,
    bearing: &str,
    field: &'static str,
    values: &[f64],
) -> Result<(), PlotError> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(index) => Err(PlotError::NonFinite {
            path: path.to_path_buf(),
            bearing: bearing.to_string(),
            field,
            index,
            value: values[index],
        }),
    }
}

/// Checks that `a` and `b` have the same length.
pub(crate) fn check_len(
    path: &Path,
    bearing: &str,
    (field, a): (&'static str, &[f64]),
    (other_field, b): (&'static str, &[f64]),
) -> Result<(), PlotError> {
    if a.len() == b.len() {
        Ok(())
    } else {
        Err(PlotError::LengthMismatch {
            path: path.to_path_buf(),
            bearing: bearing.to_string(),
            field,
            len: a.len(),
            other_field,
            other_len: b.len(),
        })
    }
}

/// One bearing's orbit, validated and in plot units.
struct Panel<'a> {
    trace: &'a OrbitTrace,
    /// Orbit points in plot units.
    points: Vec<(f64, f64)>,
    /// Clearance circle radius in plot units.
    radius: f64,
    /// Half-width of both axis ranges.
    half_range: f64,
    t_min: f64,
    t_max: f64,
}

impl<'a> Panel<'a> {
    fn new(path: &Path, trace: &'a OrbitTrace, units: OrbitUnits) -> Result<Self, PlotError> {
        let bearing = trace.bearing.as_str();
        let err_path = || -> PathBuf { path.to_path_buf() };
        if !(trace.clearance_m.is_finite() && trace.clearance_m > 0.0) {
            return Err(PlotError::BadClearance {
                path: err_path(),
                bearing: bearing.to_string(),
                clearance_m: trace.clearance_m,
            });
        }
        check_len(path, bearing, ("x_m", &trace.x_m), ("t_s", &trace.t_s))?;
        check_len(path, bearing, ("y_m", &trace.y_m), ("t_s", &trace.t_s))?;
        if trace.t_s.is_empty() {
            return Err(PlotError::EmptyTrace {
                path: err_path(),
                bearing: bearing.to_string(),
            });
        }
        check_finite(path, bearing, "t_s", &trace.t_s)?;
        check_finite(path, bearing, "x_m", &trace.x_m)?;
        check_finite(path, bearing, "y_m", &trace.y_m)?;

        let scale = match units {
            OrbitUnits::Micrometres => 1e6,
            OrbitUnits::Clearance => 1.0 / trace.clearance_m,
        };
        let points: Vec<(f64, f64)> = trace
            .x_m
            .iter()
            .zip(&trace.y_m)
            .map(|(x, y)| (x * scale, y * scale))
            .collect();
        let radius = trace.clearance_m * scale;
        let extent = points
            .iter()
            .fold(radius, |m, (x, y)| m.max(x.abs()).max(y.abs()));
        let (t_min, t_max) = trace
            .t_s
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), t| {
                (lo.min(*t), hi.max(*t))
            });
        Ok(Self {
            trace,
            points,
            radius,
            half_range: extent * RANGE_PAD,
            t_min,
            t_max,
        })
    }

    /// The orbit point at the sample nearest to `t`, if `t` lies within the
    /// trace's time span widened by one mean sample interval.
    fn point_at(&self, t: f64) -> Option<(f64, f64)> {
        let ts = &self.trace.t_s;
        let n = ts.len();
        let dt = if n > 1 {
            (self.t_max - self.t_min) / (n - 1) as f64
        } else {
            0.0
        };
        if t < self.t_min - dt || t > self.t_max + dt {
            return None;
        }
        let i = ts
            .iter()
            .enumerate()
            .min_by(|a, b| (a.1 - t).abs().total_cmp(&(b.1 - t).abs()))
            .map(|(i, _)| i)?;
        self.points.get(i).copied()
    }

    /// Position of time `t` in the colour map, in [0, 1].
    fn time_fraction(&self, t: f64) -> f64 {
        let span = self.t_max - self.t_min;
        if span > 0.0 {
            (t - self.t_min) / span
        } else {
            0.0
        }
    }

    /// The orbit split into runs of one colour bin each, every run a
    /// polyline, with points closer than `eps` to the previous kept point
    /// dropped (run ends are always kept, so runs join up).
    fn colour_runs(&self, eps: f64) -> Vec<(usize, Vec<(f64, f64)>)> {
        let bin_of = |i: usize| {
            let u = self.time_fraction(self.trace.t_s[i]);
            ((u * COLOUR_BINS as f64) as usize).min(COLOUR_BINS - 1)
        };
        let n = self.points.len();
        let mut runs = Vec::new();
        if n < 2 {
            return runs;
        }
        let eps2 = eps * eps;
        let mut bin = bin_of(0);
        let mut run = vec![self.points[0]];
        for i in 0..n - 1 {
            let b = bin_of(i);
            if b != bin {
                if run.last() != Some(&self.points[i]) {
                    run.push(self.points[i]);
                }
                runs.push((bin, std::mem::replace(&mut run, vec![self.points[i]])));
                bin = b;
            }
            let next = self.points[i + 1];
            let far = run.last().is_none_or(|&(x, y)| {
                let (dx, dy) = (next.0 - x, next.1 - y);
                dx * dx + dy * dy >= eps2
            });
            if far || i + 2 == n {
                run.push(next);
            }
        }
        runs.push((bin, run));
        runs
    }
}

/// The prepared orbit figure.
struct OrbitFigure<'a> {
    title: &'a str,
    units: OrbitUnits,
    panels: Vec<Panel<'a>>,
    events: &'a [DropEvent],
    relative: bool,
}

impl Figure for OrbitFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let body = title_band(root, self.title)?;
        let (cols, rows) = grid(self.panels.len());
        let areas = body.split_evenly((rows as usize, cols as usize));
        for (panel, area) in self.panels.iter().zip(&areas) {
            self.draw_panel(panel, area)?;
        }
        Ok(())
    }
}

impl OrbitFigure<'_> {
    fn draw_panel<DB: DrawingBackend>(
        &self,
        panel: &Panel<'_>,
        area: &DrawingArea<DB, Shift>,
    ) -> DrawResult {
        let heading = format!(
            "{}{} \u{2014} clearance {} \u{b5}m",
            panel.trace.bearing,
            if self.relative {
                " relative to its housing"
            } else {
                ""
            },
            fmt_sig(panel.trace.clearance_m * 1e6, 3)
        );
        let area = area.margin(6, 0, 0, 0).titled(
            &heading,
            TextStyle::from((FONT, 20).into_font()).color(&INK),
        )?;

        // Lay out a square plotting area of side `side`, its label areas,
        // and the legend strip to its right, centred in the panel.
        let (w, h) = area.dim_in_pixel();
        let (w, h) = (w as i32, h as i32);
        let fixed_w = MARGIN + Y_LABEL_AREA + STRIP_GAP + STRIP_W + MARGIN;
        let fixed_h = MARGIN + X_LABEL_AREA + MARGIN;
        let side = (w - fixed_w).min(h - fixed_h).max(50);
        let left = ((w - fixed_w - side) / 2).max(0) + MARGIN;
        let chart_area = area
            .clone()
            .shrink((left, MARGIN), (Y_LABEL_AREA + side, side + X_LABEL_AREA));
        let strip = area.clone().shrink(
            (left + Y_LABEL_AREA + side + STRIP_GAP, MARGIN),
            (STRIP_W, side),
        );

        let l = panel.half_range;
        let mut chart = ChartBuilder::on(&chart_area)
            .x_label_area_size(X_LABEL_AREA)
            .y_label_area_size(Y_LABEL_AREA)
            .build_cartesian_2d(-l..l, -l..l)?;
        let (x_desc, y_desc) = match (self.units, self.relative) {
            (OrbitUnits::Micrometres, false) => ("x (\u{b5}m)", "y (\u{b5}m)"),
            (OrbitUnits::Clearance, false) => ("x / clearance", "y / clearance"),
            (OrbitUnits::Micrometres, true) => (
                "x \u{2212} housing x (\u{b5}m)",
                "y \u{2212} housing y (\u{b5}m)",
            ),
            (OrbitUnits::Clearance, true) => (
                "(x \u{2212} housing x) / clearance",
                "(y \u{2212} housing y) / clearance",
            ),
        };
        house_mesh(&mut chart)
            .x_desc(x_desc)
            .y_desc(y_desc)
            .x_labels(9)
            .y_labels(9)
            .draw()?;

        // Orbit, coloured by time; points closer than half a pixel dropped.
        let eps = 0.5 * 2.0 * l / f64::from(side);
        let width = if panel.points.len() > 20_000 { 1 } else { 2 };
        let runs = panel.colour_runs(eps);
        chart.draw_series(runs.into_iter().map(|(bin, pts)| {
            let colour = viridis((bin as f64 + 0.5) / COLOUR_BINS as f64);
            PathElement::new(pts, colour.stroke_width(width))
        }))?;

        // Clearance circle, over the orbit but translucent so contact shows.
        let circle: Vec<(f64, f64)> = (0..=720)
            .map(|k| {
                let a = TAU * f64::from(k) / 720.0;
                (panel.radius * a.cos(), panel.radius * a.sin())
            })
            .collect();
        chart.draw_series(std::iter::once(PathElement::new(
            circle,
            INK.mix(0.55).stroke_width(2),
        )))?;

        // Start and end markers.
        let (first, last) = match (panel.points.first(), panel.points.last()) {
            (Some(f), Some(l)) => (*f, *l),
            _ => return Ok(()),
        };
        chart.draw_series(std::iter::once(Circle::new(first, 7, START_GREEN.filled())))?;
        chart.draw_series(std::iter::once(Circle::new(first, 7, INK.stroke_width(1))))?;
        chart.draw_series(std::iter::once(Cross::new(
            last,
            8,
            END_RED.stroke_width(3),
        )))?;
        let (bx, by) = chart_area.get_base_pixel();
        for e in self.events {
            if let Some(p) = panel.point_at(e.t_s) {
                let (px, py) = chart.backend_coord(&p);
                let c = event_colour(e.kind);
                draw_event_marker(&chart_area, e.kind, c, (px - bx, py - by))?;
            }
        }

        self.draw_strip(panel, &strip)
    }

    /// The legend and the time colour bar to the right of a panel.
    fn draw_strip<DB: DrawingBackend>(
        &self,
        panel: &Panel<'_>,
        strip: &DrawingArea<DB, Shift>,
    ) -> DrawResult {
        let t = &panel.trace.t_s;
        let span = panel.t_max - panel.t_min;
        let (t_first, t_last) = match (t.first(), t.last()) {
            (Some(f), Some(l)) => (*f, *l),
            _ => return Ok(()),
        };
        let mut entries = vec![
            (
                Swatch::Ring(INK),
                if self.relative {
                    "clearance circle of the housing".to_string()
                } else {
                    "clearance circle".to_string()
                },
            ),
            (
                Swatch::Dot(START_GREEN),
                format!("start, t = {} s", fmt_time(t_first, span)),
            ),
            (
                Swatch::Cross(END_RED),
                format!("end, t = {} s", fmt_time(t_last, span)),
            ),
        ];
        // Each instant on two rows: what, then when (and the detail).
        for e in self.events {
            if panel.point_at(e.t_s).is_none() {
                continue;
            }
            let c = event_colour(e.kind);
            let swatch = match e.kind {
                DropEventKind::Trip => Swatch::Square(c),
                DropEventKind::Delevitation => Swatch::Triangle(c),
                DropEventKind::Relevitation => Swatch::TriangleUp(c),
            };
            entries.push((swatch, e.kind.words().to_string()));
            let when = format!("t = {} s", fmt_time_fine(e.t_s, span));
            entries.push((
                Swatch::Blank,
                if e.detail.is_empty() {
                    when
                } else {
                    format!("{}, {when}", e.detail)
                },
            ));
        }
        let legend_h = draw_legend(strip, (0, 0), &entries)?;

        // Colour bar: time upwards, viridis from first to last sample.
        let (_, strip_h) = strip.dim_in_pixel();
        let top = legend_h + 28;
        strip.draw_text("time (s)", &text(15.0, INK), (0, top))?;
        let bar_top = top + 18;
        let bar_h = strip_h as i32 - bar_top - 8;
        if bar_h < 40 {
            return Ok(());
        }
        let bar_area = strip.clone().shrink((0, bar_top), (110, bar_h));
        let (lo, hi) = if span > 0.0 {
            (panel.t_min, panel.t_max)
        } else {
            (panel.t_min - 0.5, panel.t_min + 0.5)
        };
        let mut bar = ChartBuilder::on(&bar_area)
            .set_label_area_size(LabelAreaPosition::Right, 80)
            .margin_top(8)
            .margin_bottom(8)
            .build_cartesian_2d(0.0..1.0, lo..hi)?;
        let fmt = |v: &f64| fmt_time(*v, hi - lo);
        bar.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_labels(6)
            .y_label_formatter(&fmt)
            .label_style((FONT, 14).into_font().color(&INK))
            .draw()?;
        let steps = 100;
        bar.draw_series((0..steps).map(|k| {
            let a = lo + (hi - lo) * f64::from(k) / f64::from(steps);
            let b = lo + (hi - lo) * f64::from(k + 1) / f64::from(steps);
            let u = (f64::from(k) + 0.5) / f64::from(steps);
            Rectangle::new([(0.0, a), (1.0, b)], viridis(u).filled())
        }))?;
        bar.draw_series(std::iter::once(Rectangle::new(
            [(0.0, lo), (1.0, hi)],
            INK.stroke_width(1),
        )))?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_shapes() {
        assert_eq!(grid(0), (1, 1));
        assert_eq!(grid(1), (1, 1));
        assert_eq!(grid(2), (2, 1));
        assert_eq!(grid(3), (2, 2));
        assert_eq!(grid(4), (2, 2));
        assert_eq!(grid(5), (3, 2));
        assert_eq!(grid(9), (3, 3));
    }

    #[test]
    fn runs_cover_the_orbit_and_join() {
        let n = 1000;
        let trace = OrbitTrace {
            bearing: "NDE".into(),
            clearance_m: 1e-4,
            t_s: (0..n).map(|i| i as f64 * 1e-4).collect(),
            x_m: (0..n).map(|i| 1e-4 * (i as f64 * 0.05).cos()).collect(),
            y_m: (0..n).map(|i| 1e-4 * (i as f64 * 0.05).sin()).collect(),
        };
        let panel = Panel::new(Path::new("o.png"), &trace, OrbitUnits::Clearance).unwrap();
        let runs = panel.colour_runs(0.0);
        assert_eq!(runs.len(), COLOUR_BINS);
        assert_eq!(runs[0].1[0], panel.points[0]);
        assert_eq!(runs.last().unwrap().1.last(), panel.points.last());
        for pair in runs.windows(2) {
            assert_eq!(pair[0].1.last(), pair[1].1.first());
            assert!(pair[0].0 < pair[1].0);
        }
        // With a coarse eps most points go, but the ends stay.
        let coarse = panel.colour_runs(0.5);
        let kept: usize = coarse.iter().map(|r| r.1.len()).sum();
        assert!(kept < n);
        assert_eq!(coarse.last().unwrap().1.last(), panel.points.last());
    }
}
