//! The feed's rate, measured from its acquisition times.
//!
//! Vval is a rate: `fs/(n r)` times the distance over `n` slots. A feed at
//! another rate than `fs_hz` (a DAQ set to 20 kHz into a 10 kHz config)
//! scales every figure by the ratio, so a violent drop can read half of
//! what it is and never trip. Every [`CHECK_S`] of samples (counted in
//! slots at the configured rate) the rate over the last [`SPAN_S`] is
//! `slots / (t_last - t_first)`; [`BAD_CHECKS`] checks in a row outside
//! the tolerance make the feed not OK (within 0.05 s of samples),
//! [`GOOD_CHECKS`] in a row inside it make it OK again. Acquisition times
//! that are not finite or do not increase give no rate: that is outside
//! the tolerance too (a feed whose rate cannot be checked is not trusted).
//!
//! The span is long enough that time stamps rounded to 0.1 ms (a CSV log
//! at 10 kHz with four decimals) stay within 0.25 % of the true rate.

/// Spacing of the checks, s of samples at the configured rate.
pub const CHECK_S: f64 = 0.01;
/// Span of one rate measurement, s of samples.
pub const SPAN_S: f64 = 0.04;
/// Checks in a row outside the tolerance that make the feed not OK.
pub const BAD_CHECKS: u32 = 2;
/// Checks in a row inside the tolerance that make it OK again.
pub const GOOD_CHECKS: u32 = 5;

/// Checkpoints kept: the span is `POINTS - 1` checks long.
const POINTS: usize = 5;

/// What one sample did to the rate check.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum RateChange {
    None,
    /// The rate went out of tolerance: the feed is not OK.
    Faulted,
    /// The rate agrees again.
    Restored,
}

#[derive(Debug, Clone)]
pub(crate) struct RateCheck {
    fs_hz: f64,
    tolerance: f64,
    step: u64,
    /// Checkpoints `(seq, t_s)`, a ring of the last `POINTS`.
    points: [(u64, f64); POINTS],
    filled: usize,
    head: usize,
    next_seq: u64,
    bad_run: u32,
    good_run: u32,
    faulted: bool,
    /// The latest measured rate, Hz (NaN before the first).
    pub(crate) measured_hz: f64,
    /// Checks outside the tolerance.
    pub(crate) errors: u64,
}

impl RateCheck {
    pub(crate) fn new(fs_hz: f64, tolerance: f64) -> Self {
        RateCheck {
            fs_hz,
            tolerance,
            step: ((CHECK_S * fs_hz).round() as u64).max(1),
            points: [(0, 0.0); POINTS],
            filled: 0,
            head: 0,
            next_seq: 0,
            bad_run: 0,
            good_run: 0,
            faulted: false,
            measured_hz: f64::NAN,
            errors: 0,
        }
    }

    /// A new time base (the sequence restarted): measure afresh; a fault
    /// stands until the new feed's rate has been seen to agree.
    pub(crate) fn restart(&mut self) {
        self.filled = 0;
        self.head = 0;
        self.bad_run = 0;
        self.good_run = 0;
    }

    /// The sample `seq` acquired at `t_s`. Allocation-free.
    #[inline]
    pub(crate) fn push(&mut self, seq: u64, t_s: f64) -> RateChange {
        if self.filled > 0 && seq < self.next_seq {
            return RateChange::None;
        }
        self.next_seq = seq.saturating_add(self.step);
        self.points[self.head] = (seq, t_s);
        self.head = (self.head + 1) % POINTS;
        if self.filled < POINTS {
            self.filled += 1;
            if self.filled < POINTS {
                return RateChange::None;
            }
        }
        // The oldest checkpoint is the one to be overwritten next.
        let (seq0, t0) = self.points[self.head];
        let dt = t_s - t0;
        let rate = if dt.is_finite() && dt > 0.0 {
            (seq - seq0) as f64 / dt
        } else {
            f64::NAN
        };
        self.measured_hz = rate;
        let within = (rate / self.fs_hz - 1.0).abs() <= self.tolerance;
        if within {
            self.bad_run = 0;
            self.good_run += 1;
            if self.faulted && self.good_run >= GOOD_CHECKS {
                self.faulted = false;
                return RateChange::Restored;
            }
        } else {
            self.errors += 1;
            self.good_run = 0;
            self.bad_run += 1;
            if !self.faulted && self.bad_run >= BAD_CHECKS {
                self.faulted = true;
                return RateChange::Faulted;
            }
        }
        RateChange::None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const FS: f64 = 10_000.0;

    /// The first sample at which the check changes, feeding `n` samples
    /// acquired at `rate_hz`.
    fn first_change(rate_hz: f64, n: u64) -> Option<(u64, RateChange)> {
        let mut r = RateCheck::new(FS, 0.01);
        (0..n).find_map(|i| match r.push(i, i as f64 / rate_hz) {
            RateChange::None => None,
            c => Some((i, c)),
        })
    }

    #[test]
    fn a_feed_at_the_configured_rate_is_never_faulted() {
        assert_eq!(first_change(FS, 100_000), None);
        // Within the tolerance (0.5 % off), and with times rounded to 0.1 ms.
        assert_eq!(first_change(FS * 1.005, 100_000), None);
        let mut r = RateCheck::new(FS, 0.01);
        for i in 0..100_000u64 {
            let t = (i as f64 / FS * 1e4).round() / 1e4;
            assert_eq!(r.push(i, t), RateChange::None);
        }
        assert!((r.measured_hz - FS).abs() < 1e-6 * FS);
    }

    #[test]
    fn a_wrong_rate_faults_within_50_ms_of_samples() {
        for rate in [2.0 * FS, 0.5 * FS, 1.02 * FS, 0.98 * FS] {
            let (at, change) = first_change(rate, 10_000).expect("faulted");
            assert_eq!(change, RateChange::Faulted);
            // Checks at 400 (the first whole span) and 500 slots.
            assert_eq!(at, 500, "{rate}");
        }
    }

    #[test]
    fn times_that_do_not_advance_are_not_a_rate() {
        let mut r = RateCheck::new(FS, 0.01);
        let changes: Vec<_> = (0..1000u64)
            .map(|i| r.push(i, 0.0))
            .filter(|c| *c != RateChange::None)
            .collect();
        assert_eq!(changes, vec![RateChange::Faulted]);
        assert!(r.measured_hz.is_nan());
    }

    #[test]
    fn the_right_rate_restores_after_five_checks() {
        let mut r = RateCheck::new(FS, 0.01);
        let mut t = 0.0;
        let mut log = vec![];
        for i in 0..3000u64 {
            t += if i < 1000 { 0.5 / FS } else { 1.0 / FS };
            let c = r.push(i, t);
            if c != RateChange::None {
                log.push((i, c));
            }
        }
        // Faulted at 500; from 1000 on, the spans that reach back before
        // 1000 still disagree: the first whole good span ends at 1400, the
        // fifth good check at 1800.
        assert_eq!(
            log,
            vec![(500, RateChange::Faulted), (1800, RateChange::Restored)]
        );
    }
}
