//! Scoring a drop log: select the event, feed every bearing's samples to the
//! severity engine, estimate the noise floor from the levitated lead-in.

use crate::columns::{
    detect_bearings, resolve_bearings, time_scale, BearingColumns, BearingSpec, LengthUnit,
};
use crate::error::{LogError, RowProblem};
use crate::reader::{for_each_row, Flow, LogSource, ReadPlan};
use std::path::{Path, PathBuf};
use touchdown_severity::{
    noise_floor_per_s, EventReport, EventSeverity, NoiseEstimator, SampleError,
};

/// Clearance radii: one for all bearings and/or one per bearing (metres).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Clearances {
    pub all_m: Option<f64>,
    pub per_bearing_m: Vec<(String, f64)>,
}

impl Clearances {
    /// Adds one `--clearance` argument: `METRES` or `NAME=METRES`.
    pub fn add_arg(&mut self, arg: &str) -> Result<(), String> {
        let parse = |v: &str| -> Result<f64, String> {
            let c: f64 = v
                .trim()
                .parse()
                .map_err(|_| format!("--clearance {arg}: {v:?} is not a number of metres"))?;
            if c.is_finite() && c > 0.0 {
                Ok(c)
            } else {
                Err(format!("--clearance {arg}: a clearance must be > 0 m"))
            }
        };
        match arg.split_once('=') {
            Some((name, v)) => {
                let name = name.trim();
                if self.per_bearing_m.iter().any(|(n, _)| n == name) {
                    return Err(format!("--clearance {name}=...: given twice"));
                }
                self.per_bearing_m.push((name.to_string(), parse(v)?));
            }
            None => {
                if self.all_m.is_some() {
                    return Err("--clearance METRES for all bearings: given twice".into());
                }
                self.all_m = Some(parse(arg)?);
            }
        }
        Ok(())
    }

    fn for_bearing(&self, name: &str) -> Option<f64> {
        self.per_bearing_m
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, c)| *c)
            .or(self.all_m)
    }
}

/// What to analyse and how.
#[derive(Debug, Clone)]
pub struct AnalyzeOptions {
    /// Explicit bearings; empty: found by the `<name>_x`/`<name>_y` convention.
    pub bearings: Vec<BearingSpec>,
    pub clearances: Clearances,
    /// Unit of position columns without a unit suffix.
    pub length_unit: LengthUnit,
    /// Sampling rate; `None`: inferred from the time column.
    pub fs_hz: Option<f64>,
    /// Time column (default `t`); unit from its suffix (`_ms`, `_us`, else s).
    pub time_column: Option<String>,
    /// The event starts at the first sample with `t >= start_s`.
    pub start_s: Option<f64>,
    /// The event spans `duration_s * fs` segments.
    pub duration_s: Option<f64>,
    /// Tumbling (and sliding) window, segments.
    pub window: u64,
    /// Bad rows become missing samples instead of errors.
    pub skip_bad_rows: bool,
    /// Known sensor noise (standard deviation per axis, m).
    pub noise_sigma_m: Option<f64>,
    pub delimiter: u8,
    /// Parsing threads (0: one per core).
    pub threads: usize,
}

impl Default for AnalyzeOptions {
    fn default() -> Self {
        AnalyzeOptions {
            bearings: vec![],
            clearances: Clearances::default(),
            length_unit: LengthUnit::Metre,
            fs_hz: None,
            time_column: None,
            start_s: None,
            duration_s: None,
            window: 1000,
            skip_bad_rows: false,
            noise_sigma_m: None,
            delimiter: b',',
            threads: 0,
        }
    }
}

/// Where the sampling rate came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FsSource {
    Given,
    /// Inferred from the time column over this many sample intervals.
    TimeColumn {
        intervals: u64,
    },
}

/// Where the noise estimate came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NoiseSource {
    Given,
    /// Second differences of the lead-in before the event.
    Baseline {
        samples: u64,
    },
}

/// The analysed span of the log.
#[derive(Debug, Clone, PartialEq)]
pub struct EventInfo {
    pub start_s: f64,
    pub end_s: f64,
    pub first_line: u64,
    pub last_line: u64,
    /// Sample slots (`segments + 1`, missing samples included).
    pub samples: u64,
    pub segments: u64,
    pub speed_rpm_start: Option<f64>,
    pub speed_rpm_end: Option<f64>,
}

