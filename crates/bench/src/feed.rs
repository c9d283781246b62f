//! Phase 1: the 10 kHz feed, the monitor's send -> decision latency and CPU.

use crate::error::Result;
use crate::latency::Quantiles;
use crate::procstat::cpu_s;
use crate::session::{circle, publisher, Session};
use std::time::{Duration, Instant};
use touchdown_feed::Histogram;
use touchdown_feed::{monotonic_ns, Backpressure};

/// What a 10 kHz feed run measured.
pub(crate) struct FeedRun {
    /// The monitor's send -> decision latency.
    pub(crate) decision: Quantiles,
    /// The monitor's CPU, % of one core.
    pub(crate) cpu_percent: f64,
    /// Samples the monitor counted missing.
    pub(crate) missing: u64,
    /// The publisher's own lateness to its deadlines, p99, us.
    pub(crate) lateness_p99_us: f64,
}

/// Phase 1: the 10 kHz feed.
pub(crate) fn feed_10khz(
    b: &mut Session,
    seconds: f64,
    busy: bool,
    capture: bool,
) -> Result<FeedRun> {
    let (mon, names) = b.monitor(1000, "danger_per_s = 1e6", "", busy, capture)?;
    let p = publisher(&b.node, &names, Backpressure::Discard)?;
    let n = (seconds * 10_000.0) as u64;
    let cpu0 = cpu_s(mon.child.id())?;
    let wall0 = Instant::now();
    let t0 = monotonic_ns() + 1_000_000;
    let mut late = Histogram::new();
    for i in 0..n {
        let deadline = t0 + i * 100_000;
        touchdown_replay::sleep_until(deadline);
        late.add(monotonic_ns().saturating_sub(deadline));
        p.send(circle(i))?;
    }
    let st = b.status(&names, |s| s.received >= n, Duration::from_secs(5))?;
    let cpu = cpu_s(mon.child.id())? - cpu0;
    let wall = wall0.elapsed().as_secs_f64();
    Ok(FeedRun {
        decision: Quantiles {
            n: st.decision_count,
            p50_us: st.decision_p50_ns as f64 * 1e-3,
            p99_us: st.decision_p99_ns as f64 * 1e-3,
            p999_us: st.decision_p999_ns as f64 * 1e-3,
            max_us: st.decision_max_ns as f64 * 1e-3,
        },
        cpu_percent: 100.0 * cpu / wall,
        missing: st.missing,
        lateness_p99_us: late.quantile_ns(0.99) as f64 * 1e-3,
    })
}
