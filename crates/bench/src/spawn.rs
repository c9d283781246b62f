//! The `touchdown monitor` child process a benchmark runs against.

use std::os::unix::process::CommandExt as _;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// A `touchdown monitor` child process,
/// stopped with SIGTERM (SIGKILL after 3 s) when dropped.
pub struct Monitor {
    /// The monitor process.
    pub child: Child,
}

impl Monitor {
    /// Starts `BIN monitor --config <config>` (`bin`: the touchdown
    /// binary), its event log (standard error) to `log`, with
    /// `RUST_LOG=warn`.
    pub fn start(bin: &Path, config: &Path, log: Stdio) -> std::io::Result<Monitor> {
        let mut cmd = Command::new(bin);
        cmd.args(["monitor", "--config"])
            .arg(config)
            .env("RUST_LOG", "warn")
            .stdout(Stdio::null())
            .stderr(log)
            // Its own process group: a Ctrl-C meant for this process does
            // not stop the monitor under it.
            .process_group(0);
        // SAFETY: prctl(2) only, async-signal-safe, between fork and exec.
        // If this process dies without stopping it, the monitor is sent
        // SIGTERM and stops cleanly.
        unsafe {
            cmd.pre_exec(|| {
                libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM);
                Ok(())
            });
        }
        Ok(Monitor {
            child: cmd.spawn()?,
        })
    }
}

impl Drop for Monitor {
    fn drop(&mut self) {
        // Already reaped (its pid may be another process's by now).
        if matches!(self.child.try_wait(), Ok(Some(_))) {
            return;
        }
        // SAFETY: kill(2) on our own child, not yet reaped.
        unsafe {
            libc::kill(self.child.id() as i32, libc::SIGTERM);
        }
        let start = Instant::now();
        while matches!(self.child.try_wait(), Ok(None)) {
            if start.elapsed() > Duration::from_secs(3) {
                let _ = self.child.kill();
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        let _ = self.child.wait();
    }
}
