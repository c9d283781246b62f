//! What can stop a benchmark.

/// A benchmark that could not run to its end.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// A file, socket, pipe or child process failed (the operating system's
    /// error).
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// The sample feed (iceoryx2) refused to open a service or a port, or
    /// to publish.
    #[error(transparent)]
    Feed(#[from] touchdown_feed::FeedError),
    /// The counters a `touchdown ingest udp` child printed are not JSON.
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    /// A service prefix with a NUL byte in it (for the C library).
    #[error(transparent)]
    Nul(#[from] std::ffi::NulError),
    /// A `/proc` figure that is not a number.
    #[error(transparent)]
    Parse(#[from] std::num::ParseIntError),
    /// The monitor config a soak runs is not valid.
    #[error(transparent)]
    MonitorConfig(#[from] touchdown_monitor::ConfigError),
    /// The monitor config a soak runs cannot be read.
    #[error("monitor config {from}")]
    ConfigFile {
        /// The config's path.
        from: String,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The monitor config a soak runs is not TOML.
    #[error("monitor config {from}")]
    ConfigToml {
        /// The config's path (`configs/monitor.toml`: the shipped one).
        from: String,
        /// Where and why.
        #[source]
        source: toml::de::Error,
    },
    /// The soak's monitor config could not be written as TOML.
    #[error(transparent)]
    ConfigWrite(#[from] toml::ser::Error),
    /// The soak's severity engines refused the monitor's window or
    /// clearance.
    #[error(transparent)]
    Severity(#[from] touchdown_severity::ConfigError),
    /// The soak's severity engines refused a sample of its plan.
    #[error(transparent)]
    Sample(#[from] touchdown_severity::SampleError),
    /// The counter file a soak shares with its feed process cannot be
    /// opened.
    #[error("counter file {}", path.display())]
    CounterFile {
        /// The file.
        path: std::path::PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The soak's feed process cannot read its plan.
    #[error("soak plan {}", path.display())]
    PlanFile {
        /// The plan file.
        path: std::path::PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The soak's feed process finds its plan is not the plan's JSON.
    #[error("soak plan {}", path.display())]
    PlanJson {
        /// The plan file.
        path: std::path::PathBuf,
        /// Where and why.
        #[source]
        source: serde_json::Error,
    },
    /// A soak feed process told to go on counting the sequence from an
    /// offset past its first slot (`seq = slot - offset` would be
    /// negative).
    #[error("sequence offset {offset} is past the first slot {first_slot}")]
    SeqOffset {
        /// The offset given.
        offset: u64,
        /// The feed's first slot.
        first_slot: u64,
    },
    /// A process of the soak did not come up: the monitor did not report,
    /// or the feed process exited before it started.
    #[error("{what} (its log: {}{})", .log.display(), if *.log_kept { "" } else { ", removed with the run's temporary directory" })]
    NotStarted {
        /// What happened (`the monitor did not report within 10 s`).
        what: String,
        /// The process's log file.
        log: std::path::PathBuf,
        /// Whether the log stays after the run (the run's directory was
        /// given, [`crate::SoakOptions::dir`]).
        log_kept: bool,
    },
    /// The benchmark's processes did not behave as expected (a monitor that
    /// does not report or subscribe in time, a bridge that does not start,
    /// SCHED_FIFO refused; a soak's monitor config whose trips it cannot
    /// predict, a monitor or feed that does not start); the message says
    /// which.
    #[error("{0}")]
    Failed(String),
}

/// The result of a benchmark step.
pub type Result<T, E = BenchError> = std::result::Result<T, E>;

/// `BenchError::Failed` from a format string.
macro_rules! failed {
    ($($arg:tt)*) => {
        $crate::error::BenchError::Failed(format!($($arg)*))
    };
}

/// Returns `BenchError::Failed` from a format string.
macro_rules! bail {
    ($($arg:tt)*) => {
        return Err($crate::error::failed!($($arg)*))
    };
}

pub(crate) use {bail, failed};
