//! The Vval plot: sliding and tumbling Vval over time, per bearing.

use std::path::Path;

use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

use crate::draw::{
    draw_event_lines, draw_legend, event_entry, fmt_sig, house_mesh, legend_width, render, text,
    title_band, DrawResult, Figure, Swatch, FONT, INK, SETPOINT_RED, SLIDING_BLUE, TITLE_H,
    TUMBLING_ORANGE,
};
use crate::orbit::{check_events, check_finite, check_len};
use crate::{DropEvent, OutputFormat, PlotError, VvalTrace};

/// Width of the canvas in pixels.
const CANVAS_W: u32 = 1200;
/// Height of one bearing panel in pixels.
const PANEL_H: u32 = 340;
const MARGIN: i32 = 10;
const Y_LABEL_AREA: i32 = 80;
const X_LABEL_AREA: i32 = 50;
/// Gap between the plotting area and the legend (holds the setpoint label).
const STRIP_GAP: i32 = 76;
const STRIP_W: i32 = 200;

/// The canvas size in pixels (width, height) of a Vval plot of `n_traces`
/// bearings.
pub fn vval_canvas_size(n_traces: usize) -> (u32, u32) {
    (CANVAS_W, TITLE_H + n_traces.max(1) as u32 * PANEL_H)
}

/// Draws the Vval of each bearing over time and writes it to `path` (`.png`
/// or `.svg`, see [`OutputFormat::from_path`]).
///
/// One panel per bearing, stacked vertically on a common time axis: the
/// sliding-window Vval as a line, each tumbling window as a bar over
/// `[t_start, t_end]` at its value, and, if `setpoint_per_s` is given, a
/// dashed horizontal line labelled "setpoint". The canvas size is
/// [`vval_canvas_size`].
///
/// A trace needs sliding values or tumbling windows (or both).
///
/// # Errors
/// [`PlotError::UnknownFormat`] for an extension other than png/svg;
/// [`PlotError::NoTraces`], [`PlotError::EmptyTrace`],
/// [`PlotError::LengthMismatch`], [`PlotError::NonFinite`],
/// [`PlotError::BadWindow`] or [`PlotError::BadSetpoint`] for bad input;
/// [`PlotError::Draw`] when drawing or writing the file fails.
pub fn vval_plot(
    path: &Path,
    title: &str,
    traces: &[VvalTrace],
    setpoint_per_s: Option<f64>,
) -> Result<(), PlotError> {
    vval_plot_with(path, title, traces, setpoint_per_s, &[])
}

/// As [`vval_plot`], with the instants of `events` (delevitation, the
/// monitor's trip, re-levitation) drawn as vertical lines across every
/// panel, each with a legend entry giving its time. An event outside the
/// time axis is left out.
///
/// # Errors
/// As [`vval_plot`]; [`PlotError::BadData`] for an event at a time that is
/// not finite.
pub fn vval_plot_with(
    path: &Path,
    title: &str,
    traces: &[VvalTrace],
    setpoint_per_s: Option<f64>,
    events: &[DropEvent],
) -> Result<(), PlotError> {
    let format = OutputFormat::from_path(path)?;
    if traces.is_empty() {
        return Err(PlotError::NoTraces {
            path: path.to_path_buf(),
        });
    }
    if let Some(value) = setpoint_per_s.filter(|v| !v.is_finite()) {
        return Err(PlotError::BadSetpoint {
            path: path.to_path_buf(),
            value,
        });
    }
    for trace in traces {
        validate(path, trace)?;
    }
    check_events(path, events)?;
    let (t_lo, t_hi) = time_range(traces);
    let figure = VvalFigure {
        title,
        traces,
        setpoint: setpoint_per_s,
        events,
        t_lo,
        t_hi,
    };
    render(path, format, vval_canvas_size(traces.len()), &figure)
}

/// Checks one trace: matching lengths, finite values, sane windows, and
/// something to draw.
fn validate(path: &Path, trace: &VvalTrace) -> Result<(), PlotError> {
    let bearing = trace.bearing.as_str();
    check_len(
        path,
        bearing,
        ("sliding_per_s", &trace.sliding_per_s),
        ("t_s", &trace.t_s),
    )?;
    if trace.t_s.is_empty() && trace.windows.is_empty() {
        return Err(PlotError::EmptyTrace {
            path: path.to_path_buf(),
            bearing: bearing.to_string(),
        });
    }
    check_finite(path, bearing, "t_s", &trace.t_s)?;
    check_finite(path, bearing, "sliding_per_s", &trace.sliding_per_s)?;
    for (index, w) in trace.windows.iter().enumerate() {
        for (field, value) in [
            ("windows.t_start_s", w.t_start_s),
            ("windows.t_end_s", w.t_end_s),
            ("windows.vval_per_s", w.vval_per_s),
        ] {
            if !value.is_finite() {
                return Err(PlotError::NonFinite {
                    path: path.to_path_buf(),
                    bearing: bearing.to_string(),
                    field,
                    index,
                    value,
                });
            }
        }
        if w.t_end_s < w.t_start_s {
            return Err(PlotError::BadWindow {
                path: path.to_path_buf(),
                bearing: bearing.to_string(),
                index,
                t_start_s: w.t_start_s,
                t_end_s: w.t_end_s,
            });
        }
    }
    Ok(())
}

