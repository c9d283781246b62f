//! What an analysis finds, and the observer that sees its samples.

use crate::error::RowUnit;
use std::path::PathBuf;
use touchdown_severity::EventReport;
use touchdown_severity::RegimeSummary;

/// Where the sampling rate came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FsSource {
    /// Given with the analysis (`fs_hz`).
    Given,
    /// Inferred from the time column over this many sample intervals.
    TimeColumn {
        /// The sample intervals the rate was inferred over.
        intervals: u64,
    },
}

/// Where the noise estimate came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NoiseSource {
    /// Given with the analysis (`noise_sigma_m`).
    Given,
    /// Second differences of the lead-in before the event.
    Baseline {
        /// The lead-in samples the estimate is from.
        samples: u64,
    },
}

/// The analysed span of the log.
#[derive(Debug, Clone, PartialEq)]
pub struct EventInfo {
    /// Time of the event's first sample, s (the log's time base).
    pub start_s: f64,
    /// Time of the event's last accepted sample, s.
    pub end_s: f64,
    /// Line (or row, by the report's `row_unit`) of the first sample.
    pub first_line: u64,
    /// Line (or row) of the last accepted sample.
    pub last_line: u64,
    /// Sample slots (`segments + 1`, missing samples included).
    pub samples: u64,
    /// Segments between consecutive sample slots, the `N` that Vvala
    /// divides by.
    pub segments: u64,
    /// Rotor speed at the first sample, rpm (`None`: no speed column).
    pub speed_rpm_start: Option<f64>,
    /// Rotor speed at the last sample that has one, rpm.
    pub speed_rpm_end: Option<f64>,
}

/// One bearing's figures.
#[derive(Debug, Clone, PartialEq)]
pub struct BearingReport {
    /// The bearing's name (`de` for columns `de_x`, `de_y`).
    pub name: String,
    /// The column of the rotor's x position at the bearing.
    pub x_column: String,
    /// The column of the rotor's y position at the bearing.
    pub y_column: String,
    /// Vval, Vvala and the Dval of the windows, in clearance radii
    /// (docs/design.md section 2).
    pub severity: EventReport,
    /// The sensor noise, standard deviation per axis, m (`None`: neither
    /// given nor estimated).
    pub noise_sigma_m: Option<f64>,
    /// Where `noise_sigma_m` came from.
    pub noise_source: Option<NoiseSource>,
    /// The noise floor of Vval, `fs * sigma * sqrt(pi) / r`, 1/s: the mean
    /// segment length of white noise of standard deviation `sigma` per axis
    /// is `sigma * sqrt(pi)` (docs/design.md section 2).
    pub noise_floor_per_s: Option<f64>,
    /// Time in each whirl regime.
    pub regimes: RegimeSummary,
}

/// The whole analysis.
#[derive(Debug, Clone, PartialEq)]
pub struct AnalysisReport {
    /// The log analysed.
    pub path: PathBuf,
    /// What the event's `first_line`, `last_line` and the bad-row numbers
    /// count: lines of a text log, or rows of a log without lines.
    pub row_unit: RowUnit,
    /// The sampling rate `fs`, Hz.
    pub fs_hz: f64,
    /// Where `fs_hz` came from.
    pub fs_source: FsSource,
    /// The analysed span of the log.
    pub event: EventInfo,
    /// The figures of each backup bearing, in the order of the log's
    /// columns.
    pub bearings: Vec<BearingReport>,
    /// Data rows read (up to the end of the event).
    pub rows_read: u64,
    /// Bad rows turned into missing samples (`skip_bad_rows`).
    pub bad_rows_skipped: u64,
    /// First line numbers of skipped rows (at most 10).
    pub bad_row_lines: Vec<u64>,
    /// What the analysis noticed and went on with, one sentence each (notes
    /// on the columns, a time column that disagrees with the given rate,
    /// gaps longer than the window).
    pub warnings: Vec<String>,
}

/// Sees every accepted sample of the event (for plots).
pub trait SampleObserver {
    /// Sample of `bearing` (index into the report's bearings) at `t_s`, with
    /// the sliding window's Dval after it (clearance radii) once the window
    /// spans `n` segments of the event (`None` before).
    fn sample(&mut self, t_s: f64, bearing: usize, x_m: f64, y_m: f64, sliding_dval: Option<f64>);

    /// Called once, before the first sample, with the sampling rate (as
    /// first estimated, when inferred) and the bearings (in the order of the
    /// `bearing` index).
    fn begin(&mut self, _fs_hz: f64, _bearings: &[&str]) {}

    /// Called after the samples of each accepted row: `seq` is the row's
    /// sample slot in the event (counted from its first; missing samples
    /// leave gaps), `speed_rpm` when the log has that column and it parses.
    ///
    /// `amb_on` is the AMB-state column's reading (when the log has one).
    fn row(&mut self, _seq: u64, _t_s: f64, _speed_rpm: Option<f64>, _amb_on: Option<bool>) {}

    /// Whether the observer looks at the samples and rows at all. One that
    /// does not ([`NoObserver`]) lets an analysis of a log in memory score
    /// each bearing's columns on their own, in parallel, without calling
    /// [`SampleObserver::sample`] or [`SampleObserver::row`].
    fn wants_samples(&self) -> bool {
        true
    }
}

/// An observer that ignores everything.
pub struct NoObserver;

impl SampleObserver for NoObserver {
    #[inline]
    fn sample(&mut self, _: f64, _: usize, _: f64, _: f64, _: Option<f64>) {}

    fn wants_samples(&self) -> bool {
        false
    }
}
