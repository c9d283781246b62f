//! The drop plot: contact force, inner-race speed and rotor speed over
//! time, per backup bearing.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::draw::{
    draw_event_lines, draw_legend, event_entry, house_mesh, legend_width, render, title_band,
    DrawResult, Figure, Swatch, FONT, INK, TAB10, TITLE_H,
};
use crate::orbit::{check_events, check_finite, check_len};
use crate::vval::envelope;
use crate::{DropEvent, OutputFormat, PlotError};

/// Width of the canvas in pixels.
const CANVAS_W: u32 = 1200;
/// Height of one bearing's pair of charts in pixels.
const PANEL_H: u32 = 560;
const MARGIN: i32 = 10;
const Y_LABEL_AREA: i32 = 84;
const X_LABEL_AREA: i32 = 50;
const STRIP_GAP: i32 = 24;
const STRIP_W: i32 = 200;

/// Colour of the contact force.
const FORCE: RGBColor = TAB10[3];
/// Colour of the rotor speed.
const ROTOR: RGBColor = TAB10[0];
/// Colour of the inner-race speed.
const RACE: RGBColor = TAB10[1];

/// One backup bearing's time series of a drop.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DropTrace {
    /// Name of the backup bearing (shown in the panel title).
    pub bearing: String,
    /// Time of each sample, s.
    pub t_s: Vec<f64>,
    /// Normal contact force between the rotor and the inner race, N.
    pub normal_force_n: Vec<f64>,
    /// Inner-race speed, rpm.
    pub race_speed_rpm: Vec<f64>,
    /// Rotor speed, rpm.
    pub rotor_speed_rpm: Vec<f64>,
}

/// The canvas size in pixels (width, height) of a drop plot of `n_traces`
/// bearings.
pub fn drop_canvas_size(n_traces: usize) -> (u32, u32) {
    (CANVAS_W, TITLE_H + n_traces.max(1) as u32 * PANEL_H)
}

/// Draws each bearing's contact force (upper chart, N) and inner-race and
/// rotor speeds (lower chart, rpm) against time and writes it to `path`
/// (`.png` or `.svg`, see [`OutputFormat::from_path`]), with the instants
/// of `events` as vertical lines across both charts, each with a legend
/// entry giving its time. The canvas size is [`drop_canvas_size`].
///
/// # Errors
/// [`PlotError::UnknownFormat`] for an extension other than png/svg;
/// [`PlotError::NoTraces`], [`PlotError::EmptyTrace`],
/// [`PlotError::LengthMismatch`], [`PlotError::NonFinite`] or
/// [`PlotError::BadData`] (an event not at a finite time) for bad input;
/// [`PlotError::Draw`] when drawing or writing the file fails.
pub fn drop_plot(
    path: &Path,
    title: &str,
    traces: &[DropTrace],
    events: &[DropEvent],
) -> Result<(), PlotError> {
    let format = OutputFormat::from_path(path)?;
    if traces.is_empty() {
        return Err(PlotError::NoTraces {
            path: path.to_path_buf(),
        });
    }
    for tr in traces {
        let b = tr.bearing.as_str();
        for (field, v) in [
            ("normal_force_n", &tr.normal_force_n),
            ("race_speed_rpm", &tr.race_speed_rpm),
            ("rotor_speed_rpm", &tr.rotor_speed_rpm),
        ] {
            check_len(path, b, (field, v), ("t_s", &tr.t_s))?;
        }
        if tr.t_s.is_empty() {
            return Err(PlotError::EmptyTrace {
                path: path.to_path_buf(),
                bearing: b.to_string(),
            });
        }
        check_finite(path, b, "t_s", &tr.t_s)?;
        check_finite(path, b, "normal_force_n", &tr.normal_force_n)?;
        check_finite(path, b, "race_speed_rpm", &tr.race_speed_rpm)?;
        check_finite(path, b, "rotor_speed_rpm", &tr.rotor_speed_rpm)?;
    }
    check_events(path, events)?;
    let (lo, hi) = traces
        .iter()
        .flat_map(|tr| tr.t_s.iter().copied())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), t| {
            (lo.min(t), hi.max(t))
        });
    let (t_lo, t_hi) = if hi > lo {
        (lo, hi)
    } else {
        (lo - 0.5, lo + 0.5)
    };
    let figure = DropFigure {
        title,
        traces,
        events,
        t: (t_lo, t_hi),
    };
    render(path, format, drop_canvas_size(traces.len()), &figure)
}