/// One bearing's figures.
#[derive(Debug, Clone, PartialEq)]
pub struct BearingReport {
    pub name: String,
    pub x_column: String,
    pub y_column: String,
    pub severity: EventReport,
    pub noise_sigma_m: Option<f64>,
    pub noise_source: Option<NoiseSource>,
    /// `fs * sigma * sqrt(pi) / r`, 1/s.
    pub noise_floor_per_s: Option<f64>,
}

/// The whole analysis.
#[derive(Debug, Clone, PartialEq)]
pub struct AnalysisReport {
    pub path: PathBuf,
    pub fs_hz: f64,
    pub fs_source: FsSource,
    pub event: EventInfo,
    pub bearings: Vec<BearingReport>,
    /// Data rows read (up to the end of the event).
    pub rows_read: u64,
    /// Bad rows turned into missing samples (`skip_bad_rows`).
    pub bad_rows_skipped: u64,
    /// First line numbers of skipped rows (at most 10).
    pub bad_row_lines: Vec<u64>,
    pub warnings: Vec<String>,
}

/// Sees every accepted sample of the event (for plots).
pub trait SampleObserver {
    /// Sample of `bearing` (index into the report's bearings) at `t_s`, with
    /// the sliding window's Dval after it (clearance radii).
    fn sample(&mut self, t_s: f64, bearing: usize, x_m: f64, y_m: f64, sliding_dval: f64);

    /// Called once, before the first sample, with the sampling rate and the
    /// bearings (in the order of the `bearing` index).
    fn begin(&mut self, _fs_hz: f64, _bearings: &[&str]) {}

    /// Called after the samples of each accepted row: `seq` is the row's
    /// slot in the event (data row index minus the event's first; skipped
    /// rows leave gaps), `speed_rpm` when the log has that column.
    fn row(&mut self, _seq: u64, _t_s: f64, _speed_rpm: Option<f64>) {}
}

/// An observer that ignores everything.
pub struct NoObserver;

impl SampleObserver for NoObserver {
    #[inline]
    fn sample(&mut self, _: f64, _: usize, _: f64, _: f64, _: f64) {}
}

/// Intervals of the time column used to infer the sampling rate.
const FS_PROBE_INTERVALS: u64 = 10_000;
/// Time-spacing jitter that earns a warning.
const JITTER_LIMIT: f64 = 0.01;

struct Layout {
    bearings: Vec<BearingColumns>,
    clearances: Vec<f64>,
    t_col: Option<(usize, f64)>,
    speed_col: Option<usize>,
    notes: Vec<String>,
}

