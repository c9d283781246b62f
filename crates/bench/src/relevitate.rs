//! Phase 2: crossing sample sent -> relevitate wake-up in this process,
//! through touchdown-feed (in the control loop and on a thread of its own)
//! and through the C library.

use crate::error::{bail, failed, Result};
use crate::latency::{record_trips, Quantiles, Trips};
use crate::realtime::set_fifo;
use crate::session::{publisher, relevitate_ports, step_sample, Session};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use touchdown_feed::{monotonic_ns, Backpressure, ServiceNames};

/// Where the relevitate listener of phase 2 waits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Waiter {
    /// In the publishing loop itself: between samples the loop waits on the
    /// relevitate event with the next sample's deadline as timeout (an AMB
    /// controller whose idle wait between control cycles is the relevitate
    /// wait). The monitor is woken by the thread that is about to sleep, so
    /// the kernel runs it on the same core, and that core is awake when the
    /// relevitate arrives.
    ControlLoop,
    /// A thread of its own, blocked on the relevitate event only.
    Thread,
    /// As `ControlLoop`, through the C library's functions
    /// (`td_publisher_loan`/`td_publisher_send`, `td_relevitate_wait`,
    /// `td_alerts_next`): what a C controller linked to
    /// `libtouchdown_feed` runs.
    CLibrary,
}

