//! Orbit and Vval plots for rotor-drop events, as PNG or SVG files.
//!
//! The figures:
//!
//! * [`orbit_plot`]: the rotor-centre orbit inside each backup bearing's
//!   clearance circle, coloured by time, one square panel per bearing;
//! * [`vval_plot`]: the sliding-window Vval over time with the tumbling
//!   windows as bars and an optional setpoint, one panel per bearing;
//! * [`drop_plot`]: a drop's contact force, inner-race speed and rotor
//!   speed over time, per bearing;
//! * the instants of a drop ([`DropEvent`]: delevitation, the monitor's
//!   trip, re-levitation) marked on the orbit ([`orbit_plot_with`]), Vval
//!   ([`vval_plot_with`]) and drop plots;
//! * for parametric studies, [`heatmap_plot`] (a metric over two axes, a
//!   panel per value of a third, log axes where the sweep is logarithmic)
//!   and [`line_plot`] (metrics over one axis, replicate spread as bands
//!   that the legend names, [`line_plot_with_band`]);
//! * [`campbell_plot`]: a rig's Campbell diagram (closed-loop damped natural
//!   frequencies over speed by whirl direction, with the synchronous line);
//! * [`unbalance_plot`]: steady-state unbalance response amplitude and
//!   phase over speed per plane;
//! * [`sensitivity_plot`]: the AMB loops' output sensitivity over frequency
//!   with the ISO 14839-3 zone limits.
//!
//! The output format follows the file extension (`.png` or `.svg`, see
//! [`OutputFormat::from_path`]). Text is drawn with Noto Sans embedded in the
//! binary and registered with plotters on first use, so plots render on a
//! machine without any system fonts; [`register_embedded_font`] is public for
//! callers that draw with plotters themselves (e.g. a benchmark harness).
//!
//! Long traces (hundreds of thousands of samples) are thinned to what the
//! pixels can show before drawing; for callers that stream a log of unknown
//! length, [`StrideDecimator`] and [`PeakDecimator`] keep a bounded number
//! of them.
//!
//! ```no_run
//! use std::path::Path;
//! use touchdown_plot::{orbit_plot, vval_plot, OrbitTrace, OrbitUnits, TumblingWindow, VvalTrace};
//!
//! let orbit = OrbitTrace {
//!     bearing: "DE".into(),
//!     clearance_m: 250e-6,
//!     t_s: vec![0.0, 1e-4, 2e-4],
//!     x_m: vec![0.0, 10e-6, 30e-6],
//!     y_m: vec![0.0, -50e-6, -120e-6],
//! };
//! orbit_plot(Path::new("orbit.png"), "Drop 17", &[orbit], OrbitUnits::Micrometres)?;
//!
//! let vval = VvalTrace {
//!     bearing: "DE".into(),
//!     t_s: vec![0.1, 0.2],
//!     sliding_per_s: vec![40.0, 55.0],
//!     windows: vec![TumblingWindow { t_start_s: 0.0, t_end_s: 0.1, vval_per_s: 38.0 }],
//! };
//! vval_plot(Path::new("vval.svg"), "Drop 17", &[vval], Some(50.0))?;
//! # Ok::<(), touchdown_plot::PlotError>(())
//! ```

#![warn(missing_docs)]

mod campbell;
mod decimate;
mod draw;
mod droptime;
mod error;
mod font;
mod glyphs;
mod orbit;
mod sensitivity;
mod study;
mod vval;

use std::path::Path;

pub use campbell::{campbell_plot, unbalance_plot, CampbellPoint, ResponseTrace, WhirlDirection};
pub use decimate::{PeakDecimator, StrideDecimator};
pub use droptime::{drop_canvas_size, drop_plot, DropTrace};
pub use error::PlotError;
pub use font::register_embedded_font;
pub use orbit::{orbit_canvas_size, orbit_plot, orbit_plot_with, OrbitOptions};
pub use sensitivity::{sensitivity_plot, SensitivityTrace};
pub use study::{
    heatmap_plot, line_plot, line_plot_with_band, HeatmapAxes, HeatmapPanel, LineAxes, StudyLine,
};
pub use vval::{vval_canvas_size, vval_plot, vval_plot_with};

/// The file format of a plot, chosen from the output path's extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum OutputFormat {
    /// A raster image (`.png`).
    Png,
    /// A vector image (`.svg`).
    Svg,
}

impl OutputFormat {
    /// The format for `path` from its extension, compared case-insensitively:
    /// `.png` or `.svg`. Anything else (or no extension) is
    /// [`PlotError::UnknownFormat`] naming the path.
    pub fn from_path(path: &Path) -> Result<Self, PlotError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("png") => Ok(Self::Png),
            Some("svg") => Ok(Self::Svg),
            _ => Err(PlotError::UnknownFormat {
                path: path.to_path_buf(),
            }),
        }
    }
}

/// The unit of the axes of an orbit plot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum OrbitUnits {
    /// Displacements in micrometres; the clearance circle has radius
    /// `clearance_m * 1e6`.
    #[default]
    Micrometres,
    /// Displacements divided by the bearing's radial clearance; the clearance
    /// circle is the unit circle.
    Clearance,
}

/// The rotor-centre orbit at one backup-bearing plane.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct OrbitTrace {
    /// Name of the backup bearing (shown in the panel title).
    pub bearing: String,
    /// Radial clearance of the bearing in metres; must be positive.
    pub clearance_m: f64,
    /// Time of each sample in seconds.
    pub t_s: Vec<f64>,
    /// Horizontal position of the rotor centre relative to the bearing
    /// centre, in metres.
    pub x_m: Vec<f64>,
    /// Vertical position of the rotor centre relative to the bearing centre,
    /// in metres.
    pub y_m: Vec<f64>,
}

/// Vval over time at one backup bearing.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct VvalTrace {
    /// Name of the backup bearing (shown in the panel title).
    pub bearing: String,
    /// Time of each sliding value, in seconds.
    pub t_s: Vec<f64>,
    /// Sliding-window Vval (1/s) at the times in `t_s`.
    pub sliding_per_s: Vec<f64>,
    /// The complete tumbling windows and their Vval.
    pub windows: Vec<TumblingWindow>,
}

/// One tumbling window and its Vval.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TumblingWindow {
    /// Start of the window in seconds.
    pub t_start_s: f64,
    /// End of the window in seconds (not before `t_start_s`).
    pub t_end_s: f64,
    /// Vval of the window in 1/s.
    pub vval_per_s: f64,
}

/// What happened at a marked instant of a drop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DropEventKind {
    /// The AMBs switched off: the rotor starts to fall (`amb_on` 1 to 0).
    Delevitation,
    /// The monitor raised *relevitate* on this sample.
    Trip,
    /// The AMBs switched back on (`amb_on` 0 to 1).
    Relevitation,
}

impl DropEventKind {
    /// The words of a legend entry ("delevitation (AMBs off)").
    pub fn words(self) -> &'static str {
        match self {
            Self::Delevitation => "delevitation (AMBs off)",
            Self::Trip => "monitor trip",
            Self::Relevitation => "re-levitation (AMBs on)",
        }
    }
}

/// An instant of a drop marked on its figures: a vertical line on time
/// axes, a marker on the orbit at the sample nearest to it, each with a
/// legend entry `<what>, t = <t_s> s`.
#[derive(Debug, Clone, PartialEq)]
pub struct DropEvent {
    /// What happened.
    pub kind: DropEventKind,
    /// When, s (the time base of the traces).
    pub t_s: f64,
    /// Words added to the legend entry in parentheses (the trip's bearing
    /// and level), or empty.
    pub detail: String,
}