/// The range of `values` from zero (or below), padded above.
fn y_range<'a>(values: impl Iterator<Item = &'a f64>) -> (f64, f64) {
    let (lo, hi) = values.fold((0.0_f64, 0.0_f64), |(lo, hi), v| (lo.min(*v), hi.max(*v)));
    if hi > lo {
        (lo, hi + 0.08 * (hi - lo))
    } else {
        (lo, lo + 1.0)
    }
}

struct DropFigure<'a> {
    title: &'a str,
    traces: &'a [DropTrace],
    events: &'a [DropEvent],
    t: (f64, f64),
}

impl Figure for DropFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let body = title_band(root, self.title)?;
        let areas = body.split_evenly((self.traces.len(), 1));
        for (trace, area) in self.traces.iter().zip(&areas) {
            self.draw_panel(trace, area)?;
        }
        Ok(())
    }
}

impl DropFigure<'_> {
    fn draw_panel<DB: DrawingBackend>(
        &self,
        trace: &DropTrace,
        area: &DrawingArea<DB, Shift>,
    ) -> DrawResult {
        let (t_lo, t_hi) = self.t;
        let mut entries = vec![
            (Swatch::Line(FORCE, 2), "contact force".to_string()),
            (Swatch::Line(ROTOR, 2), "rotor speed".to_string()),
            (Swatch::Line(RACE, 2), "inner-race speed".to_string()),
        ];
        for e in self
            .events
            .iter()
            .filter(|e| e.t_s >= t_lo && e.t_s <= t_hi)
        {
            entries.push(event_entry(e, t_hi - t_lo));
        }
        let strip_w = legend_width(area, &entries)?.max(STRIP_W);
        let (w, h) = area.dim_in_pixel();
        let (w, h) = (w as i32, h as i32);
        let chart_w = w - STRIP_GAP - strip_w - MARGIN;
        let charts = area.clone().shrink((0, 0), (chart_w, h));
        let strip = area
            .clone()
            .shrink((chart_w + STRIP_GAP, 0), (strip_w, h - MARGIN));
        let (upper, lower) = charts.split_vertically(h / 2);

        let columns = (chart_w - Y_LABEL_AREA - 2 * MARGIN).max(1) as usize;
        let thin = |v: &[f64]| envelope(&trace.t_s, v, (t_lo, t_hi), columns);

        let max_force = trace.normal_force_n.iter().copied().fold(0.0, f64::max);
        let heading = format!(
            "{} \u{2014} contact force and speeds (max force {:.0} N)",
            trace.bearing, max_force
        );
        let force_y = y_range(trace.normal_force_n.iter());
        let mut chart = ChartBuilder::on(&upper)
            .caption(&heading, (FONT, 18).into_font().color(&INK))
            .margin(MARGIN)
            .x_label_area_size(X_LABEL_AREA)
            .y_label_area_size(Y_LABEL_AREA)
            .build_cartesian_2d(t_lo..t_hi, force_y.0..force_y.1)?;
        house_mesh(&mut chart)
            .x_desc("time (s)")
            .y_desc("contact force (N)")
            .x_labels(12)
            .y_labels(6)
            .draw()?;
        draw_event_lines(&mut chart, self.events, (t_lo, t_hi), force_y)?;
        chart.draw_series(std::iter::once(PathElement::new(
            thin(&trace.normal_force_n),
            FORCE.stroke_width(1),
        )))?;

        let speed_y = y_range(
            trace
                .race_speed_rpm
                .iter()
                .chain(trace.rotor_speed_rpm.iter()),
        );
        let mut chart = ChartBuilder::on(&lower)
            .margin(MARGIN)
            .x_label_area_size(X_LABEL_AREA)
            .y_label_area_size(Y_LABEL_AREA)
            .build_cartesian_2d(t_lo..t_hi, speed_y.0..speed_y.1)?;
        house_mesh(&mut chart)
            .x_desc("time (s)")
            .y_desc("speed (rpm)")
            .x_labels(12)
            .y_labels(6)
            .draw()?;
        draw_event_lines(&mut chart, self.events, (t_lo, t_hi), speed_y)?;
        chart.draw_series(std::iter::once(PathElement::new(
            thin(&trace.rotor_speed_rpm),
            ROTOR.stroke_width(2),
        )))?;
        chart.draw_series(std::iter::once(PathElement::new(
            thin(&trace.race_speed_rpm),
            RACE.stroke_width(2),
        )))?;

        let (_, strip_h) = strip.dim_in_pixel();
        let legend_top = (strip_h as i32 / 2 - 12 * entries.len() as i32 - 8).max(8);
        draw_legend(&strip, (0, legend_top), &entries)?;
        Ok(())
    }
}
