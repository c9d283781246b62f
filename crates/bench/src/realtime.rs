//! Real-time scheduling of the benchmark's threads and of the monitor's
//! sample loop: SCHED_FIFO at a chosen priority, as deploy/ runs the monitor.

use crate::error::{bail, Result};

/// Puts thread or process `tid` (0: the calling thread) at SCHED_FIFO `prio`.
pub fn set_fifo(tid: i32, prio: i32) -> Result<()> {
    if prio <= 0 {
        return Ok(());
    }
    let param = libc::sched_param {
        sched_priority: prio,
    };
    // SAFETY: a valid sched_param; tid is ours or our child's.
    if unsafe { libc::sched_setscheduler(tid, libc::SCHED_FIFO, &param) } != 0 {
        bail!(
            "SCHED_FIFO {prio}: {} (needs root or CAP_SYS_NICE)",
            std::io::Error::last_os_error()
        );
    }
    Ok(())
}
