//! Errors of drop-log reading and analysis. Every message names the file,
//! and where it applies the line and column.

use std::fmt;
use std::path::PathBuf;
use touchdown_severity::{clip, list, quote};

/// What is wrong with one data row.
#[derive(Debug, Clone, PartialEq)]
pub enum RowProblem {
    /// A blank line between data rows.
    Blank,
    /// Not as many fields as the header has columns.
    FieldCount {
        /// The header's number of columns.
        expected: usize,
        /// The row's number of fields.
        found: usize,
    },
    /// A field that does not parse as a number.
    NotANumber {
        /// The column, from 1.
        column: usize,
        /// The column's name in the header.
        name: String,
        /// The field as written.
        text: String,
    },
    /// A position so far from the bearing that it cannot be the rotor.
    OutOfRange {
        /// The column, from 1.
        column: usize,
        /// The column's name in the header.
        name: String,
        /// The position read, m.
        value_m: f64,
        /// The largest position accepted (1e6 clearances), m.
        limit_m: f64,
    },
    /// The timestamp is not after the previous row's.
    TimeNotIncreasing {
        /// The row's timestamp, s.
        t_s: f64,
        /// The previous row's timestamp, s.
        previous_s: f64,
    },
    /// The timestamp jumps far ahead and the next row does not continue
    /// from it (a wild timestamp), or further than any gap kept.
    TimeJump {
        /// The row's timestamp, s.
        t_s: f64,
        /// The previous row's timestamp, s.
        previous_s: f64,
    },
    /// NaN or infinite.
    NonFinite {
        /// The column, from 1.
        column: usize,
        /// The column's name in the header.
        name: String,
        /// The field as written.
        text: String,
    },
}

impl fmt::Display for RowProblem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RowProblem::Blank => f.write_str("blank line among the data rows"),
            RowProblem::FieldCount { expected, found } => {
                write!(f, "expected {expected} fields as in the header, found {found}")
            }
            RowProblem::NotANumber { column, name, text } => {
                write!(f, "column {column} ({}): {} is not a number", clip(name), quote(text))
            }
            RowProblem::OutOfRange {
                column,
                name,
                value_m,
                limit_m,
            } => write!(
                f,
                "column {column} ({}): {value_m:e} m is beyond {limit_m:e} m (1e6 clearances), not a rotor position",
                clip(name)
            ),
            RowProblem::TimeNotIncreasing { t_s, previous_s } => {
                write!(f, "t = {t_s} s does not follow the previous row's {previous_s} s")
            }
            RowProblem::TimeJump { t_s, previous_s } => write!(
                f,
                "t = {t_s} s jumps {:e} s ahead of the previous row's {previous_s} s, and the next row does not continue from it",
                t_s - previous_s
            ),
            RowProblem::NonFinite { column, name, text } => {
                write!(f, "column {column} ({}): {} is not a finite number", clip(name), quote(text))
            }
        }
    }
}

/// What a row's number counts: lines of a text log, or rows (samples, from
/// 1) of a log without lines (TDMS, MAT, Parquet, Arrow).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RowUnit {
    /// A line of the file, from 1, the header included (CSV, LVM).
    #[default]
    Line,
    /// A row of samples, from 1 (TDMS, MAT, Parquet, Arrow).
    Row,
}

impl RowUnit {
    /// `line` or `row`.
    pub fn word(self) -> &'static str {
        match self {
            RowUnit::Line => "line",
            RowUnit::Row => "row",
        }
    }
}

impl fmt::Display for RowUnit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.word())
    }
}

/// `, line N (header)` for a text log's header; nothing for a log whose
/// column names are not a line (`line` 0).
fn header_at(line: &u64) -> String {
    if *line == 0 {
        String::new()
    } else {
        format!(", line {line} (header)")
    }
}

