//! The command line's words for the libraries' settings: an error about a
//! setting names the flag that sets it (`--fs`, `--clearance`, ...), where the
//! library's own message names the quantity.

use touchdown_bench::BenchError;
use touchdown_droplog::{delimiter_name, LogError, Setting, SettingError};
use touchdown_replay::ReplayError;
use touchdown_severity::{clip, list, quote};
use touchdown_study::{ResultsError, ShardError, K8S_INDEX, SLURM_INDEX};

/// The flag that sets `setting`.
pub fn flag(setting: Setting) -> &'static str {
    match setting {
        Setting::SampleRate => "--fs",
        Setting::Clearance => "--clearance",
        Setting::TimeColumn => "--time-column",
        Setting::Bearing => "--bearing",
        Setting::AmbColumn => "--amb-column",
        Setting::Start => "--start",
        Setting::Duration => "--duration",
        Setting::Window => "--window-s",
        Setting::NoiseSigma => "--noise-sigma-m",
        Setting::RegimeWindow => "--regime-window-s",
        Setting::Threads => "--threads",
        Setting::Delimiter => "--delimiter",
    }
}

/// `PATH, line N (header)`, or `PATH` for a log whose column names are not
/// a line (line 0).
fn at(path: &std::path::Path, line: u64) -> String {
    if line == 0 {
        path.display().to_string()
    } else {
        format!("{}, line {line} (header)", path.display())
    }
}

/// `e` in the command line's words.
pub fn setting_message(e: &SettingError) -> String {
    use touchdown_droplog::SettingError as E;
    let num = |v: f64| {
        if v != 0.0 && !(1e-4..1e6).contains(&v.abs()) {
            format!("{v:e}")
        } else {
            format!("{v}")
        }
    };
    let f = flag(e.setting());
    match e {
        E::ClearanceNotANumber { arg, text } => {
            format!("{f} {}: {} is not a number of metres", clip(arg), quote(text))
        }
        E::ClearanceNotPositive { arg } => format!("{f} {arg}: a clearance must be > 0 m"),
        E::ClearanceTwice { bearing: Some(b) } => format!("{f} {b}=...: given twice"),
        E::ClearanceTwice { bearing: None } => format!("{f} METRES for all bearings: given twice"),
        E::ClearanceForNoBearing { bearing, bearings } => format!(
            "{f} {}=...: the log has no bearing {} (bearings: {})",
            clip(bearing),
            quote(bearing),
            list(bearings.iter().map(String::as_str))
        ),
        E::NoClearance { bearing } => format!(
            "no clearance for bearing {}: give {f} {}=METRES or {f} METRES",
            quote(bearing),
            clip(bearing)
        ),
        E::NoTimeBase { path, line } => format!(
            "{}: no time column `t`: name one with {f}, or give the sampling rate with {}",
            at(path, *line),
            flag(Setting::SampleRate)
        ),
        E::Delimiter {
            path,
            line,
            used,
            found,
        } => {
            let value = match found {
                b'\t' => "tab".to_string(),
                d => format!("'{}'", char::from(*d)),
            };
            format!(
                "{}: the header is a single field with {} in it: the fields are not delimited by {}; pass {f} {value}",
                at(path, *line),
                delimiter_name(*found, true),
                delimiter_name(*used, false)
            )
        }
        E::LoneColumn { path, line, note } => format!(
            "{}: {note}; name the bearings with {f} NAME=XCOL,YCOL to use other columns",
            at(path, *line)
        ),
        E::NoBearingColumns {
            path,
            line,
            columns,
        } => format!(
            "{}: no bearing columns found: expected pairs <name>_x, <name>_y (optionally with _m, _mm \
             or _um), or name them with {f} NAME=XCOL,YCOL (columns: {})",
            at(path, *line),
            list(columns.iter().map(String::as_str))
        ),
        E::NoAmbColumn { path, line } => format!(
            "{}: {} delevitation needs an AMB-state column (`amb_on`, or name it with {f})",
            at(path, *line),
            flag(Setting::Start)
        ),
        E::RateNotInferred { path, why } => format!("{}: {why}; give {f}", path.display()),
        E::RateOutOfRange { path, fs_hz } => format!(
            "{}: the time column gives a sampling rate of {} Hz, outside 1e-3 to 1e9 Hz: check its unit ({} NAME_ms) or give {f}",
            path.display(),
            num(*fs_hz),
            flag(Setting::TimeColumn)
        ),
        E::BearingTwice { name } => format!("{f} {name}: named twice"),
        E::StartTwice => format!("{f} takes a time or `delevitation`, not both"),
        E::Start(s) => format!("{f} {s}: must be a finite time in s"),
        E::SampleRate(fs) => {
            format!("{f} {}: a sampling rate must be between 1e-3 and 1e9 Hz", num(*fs))
        }
        E::SampleRateForStdin => format!(
            "reading standard input: give {f} (the rate cannot be inferred without reading twice)"
        ),
        E::NoiseSigma(s) => format!("{f} {}: must be >= 0 m", num(*s)),
        E::Window { window_s, period_s } => format!(
            "{f} {}: must be at least one sample period ({} s)",
            num(*window_s),
            num(*period_s)
        ),
        E::Duration(d) => format!("{f} {}: must be > 0 s and under 1e15 samples", num(*d)),
        // As the whirl-regime parameters' own messages, which name the
        // quantity.
        E::RegimeWindow { .. } | E::Regime(_) | E::Engine(_) | E::Threads(_) => e.to_string(),
    }
}

