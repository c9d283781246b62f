//! Severity of one bearing over a whole event (a logged or simulated drop).

use crate::error::{ConfigError, SampleError};
use crate::fixed::FixedRadii;
use crate::segment::{SegmentTracker, Step, BLOCK};
use crate::window::{SlidingWindow, TumblingWindows};
use crate::{check_clearance, check_sampling_rate, vval_from_dval};

/// Scores one bearing over an event: tumbling Vval(n) with every window's
/// Dval, Vvala, and the maximum of the sliding Vval. Feed it the event's
/// samples in order with [`EventSeverity::push`], then call
/// [`EventSeverity::finish`].
///
/// The event's time base starts at the first accepted sample; slot `k` holds
/// segment `s_k`. Memory is O(n) plus one `f64` per complete window.
#[derive(Debug, Clone)]
pub struct EventSeverity {
    clearance_m: f64,
    tracker: SegmentTracker,
    sliding: SlidingWindow,
    tumbling: TumblingWindows,
    total: FixedRadii,
    slots: u64,
    sliding_max: FixedRadii,
    sliding_max_slot: Option<u64>,
    missing_slots: u64,
    interruptions: u64,
}

/// What one sample did to the event.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EventUpdate {
    /// Slots (segments) in the event so far.
    pub slots: u64,
    /// The sliding window's Dval after this sample (clearance radii).
    pub sliding_dval: f64,
    /// Whether the sliding window spans `n` slots yet (before that,
    /// `sliding_dval` covers fewer segments).
    pub window_full: bool,
    /// The step the sample made (gap information).
    pub step: Step,
}

/// The figures of one bearing over an event (all per docs/design.md section 2).
#[derive(Debug, Clone, PartialEq)]
pub struct EventReport {
    /// The backup bearing's radial clearance `r`, m: the unit of Dval.
    pub clearance_m: f64,
    /// Window length `n`, segments.
    pub window: u64,
    /// Segment slots in the event, `M = N - 1` (missing samples included).
    pub segments: u64,
    /// Dval of each complete tumbling window, clearance radii.
    pub dval: Vec<f64>,
    /// Tumbling `Vval(n)` in 1/s; `None` when no window is complete.
    pub vval_per_s: Option<f64>,
    /// Index of the tumbling window that gave `vval_per_s`.
    pub vval_window_index: Option<usize>,
    /// Largest sliding-window Vval (1/s); >= `vval_per_s`.
    pub vval_sliding_max_per_s: f64,
    /// Slot (segment index) at which the sliding maximum was first reached.
    pub vval_sliding_max_segment: Option<u64>,
    /// `Vvala` in 1/s; `None` for an event of fewer than two samples.
    pub vvala_per_s: Option<f64>,
    /// Total distance travelled, clearance radii.
    pub distance_radii: f64,
    /// Slots with no sample (sequence gaps).
    pub missing_slots: u64,
    /// Gaps longer than the window (feed interruptions).
    pub interruptions: u64,
}

impl EventSeverity {
    /// One bearing of radial clearance `clearance_m` (metres), tumbling and
    /// sliding windows of `window` segments.
    pub fn new(clearance_m: f64, window: u64) -> Result<Self, ConfigError> {
        let clearance_m = check_clearance(clearance_m)?;
        Ok(EventSeverity {
            clearance_m,
            tracker: SegmentTracker::new(clearance_m, window),
            sliding: SlidingWindow::new(window)?,
            tumbling: TumblingWindows::new(window)?,
            total: FixedRadii::ZERO,
            slots: 0,
            sliding_max: FixedRadii::ZERO,
            sliding_max_slot: None,
            missing_slots: 0,
            interruptions: 0,
        })
    }

    /// Adds the sample with sequence number `seq` at `(x, y)` metres. A
    /// refused sample changes nothing (a later one bridges the gap).
    #[inline(always)]
    pub fn push(&mut self, seq: u64, x: f64, y: f64) -> Result<EventUpdate, SampleError> {
        let step = self.tracker.push(seq, x, y)?;
        self.tumbling.apply(step);
        let sum = self.sliding.apply(step);
        match step {
            Step::Start => {}
            Step::Segment { missing, length } => {
                self.total = self.total.saturating_add(length);
                self.missing_slots += missing;
            }
            Step::Interrupted { missing } => {
                self.missing_slots += missing;
                self.interruptions += 1;
            }
        }
        self.slots += step.slots();
        if step != Step::Start && (self.sliding_max_slot.is_none() || sum > self.sliding_max) {
            self.sliding_max = sum;
            self.sliding_max_slot = Some(self.slots - 1);
        }
        Ok(EventUpdate {
            slots: self.slots,
            sliding_dval: sum.to_f64(),
            window_full: self.sliding.is_full(),
            step,
        })
    }