/// A setting of an analysis, named by the quantity it sets. A front end
/// names each in its own words (the command line by its flag).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Setting {
    /// The sampling rate `fs`, Hz.
    SampleRate,
    /// The radial clearance of a backup bearing (or of all), m.
    Clearance,
    /// The time column of the log.
    TimeColumn,
    /// The columns of a bearing's x and y positions.
    Bearing,
    /// The AMB-state column.
    AmbColumn,
    /// The start of the event: a time, s, or delevitation.
    Start,
    /// The duration of the event, s.
    Duration,
    /// The Vval window, as a time, s.
    Window,
    /// The sensor noise, standard deviation per axis, m.
    NoiseSigma,
    /// The window of the whirl-regime classification, s.
    RegimeWindow,
    /// The number of parsing threads.
    Threads,
    /// The field delimiter of a text log.
    Delimiter,
}

impl Setting {
    /// The quantity in words: `sampling rate`, `clearance`, ...
    pub fn quantity(self) -> &'static str {
        match self {
            Setting::SampleRate => "sampling rate",
            Setting::Clearance => "clearance",
            Setting::TimeColumn => "time column",
            Setting::Bearing => "bearing columns",
            Setting::AmbColumn => "AMB-state column",
            Setting::Start => "event start",
            Setting::Duration => "event duration",
            Setting::Window => "window",
            Setting::NoiseSigma => "noise sigma",
            Setting::RegimeWindow => "regime window",
            Setting::Threads => "threads",
            Setting::Delimiter => "field delimiter",
        }
    }
}

