//! Sliding and tumbling windows over segment slots.

use crate::error::ConfigError;
use crate::fixed::FixedRadii;
use crate::segment::Step;

/// Largest window length, in segments (16.7 M: 28 minutes at 10 kHz).
pub const MAX_WINDOW: u64 = 1 << 24;

fn check_window(n: u64) -> Result<u64, ConfigError> {
    if (1..=MAX_WINDOW).contains(&n) {
        Ok(n)
    } else {
        Err(ConfigError::Window(n))
    }
}

/// The sum of the last `n` segment slots, updated in O(1) per slot:
/// `S_k = S_{k-1} + s_k - s_{k-n}` in exact fixed point, so it never drifts.
///
/// Slots before the first segment count as empty, so until `n` slots have
/// passed the sum covers fewer segments (and is never larger than the first
/// full window's).
#[derive(Debug, Clone)]
pub struct SlidingWindow {
    ring: Box<[FixedRadii]>,
    head: usize,
    sum: FixedRadii,
    /// Set once the ring has wrapped: `n` slots have passed.
    full: bool,
}

impl SlidingWindow {
    /// A window of `n` segments (allocates its ring once, here).
    pub fn new(n: u64) -> Result<Self, ConfigError> {
        let n = check_window(n)?;
        Ok(SlidingWindow {
            ring: vec![FixedRadii::ZERO; n as usize].into_boxed_slice(),
            head: 0,
            sum: FixedRadii::ZERO,
            full: false,
        })
    }

    /// Window length in segments.
    pub fn len(&self) -> u64 {
        self.ring.len() as u64
    }

    /// Never true: a window has at least one slot.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Whether `n` slots have passed since the start or the last reset.
    pub fn is_full(&self) -> bool {
        self.full
    }

    /// The exact window sum, in clearance radii (the sliding Dval).
    #[inline]
    pub fn sum(&self) -> FixedRadii {
        self.sum
    }

    /// Puts segment `length` in the next slot; returns the new sum.
    #[inline(always)]
    pub fn push(&mut self, length: FixedRadii) -> FixedRadii {
        let slot = &mut self.ring[self.head];
        let old = *slot;
        *slot = length;
        self.head += 1;
        if self.head == self.ring.len() {
            self.head = 0;
            self.full = true;
        }
        self.sum = self.sum - old + length;
        self.sum
    }

    /// Puts `lengths` in the next slots, as [`SlidingWindow::push`] of each
    /// in turn; of the sums after each, the largest above `above` and the
    /// index of the first push that gave it (`None`: none above `above`).
    pub fn push_block_max(
        &mut self,
        lengths: &[FixedRadii],
        above: FixedRadii,
    ) -> Option<(usize, FixedRadii)> {
        let mut best: Option<(usize, FixedRadii)> = None;
        let mut max = above;
        let mut sum = self.sum;
        let mut done = 0;
        while done < lengths.len() {
            // The ring from `head` to its end, or the rest of `lengths`.
            let take = (self.ring.len() - self.head).min(lengths.len() - done);
            let ring = &mut self.ring[self.head..self.head + take];
            for (k, (slot, &length)) in ring.iter_mut().zip(&lengths[done..done + take]).enumerate()
            {
                let old = *slot;
                *slot = length;
                sum = sum - old + length;
                if sum > max {
                    max = sum;
                    best = Some((done + k, sum));
                }
            }
            done += take;
            self.head += take;
            if self.head == self.ring.len() {
                self.head = 0;
                self.full = true;
            }
        }
        self.sum = sum;
        best
    }

    /// Advances by `k` empty slots. O(min(k, n)).
    pub fn push_empty(&mut self, k: u64) {
        if k >= self.len() {
            self.reset();
            self.full = true;
            return;
        }
        for _ in 0..k {
            self.push(FixedRadii::ZERO);
        }
    }

    /// Empties the window.
    pub fn reset(&mut self) {
        self.ring.fill(FixedRadii::ZERO);
        self.head = 0;
        self.sum = FixedRadii::ZERO;
        self.full = false;
    }

    /// Applies one [`Step`] of a [`crate::SegmentTracker`]; returns the sum.
    #[inline(always)]
    pub fn apply(&mut self, step: Step) -> FixedRadii {
        match step {
            Step::Start => {}
            Step::Segment { missing, length } => {
                if missing > 0 {
                    self.push_empty(missing);
                }
                self.push(length);
            }
            Step::Interrupted { .. } => {
                // The window restarts with this sample's (empty) slot.
                self.reset();
                self.push(FixedRadii::ZERO);
            }
        }
        self.sum
    }

    /// Re-sums the ring from scratch (for checks; O(n)).
    pub fn fresh_sum(&self) -> FixedRadii {
        self.ring.iter().fold(FixedRadii::ZERO, |a, &s| a + s)
    }
}

