//! From position samples to segment lengths in sample slots.

use crate::error::{Axis, SampleError};
use crate::fixed::{FixedRadii, BELOW_2_31, MAX_POSITION_RADII};

/// Samples per block of the block paths ([`crate::EventSeverity::push_run`],
/// [`crate::RegimeClassifier::push_run`]): each step (lengths, their fixed
/// point, the sums) runs over a block before the next starts.
pub(crate) const BLOCK: usize = 1024;

/// What one accepted sample contributes to the windows.
///
/// Slot `k` of an event holds segment `s_k`, the one that *ends* at sample
/// `k+1` (docs/design.md section 2 numbers segments from 0). A sample therefore fills
/// the slot just before its own sequence number.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Step {
    /// The first sample since arming: no segment yet, no slot filled.
    Start,
    /// `missing` empty (zero-length) slots, then the slot of this sample
    /// holding the segment from the previous accepted sample (the bridging
    /// segment when `missing > 0`).
    Segment {
        /// Empty slots before this sample's (sequence numbers skipped).
        missing: u64,
        /// The segment's length, clearance radii.
        length: FixedRadii,
    },
    /// A gap of `missing` slots, more than the window: a feed interruption.
    /// The missing slots and this sample's own slot are empty, the bridging
    /// segment is not counted, and sliding windows restart.
    Interrupted {
        /// Slots skipped (sequence numbers missing).
        missing: u64,
    },
}

impl Step {
    /// Number of slots this step advances the time base by.
    #[inline]
    pub fn slots(&self) -> u64 {
        match *self {
            Step::Start => 0,
            Step::Segment { missing, .. } | Step::Interrupted { missing } => missing + 1,
        }
    }
}

/// Turns `(seq, x, y)` samples of one bearing into [`Step`]s: validates each
/// coordinate, measures the segment from the previous accepted sample in
/// clearance radii, and classifies sequence gaps.
///
/// Performance note: the previous position is stored as two 8-byte writes.
/// Left to itself, the compiler reads it back as one 16-byte vector load,
/// which the CPU's store forwarding cannot serve from two smaller stores: a
/// stall on every sample that tripled the cost of an update. So it is read
/// back as two 8-byte loads (`SegmentTracker::previous_position`).
#[derive(Debug, Clone)]
pub struct SegmentTracker {
    last_xy: [f64; 2],
    last_seq: u64,
    inv_clearance: f64,
    max_abs_m: f64,
    interruption_after: u64,
    started: bool,
}

impl SegmentTracker {
    /// `clearance_m` must already be checked (> 0, finite); a gap of more than
    /// `interruption_after` missing slots is a feed interruption.
    pub fn new(clearance_m: f64, interruption_after: u64) -> Self {
        SegmentTracker {
            inv_clearance: 1.0 / clearance_m,
            max_abs_m: MAX_POSITION_RADII * clearance_m,
            interruption_after,
            started: false,
            last_seq: 0,
            last_xy: [0.0; 2],
        }
    }

    /// Forgets the previous sample: the next one is a [`Step::Start`].
    pub fn restart(&mut self) {
        self.started = false;
    }

    /// Sequence number of the last accepted sample.
    pub fn last_seq(&self) -> Option<u64> {
        self.started.then_some(self.last_seq)
    }

    /// The previous position, read as two 8-byte loads (see the layout note
    /// on the type).
    #[inline(always)]
    fn previous_position(&self) -> [f64; 2] {
        // SAFETY: plain reads of two initialised, aligned f64 fields of
        // `self`. `read_volatile` only keeps the compiler from fusing them
        // into one 16-byte load.
        unsafe {
            [
                std::ptr::read_volatile(&self.last_xy[0]),
                std::ptr::read_volatile(&self.last_xy[1]),
            ]
        }
    }

    /// Checks one coordinate: one comparison on the hot path (NaN fails it
    /// too), the classification only for a refused value.
    #[inline]
    fn check(&self, seq: u64, axis: Axis, v: f64) -> Result<(), SampleError> {
        if v.abs() <= self.max_abs_m {
            return Ok(());
        }
        Err(Self::refusal(seq, axis, v))
    }

    #[cold]
    fn refusal(seq: u64, axis: Axis, v: f64) -> SampleError {
        if !v.is_finite() {
            SampleError::NonFinite {
                seq,
                axis,
                value: v,
            }
        } else {
            SampleError::OutOfRange {
                seq,
                axis,
                value_m: v,
            }
        }
    }

