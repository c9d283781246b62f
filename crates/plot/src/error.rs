//! The error type of the plotting functions.

use std::path::PathBuf;

/// Why a plot could not be made. Every message names the output file.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The output path's extension is neither `.png` nor `.svg`.
    #[error("{}: unknown plot format: the file name must end in .png or .svg", path.display())]
    UnknownFormat {
        /// The output path.
        path: PathBuf,
    },
    /// No traces were given.
    #[error("{}: nothing to plot: no traces given", path.display())]
    NoTraces {
        /// The output path.
        path: PathBuf,
    },
    /// A trace has no samples.
    #[error("{}: bearing '{bearing}': the trace has no samples", path.display())]
    EmptyTrace {
        /// The output path.
        path: PathBuf,
        /// The bearing whose trace is empty.
        bearing: String,
    },
    /// Two vectors of one trace differ in length.
    #[error(
        "{}: bearing '{bearing}': {field} has {len} values but {other_field} has {other_len}",
        path.display()
    )]
    LengthMismatch {
        /// The output path.
        path: PathBuf,
        /// The bearing of the trace.
        bearing: String,
        /// The vector whose length is off.
        field: &'static str,
        /// Its length.
        len: usize,
        /// The vector it is compared with.
        other_field: &'static str,
        /// That vector's length.
        other_len: usize,
    },
    /// A clearance is zero, negative or not finite.
    #[error(
        "{}: bearing '{bearing}': the clearance must be positive and finite, got {clearance_m} m",
        path.display()
    )]
    BadClearance {
        /// The output path.
        path: PathBuf,
        /// The bearing of the trace.
        bearing: String,
        /// The clearance given.
        clearance_m: f64,
    },
    /// A value is NaN or infinite.
    #[error(
        "{}: bearing '{bearing}': {field}[{index}] is not a finite number ({value})",
        path.display()
    )]
    NonFinite {
        /// The output path.
        path: PathBuf,
        /// The bearing of the trace.
        bearing: String,
        /// The vector holding the value.
        field: &'static str,
        /// The index of the value.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A tumbling window ends before it starts.
    #[error(
        "{}: bearing '{bearing}': tumbling window {index} ends before it starts ({t_start_s} s to {t_end_s} s)",
        path.display()
    )]
    BadWindow {
        /// The output path.
        path: PathBuf,
        /// The bearing of the trace.
        bearing: String,
        /// The index of the window.
        index: usize,
        /// Its start in seconds.
        t_start_s: f64,
        /// Its end in seconds.
        t_end_s: f64,
    },
    /// The setpoint is not a finite number.
    #[error("{}: the setpoint must be a finite number, got {value} 1/s", path.display())]
    BadSetpoint {
        /// The output path.
        path: PathBuf,
        /// The setpoint given.
        value: f64,
    },
    /// Study plot data that cannot be drawn (lengths, no finite values).
    #[error("{}: {message}", path.display())]
    BadData {
        /// The output file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The embedded font could not be registered with plotters.
    #[error("cannot register the embedded Noto Sans font with plotters: {message}")]
    Font {
        /// What went wrong.
        message: String,
    },
    /// Drawing or writing the file failed.
    #[error("{}: drawing the plot failed: {message}", path.display())]
    Draw {
        /// The output path.
        path: PathBuf,
        /// What the drawing backend reported.
        message: String,
    },
}