/// Tumbling windows of `n` slots starting at slot 0 of an event: the Dval of
/// every complete window, in clearance radii.
#[derive(Debug, Clone)]
pub struct TumblingWindows {
    n: u64,
    current: FixedRadii,
    filled: u64,
    dval: Vec<f64>,
    max: Option<(usize, FixedRadii)>,
}

impl TumblingWindows {
    /// Tumbling windows of `n` segment slots; fails ([`ConfigError::Window`])
    /// unless `n` is in `1..=MAX_WINDOW`.
    pub fn new(n: u64) -> Result<Self, ConfigError> {
        Ok(TumblingWindows {
            n: check_window(n)?,
            current: FixedRadii::ZERO,
            filled: 0,
            dval: Vec::new(),
            max: None,
        })
    }

    /// Window length in segments.
    pub fn window(&self) -> u64 {
        self.n
    }

    fn close(&mut self) {
        let idx = self.dval.len();
        self.dval.push(self.current.to_f64());
        if self.max.is_none_or(|(_, m)| self.current > m) {
            self.max = Some((idx, self.current));
        }
        self.current = FixedRadii::ZERO;
        self.filled = 0;
    }

    /// Puts segment `length` in the next slot.
    #[inline(always)]
    pub fn push(&mut self, length: FixedRadii) {
        self.current += length;
        self.filled += 1;
        if self.filled == self.n {
            self.close();
        }
    }

    /// Puts `lengths` in the next slots, as [`TumblingWindows::push`] of
    /// each in turn (the sums are exact, so adding them a window's part at
    /// a time gives the same bits); returns their sum.
    pub fn push_block(&mut self, lengths: &[FixedRadii]) -> FixedRadii {
        let mut total = FixedRadii::ZERO;
        let mut rest = lengths;
        while !rest.is_empty() {
            let room = (self.n - self.filled).min(rest.len() as u64) as usize;
            let (part, after) = rest.split_at(room);
            let sum = part.iter().fold(FixedRadii::ZERO, |a, &l| a + l);
            self.current += sum;
            total += sum;
            self.filled += room as u64;
            if self.filled == self.n {
                self.close();
            }
            rest = after;
        }
        total
    }

    /// Advances by `k` empty slots (O(1) per window completed).
    pub fn push_empty(&mut self, mut k: u64) {
        while k > 0 {
            let room = self.n - self.filled;
            if k >= room {
                k -= room;
                self.filled = self.n;
                self.close();
            } else {
                self.filled += k;
                k = 0;
            }
        }
    }

    /// Applies one [`Step`] of a [`crate::SegmentTracker`].
    #[inline(always)]
    pub fn apply(&mut self, step: Step) {
        match step {
            Step::Start => {}
            Step::Segment { missing, length } => {
                if missing > 0 {
                    self.push_empty(missing);
                }
                self.push(length);
            }
            Step::Interrupted { missing } => self.push_empty(missing + 1),
        }
    }

    /// Dval of each complete window so far.
    pub fn dval(&self) -> &[f64] {
        &self.dval
    }

    /// Index and exact Dval of the largest complete window (the first one on
    /// ties).
    pub fn max(&self) -> Option<(usize, FixedRadii)> {
        self.max
    }

    /// Takes the list of Dval values.
    pub fn into_dval(self) -> Vec<f64> {
        self.dval
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn f(v: f64) -> FixedRadii {
        FixedRadii::from_f64(v)
    }

    #[test]
    fn sliding_sum_of_last_n() {
        let mut w = SlidingWindow::new(3).unwrap();
        let vals = [1.0, 2.0, 3.0, 4.0, 5.0];
        let mut sums = vec![];
        for v in vals {
            sums.push(w.push(f(v)).to_f64());
        }
        assert_eq!(sums, vec![1.0, 3.0, 6.0, 9.0, 12.0]);
        assert!(w.is_full());
        w.push_empty(2);
        assert_eq!(w.sum().to_f64(), 5.0);
        w.push_empty(3);
        assert_eq!(w.sum().to_f64(), 0.0);
        assert_eq!(w.fresh_sum(), w.sum());
    }

    #[test]
    fn tumbling_complete_windows_only() {
        let mut t = TumblingWindows::new(2).unwrap();
        for v in [1.0, 2.0, 3.0, 4.0, 5.0] {
            t.push(f(v));
        }
        assert_eq!(t.dval(), &[3.0, 7.0]);
        assert_eq!(t.max().map(|m| m.0), Some(1));
        t.push_empty(5); // completes [5, 0], [0, 0], [0, 0]
        assert_eq!(t.dval(), &[3.0, 7.0, 5.0, 0.0, 0.0]);
        t.push(f(1.0));
        t.push(f(1.5));
        assert_eq!(t.dval(), &[3.0, 7.0, 5.0, 0.0, 0.0, 2.5]);
    }

    #[test]
    fn window_limits() {
        assert!(SlidingWindow::new(0).is_err());
        assert!(TumblingWindows::new(MAX_WINDOW + 1).is_err());
    }
}
