//! The health of one bearing's position channel: which samples are rotor
//! positions, and when refused samples add up to a fault.
//!
//! Eddy-current probes glitch at impact (runout, cable movement, ADC
//! spikes), exactly when the monitor is needed. So a single bad sample is
//! not a broken channel: it is **refused**, a missing slot that the next
//! good sample bridges (the window counts slots, the bridging segment goes
//! in the slot of the sample that arrived), and the figures go on. The
//! channel goes **not OK** only on a sustained fault:
//!
//! * more than `bad_fraction` of the last `window` samples refused, or
//!   `bad_run_samples` refused in a row (then the kinds refused become
//!   `FAULT_*` bits);
//! * a flat-lined sensor (`flatline_samples` identical positions).
//!
//! A sample is refused when it is not finite, lies beyond `range` from the
//! bearing centre, jumps from the last accepted position faster than
//! `spike` per sample slot, or its plane is missing from the message.

use crate::config::ChannelFile;
use touchdown_feed::bearing_flags as bf;

/// The `FAULT_*` bits that name a kind of refused sample.
pub(crate) const REFUSAL_KINDS: u32 =
    bf::FAULT_NON_FINITE | bf::FAULT_RANGE | bf::FAULT_SPIKE | bf::FAULT_MISSING_PLANE;

/// The verdicts of the last `len` samples, one bit each, and their count.
#[derive(Debug, Clone)]
struct VerdictRing {
    bits: Vec<u64>,
    len: usize,
    pos: usize,
    refused: u32,
}

impl VerdictRing {
    fn new(len: usize) -> Self {
        VerdictRing {
            bits: vec![0; len.div_ceil(64)],
            len,
            pos: 0,
            refused: 0,
        }
    }

    /// Records one verdict, forgetting the one `len` samples ago.
    #[inline]
    fn push(&mut self, refused: bool) {
        let (word, bit) = (self.pos / 64, 1u64 << (self.pos % 64));
        if self.bits[word] & bit != 0 {
            self.refused -= 1;
        }
        if refused {
            self.bits[word] |= bit;
            self.refused += 1;
        } else {
            self.bits[word] &= !bit;
        }
        self.pos = (self.pos + 1) % self.len;
    }
}

/// The channel of one bearing.
#[derive(Debug, Clone)]
pub(crate) struct ChannelHealth {
    range_m2: f64,
    /// Largest step per sample slot, m (infinite: no spike test).
    spike_m: f64,
    /// Refused samples in the window above which the channel is not OK.
    bad_max: u32,
    bad_run_max: u32,
    ok_after: u64,
    flat_n: u64,
    flat_tol_m: f64,
    window: u64,
    history: VerdictRing,
    bad_run: u32,
    good_run: u64,
    /// Accepted samples since the last refused one.
    clean_run: u64,
    /// The last accepted sample: sequence number and position.
    anchor: Option<(u64, [f64; 2])>,
    flat_run: u64,
    /// Kinds refused since the channel was last clean (`FAULT_*` bits).
    kinds: u32,
    /// Not-OK bits of this channel's own (refusals, flat line).
    fault: u32,
}

impl ChannelHealth {
    pub(crate) fn new(c: &ChannelFile, clearance_m: f64, window: u64) -> Self {
        let range = c.range_clearances * clearance_m;
        let spike = c.spike_clearances_per_sample * clearance_m;
        ChannelHealth {
            range_m2: range * range,
            spike_m: if spike > 0.0 { spike } else { f64::INFINITY },
            bad_max: (c.bad_fraction * window as f64).floor() as u32,
            bad_run_max: c
                .bad_run_samples
                .min(u32::try_from(window).unwrap_or(u32::MAX)),
            ok_after: c.ok_after_samples,
            flat_n: c.flatline_samples,
            flat_tol_m: c.flatline_tolerance_m,
            window,
            history: VerdictRing::new(window as usize),
            bad_run: 0,
            good_run: 0,
            clean_run: 0,
            anchor: None,
            flat_run: 0,
            kinds: 0,
            fault: 0,
        }
    }