fn layout(src: &LogSource, opts: &AnalyzeOptions) -> Result<Layout, LogError> {
    let path = &src.path;
    let header = &src.header;
    let header_err = |message: String| LogError::Header {
        path: path.clone(),
        line: header.line,
        message,
    };
    let t_col = match &opts.time_column {
        Some(name) => {
            let i = header.find(name).ok_or_else(|| {
                header_err(format!(
                    "no time column named {name:?} (columns: {})",
                    header.names.join(", ")
                ))
            })?;
            Some((i, time_scale(&header.names[i])))
        }
        None => header.find("t").map(|i| (i, 1.0)),
    };
    if t_col.is_none() && opts.fs_hz.is_none() {
        return Err(header_err(
            "no time column `t`: name one with --time-column, or give the sampling rate with --fs"
                .into(),
        ));
    }
    let (bearings, notes) = if opts.bearings.is_empty() {
        let (b, notes) = detect_bearings(header, opts.length_unit);
        if b.is_empty() {
            return Err(header_err(format!(
                "no bearing columns found: expected pairs <name>_x, <name>_y (optionally with _m, _mm \
                 or _um), or name them with --bearing NAME=XCOL,YCOL (columns: {})",
                header.names.join(", ")
            )));
        }
        (b, notes)
    } else {
        (
            resolve_bearings(path, header, &opts.bearings, opts.length_unit)?,
            vec![],
        )
    };
    for (name, _) in &opts.clearances.per_bearing_m {
        if !bearings.iter().any(|b| &b.name == name) {
            return Err(LogError::Options(format!(
                "--clearance {name}=...: the log has no bearing {name:?} (bearings: {})",
                bearings
                    .iter()
                    .map(|b| b.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            )));
        }
    }
    let clearances = bearings
        .iter()
        .map(|b| {
            opts.clearances.for_bearing(&b.name).ok_or_else(|| {
                LogError::Options(format!(
                    "no clearance for bearing {:?}: give --clearance {}=METRES or --clearance METRES",
                    b.name, b.name
                ))
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Layout {
        bearings,
        clearances,
        t_col,
        speed_col: header.find("speed_rpm"),
        notes,
    })
}

/// Infers the sampling rate from the first intervals of the time column:
/// `fs = (i_k - i_0) / (t_k - t_0)` over row indices `i` (so skipped rows
/// keep their slots).
fn infer_fs(
    path: &Path,
    opts: &AnalyzeOptions,
    t_col: usize,
    t_scale: f64,
) -> Result<(f64, u64), LogError> {
    let src = LogSource::open(path, opts.delimiter)?;
    let plan = ReadPlan::new(&src.header, opts.delimiter, &[t_col]);
    let mut first: Option<(u64, f64)> = None;
    let mut last: Option<(u64, f64)> = None;
    let stats = for_each_row(src, &plan, 1, |row| {
        if let Ok(v) = row.values {
            let t = v[0] * t_scale;
            match first {
                None => first = Some((row.index, t)),
                Some((i0, _)) => {
                    last = Some((row.index, t));
                    if row.index - i0 >= FS_PROBE_INTERVALS {
                        return Ok(Flow::Stop);
                    }
                }
            }
        }
        Ok(Flow::Continue)
    })?;
    if stats.rows == 0 {
        return Err(LogError::NoData {
            path: path.to_path_buf(),
        });
    }
    match (first, last) {
        (Some((i0, t0)), Some((i1, t1))) if t1 > t0 => Ok(((i1 - i0) as f64 / (t1 - t0), i1 - i0)),
        (Some(_), Some(_)) => Err(LogError::Event {
            path: path.to_path_buf(),
            message: "the time column does not increase: cannot infer the sampling rate; give --fs"
                .into(),
        }),
        _ => Err(LogError::Event {
            path: path.to_path_buf(),
            message:
                "fewer than two readable rows: cannot infer the sampling rate from the time column"
                    .into(),
        }),
    }
}

enum Phase {
    /// Before the event: the lead-in.
    LeadIn,
    /// In the event, which started at data row `first_index`.
    Event { first_index: u64 },
}

/// Analyses the log at `path` (`-`: standard input, when `fs` is given).
pub fn analyze(
    path: &Path,
    opts: &AnalyzeOptions,
    observer: &mut impl SampleObserver,
) -> Result<AnalysisReport, LogError> {
    let src = LogSource::open(path, opts.delimiter)?;
    let lay = layout(&src, opts)?;
    let mut warnings = lay.notes.clone();
    let event_err = |message: String| LogError::Event {
        path: path.to_path_buf(),
        message,
    };
    if let Some(fs) = opts.fs_hz {
        if !(fs.is_finite() && fs > 0.0) {
            return Err(LogError::Options(format!("--fs {fs}: must be > 0 Hz")));
        }
    }
    if let Some(s) = opts.noise_sigma_m {
        if !(s.is_finite() && s >= 0.0) {
            return Err(LogError::Options(format!(
                "--noise-sigma {s}: must be >= 0 m"
            )));
        }
    }
    let (fs, fs_source) = match (opts.fs_hz, lay.t_col) {
        (Some(fs), _) => (fs, FsSource::Given),
        (None, Some((c, scale))) => {
            if path == Path::new("-") {
                return Err(LogError::Options(
                    "reading standard input: give --fs (the rate cannot be inferred without reading twice)".into(),
                ));
            }
            let (fs, intervals) = infer_fs(path, opts, c, scale)?;
            (fs, FsSource::TimeColumn { intervals })
        }
        (None, None) => unreachable!("layout() requires a time column or --fs"),
    };
    let dt = 1.0 / fs;
    let end_segments = match opts.duration_s {
        Some(d) if d.is_finite() && d > 0.0 => Some((d * fs).round() as u64),
        Some(d) => return Err(LogError::Options(format!("--duration {d}: must be > 0 s"))),
        None => None,
    };
    if let Some(m) = end_segments {
        if m < opts.window {
            return Err(event_err(format!(
                "the window of {} segments is longer than the event ({m} segments = --duration {} s at {fs} Hz)",
                opts.window,
                opts.duration_s.unwrap_or(0.0)
            )));
        }
    }
    let mut engines = lay
        .clearances
        .iter()
        .map(|&c| EventSeverity::new(c, opts.window))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| LogError::Options(e.to_string()))?;
    let mut baseline: Vec<NoiseEstimator> = vec![NoiseEstimator::new(); lay.bearings.len()];

    // Column order delivered by the reader: [t?, speed?, x0, y0, x1, y1, ...].
    let mut cols = vec![];
    let t_pos = lay.t_col.map(|(c, _)| {
        cols.push(c);
        cols.len() - 1
    });
    let t_scale = lay.t_col.map_or(1.0, |(_, s)| s);
    let speed_pos = lay.speed_col.map(|c| {
        cols.push(c);
        cols.len() - 1
    });
    let first_xy = cols.len();
    let scales: Vec<(f64, f64)> = lay
        .bearings
        .iter()
        .map(|b| {
            cols.push(b.x);
            cols.push(b.y);
            (b.x_unit.to_metres(), b.y_unit.to_metres())
        })
        .collect();
    let plan = ReadPlan::new(&src.header, opts.delimiter, &cols);
    let names = src.header.names.clone();

    {
        let bearing_names: Vec<&str> = lay.bearings.iter().map(|b| b.name.as_str()).collect();
        observer.begin(fs, &bearing_names);
    }
    let mut phase = Phase::LeadIn;
    let mut skipped = 0u64;
    let mut skipped_lines = vec![];
    let mut prev_t: Option<(u64, f64)> = None;
    let (mut jitter_count, mut jitter_max) = (0u64, 0.0f64);
    let mut info = EventInfo {
        start_s: 0.0,
        end_s: 0.0,
        first_line: 0,
        last_line: 0,
        samples: 0,
        segments: 0,
        speed_rpm_start: None,
        speed_rpm_end: None,
    };
    let mut last_t = f64::NAN;
    let skip = opts.skip_bad_rows;
    let stats = for_each_row(src, &plan, opts.threads, |row| {
        let bad = |problem: RowProblem| LogError::BadRow {
            path: path.to_path_buf(),
            line: row.line,
            problem,
        };
        let mut skip_row =
            |problem: RowProblem, baseline: &mut [NoiseEstimator]| -> Result<Flow, LogError> {
                if !skip {
                    return Err(bad(problem));
                }
                skipped += 1;
                if skipped_lines.len() < 10 {
                    skipped_lines.push(row.line);
                }
                baseline.iter_mut().for_each(NoiseEstimator::gap);
                Ok(Flow::Continue)
            };
        let v = match row.values {
            Ok(v) => v,
            Err(p) => return skip_row(p.clone(), &mut baseline),
        };
        let t = match t_pos {
            Some(k) => v[k] * t_scale,
            None => row.index as f64 * dt,
        };
        if t_pos.is_some() {
            if let Some((pi, pt)) = prev_t {
                if row.index == pi + 1 {
                    let dev = ((t - pt) * fs - 1.0).abs();
                    if dev > JITTER_LIMIT {
                        jitter_count += 1;
                        jitter_max = jitter_max.max(dev);
                    }
                }
            }
            prev_t = Some((row.index, t));
        }
        if let Phase::LeadIn = phase {
            if opts.start_s.is_none_or(|s| t >= s) {
                phase = Phase::Event {
                    first_index: row.index,
                };
                info.start_s = t;
                info.first_line = row.line;
                info.speed_rpm_start = speed_pos.map(|k| v[k]);
            } else {
                for (b, est) in baseline.iter_mut().enumerate() {
                    let (sx, sy) = scales[b];
                    est.push(v[first_xy + 2 * b] * sx, v[first_xy + 2 * b + 1] * sy);
                }
                return Ok(Flow::Continue);
            }
        }
        let Phase::Event { first_index } = phase else {
            unreachable!("lead-in handled above")
        };
        let seq = row.index - first_index;
        // Check the whole row first, so a refused row changes no bearing.
        for (b, &(sx, sy)) in scales.iter().enumerate() {
            let (x, y) = (v[first_xy + 2 * b] * sx, v[first_xy + 2 * b + 1] * sy);
            let limit = touchdown_severity::MAX_POSITION_RADII * lay.clearances[b];
            for (val, col) in [(x, lay.bearings[b].x), (y, lay.bearings[b].y)] {
                if val.abs() > limit {
                    return skip_row(
                        RowProblem::OutOfRange {
                            column: col + 1,
                            name: names[col].clone(),
                            value_m: val,
                            limit_m: limit,
                        },
                        &mut baseline,
                    );
                }
            }
        }
        for (b, engine) in engines.iter_mut().enumerate() {
            let (sx, sy) = scales[b];
            let (x, y) = (v[first_xy + 2 * b] * sx, v[first_xy + 2 * b + 1] * sy);
            let update = engine.push(seq, x, y).map_err(|e: SampleError| {
                // Only a time-order problem can remain after the checks above.
                LogError::Event {
                    path: path.to_path_buf(),
                    message: format!("line {}: {e}", row.line),
                }
            })?;
            observer.sample(t, b, x, y, update.sliding_dval);
        }
        observer.row(seq, t, speed_pos.map(|k| v[k]));
        info.last_line = row.line;
        info.speed_rpm_end = speed_pos.map(|k| v[k]);
        last_t = t;
        if end_segments == Some(seq) {
            return Ok(Flow::Stop);
        }
        Ok(Flow::Continue)
    })?;
    if stats.rows == 0 {
        return Err(LogError::NoData {
            path: path.to_path_buf(),
        });
    }
    let Phase::Event { .. } = phase else {
        return Err(event_err(match opts.start_s {
            Some(s) => {
                format!("no sample with t >= {s} s (--start); the log ends at t = {last_t:.6} s")
            }
            None => "no readable sample".into(),
        }));
    };
    let segments = engines.first().map_or(0, |e| e.segments());
    info.end_s = last_t;
    info.segments = segments;
    info.samples = segments + 1;
    if let Some(m) = end_segments {
        if segments < m {
            return Err(event_err(format!(
                "the log ends {:.6} s into the event (line {}), before --duration {} s ({m} segments)",
                segments as f64 * dt,
                info.last_line,
                opts.duration_s.unwrap_or(0.0)
            )));
        }
    }
    if segments < opts.window {
        return Err(event_err(format!(
            "the window of {} segments is longer than the event ({segments} segments, {:.6} s at {fs} Hz)",
            opts.window,
            segments as f64 * dt
        )));
    }
    if jitter_count > 0 {
        let what = match fs_source {
            FsSource::Given => format!("the given --fs {fs} Hz"),
            FsSource::TimeColumn { .. } => format!("the inferred {fs:.6} Hz"),
        };
        warnings.push(format!(
            "time column spacing jitters: {jitter_count} intervals differ from 1/fs of {what} by more than 1 % \
             (worst {:.1} %)",
            jitter_max * 100.0
        ));
    }
    if skipped > 0 {
        warnings.push(format!(
            "{skipped} bad rows skipped as missing samples (first at lines {})",
            skipped_lines
                .iter()
                .map(u64::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    let mut bearings = vec![];
    for ((b, engine), est) in lay.bearings.iter().zip(engines).zip(&baseline) {
        let severity = engine
            .finish(fs)
            .map_err(|e| LogError::Options(e.to_string()))?;
        let (sigma, source) = match opts.noise_sigma_m {
            Some(s) => (Some(s), Some(NoiseSource::Given)),
            None => match est.sigma_m() {
                Some(s) => (
                    Some(s),
                    Some(NoiseSource::Baseline {
                        samples: est.count() + 2,
                    }),
                ),
                None => (None, None),
            },
        };
        if severity.interruptions > 0 {
            warnings.push(format!(
                "bearing {}: {} gaps longer than the window (feed interruptions)",
                b.name, severity.interruptions
            ));
        }
        bearings.push(BearingReport {
            name: b.name.clone(),
            x_column: names[b.x].clone(),
            y_column: names[b.y].clone(),
            noise_floor_per_s: sigma.map(|s| noise_floor_per_s(s, fs, severity.clearance_m)),
            noise_sigma_m: sigma,
            noise_source: source,
            severity,
        });
    }
    Ok(AnalysisReport {
        path: path.to_path_buf(),
        fs_hz: fs,
        fs_source,
        event: info,
        bearings,
        rows_read: stats.rows,
        bad_rows_skipped: skipped,
        bad_row_lines: skipped_lines,
        warnings,
    })
}
