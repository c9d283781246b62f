//! What can stop a calibration.

use std::path::PathBuf;

/// A calibration that cannot start or cannot go on.
#[derive(Debug, thiserror::Error)]
pub enum CalibrationError {
    /// A file (the calibration file, its rig) cannot be read.
    #[error("cannot read {}: {source}", path.display())]
    Read {
        /// The file that was to be read.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// The calibration file is wrong: `key` names the value (e.g.
    /// `parameters[1].max`), `reason` what is wrong with it.
    #[error("{}: {key}: {reason}", file.display())]
    Invalid {
        /// The calibration file.
        file: PathBuf,
        /// The key path of the wrong value, e.g. `parameters[1].max`.
        key: String,
        /// What is wrong with it.
        reason: String,
    },
    /// An output (calibrated rig, report, cache) cannot be written.
    #[error("cannot write {}: {source}", path.display())]
    Write {
        /// The file that was to be written.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// The starting point itself cannot be simulated (every member of a
    /// drop fails): nothing to calibrate from.
    #[error("the starting point cannot be simulated: {0}")]
    Simulation(String),
    /// A plot of the report cannot be drawn.
    #[error(transparent)]
    Plot(#[from] touchdown_plot::PlotError),
    /// The thread pool cannot be started.
    #[error("threads: {0}")]
    Threads(String),
}

impl CalibrationError {
    /// True for errors in the input (the file, its keys, its logs), false
    /// for I/O and simulation failures.
    pub fn is_bad_input(&self) -> bool {
        matches!(self, CalibrationError::Invalid { .. })
    }
}
