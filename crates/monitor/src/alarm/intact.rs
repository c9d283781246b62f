//! The sliding Vval of a window with holes in it.
//!
//! A refused or lost sample is a missing slot: the next good sample bridges
//! it, and the missing slot counts zero (the window's exact definition).
//! For the rotor's motion that loses nothing (the bridge spans both
//! slots), but the sensor noise of the missing segment is lost: with the
//! shipped drop log (0.5 um of noise, a 35 /s floor) one sample in four
//! refused reads 1.3 /s low, and near a setpoint that the figure crosses
//! slowly (1 /s per 100 samples there) that is a trip 140 samples late.
//!
//! So while a full window holds missing slots, the monitor also estimates
//! the figure from the window's **intact** segments (both ends accepted,
//! one slot apart): their mean length times the window, `n/k * sum`, which
//! is unbiased whatever the share of noise and motion; the figure decided
//! on is the larger of the two (it never reads below the exact definition).
//! With fewer than a quarter of the window intact the estimate is not
//! trusted and the exact window sum alone decides. A window without
//! missing slots is decided on its exact sum alone, so a clean feed trips on
//! exactly the sample where the offline sliding Vval reaches the setpoint.

use touchdown_severity::FixedRadii;

/// A slot whose segment is not intact.
const HOLE: u128 = u128::MAX;

/// The intact segments of the last `n` slots.
#[derive(Debug, Clone)]
pub(crate) struct IntactWindow {
    ring: Vec<u128>,
    pos: usize,
    /// Slots recorded since the start (saturating at `n`).
    slots: usize,
    sum: FixedRadii,
    intact: usize,
}

impl IntactWindow {
    pub(crate) fn new(n: u64) -> Self {
        IntactWindow {
            ring: vec![HOLE; n as usize],
            pos: 0,
            slots: 0,
            sum: FixedRadii::ZERO,
            intact: 0,
        }
    }

    /// Forgets everything (a new event or an interruption).
    pub(crate) fn restart(&mut self) {
        self.ring.fill(HOLE);
        self.pos = 0;
        self.slots = 0;
        self.sum = FixedRadii::ZERO;
        self.intact = 0;
    }

    #[inline]
    fn push(&mut self, segment: Option<FixedRadii>) {
        let old = self.ring[self.pos];
        if old != HOLE {
            self.sum -= FixedRadii::from_raw(old);
            self.intact -= 1;
        }
        self.ring[self.pos] = match segment {
            Some(s) => {
                self.sum += s;
                self.intact += 1;
                s.raw()
            }
            None => HOLE,
        };
        self.pos = (self.pos + 1) % self.ring.len();
        self.slots = (self.slots + 1).min(self.ring.len());
    }

    /// A sample arrived `missing` slots after the last one, with the
    /// segment `length` from it. O(1) amortised: every slot is recorded
    /// once (a gap longer than the window is an interruption: restart).
    #[inline]
    pub(crate) fn record(&mut self, missing: u64, length: FixedRadii) {
        if missing as usize >= self.ring.len() {
            self.restart();
            return;
        }
        for _ in 0..missing {
            self.push(None);
        }
        self.push((missing == 0).then_some(length));
    }

    /// The first sample of an event: a slot without a segment.
    pub(crate) fn start(&mut self) {
        self.push(None);
    }

    /// The figure to decide on, given the exact window sum `exact`.
    #[inline]
    pub(crate) fn decide(&self, exact: FixedRadii) -> FixedRadii {
        let n = self.ring.len();
        // Only a full window with holes, at least a quarter of it intact.
        if self.slots < n || self.intact == n || self.intact * 4 < n {
            return exact;
        }
        let estimate = FixedRadii::from_f64(self.sum.to_f64() * (n as f64 / self.intact as f64));
        exact.max(estimate)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn r(x: f64) -> FixedRadii {
        FixedRadii::from_f64(x)
    }

    #[test]
    fn a_window_without_holes_decides_on_its_exact_sum() {
        let mut w = IntactWindow::new(10);
        w.start();
        for _ in 0..20 {
            w.record(0, r(0.5));
        }
        assert_eq!(w.decide(r(1.234)), r(1.234));
    }

    #[test]
    fn holes_are_filled_with_the_mean_of_the_intact_segments() {
        let mut w = IntactWindow::new(10);
        w.start();
        for _ in 0..9 {
            w.record(0, r(0.5));
        }
        // One refused sample: the next one bridges two slots.
        w.record(1, r(0.7));
        // 10 slots: 8 intact of 0.5, one hole, one bridge: estimate 5.0.
        let d = w.decide(r(4.7));
        assert!((d.to_f64() - 5.0).abs() < 1e-12, "{}", d.to_f64());
        // Never below the exact sum.
        assert_eq!(w.decide(r(6.0)), r(6.0));
        // The hole leaves the window after 10 more slots.
        for _ in 0..10 {
            w.record(0, r(0.5));
        }
        assert_eq!(w.decide(r(5.0)), r(5.0));
    }

    #[test]
    fn too_few_intact_segments_or_a_filling_window_are_not_estimated() {
        let mut w = IntactWindow::new(8);
        w.start();
        w.record(0, r(1.0));
        w.record(1, r(1.0));
        assert_eq!(w.decide(r(2.0)), r(2.0), "window not yet full");
        for _ in 0..4 {
            w.record(1, r(1.0));
        }
        // Full, no intact segment left in it.
        assert_eq!(w.decide(r(4.0)), r(4.0));
        w.record(100, r(1.0));
        assert_eq!(w.decide(r(0.0)), r(0.0), "an interruption restarts");
    }
}
