//! Scoring a drop log: select the event, feed every bearing's samples to the
//! severity engine, estimate the noise floor from the levitated lead-in,
//! classify the whirl regimes.

mod json;
mod layout;
mod options;
mod report;
mod scan;
mod timebase;

pub use layout::{layout, Layout};
pub use options::{AnalyzeOptions, Clearances};
pub use report::{
    AnalysisReport, BearingReport, EventInfo, FsSource, NoObserver, NoiseSource, SampleObserver,
};

use crate::error::{num, LogError, SettingError};
use crate::memory::MemoryLog;
use crate::reader::{for_each_row, LogSource, ReadPlan};
use scan::{EventPlan, Scan};
use std::path::Path;
use timebase::infer_fs;

/// What an analysis reads: a log file, or columns in memory.
#[derive(Clone, Copy)]
pub(crate) enum Input<'a> {
    /// The log at this path (`-`: standard input).
    File(&'a Path),
    /// Columns in memory.
    Memory(&'a MemoryLog),
}

impl<'a> Input<'a> {
    /// The path, or the in-memory log's name, for reports and messages.
    fn path(self) -> &'a Path {
        match self {
            Input::File(p) => p,
            Input::Memory(m) => m.name(),
        }
    }

    /// Opens the input from its first row (again, for a second pass).
    pub(crate) fn open(&self, delimiter: u8) -> Result<LogSource, LogError> {
        match self {
            Input::File(p) => LogSource::open(p, delimiter),
            Input::Memory(m) => Ok(m.source(delimiter)),
        }
    }

    /// Whether this is standard input (read once only).
    fn is_stdin(&self) -> bool {
        matches!(self, Input::File(p) if *p == Path::new("-"))
    }
}

/// Analyses the log at `path` (`-`: standard input, when `fs` is given).
pub fn analyze(
    path: &Path,
    opts: &AnalyzeOptions,
    observer: &mut impl SampleObserver,
) -> Result<AnalysisReport, LogError> {
    analyze_input(Input::File(path), opts, observer)
}

/// Analyses a log held in memory, exactly as a log file of the same columns
/// (and the same options) is analysed; row numbers in the report and in
/// messages count from 1.
///
/// With an observer that does not want the samples
/// ([`SampleObserver::wants_samples`], [`NoObserver`]) each bearing's
/// columns are scored on their own, the bearings on up to `opts.threads`
/// threads, to the same figures bit for bit; a log with a bad row up to the
/// end of the event is read row by row, which reports (or skips) the row as
/// in a file.
pub fn analyze_memory(
    log: &MemoryLog,
    opts: &AnalyzeOptions,
    observer: &mut impl SampleObserver,
) -> Result<AnalysisReport, LogError> {
    analyze_input(Input::Memory(log), opts, observer)
}

fn analyze_input(
    input: Input<'_>,
    opts: &AnalyzeOptions,
    observer: &mut impl SampleObserver,
) -> Result<AnalysisReport, LogError> {
    let path = input.path();
    let src = input.open(opts.delimiter)?;
    let unit = src.row_unit;
    let lay = layout(&src, opts)?;
    let mut warnings = lay.notes.clone();
    let event_err = |message: String| LogError::Event {
        path: path.to_path_buf(),
        message,
    };
    if let Some(fs) = opts.fs_hz {
        if !(fs.is_finite() && (1e-3..=1e9).contains(&fs)) {
            return Err(SettingError::SampleRate(fs).into());
        }
    }
    if let Some(s) = opts.noise_sigma_m {
        if !(s.is_finite() && s >= 0.0) {
            return Err(SettingError::NoiseSigma(s).into());
        }
    }
    if let Some(s) = opts.start_s {
        if !s.is_finite() {
            return Err(SettingError::Start(s).into());
        }
    }
    // With the sampling rate given, the timestamps place the rows only if they agree
    // with it; otherwise rows are placed by their index.
    let mut t_agrees = true;
    let fs_probe = match (opts.fs_hz, lay.t_col) {
        (Some(fs), Some((c, scale))) if !input.is_stdin() => {
            match infer_fs(input, opts, c, scale) {
                Ok(f) if (f / fs - 1.0).abs() <= 0.01 => {}
                Ok(f) => {
                    t_agrees = false;
                    warnings.push(format!(
                        "the time column's spacing gives {} Hz, not the given sampling rate {} Hz: rows are placed by their order, t is not used for the time base",
                        num(f),
                        num(fs)
                    ));
                }
                Err(_) => {
                    t_agrees = false;
                    warnings.push(
                        "the time column gives no rate: rows are placed by their order, t is not used for the time base".into(),
                    );
                }
            }
            fs
        }
        (Some(fs), _) => fs,
        (None, Some((c, scale))) => {
            if input.is_stdin() {
                return Err(SettingError::SampleRateForStdin.into());
            }
            infer_fs(input, opts, c, scale)?
        }
        (None, None) => unreachable!("layout() requires a time column or a sampling rate"),
    };
    let dt = 1.0 / fs_probe;
    let window = match opts.window_s {
        Some(w) if w.is_finite() && w > 0.0 && (w * fs_probe).round() >= 1.0 => {
            (w * fs_probe).round() as u64
        }
        Some(w) => {
            return Err(SettingError::Window {
                window_s: w,
                period_s: dt,
            }
            .into())
        }
        None => opts.window,
    };
    let end_segments = match opts.duration_s {
        Some(d) if d.is_finite() && d > 0.0 && d * fs_probe < 1e15 => {
            Some((d * fs_probe).round() as u64)
        }
        Some(d) => return Err(SettingError::Duration(d).into()),
        None => None,
    };
    if let Some(m) = end_segments {
        if m < window {
            return Err(event_err(format!(
                "the window of {} segments is longer than the event ({m} segments = {} s at {} Hz)",
                window,
                num(opts.duration_s.unwrap_or(0.0)),
                num(fs_probe)
            )));
        }
    }
    let plan = EventPlan {
        fs_probe,
        t_agrees,
        window,
        end_segments,
    };
    let names = src.header.names.clone();
    let mut begun = false;
    if let Input::Memory(log) = input {
        if !observer.wants_samples() {
            // Column by column; a log with a bad row (or a value the
            // columnar scan does not take) goes through the rows instead,
            // which say what is wrong where.
            let mut scan = Scan::new(
                path,
                opts,
                unit,
                lay.clone(),
                names.clone(),
                plan,
                warnings.clone(),
                observer,
            )?;
            scan.begin();
            begun = true;
            if let Some(report) = scan.columnar(log) {
                return report;
            }
        }
    }
    let mut scan = Scan::new(path, opts, unit, lay, names, plan, warnings, observer)?;
    if !begun {
        scan.begin();
    }
    let (read, lenient) = scan.columns();
    let read_plan = ReadPlan::with_lenient(&src.header, opts.delimiter, read, lenient);
    let stats = for_each_row(src, &read_plan, opts.threads, |row| scan.row(row))?;
    scan.finish(stats)
}
