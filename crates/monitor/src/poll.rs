//! How long the monitor's helper threads (capture, event log) sleep between
//! polls of their queues.
//!
//! They poll rather than block so that the sample loop's `try_send` never
//! has a sleeping receiver to wake (a futex call on the hot path, and a
//! thread competing for a core right after a relevitate). Each wake-up of a
//! helper costs some 20 us of CPU on a virtual machine, so they sleep as
//! long as their queue allows: a queue that stays below a quarter full at
//! the rate it is filling, between `min` and `max`.

use std::time::{Duration, Instant};

pub(crate) struct PollPeriod {
    min: Duration,
    max: Duration,
    capacity: usize,
    current: Duration,
    last: Instant,
}

impl PollPeriod {
    /// `capacity`: the queue's; `None` for an unbounded one (then the period
    /// only backs off while nothing arrives).
    pub(crate) fn new(min: Duration, max: Duration, capacity: Option<usize>) -> Self {
        PollPeriod {
            min,
            max,
            capacity: capacity.unwrap_or(usize::MAX),
            current: min,
            last: Instant::now(),
        }
    }

    /// Sleeps for the current period.
    pub(crate) fn sleep(&self) {
        std::thread::sleep(self.current);
    }

    /// After a poll that took `taken` items: nothing, back off (double);
    /// something, sleep for the time it takes the queue to fill a quarter
    /// at the rate just seen.
    pub(crate) fn taken(&mut self, taken: usize) {
        let now = Instant::now();
        let since = now.duration_since(self.last).as_secs_f64();
        self.last = now;
        self.current = if taken == 0 {
            (self.current * 2).min(self.max)
        } else {
            let rate = taken as f64 / since.max(1e-6);
            let quarter = self.capacity as f64 / 4.0 / rate;
            Duration::from_secs_f64(quarter.min(self.max.as_secs_f64())).max(self.min)
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn backs_off_when_idle_and_keeps_a_filling_queue_a_quarter_full() {
        let ms = Duration::from_millis;
        let mut p = PollPeriod::new(ms(10), ms(100), Some(4000));
        for _ in 0..10 {
            p.taken(0);
        }
        assert_eq!(p.current, ms(100));
        // 1000 items in (about) 10 ms: 100 k/s, a quarter of 4000 in 10 ms.
        p.last = Instant::now() - ms(10);
        p.taken(1000);
        assert!(p.current >= ms(10) && p.current < ms(11), "{:?}", p.current);
        // Slow: 10 items in 100 ms, the period stays at its maximum.
        p.last = Instant::now() - ms(100);
        p.taken(10);
        assert_eq!(p.current, ms(100));
        // Faster than min allows: clamped to min.
        p.last = Instant::now() - ms(1);
        p.taken(4000);
        assert_eq!(p.current, ms(10));
    }
}