/// The common time range of all traces (widened if it is a single instant).
fn time_range(traces: &[VvalTrace]) -> (f64, f64) {
    let (lo, hi) = traces
        .iter()
        .flat_map(|tr| {
            tr.t_s
                .iter()
                .copied()
                .chain(tr.windows.iter().flat_map(|w| [w.t_start_s, w.t_end_s]))
        })
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), t| {
            (lo.min(t), hi.max(t))
        });
    if hi > lo {
        (lo, hi)
    } else {
        (lo - 0.5, lo + 0.5)
    }
}

/// Thins a time series to what `columns` pixel columns can show: for each
/// column, the first, minimum, maximum and last point, in time order. Series
/// that are short or not sorted by time are returned whole.
pub(crate) fn envelope(
    t: &[f64],
    v: &[f64],
    (lo, hi): (f64, f64),
    columns: usize,
) -> Vec<(f64, f64)> {
    let all = || t.iter().copied().zip(v.iter().copied()).collect();
    let sorted = t.windows(2).all(|w| w[0] <= w[1]);
    if t.len() <= 4 * columns || !sorted || columns == 0 {
        return all();
    }
    let column_of = |x: f64| (((x - lo) / (hi - lo) * columns as f64) as usize).min(columns - 1);
    let mut out = Vec::with_capacity(4 * columns);
    let mut start = 0;
    while start < t.len() {
        let col = column_of(t[start]);
        let mut end = start + 1;
        while end < t.len() && column_of(t[end]) == col {
            end += 1;
        }
        let (mut i_min, mut i_max) = (start, start);
        for i in start..end {
            if v[i] < v[i_min] {
                i_min = i;
            }
            if v[i] > v[i_max] {
                i_max = i;
            }
        }
        let mut idx = [start, i_min, i_max, end - 1];
        idx.sort_unstable();
        let mut prev = None;
        for i in idx {
            if prev != Some(i) {
                out.push((t[i], v[i]));
                prev = Some(i);
            }
        }
        start = end;
    }
    out
}

/// The prepared Vval figure.
struct VvalFigure<'a> {
    title: &'a str,
    traces: &'a [VvalTrace],
    setpoint: Option<f64>,
    events: &'a [DropEvent],
    t_lo: f64,
    t_hi: f64,
}

impl Figure for VvalFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let body = title_band(root, self.title)?;
        let areas = body.split_evenly((self.traces.len(), 1));
        for (trace, area) in self.traces.iter().zip(&areas) {
            self.draw_panel(root, trace, area)?;
        }
        Ok(())
    }
}

