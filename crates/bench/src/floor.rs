//! Phase 0, the machine's floor: how late a sleeping thread wakes at 10 kHz
//! deadlines, and the CPU of a process that only wakes on a socket at 10 kHz.

use crate::error::{bail, failed, Result};
use crate::latency::Quantiles;
use touchdown_feed::monotonic_ns;
use touchdown_feed::Histogram;

/// Phase 0, the machine's own floor: a thread that only sleeps to absolute
/// deadlines 100 us apart (timer slack 1 ns) and records how late it wakes,
/// as `cyclictest -i 100` does. Every wake-up of the live path costs at
/// least one such wake-up of a sleeping thread, so no latency of it can
/// have a tail below this one's.
pub(crate) fn timer_floor(seconds: f64) -> Result<Quantiles> {
    std::thread::spawn(move || {
        // SAFETY: prctl(PR_SET_TIMERSLACK) on the calling thread only.
        unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, 1u64, 0u64, 0u64, 0u64) };
        let n = (seconds * 10_000.0) as u64;
        let mut late = Histogram::new();
        let t0 = monotonic_ns() + 1_000_000;
        for i in 0..n {
            let deadline = t0 + i * 100_000;
            touchdown_replay::sleep_until(deadline);
            late.add(monotonic_ns().saturating_sub(deadline));
        }
        Quantiles::of(&late)
    })
    .join()
    .map_err(|_| failed!("timer floor thread panicked"))
}

/// Phase 0b, the floor of CPU: a child process that does nothing but block
/// on a socket, woken by one byte this process sends at 10 kHz on absolute
/// deadlines (the least a wake-up per sample in another process can cost:
/// one receive and the switches into and out of its address space).
/// Returns its CPU use, % of one core, from its schedstat.
pub(crate) fn wakeup_cpu_floor(seconds: f64) -> Result<f64> {
    use std::os::fd::AsRawFd;
    use std::os::unix::net::UnixDatagram;
    let (tx, rx) = UnixDatagram::pair()?;
    // SAFETY: the child only calls recv(2) and _exit(2), both
    // async-signal-safe, so forking a process with other threads is sound.
    let pid = unsafe { libc::fork() };
    if pid < 0 {
        bail!("fork: {}", std::io::Error::last_os_error());
    }
    if pid == 0 {
        let fd = rx.as_raw_fd();
        let mut buf = [0u8; 1];
        loop {
            // SAFETY: a valid socket and a one-byte buffer.
            let n = unsafe { libc::recv(fd, buf.as_mut_ptr().cast(), 1, 0) };
            if n <= 0 || buf[0] == 0 {
                // SAFETY: ends the child without running the parent's
                // destructors.
                unsafe { libc::_exit(0) };
            }
        }
    }
    drop(rx);
    let on_cpu_ns = || -> Result<u64> {
        let text = std::fs::read_to_string(format!("/proc/{pid}/schedstat"))?;
        Ok(text
            .split_whitespace()
            .next()
            .ok_or_else(|| failed!("empty schedstat"))?
            .parse()?)
    };
    let n = (seconds * 10_000.0) as u64;
    let t0 = monotonic_ns() + 1_000_000;
    let measured = (|| -> Result<f64> {
        touchdown_replay::sleep_until(t0);
        let cpu0 = on_cpu_ns()?;
        let wall0 = monotonic_ns();
        for i in 0..n {
            touchdown_replay::sleep_until(t0 + i * 100_000);
            tx.send(&[1])?;
        }
        let cpu = on_cpu_ns()? - cpu0;
        Ok(100.0 * cpu as f64 / (monotonic_ns() - wall0) as f64)
    })();
    let _ = tx.send(&[0]);
    drop(tx);
    // SAFETY: reaping our own child.
    unsafe { libc::waitpid(pid, std::ptr::null_mut(), 0) };
    measured
}