/// Phase 2 through the C library: the control loop of
/// `relevitate_wakeup`, each call one of `libtouchdown_feed`'s C functions
/// (the same machine code a C program linked to it runs).
fn c_control_loop(names: &ServiceNames, trips: u64, limit: Instant) -> Result<Trips> {
    use std::ptr::null_mut;
    use touchdown_feed_c as c;
    let prefix = std::ffi::CString::new(names.samples.trim_end_matches("/samples"))?;
    let check = |what: &str, rc: i32| -> Result<i32> {
        if rc < 0 {
            // SAFETY: td_last_error returns a NUL-terminated string.
            let msg = unsafe { std::ffi::CStr::from_ptr(c::td_last_error()) };
            bail!("{what}: {}", msg.to_string_lossy());
        }
        Ok(rc)
    };
    let (mut relev, mut alerts, mut publisher) = (null_mut(), null_mut(), null_mut());
    // SAFETY: valid pointers and handles of this thread, as a C caller's.
    unsafe {
        check(
            "td_relevitate_open",
            c::td_relevitate_open(prefix.as_ptr(), &mut relev),
        )?;
        check(
            "td_alerts_open",
            c::td_alerts_open(prefix.as_ptr(), &mut alerts),
        )?;
        std::thread::sleep(Duration::from_millis(50));
        check(
            "td_publisher_open",
            c::td_publisher_open(prefix.as_ptr(), c::TD_BACKPRESSURE_DISCARD, &mut publisher),
        )?;
    }
    let result = (|| {
        let start = Instant::now();
        loop {
            let mut n = 0;
            // SAFETY: as above.
            check("td_publisher_subscribers", unsafe {
                c::td_publisher_subscribers(publisher, &mut n)
            })?;
            if n > 0 {
                break;
            }
            if start.elapsed() > Duration::from_secs(5) {
                bail!("the monitor did not subscribe");
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        std::thread::sleep(Duration::from_millis(100));
        let t0 = monotonic_ns() + 1_000_000;
        let mut h = Trips::default();
        let mut i = 0u64;
        // SAFETY: zeroed is a valid Alert (plain integers and floats).
        let mut alert: touchdown_feed::Alert = unsafe { std::mem::zeroed() };
        while h.total.count() < trips && Instant::now() < limit {
            let deadline = t0 + i * 100_000;
            loop {
                let now = monotonic_ns();
                if now >= deadline {
                    break;
                }
                let mut fired = 0u32;
                // SAFETY: as above.
                let rc = check("td_relevitate_wait", unsafe {
                    c::td_relevitate_wait(relev, deadline - now, &mut fired)
                })?;
                if rc == c::TD_OK && fired & c::TD_FIRED_RELEVITATE != 0 {
                    let t = monotonic_ns();
                    // SAFETY: as above.
                    while unsafe { c::td_alerts_next(alerts, &mut alert) } == c::TD_OK {
                        h.record(&alert, t);
                    }
                }
            }
            let mut s = null_mut();
            // SAFETY: as above; the loaned sample is written before the send.
            unsafe {
                check("td_publisher_loan", c::td_publisher_loan(publisher, &mut s))?;
                *s = step_sample(i);
                check(
                    "td_publisher_send",
                    c::td_publisher_send(publisher, null_mut()),
                )?;
            }
            i += 1;
        }
        Ok(h)
    })();
    // SAFETY: the handles of this function, not used again.
    unsafe {
        c::td_publisher_free(publisher);
        c::td_alerts_free(alerts);
        c::td_relevitate_free(relev);
    }
    result
}

/// Phase 2: crossing sample sent -> relevitate wake-up in this process.
pub(crate) fn relevitate_wakeup(
    b: &mut Session,
    trips: u64,
    busy: bool,
    waiter: Waiter,
) -> Result<[Quantiles; 3]> {
    let (_mon, names) = b.monitor(10, "danger_per_s = 250", "latching = false", busy, false)?;
    let limit = Instant::now() + Duration::from_secs(5 + trips * 30 / 10_000 * 2);
    if waiter == Waiter::CLibrary {
        return Ok(c_control_loop(&names, trips, limit)?.quantiles());
    }
    if waiter == Waiter::ControlLoop {
        let (l, sub) = relevitate_ports(&b.node, &names)?;
        std::thread::sleep(Duration::from_millis(50));
        let p = publisher(&b.node, &names, Backpressure::Discard)?;
        let t0 = monotonic_ns() + 1_000_000;
        let mut h = Trips::default();
        let mut i = 0u64;
        while h.total.count() < trips && Instant::now() < limit {
            let deadline = t0 + i * 100_000;
            // Wait for the relevitate event until this sample is due.
            loop {
                let now = monotonic_ns();
                if now >= deadline {
                    break;
                }
                let mut woke = 0;
                touchdown_feed::wait_for_events(&l, Duration::from_nanos(deadline - now), |_| {
                    woke += 1
                })?;
                if woke > 0 {
                    record_trips(&sub, monotonic_ns(), &mut h);
                }
            }
            p.send(step_sample(i))?;
            i += 1;
        }
        return Ok(h.quantiles());
    }
    let done = Arc::new(AtomicBool::new(false));
    let (ready_tx, ready_rx) = crossbeam_channel::bounded(1);
    let listener = {
        let names = names.clone();
        let done = done.clone();
        let fifo = b.fifo;
        std::thread::spawn(move || -> Result<Trips> {
            set_fifo(0, fifo)?;
            let node =
                touchdown_feed::node(&format!("touchdown-bench-l-{}", std::process::id()), false)?;
            let (l, sub) = relevitate_ports(&node, &names)?;
            let _ = ready_tx.send(());
            let mut h = Trips::default();
            while h.total.count() < trips && !done.load(Ordering::Relaxed) {
                let mut woke = 0;
                let _ =
                    touchdown_feed::wait_for_events(&l, Duration::from_millis(100), |_| woke += 1);
                if woke > 0 {
                    record_trips(&sub, monotonic_ns(), &mut h);
                }
            }
            Ok(h)
        })
    };
    let _ = ready_rx.recv_timeout(Duration::from_secs(5));
    std::thread::sleep(Duration::from_millis(50));
    let p = publisher(&b.node, &names, Backpressure::Discard)?;
    let t0 = monotonic_ns() + 1_000_000;
    let mut i = 0u64;
    while !listener.is_finished() && Instant::now() < limit {
        touchdown_replay::sleep_until(t0 + i * 100_000);
        p.send(step_sample(i))?;
        i += 1;
    }
    done.store(true, Ordering::Relaxed);
    let h = listener
        .join()
        .map_err(|_| failed!("listener thread panicked"))??;
    Ok(h.quantiles())
}
