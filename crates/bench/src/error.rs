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
    /// The benchmark's processes did not behave as expected (a monitor that
    /// does not report or subscribe in time, a bridge that does not start,
    /// SCHED_FIFO refused); the message says which.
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