    /// Not-OK bits (`FAULT_*`) of the channel itself.
    pub(crate) fn fault(&self) -> u32 {
        self.fault
    }

    /// Kinds refused within the last window, as `GLITCH_*` bits.
    pub(crate) fn glitch(&self) -> u32 {
        self.kinds << 8
    }

    /// Whether the sample at `seq` with coordinates `xy` (`None`: its plane
    /// is missing) is a rotor position; the `FAULT_*` bit of its kind if
    /// not.
    #[inline]
    pub(crate) fn judge(&self, seq: u64, xy: Option<[f64; 2]>) -> Result<[f64; 2], u32> {
        let Some([x, y]) = xy else {
            return Err(bf::FAULT_MISSING_PLANE);
        };
        if !(x.is_finite() && y.is_finite()) {
            return Err(bf::FAULT_NON_FINITE);
        }
        if x * x + y * y > self.range_m2 {
            return Err(bf::FAULT_RANGE);
        }
        if let Some((at, [ax, ay])) = self.anchor {
            // The allowance grows with the slots since the last accepted
            // sample, so a channel never stays locked out after a real move.
            let limit = self.spike_m * seq.saturating_sub(at).max(1) as f64;
            let (dx, dy) = (x - ax, y - ay);
            if dx * dx + dy * dy > limit * limit {
                return Err(bf::FAULT_SPIKE);
            }
        }
        Ok([x, y])
    }

    /// Records a refused sample of `kind` (a `FAULT_*` bit).
    #[inline]
    pub(crate) fn refused(&mut self, kind: u32) {
        self.history.push(true);
        self.bad_run = self.bad_run.saturating_add(1);
        self.good_run = 0;
        self.clean_run = 0;
        self.kinds |= kind;
        if self.bad_run >= self.bad_run_max || self.history.refused > self.bad_max {
            self.fault |= self.kinds;
        }
    }

    /// Records an accepted sample at `seq`, position `xy`.
    #[inline]
    pub(crate) fn accepted(&mut self, seq: u64, xy: [f64; 2]) {
        self.history.push(false);
        self.bad_run = 0;
        self.good_run += 1;
        self.clean_run += 1;
        if let Some((_, [lx, ly])) = self.anchor {
            let tol = self.flat_tol_m;
            if (xy[0] - lx).abs() <= tol && (xy[1] - ly).abs() <= tol {
                self.flat_run += 1;
            } else {
                self.flat_run = 0;
            }
        }
        self.anchor = Some((seq, xy));
        if self.flat_n > 0 && self.flat_run >= self.flat_n {
            self.fault |= bf::FAULT_FLATLINE;
        } else {
            self.fault &= !bf::FAULT_FLATLINE;
        }
        if self.fault & REFUSAL_KINDS != 0
            && self.good_run >= self.ok_after
            && self.history.refused <= self.bad_max
        {
            self.fault &= !REFUSAL_KINDS;
        }
        if self.clean_run >= self.window && self.fault & REFUSAL_KINDS == 0 {
            self.kinds = 0;
        }
    }