/// A setting of an analysis that cannot be used as given, or that the log
/// needs and was not given. The message speaks of the quantity
/// ([`Setting::quantity`]); [`SettingError::setting`] says which.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SettingError {
    /// A clearance argument (`METRES` or `NAME=METRES`) whose value is not a
    /// number.
    #[error("clearance {}: {} is not a number of metres", clip(.arg), quote(.text))]
    ClearanceNotANumber {
        /// The argument as given.
        arg: String,
        /// The part that should be a number.
        text: String,
    },
    /// A clearance that is not finite and > 0 m.
    #[error("clearance {arg}: a clearance must be > 0 m")]
    ClearanceNotPositive {
        /// The argument as given.
        arg: String,
    },
    /// A clearance given twice for a bearing (`None`: for all bearings).
    #[error("{}: given twice", match .bearing {
        Some(b) => format!("clearance of bearing {}", clip(b)),
        None => "clearance for all bearings".into(),
    })]
    ClearanceTwice {
        /// The bearing, or `None` for the clearance of all.
        bearing: Option<String>,
    },
    /// A clearance for a bearing the log does not have.
    #[error("clearance of bearing {}: the log has no bearing {} (bearings: {})",
        clip(.bearing), quote(.bearing), list(.bearings.iter().map(String::as_str)))]
    ClearanceForNoBearing {
        /// The bearing named.
        bearing: String,
        /// The bearings of the log.
        bearings: Vec<String>,
    },
    /// A bearing with no clearance: none for it, none for all, no default.
    #[error("no clearance for bearing {}: give its clearance or one for all bearings", quote(.bearing))]
    NoClearance {
        /// The bearing.
        bearing: String,
    },
    /// Neither a time column nor a sampling rate.
    #[error("{path}{}: no time column `t`: name the time column, or give the sampling rate", header_at(.line))]
    NoTimeBase {
        /// The log.
        path: PathBuf,
        /// The header's line (0: the column names are not a line).
        line: u64,
    },
    /// A text log whose header is a single field holding another likely
    /// delimiter (`;` or a tab): its fields are not delimited by the
    /// delimiter it was read with.
    #[error("{path}{}: the header is a single field with {} in it: the fields are not delimited by {}; give {} as the delimiter",
        header_at(.line), delimiter_name(*.found, true), delimiter_name(*.used, false), delimiter_name(*.found, false))]
    Delimiter {
        /// The log.
        path: PathBuf,
        /// The header's line.
        line: u64,
        /// The delimiter the log was read with.
        used: u8,
        /// The delimiter found in the header.
        found: u8,
    },
    /// A position column without its partner (`a_x` without `a_y`), when the
    /// bearings are found by their column names.
    #[error("{path}{}: {note}; name the bearings' columns (NAME=XCOL,YCOL) to use other columns", header_at(.line))]
    LoneColumn {
        /// The log.
        path: PathBuf,
        /// The header's line.
        line: u64,
        /// What is missing.
        note: String,
    },
    /// No `<name>_x`, `<name>_y` pairs in the log, when the bearings are
    /// found by their column names.
    #[error("{path}{}: no bearing columns found: expected pairs <name>_x, <name>_y (optionally with _m, _mm \
             or _um), or name the bearings' columns (NAME=XCOL,YCOL) (columns: {})",
        header_at(.line), list(.columns.iter().map(String::as_str)))]
    NoBearingColumns {
        /// The log.
        path: PathBuf,
        /// The header's line.
        line: u64,
        /// The log's columns.
        columns: Vec<String>,
    },
    /// An event to start at delevitation in a log without an AMB-state
    /// column.
    #[error("{path}{}: an event start at delevitation needs an AMB-state column (`amb_on`, or name one)", header_at(.line))]
    NoAmbColumn {
        /// The log.
        path: PathBuf,
        /// The header's line.
        line: u64,
    },
    /// The time column gives no sampling rate (`why`).
    #[error("{path}: {why}; give the sampling rate")]
    RateNotInferred {
        /// The log.
        path: PathBuf,
        /// Why not.
        why: String,
    },
    /// The time column gives a sampling rate outside 1e-3 to 1e9 Hz.
    #[error("{path}: the time column gives a sampling rate of {} Hz, outside 1e-3 to 1e9 Hz: check its unit (a column NAME_ms is in ms) or give the sampling rate", num(*.fs_hz))]
    RateOutOfRange {
        /// The log.
        path: PathBuf,
        /// The rate, Hz.
        fs_hz: f64,
    },
    /// The bearing columns named twice for one bearing.
    #[error("bearing {name}: named twice")]
    BearingTwice {
        /// The bearing.
        name: String,
    },
    /// A start time and a start at delevitation, both.
    #[error("the event start is a time or delevitation, not both")]
    StartTwice,
    /// A start time that is not finite.
    #[error("event start {0} s: must be a finite time")]
    Start(f64),
    /// A sampling rate outside 1e-3 to 1e9 Hz.
    #[error("sampling rate {} Hz: must be between 1e-3 and 1e9 Hz", num(*.0))]
    SampleRate(f64),
    /// Standard input read without a sampling rate.
    #[error("reading standard input: give the sampling rate (it cannot be inferred without reading twice)")]
    SampleRateForStdin,
    /// A noise sigma that is not finite and >= 0.
    #[error("noise sigma {} m: must be >= 0 m", num(*.0))]
    NoiseSigma(f64),
    /// A window shorter than one sample period.
    #[error("window {} s: must be at least one sample period ({} s)", num(*.window_s), num(*.period_s))]
    Window {
        /// The window as given, s.
        window_s: f64,
        /// The sample period `1/fs`, s.
        period_s: f64,
    },
    /// A duration that is not > 0, or too long.
    #[error("event duration {} s: must be > 0 s and under 1e15 samples", num(*.0))]
    Duration(f64),
    /// A regime window shorter than two samples.
    #[error("regime window {} s: must span at least 2 samples ({} s at {} Hz)",
        num(*.window_s), num(2.0 / *.fs_hz), num(*.fs_hz))]
    RegimeWindow {
        /// The regime window, s.
        window_s: f64,
        /// The sampling rate, Hz.
        fs_hz: f64,
    },
    /// Whirl-regime parameters that do not fit together.
    #[error("{0}")]
    Regime(String),
    /// The severity engine refuses a clearance or window.
    #[error(transparent)]
    Engine(#[from] touchdown_severity::ConfigError),
    /// A thread count beyond what can be run.
    #[error("threads: {0}")]
    Threads(String),
}