    /// Accepts the sample with sequence number `seq` at `(x, y)` metres, or
    /// refuses it (state unchanged).
    #[inline(always)]
    pub fn push(&mut self, seq: u64, x: f64, y: f64) -> Result<Step, SampleError> {
        self.check(seq, Axis::X, x)?;
        self.check(seq, Axis::Y, y)?;
        let step = if !self.started {
            self.started = true;
            Step::Start
        } else {
            if seq <= self.last_seq {
                return Err(SampleError::SequenceNotIncreasing {
                    previous: self.last_seq,
                    seq,
                });
            }
            let missing = seq - self.last_seq - 1;
            if missing > self.interruption_after {
                Step::Interrupted { missing }
            } else {
                let [lx, ly] = self.previous_position();
                let dx = x - lx;
                let dy = y - ly;
                let s = (dx * dx + dy * dy).sqrt() * self.inv_clearance;
                Step::Segment {
                    missing,
                    length: FixedRadii::from_f64(s),
                }
            }
        };
        self.last_seq = seq;
        self.last_xy = [x, y];
        Ok(step)
    }

    /// The segments of the samples `(xs[j], ys[j])` (at most [`BLOCK`]),
    /// the ones with the sequence numbers after the last accepted sample,
    /// into `lengths[j]`: the lengths of the [`Step::Segment`]s (no missing
    /// slot) that [`SegmentTracker::push`] of each in turn gives, by the
    /// same operations. `false`, and nothing changed, unless every one of
    /// them is such a step: a sample has been accepted before, every
    /// position is in range and every length is below 2^31 radii (so the
    /// fixed point is [`FixedRadii::from_f64_below_2_31`]).
    pub(crate) fn push_block(
        &mut self,
        xs: &[f64],
        ys: &[f64],
        lengths: &mut [FixedRadii],
    ) -> bool {
        let m = xs.len();
        if m == 0 || m > BLOCK || ys.len() != m || lengths.len() < m || !self.started {
            return false;
        }
        let (max, inv) = (self.max_abs_m, self.inv_clearance);
        // The positions' range and the lengths in one pass.
        let in_range = |x: f64, y: f64| (x.abs() <= max) & (y.abs() <= max);
        let length = |px: f64, py: f64, x: f64, y: f64| {
            let dx = x - px;
            let dy = y - py;
            (dx * dx + dy * dy).sqrt() * inv
        };
        let mut s = [0.0f64; BLOCK];
        let s = &mut s[..m];
        let [lx, ly] = self.last_xy;
        s[0] = length(lx, ly, xs[0], ys[0]);
        let mut ok = in_range(xs[0], ys[0]);
        for ((o, (&x, &y)), (&px, &py)) in s[1..]
            .iter_mut()
            .zip(xs[1..].iter().zip(&ys[1..]))
            .zip(xs.iter().zip(ys))
        {
            ok &= in_range(x, y);
            *o = length(px, py, x, y);
        }
        if !ok {
            return false;
        }
        if !s.iter().fold(true, |ok, &v| ok & (v < BELOW_2_31)) {
            return false;
        }
        for (l, &v) in lengths.iter_mut().zip(s.iter()) {
            // SAFETY: every length is below 2^31 (checked above) and >= 0
            // (a root times 1/r > 0).
            *l = unsafe { FixedRadii::from_f64_below_2_31(v) };
        }
        self.last_seq += m as u64;
        self.last_xy = [xs[m - 1], ys[m - 1]];
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segments_and_gaps() {
        let mut t = SegmentTracker::new(0.5, 10);
        assert_eq!(t.push(0, 0.0, 0.0), Ok(Step::Start));
        match t.push(1, 0.3, 0.4).unwrap() {
            Step::Segment { missing: 0, length } => {
                assert!((length.to_f64() - 1.0).abs() < 1e-15)
            }
            s => panic!("{s:?}"),
        }
        match t.push(4, 0.3, 0.9).unwrap() {
            Step::Segment { missing: 2, length } => {
                assert!((length.to_f64() - 1.0).abs() < 1e-15)
            }
            s => panic!("{s:?}"),
        }
        assert_eq!(t.push(16, 0.0, 0.0), Ok(Step::Interrupted { missing: 11 }));
        assert_eq!(Step::Interrupted { missing: 11 }.slots(), 12);
    }

    #[test]
    fn refused_samples_leave_state_unchanged() {
        let mut t = SegmentTracker::new(1e-3, 10);
        t.push(0, 0.0, 0.0).unwrap();
        assert!(matches!(
            t.push(1, f64::NAN, 0.0),
            Err(SampleError::NonFinite { axis: Axis::X, .. })
        ));
        assert!(matches!(
            t.push(1, 0.0, f64::NEG_INFINITY),
            Err(SampleError::NonFinite { axis: Axis::Y, .. })
        ));
        assert!(matches!(
            t.push(1, 2e3, 0.0),
            Err(SampleError::OutOfRange { .. })
        ));
        assert!(matches!(
            t.push(0, 0.0, 0.0),
            Err(SampleError::SequenceNotIncreasing { .. })
        ));
        assert_eq!(t.last_seq(), Some(0));
        assert!(matches!(
            t.push(2, 0.0, 1e-3).unwrap(),
            Step::Segment { missing: 1, .. }
        ));
    }
}