    /// Adds the samples `(xs[j], ys[j])` metres with the sequence numbers
    /// `seq + j` (the shorter slice's length), as [`EventSeverity::push`]
    /// of each in turn does, to the same figures bit for bit: a block of
    /// samples at a time, each step (the segment lengths, their fixed
    /// point, the tumbling sums, the sliding sums and their maximum) over
    /// the whole block before the next. At a refused sample the ones
    /// before it are added and its error is returned.
    pub fn push_run(&mut self, seq: u64, xs: &[f64], ys: &[f64]) -> Result<(), SampleError> {
        let n = xs.len().min(ys.len());
        let mut j = 0;
        // One at a time the first sample (it may start the event or end a
        // gap) and, after a start, the sample that first sets the sliding
        // maximum.
        while j < n && (j == 0 || self.sliding_max_slot.is_none()) {
            self.push(seq + j as u64, xs[j], ys[j])?;
            j += 1;
        }
        let mut lengths = [FixedRadii::ZERO; BLOCK];
        while j < n {
            let end = (j + BLOCK).min(n);
            let m = end - j;
            if self
                .tracker
                .push_block(&xs[j..end], &ys[j..end], &mut lengths)
            {
                let lengths = &lengths[..m];
                let sum = self.tumbling.push_block(lengths);
                self.total = self.total.saturating_add(sum);
                if let Some((k, max)) = self.sliding.push_block_max(lengths, self.sliding_max) {
                    self.sliding_max = max;
                    self.sliding_max_slot = Some(self.slots + k as u64);
                }
                self.slots += m as u64;
            } else {
                // A refused sample in the block (or a length out of the
                // block's range): one at a time, which says which.
                for k in j..end {
                    self.push(seq + k as u64, xs[k], ys[k])?;
                }
            }
            j = end;
        }
        Ok(())
    }

    /// Segment slots so far.
    pub fn segments(&self) -> u64 {
        self.slots
    }

    /// The figures at sampling rate `fs_hz`, for an event that ends with the
    /// last accepted sample.
    pub fn finish(self, fs_hz: f64) -> Result<EventReport, ConfigError> {
        let last = self.tracker.last_seq().unwrap_or(0);
        self.finish_at(last, fs_hz)
    }

    /// The figures for an event that ends at sample `last_seq`, after the
    /// last accepted sample: the slots in between are missing samples (zero
    /// length, counted in `segments`, docs/design.md section 2). A `last_seq` at or
    /// before the last accepted sample changes nothing.
    pub fn finish_at(mut self, last_seq: u64, fs_hz: f64) -> Result<EventReport, ConfigError> {
        if let Some(seen) = self.tracker.last_seq() {
            let missing = last_seq.saturating_sub(seen);
            if missing > 0 {
                self.tumbling.push_empty(missing);
                self.slots += missing;
                self.missing_slots += missing;
            }
        }
        self.report(fs_hz)
    }

    fn report(self, fs_hz: f64) -> Result<EventReport, ConfigError> {
        let fs = check_sampling_rate(fs_hz)?;
        let n = self.tumbling.window();
        let max = self.tumbling.max();
        let distance = self.total.to_f64();
        Ok(EventReport {
            clearance_m: self.clearance_m,
            window: n,
            segments: self.slots,
            vval_per_s: max.map(|(_, d)| vval_from_dval(d.to_f64(), n, fs)),
            vval_window_index: max.map(|(i, _)| i),
            vval_sliding_max_per_s: vval_from_dval(self.sliding_max.to_f64(), n, fs),
            vval_sliding_max_segment: self.sliding_max_slot,
            vvala_per_s: (self.slots > 0).then(|| distance * fs / self.slots as f64),
            distance_radii: distance,
            missing_slots: self.missing_slots,
            interruptions: self.interruptions,
            dval: self.tumbling.into_dval(),
        })
    }
}