impl SettingError {
    /// Which setting is wrong or missing.
    pub fn setting(&self) -> Setting {
        use SettingError as E;
        match self {
            E::ClearanceNotANumber { .. }
            | E::ClearanceNotPositive { .. }
            | E::ClearanceTwice { .. }
            | E::ClearanceForNoBearing { .. }
            | E::NoClearance { .. }
            | E::Engine(touchdown_severity::ConfigError::Clearance(_)) => Setting::Clearance,
            E::NoTimeBase { .. } => Setting::TimeColumn,
            E::BearingTwice { .. } | E::LoneColumn { .. } | E::NoBearingColumns { .. } => {
                Setting::Bearing
            }
            E::NoAmbColumn { .. } => Setting::AmbColumn,
            E::RateNotInferred { .. } | E::RateOutOfRange { .. } => Setting::SampleRate,
            E::StartTwice | E::Start(_) => Setting::Start,
            E::SampleRate(_) | E::SampleRateForStdin => Setting::SampleRate,
            E::NoiseSigma(_) => Setting::NoiseSigma,
            E::Engine(touchdown_severity::ConfigError::SamplingRate(_)) => Setting::SampleRate,
            E::Window { .. } | E::Engine(_) => Setting::Window,
            E::Duration(_) => Setting::Duration,
            E::RegimeWindow { .. } | E::Regime(_) => Setting::RegimeWindow,
            E::Threads(_) => Setting::Threads,
            E::Delimiter { .. } => Setting::Delimiter,
        }
    }
}

/// A delimiter in words: `;`, or `tab` (`tabs` for several in a text).
pub fn delimiter_name(d: u8, plural: bool) -> String {
    match d {
        b'\t' if plural => "tabs".into(),
        b'\t' => "tab".into(),
        d => format!("`{}`", char::from(d)),
    }
}

/// A number for messages: plain in the everyday range, else `1.2e-300`.
pub(crate) fn num(v: f64) -> String {
    if v != 0.0 && !(1e-4..1e6).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// A drop log that cannot be read or analysed as asked.
#[derive(Debug, thiserror::Error)]
pub enum LogError {
    /// Reading failed (the message is in the text, not repeated as a cause).
    #[error("{path}: {error}")]
    Io {
        /// The log.
        path: PathBuf,
        /// The failure of the system.
        error: std::io::Error,
    },
    /// The file has no bytes, not even a header row.
    #[error("{path}: the file is empty (no header row)")]
    Empty {
        /// The log.
        path: PathBuf,
    },
    /// The header is the last row: the log has no samples.
    #[error("{path}: the header has no data rows after it")]
    NoData {
        /// The log.
        path: PathBuf,
    },
    /// The header cannot be used: not UTF-8 text, no column names, a named
    /// column the log does not have or has twice, one column in two roles.
    #[error("{path}{}: {message}", header_at(.line))]
    Header {
        /// The log.
        path: PathBuf,
        /// The header's line (0: the column names are not a line).
        line: u64,
        /// What is wrong with the header.
        message: String,
    },
    /// A data row that cannot be read ([`RowProblem`] says why).
    #[error("{path}, {unit} {line}: {problem}")]
    BadRow {
        /// The log.
        path: PathBuf,
        /// The line (or row, by `unit`) number, from 1.
        line: u64,
        /// Whether `line` counts lines or rows.
        unit: RowUnit,
        /// What is wrong with the row.
        problem: RowProblem,
    },
    /// The file is not of its format, or is damaged (wrong magic, truncated,
    /// a type or layout that is not read); the message says where.
    #[error("{path}: {message}")]
    Format {
        /// The log.
        path: PathBuf,
        /// What is wrong, and where in the file.
        message: String,
    },
    /// The event cannot be selected or scored as asked: no delevitation in
    /// the log, a start after its end, a log that ends before the event's
    /// duration, a window longer than the event, or a sample the severity
    /// engine refuses.
    #[error("{path}: {message}")]
    Event {
        /// The log.
        path: PathBuf,
        /// What is wrong with the event.
        message: String,
    },
    /// A setting of the analysis that cannot be used as given, or is
    /// missing.
    #[error(transparent)]
    Setting(#[from] SettingError),
}

impl LogError {
    /// Whether this is bad input (exit status 2) rather than a failing system.
    pub fn is_bad_input(&self) -> bool {
        !matches!(self, LogError::Io { .. })
    }
}