impl VvalFigure<'_> {
    fn draw_panel<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        trace: &VvalTrace,
        area: &DrawingArea<DB, Shift>,
    ) -> DrawResult {
        let max_sliding = trace.sliding_per_s.iter().copied().fold(f64::NAN, f64::max);
        let max_tumbling = trace
            .windows
            .iter()
            .map(|w| w.vval_per_s)
            .fold(f64::NAN, f64::max);
        let mut heading = trace.bearing.clone();
        let mut facts = Vec::new();
        if max_sliding.is_finite() {
            facts.push(format!("max sliding {} 1/s", fmt_sig(max_sliding, 3)));
        }
        if max_tumbling.is_finite() {
            facts.push(format!("max tumbling {} 1/s", fmt_sig(max_tumbling, 3)));
        }
        if !facts.is_empty() {
            heading = format!("{heading} \u{2014} {}", facts.join(", "));
        }

        let mut entries = Vec::new();
        if !trace.t_s.is_empty() {
            entries.push((Swatch::Line(SLIDING_BLUE, 2), "sliding Vval".to_string()));
        }
        if !trace.windows.is_empty() {
            entries.push((Swatch::Bar(TUMBLING_ORANGE), "tumbling Vval".to_string()));
        }
        if let Some(sp) = self.setpoint {
            entries.push((
                Swatch::Dashed(SETPOINT_RED),
                format!("setpoint {} 1/s", fmt_sig(sp, 3)),
            ));
        }
        for e in self
            .events
            .iter()
            .filter(|e| e.t_s >= self.t_lo && e.t_s <= self.t_hi)
        {
            entries.push(event_entry(e, self.t_hi - self.t_lo));
        }
        let strip_w = legend_width(area, &entries)?.max(STRIP_W);
        let (w, h) = area.dim_in_pixel();
        let (w, h) = (w as i32, h as i32);
        let chart_w = w - STRIP_GAP - strip_w - MARGIN;
        let chart_area = area.clone().shrink((0, 0), (chart_w, h));
        let strip = area.clone().shrink(
            (chart_w + STRIP_GAP, 0),
            (strip_w, h - MARGIN - X_LABEL_AREA),
        );

        // y range: zero (or the lowest value) to a little above the highest
        // value, the setpoint included.
        let values = trace
            .sliding_per_s
            .iter()
            .copied()
            .chain(trace.windows.iter().map(|w| w.vval_per_s))
            .chain(self.setpoint);
        let (y_min, y_max) = values.fold((0.0_f64, 0.0_f64), |(lo, hi), v| (lo.min(v), hi.max(v)));
        let y_top = if y_max > y_min {
            y_max + 0.1 * (y_max - y_min)
        } else {
            1.0
        };
        let (t_lo, t_hi) = (self.t_lo, self.t_hi);

        let mut chart = ChartBuilder::on(&chart_area)
            .caption(&heading, (FONT, 18).into_font().color(&INK))
            .margin(MARGIN)
            .x_label_area_size(X_LABEL_AREA)
            .y_label_area_size(Y_LABEL_AREA)
            .build_cartesian_2d(t_lo..t_hi, y_min..y_top)?;
        house_mesh(&mut chart)
            .x_desc("time (s)")
            .y_desc("Vval (1/s)")
            .x_labels(12)
            .y_labels(6)
            .draw()?;

        // Tumbling windows: a light bar from zero with a solid top edge.
        // (y_min is at most zero, so the bars start at zero.)
        let (plot_w, _) = chart.plotting_area().dim_in_pixel();
        let edge = if trace.windows.len() * 8 > plot_w as usize {
            2
        } else {
            3
        };
        chart.draw_series(trace.windows.iter().map(|w| {
            Rectangle::new(
                [(w.t_start_s, 0.0), (w.t_end_s, w.vval_per_s)],
                TUMBLING_ORANGE.mix(0.22).filled(),
            )
        }))?;
        chart.draw_series(trace.windows.iter().map(|w| {
            PathElement::new(
                vec![(w.t_start_s, w.vval_per_s), (w.t_end_s, w.vval_per_s)],
                TUMBLING_ORANGE.stroke_width(edge),
            )
        }))?;

        // Sliding Vval, thinned to the pixel columns of the plot.
        let line = envelope(
            &trace.t_s,
            &trace.sliding_per_s,
            (t_lo, t_hi),
            plot_w as usize,
        );
        if !line.is_empty() {
            chart.draw_series(std::iter::once(PathElement::new(
                line,
                SLIDING_BLUE.stroke_width(2),
            )))?;
        }

        draw_event_lines(&mut chart, self.events, (t_lo, t_hi), (y_min, y_top))?;

        // Setpoint, labelled in the gap right of the plot.
        if let Some(sp) = self.setpoint {
            chart.draw_series(std::iter::once(DashedPathElement::new(
                vec![(t_lo, sp), (t_hi, sp)],
                10,
                6,
                SETPOINT_RED.stroke_width(2),
            )))?;
            let (x, y) = chart.backend_coord(&(t_hi, sp));
            root.draw_text("setpoint", &text(14.0, SETPOINT_RED), (x + 6, y))?;
        }

        let (_, strip_h) = strip.dim_in_pixel();
        let legend_top = (strip_h as i32 / 2 - 12 * entries.len() as i32 - 14).max(8);
        draw_legend(&strip, (0, legend_top), &entries)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn envelope_keeps_extremes_and_order() {
        let n = 100_000;
        let t: Vec<f64> = (0..n).map(|i| i as f64 * 1e-4).collect();
        let mut v: Vec<f64> = (0..n).map(|i| (i as f64 * 1e-3).sin()).collect();
        v[54_321] = 9.0;
        v[12_345] = -9.0;
        let out = envelope(&t, &v, (0.0, t[n - 1]), 500);
        assert!(out.len() <= 4 * 500);
        assert!(out.contains(&(t[54_321], 9.0)));
        assert!(out.contains(&(t[12_345], -9.0)));
        assert_eq!(out.first(), Some(&(t[0], v[0])));
        assert_eq!(out.last(), Some(&(t[n - 1], v[n - 1])));
        assert!(out.windows(2).all(|w| w[0].0 < w[1].0));
    }

    #[test]
    fn envelope_short_or_unsorted_is_whole() {
        let t = [0.0, 2.0, 1.0];
        let v = [1.0, 2.0, 3.0];
        assert_eq!(envelope(&t, &v, (0.0, 2.0), 1).len(), 3);
    }

    #[test]
    fn time_range_widens_an_instant() {
        let tr = VvalTrace {
            bearing: "DE".into(),
            t_s: vec![2.0],
            sliding_per_s: vec![1.0],
            windows: vec![],
        };
        assert_eq!(time_range(&[tr]), (1.5, 2.5));
    }
}
