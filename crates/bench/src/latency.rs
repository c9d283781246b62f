//! Latency statistics: quantiles of a histogram of nanoseconds, and the
//! relevitate trips' latencies with their two legs.

use serde::Serialize;
use touchdown_feed::Histogram;
use touchdown_feed::{alert_kind, Ipc};

/// Quantiles of a latency, us.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Quantiles {
    /// Values measured.
    pub n: u64,
    /// Median.
    pub p50_us: f64,
    /// 99th percentile.
    pub p99_us: f64,
    /// 99.9th percentile.
    #[serde(rename = "p99_9_us")]
    pub p999_us: f64,
    /// Largest.
    pub max_us: f64,
}

impl Quantiles {
    /// The quantiles of histogram `h` (ns), in us: each the upper edge of
    /// its 250 ns bucket (at most the maximum), the maximum exact.
    pub fn of(h: &Histogram) -> Quantiles {
        Quantiles {
            n: h.count(),
            p50_us: h.quantile_ns(0.5) as f64 * 1e-3,
            p99_us: h.quantile_ns(0.99) as f64 * 1e-3,
            p999_us: h.quantile_ns(0.999) as f64 * 1e-3,
            max_us: h.max_ns() as f64 * 1e-3,
        }
    }
}

/// Latencies of the relevitate trips: the whole path and its two legs.
#[derive(Default)]
pub(crate) struct Trips {
    /// Crossing sample sent -> relevitate wake-up.
    pub(crate) total: Histogram,
    /// Sent -> the monitor's decision (its wake-up, receive, alarm logic).
    monitor: Histogram,
    /// Decision -> wake-up (alert publish, notify, the listener's wake-up).
    notify: Histogram,
}

impl Trips {
    pub(crate) fn quantiles(&self) -> [Quantiles; 3] {
        [
            Quantiles::of(&self.total),
            Quantiles::of(&self.monitor),
            Quantiles::of(&self.notify),
        ]
    }
}

impl Trips {
    /// Records relevitate alert `a` taken after a wake-up at `t`: `t` minus
    /// the send time of the sample that crossed, and the two legs.
    pub(crate) fn record(&mut self, a: &touchdown_feed::Alert, t: u64) {
        if a.kind == alert_kind::RELEVITATE && a.sample_sent_ns > 0 {
            self.total.add(t.saturating_sub(a.sample_sent_ns));
            self.monitor
                .add(a.decided_ns.saturating_sub(a.sample_sent_ns));
            self.notify.add(t.saturating_sub(a.decided_ns));
        }
    }
}

/// Takes the alerts after a wake-up at `t` and records the trips.
pub(crate) fn record_trips(
    sub: &iceoryx2::port::subscriber::Subscriber<Ipc, touchdown_feed::Alert, ()>,
    t: u64,
    trips: &mut Trips,
) {
    while let Ok(Some(a)) = sub.receive() {
        trips.record(&a, t);
    }
}
