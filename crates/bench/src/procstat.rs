//! CPU time of a process from the scheduler's account in `/proc`.

use crate::error::{failed, Result};

/// CPU time of process `pid`, all its threads, s: the scheduler's own
/// account (`/proc/PID/task/*/schedstat`, ns of time on a CPU), exact
/// rather than the 10 ms ticks of `/proc/PID/stat`, which sample whichever
/// task a timer tick happens to interrupt.
pub(crate) fn cpu_s(pid: u32) -> Result<f64> {
    let mut ns = 0u64;
    for task in std::fs::read_dir(format!("/proc/{pid}/task"))? {
        let path = task?.path().join("schedstat");
        // A thread that ended between the listing and the read is gone
        // with its time; the monitor's threads live as long as it does.
        let Ok(text) = std::fs::read_to_string(&path) else {
            continue;
        };
        let on_cpu = text
            .split_whitespace()
            .next()
            .ok_or_else(|| failed!("empty {}", path.display()))?;
        ns += on_cpu
            .parse::<u64>()
            .map_err(|e| failed!("{}: {e}", path.display()))?;
    }
    Ok(ns as f64 * 1e-9)
}
