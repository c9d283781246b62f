//! Phase 3: the lossless rate, with back-pressure and paced without it.

use crate::error::Result;
use crate::session::{circle, publisher, Session};
use std::time::Duration;
use touchdown_feed::{monotonic_ns, Backpressure};

/// Phase 3: as fast as the monitor takes.
pub(crate) fn lossless(b: &mut Session, samples: u64) -> Result<(f64, u64, u64)> {
    let (_mon, names) = b.monitor(1000, "danger_per_s = 1e6", "", false, false)?;
    let p = publisher(&b.node, &names, Backpressure::Block)?;
    let t0 = monotonic_ns();
    for i in 0..samples {
        if i % 32 == 31 {
            p.send(circle(i))?;
        } else {
            p.send_quiet(circle(i))?;
        }
    }
    p.wake()?;
    // The last send returned with at most one buffer (1024 samples) not yet
    // taken: the rate is the monitor's to within that.
    let t1 = monotonic_ns();
    let st = b.status(&names, |s| s.received >= samples, Duration::from_secs(30))?;
    let rate = samples as f64 / ((t1 - t0) as f64 * 1e-9);
    Ok((rate, st.received, st.missing))
}

/// Phase 3b: a paced feed that never waits (as a DAQ would publish: a
/// sample that finds the buffer full is dropped), in bursts of `rate / 10
/// kHz` samples every 100 us, one wake-up per burst, for `seconds`. Returns
/// (sent, received, missing) as the monitor counted them.
pub(crate) fn paced_lossless(
    b: &mut Session,
    rate_hz: f64,
    seconds: f64,
) -> Result<(u64, u64, u64)> {
    let (_mon, names) = b.monitor(1000, "danger_per_s = 1e6", "", false, false)?;
    let p = publisher(&b.node, &names, Backpressure::Discard)?;
    let burst = (rate_hz / 10_000.0).round().max(1.0) as u64;
    let ticks = (seconds * 10_000.0) as u64;
    let t0 = monotonic_ns() + 1_000_000;
    let mut i = 0u64;
    for tick in 0..ticks {
        touchdown_replay::sleep_until(t0 + tick * 100_000);
        for _ in 0..burst {
            p.send_quiet(circle(i))?;
            i += 1;
        }
        p.wake()?;
    }
    // A last sample after a pause: any loss before it shows as a gap.
    std::thread::sleep(Duration::from_millis(20));
    p.send(circle(i))?;
    i += 1;
    let st = b.status(
        &names,
        |s| s.received + s.missing >= i,
        Duration::from_secs(10),
    )?;
    Ok((i, st.received, st.missing))
}