/// `error` as the command line says it: an error about a setting (alone,
/// not inside a context) names its flag; any other is its chain of causes.
pub fn message(error: &anyhow::Error) -> String {
    let setting = error
        .downcast_ref::<SettingError>()
        .or_else(|| match error.downcast_ref::<LogError>() {
            Some(LogError::Setting(e)) => Some(e),
            _ => None,
        })
        .or_else(|| match error.downcast_ref::<ReplayError>() {
            Some(ReplayError::Log(LogError::Setting(e))) => Some(e),
            _ => None,
        })
        .or_else(
            || match error.downcast_ref::<touchdown_ingest::IngestError>() {
                Some(touchdown_ingest::IngestError::Log(LogError::Setting(e))) => Some(e),
                _ => None,
            },
        );
    // Only when nothing was added around it (a context would be lost).
    if let Some(e) = setting.filter(|e| e.to_string() == error.to_string()) {
        return setting_message(e);
    }
    if let Some(m) = error
        .downcast_ref::<BenchError>()
        .filter(|e| e.to_string() == error.to_string())
        .and_then(bench_message)
    {
        return m;
    }
    match error.downcast_ref::<ReplayError>() {
        Some(ReplayError::Rate(rate)) => format!("--rate {rate}: must be a finite number > 0"),
        Some(ReplayError::NoSubscriber { service, waited_s }) => format!(
            "no subscriber on {service} within {waited_s} s: start the monitor first, or pass --wait-for 0"
        ),
        _ => match error.downcast_ref::<ResultsError>() {
            Some(e @ ResultsError::OtherResults { .. }) if e.to_string() == error.to_string() => {
                format!("{e}: use another --out")
            }
            _ => format!("{error:#}"),
        },
    }
}

/// The errors of `bench soak` and `bench soak-feed` that a flag of theirs
/// answers, in the command line's words (`None`: the library's own).
fn bench_message(e: &BenchError) -> Option<String> {
    match e {
        BenchError::SeqOffset { offset, first_slot } => Some(format!(
            "--seq-offset {offset} is past the first slot {first_slot}"
        )),
        BenchError::NotStarted {
            what,
            log,
            log_kept: false,
        } => Some(format!(
            "{what} (its log: {}, removed: run with --dir DIR to keep it)",
            log.display()
        )),
        _ => None,
    }
}

/// A `--shard` the study cannot use, in the command line's words.
pub fn shard_message(e: &ShardError) -> String {
    use touchdown_study::ShardError as E;
    match e {
        E::NotIOfN { text } => format!("--shard {text:?}: expected I/N with 1 <= I <= N"),
        E::NotAutoN { text } => format!("--shard {text:?}: expected auto/N with N >= 1"),
        E::InArrayTask { variable, value } => format!(
            "{variable}={value} is set (a task of a job array): give --shard auto/N with N the number of shards (the array's size), or --shard 1/1 to run the whole study in this task"
        ),
        E::BothIndices { text } => format!(
            "--shard {text}: both {SLURM_INDEX} and {K8S_INDEX} are set; give the shard as --shard I/N"
        ),
        E::NoIndex { text } => format!(
            "--shard {text} takes the shard index from {SLURM_INDEX} (Slurm job array) or {K8S_INDEX} (Kubernetes Indexed Job), and neither is set"
        ),
        E::IndexNotANumber { variable, value } => {
            format!("{variable}={value:?} is not a whole number >= 0")
        }
        E::IndexOutOfRange {
            text,
            variable,
            value,
            index,
            count,
        } => format!(
            "--shard {text}: {variable}={value}: shard index {index} is not in 0..{count} (the array's indices are 0..N-1)"
        ),
    }
}