    /// A new event or time base: no last position to compare with.
    pub(crate) fn restart(&mut self) {
        self.anchor = None;
        self.flat_run = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn channel(bad_fraction: f64, bad_run: u32) -> ChannelHealth {
        let c = ChannelFile {
            bad_fraction,
            bad_run_samples: bad_run,
            ok_after_samples: 5,
            ..ChannelFile::default()
        };
        ChannelHealth::new(&c, 1e-3, 100)
    }

    #[test]
    fn the_window_counts_exactly_the_last_refusals() {
        let mut r = VerdictRing::new(100);
        for i in 0..1000 {
            r.push(i % 4 == 0);
        }
        assert_eq!(r.refused, 25);
        for _ in 0..100 {
            r.push(false);
        }
        assert_eq!(r.refused, 0);
    }

    #[test]
    fn scattered_refusals_stay_ok_and_sustained_ones_do_not() {
        // One in four refused: 25 of 100 < 50: OK, with the kind as a glitch.
        let mut ch = channel(0.5, 20);
        for i in 0..1000u64 {
            if i % 4 == 3 {
                ch.refused(bf::FAULT_RANGE);
            } else {
                ch.accepted(i, [0.0, i as f64 * 1e-7]);
            }
            assert_eq!(ch.fault(), 0, "sample {i}");
        }
        assert_eq!(ch.glitch(), bf::GLITCH_RANGE);
        ch.accepted(1000, [0.0, 0.0]);
        // Twenty in a row: not OK, of the kinds refused.
        for _ in 0..19 {
            ch.refused(bf::FAULT_NON_FINITE);
            assert_eq!(ch.fault(), 0);
        }
        ch.refused(bf::FAULT_NON_FINITE);
        assert_eq!(ch.fault(), bf::FAULT_RANGE | bf::FAULT_NON_FINITE);
        // OK again after ok_after good samples (the window is below half).
        for i in 0..5u64 {
            assert_ne!(ch.fault(), 0);
            ch.accepted(2000 + i, [0.0, i as f64 * 1e-7]);
        }
        assert_eq!(ch.fault(), 0);
        // Clean after a whole window of good samples.
        for i in 5..100u64 {
            assert_ne!(ch.glitch(), 0);
            ch.accepted(2000 + i, [0.0, i as f64 * 1e-7]);
        }
        assert_eq!(ch.glitch(), 0);
    }

    #[test]
    fn a_run_longer_than_the_window_is_cut_to_it() {
        // The default run of 20 in a window of 10 would never count.
        let ch = ChannelHealth::new(&ChannelFile::default(), 1e-3, 10);
        assert_eq!(ch.bad_run_max, 10);
        let ch = ChannelHealth::new(&ChannelFile::default(), 1e-3, 1000);
        assert_eq!(ch.bad_run_max, 20);
    }

    #[test]
    fn more_than_the_bad_fraction_is_not_ok() {
        // Two refused in three: never 20 in a row, but 66 % of the window.
        let mut ch = channel(0.5, 20);
        let mut first_fault = None;
        for i in 0..300u64 {
            if i % 3 != 0 {
                ch.refused(bf::FAULT_RANGE);
            } else {
                ch.accepted(i, [0.0, i as f64 * 1e-7]);
            }
            if ch.fault() != 0 && first_fault.is_none() {
                first_fault = Some(i);
            }
        }
        // The 51st refusal within 100 samples: sample 76.
        assert_eq!(first_fault, Some(76));
        assert_eq!(ch.fault(), bf::FAULT_RANGE);
    }

    #[test]
    fn a_spike_is_refused_and_the_allowance_grows_with_the_gap() {
        let ch = {
            let mut ch = channel(0.5, 20);
            ch.accepted(10, [0.0, 0.0]);
            ch
        };
        // 0.5 clearance per slot: 0.6 mm one slot later is a spike ...
        assert_eq!(ch.judge(11, Some([0.6e-3, 0.0])), Err(bf::FAULT_SPIKE));
        assert_eq!(ch.judge(11, Some([0.4e-3, 0.0])), Ok([0.4e-3, 0.0]));
        // ... two slots later it is not.
        assert_eq!(ch.judge(12, Some([0.6e-3, 0.0])), Ok([0.6e-3, 0.0]));
        assert_eq!(ch.judge(11, Some([4e-3, 0.0])), Err(bf::FAULT_RANGE));
        assert_eq!(
            ch.judge(11, Some([f64::NAN, 0.0])),
            Err(bf::FAULT_NON_FINITE)
        );
        assert_eq!(ch.judge(11, None), Err(bf::FAULT_MISSING_PLANE));
    }
}
