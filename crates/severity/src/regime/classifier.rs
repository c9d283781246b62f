//! The streaming classifier: contact and lift-offs per window, whirl runs
//! from the [`run`](super::run) tracker, joined into the regimes when the
//! event is finished.

use super::run::{turn, turn_by_series, RunTracker, SpinAngle, WhirlRun};
use super::{Regime, RegimeParams, RegimeSummary, RegimeTimes, WhirlRunRecord};
use crate::segment::BLOCK;

/// The block path's work space ([`RegimeClassifier::push_run`]): per
/// sample of a block, the eccentricity squared, the turn from the sample
/// before (NaN: to be found by `turn`), the spin angle's step (NaN:
/// unknown).
struct Scratch {
    e2: [f64; BLOCK],
    turns: [f64; BLOCK],
    spin_step: [f64; BLOCK],
}

/// Streaming regime classification of one bearing, O(1) work per sample,
/// memory O(1) plus one entry per change of regime (of the windows' contact
/// state, and per whirl run).
#[derive(Debug, Clone)]
pub struct RegimeClassifier {
    params: RegimeParams,
    inv_clearance: f64,
    fs_hz: f64,
    /// Sample slots so far (samples and gaps).
    slot: u64,
    // Window accumulators.
    samples: u64,
    contact: u64,
    liftoffs: u64,
    /// Onsets of contact (after a lift-off, or the first).
    landings: u64,
    /// Samples (and gap slots) in contact, lift-off hysteresis included.
    held: u64,
    in_contact: bool,
    runs: RunTracker,
    /// The spin speed the next samples run at, rad/s ([`Self::set_spin`]).
    spin_rad_s: Option<f64>,
    /// The spin angle so far.
    spin: SpinAngle,
    /// Windows closed.
    windows: u64,
    /// `(window, regime)` where the windows' contact regime (free,
    /// bouncing, rocking) changes.
    contact_changes: Vec<(u64, Regime)>,
    /// The whirl runs, in order.
    whirls: Vec<WhirlRun>,
}

impl RegimeClassifier {
    /// `clearance_m` > 0 and `fs_hz` > 0 and `params` ([`RegimeParams::check`])
    /// checked by the caller.
    pub fn new(clearance_m: f64, fs_hz: f64, params: RegimeParams) -> Self {
        RegimeClassifier {
            params,
            inv_clearance: 1.0 / clearance_m,
            fs_hz,
            slot: 0,
            samples: 0,
            contact: 0,
            liftoffs: 0,
            landings: 0,
            held: 0,
            in_contact: false,
            runs: RunTracker::new(&params, fs_hz),
            spin_rad_s: None,
            spin: SpinAngle::default(),
            windows: 0,
            contact_changes: Vec::new(),
            whirls: Vec::new(),
        }
    }

    /// The rotor's spin speed (rad/s, either sign) at the samples pushed
    /// from now on, or `None` when unknown; unknown until first set. With
    /// it, each whirl run gets its whirl frequency over the spin
    /// ([`WhirlRunRecord::spin_ratio`]) when the spin was known at every
    /// one of its samples (a non-finite speed counts as unknown).
    #[inline]
    pub fn set_spin(&mut self, spin_rad_s: Option<f64>) {
        self.spin_rad_s = spin_rad_s.filter(|w| w.is_finite());
    }

    /// The next sample (metres). A non-finite one takes no time and breaks
    /// the contact's run (its travel is unknown).
    #[inline]
    pub fn push(&mut self, x: f64, y: f64) {
        if !(x.is_finite() && y.is_finite()) {
            self.runs.end(&mut self.whirls);
            return;
        }
        match self.spin_rad_s {
            Some(w) => self.spin.rad += w.abs() / self.fs_hz,
            None => self.spin.unknown += 1,
        }
        // Compared as squares: no square root per sample.
        let e2 = (x * x + y * y) * self.inv_clearance * self.inv_clearance;
        let ec = self.params.contact_eccentricity;
        let lift = (ec - 0.1).max(0.0);
        if e2 >= ec * ec {
            self.contact += 1;
            if !self.in_contact {
                self.in_contact = true;
                self.landings += 1;
            }
        } else if self.in_contact && e2 < lift * lift {
            self.in_contact = false;
            self.liftoffs += 1;
            self.runs.end(&mut self.whirls);
        }
        if self.in_contact {
            self.held += 1;
            self.runs
                .contact(self.slot, x, y, self.spin, &mut self.whirls);
        }
        self.slot += 1;
        self.samples += 1;
        if self.samples == self.params.window {
            self.close_window();
        }
    }

    /// The samples `(xs[j], ys[j])` metres (the shortest slice's length),
    /// as [`RegimeClassifier::push`] of each in turn gives them, to the same
    /// regimes bit for bit; with `spin_rad_s`, as
    /// [`RegimeClassifier::set_spin`]`(Some(spin_rad_s[j]))` before each
    /// (a non-finite spin is unknown), else at the spin set before. A block
    /// of samples at a time: their eccentricities, the turns between them
    /// (the series of [`RegimeClassifier::push`], `atan2` only where it
    /// takes it) and the spin steps for the whole block, then the contact
    /// and the runs sample by sample.
    pub fn push_run(&mut self, xs: &[f64], ys: &[f64], spin_rad_s: Option<&[f64]>) {
        let mut n = xs.len().min(ys.len());
        if let Some(w) = spin_rad_s {
            n = n.min(w.len());
        }
        let mut scratch = Scratch {
            e2: [0.0; BLOCK],
            turns: [0.0; BLOCK],
            spin_step: [0.0; BLOCK],
        };
        let mut j = 0;
        while j < n {
            let end = (j + BLOCK).min(n);
            let (bx, by) = (&xs[j..end], &ys[j..end]);
            let bw = spin_rad_s.map(|w| &w[j..end]);
            let finite = bx
                .iter()
                .zip(by)
                .fold(true, |ok, (x, y)| ok & x.is_finite() & y.is_finite());
            if finite {
                // The sample before the block, when it is one of this run.
                let before = (j > 0).then(|| (xs[j - 1], ys[j - 1]));
                self.push_block(bx, by, bw, before, &mut scratch);
            } else {
                for k in j..end {
                    if let Some(w) = spin_rad_s {
                        self.set_spin(Some(w[k]));
                    }
                    self.push(xs[k], ys[k]);
                }
            }
            j = end;
        }
    }

    /// [`RegimeClassifier::push_run`] of a block of finite samples (at most
    /// [`BLOCK`]); `before`: the sample pushed just before `xs[0]`, when
    /// it is known here.
    fn push_block(
        &mut self,
        xs: &[f64],
        ys: &[f64],
        spin_rad_s: Option<&[f64]>,
        before: Option<(f64, f64)>,
        scratch: &mut Scratch,
    ) {
        let m = xs.len();
        let inv = self.inv_clearance;
        let fs = self.fs_hz;
        // The eccentricities squared and the turns from the sample before
        // (NaN: ask `turn`, where it takes `atan2` or the sample before
        // is not known here), as `push` and `RunTracker::contact` compute
        // them.
        let Scratch {
            e2,
            turns,
            spin_step,
        } = scratch;
        for ((e, &x), &y) in e2.iter_mut().zip(xs).zip(ys) {
            *e = (x * x + y * y) * inv * inv;
        }
        turns[0] = before.map_or(f64::NAN, |(px, py)| turn_by_series(px, py, xs[0], ys[0]));
        for ((t, (&x, &y)), (&px, &py)) in turns[1..m]
            .iter_mut()
            .zip(xs[1..].iter().zip(&ys[1..]))
            .zip(xs.iter().zip(ys))
        {
            *t = turn_by_series(px, py, x, y);
        }
        // The spin angle's steps, NaN where the spin is unknown.
        match spin_rad_s {
            Some(w) => {
                for (d, &w) in spin_step.iter_mut().zip(w) {
                    *d = if w.is_finite() {
                        w.abs() / fs
                    } else {
                        f64::NAN
                    };
                }
                self.set_spin(w.last().copied());
            }
            None => {
                let d = self.spin_rad_s.map_or(f64::NAN, |w| w.abs() / fs);
                spin_step[..m].fill(d);
            }
        }
        let ec = self.params.contact_eccentricity;
        let lift = (ec - 0.1).max(0.0);
        let (contact2, lift2) = (ec * ec, lift * lift);
        let window = self.params.window;
        let mut runs = self.runs.clone();
        let mut spin = self.spin;
        let (mut slot, mut samples, mut contact, mut liftoffs, mut landings, mut held) = (
            self.slot,
            self.samples,
            self.contact,
            self.liftoffs,
            self.landings,
            self.held,
        );
        let mut in_contact = self.in_contact;
        let mut k = 0;
        while k < m {
            if in_contact {
                // A run travelling on: the samples up to the next event
                // (or the end of the window) at once.
                let end = ((window - samples) as usize).min(m - k) + k;
                let taken = runs.go_on(
                    &e2[k..end],
                    &turns[k..end],
                    &spin_step[k..end],
                    &xs[k..end],
                    &ys[k..end],
                    contact2,
                    lift2,
                    slot,
                    &mut spin,
                    &mut contact,
                );
                if taken > 0 {
                    let t = taken as u64;
                    held += t;
                    slot += t;
                    samples += t;
                    k += taken;
                    if samples == window {
                        let r = Self::regime_of(samples, contact, liftoffs, landings, held);
                        self.window_closed(r);
                        (samples, contact, liftoffs, landings, held) = (0, 0, 0, 0, 0);
                    }
                    continue;
                }
            }
            let d = spin_step[k];
            if d.is_nan() {
                spin.unknown += 1;
            } else {
                spin.rad += d;
            }
            // `push`'s contact, lift-off and landing, without a branch (a
            // rotor at the contact radius crosses it on every other sample).
            let e2 = e2[k];
            let touching = e2 >= contact2;
            let landing = touching & !in_contact;
            let liftoff = !touching & in_contact & (e2 < lift2);
            contact += touching as u64;
            landings += landing as u64;
            liftoffs += liftoff as u64;
            in_contact = (in_contact | touching) & !liftoff;
            if liftoff {
                runs.end(&mut self.whirls);
            }
            if in_contact {
                held += 1;
                let (x, y, t) = (xs[k], ys[k], turns[k]);
                runs.contact_turning(
                    slot,
                    x,
                    y,
                    |px, py| {
                        debug_assert!(t.is_nan() || t.to_bits() == turn(px, py, x, y).to_bits());
                        if t.is_nan() {
                            turn(px, py, x, y)
                        } else {
                            t
                        }
                    },
                    spin,
                    &mut self.whirls,
                );
            }
            slot += 1;
            samples += 1;
            if samples == window {
                let r = Self::regime_of(samples, contact, liftoffs, landings, held);
                self.window_closed(r);
                (samples, contact, liftoffs, landings, held) = (0, 0, 0, 0, 0);
            }
            k += 1;
        }
        self.runs = runs;
        self.spin = spin;
        self.slot = slot;
        self.samples = samples;
        self.contact = contact;
        self.liftoffs = liftoffs;
        self.landings = landings;
        self.held = held;
        self.in_contact = in_contact;
    }

    /// A missing sample: time goes on.
    pub fn gap(&mut self) {
        self.gaps(1);
    }

    /// `k` missing samples, in O(1 + k / window). A run in contact goes on
    /// across a gap shorter than half a window (the turn across it counts,
    /// as the shortest way round, and the spin goes on at its last known
    /// speed); a longer gap ends it.
    pub fn gaps(&mut self, mut k: u64) {
        if 2 * k >= self.params.window && self.runs.running() {
            self.runs.end(&mut self.whirls);
        }
        match self.spin_rad_s {
            Some(w) => self.spin.rad += w.abs() * k as f64 / self.fs_hz,
            None => self.spin.unknown += k,
        }
        while k > 0 {
            let room = self.params.window - self.samples;
            let take = room.min(k);
            self.samples += take;
            self.slot += take;
            if self.in_contact {
                self.held += take;
            }
            k -= take;
            if self.samples == self.params.window {
                self.close_window();
            }
        }
    }

    /// The contact regime of the open window: bouncing with a flight (a
    /// lift-off and a landing) and contact under 90 % of it, else rocking
    /// when in contact at least half of it, else free.
    fn contact_regime(&self) -> Regime {
        Self::regime_of(
            self.samples,
            self.contact,
            self.liftoffs,
            self.landings,
            self.held,
        )
    }

    /// The contact regime of a window of `samples` slots with these counts.
    #[inline]
    fn regime_of(samples: u64, contact: u64, liftoffs: u64, landings: u64, held: u64) -> Regime {
        if contact == 0 {
            Regime::Free
        } else if liftoffs > 0 && landings > 0 && (contact as f64) < 0.9 * samples as f64 {
            Regime::Bouncing
        } else if 2 * held >= samples {
            Regime::Rocking
        } else {
            Regime::Free
        }
    }

    /// Records the contact regime `r` of the window just closed.
    fn window_closed(&mut self, r: Regime) {
        if self
            .contact_changes
            .last()
            .is_none_or(|&(_, last)| last != r)
        {
            self.contact_changes.push((self.windows, r));
        }
        self.windows += 1;
    }

    fn close_window(&mut self) {
        let r = self.contact_regime();
        self.window_closed(r);
        self.samples = 0;
        self.contact = 0;
        self.liftoffs = 0;
        self.landings = 0;
        self.held = 0;
    }

    /// Finishes the event and returns its regimes. A last partial window of
    /// at least half the length is classified on its own; a shorter one is
    /// too short to judge and joins the window before it.
    ///
    /// Times count one sampling interval per segment ending in a regime, so
    /// the first window, whose first sample starts the event, holds one
    /// segment less, and the times of an event of N samples sum to its
    /// duration (N - 1) / fs, as Vval counts it.
    pub fn finish(mut self) -> RegimeSummary {
        let total = self.slot;
        let w = self.params.window;
        if self.samples > 0 && (self.windows == 0 || 2 * self.samples >= w) {
            self.close_window();
        }
        self.runs.end(&mut self.whirls);
        // Window j spans slots j*w .. (j+1)*w; the last one to the end.
        let mut changes: Vec<(u64, Regime)> = Vec::new();
        let (mut c, mut r) = (0usize, 0usize);
        for j in 0..self.windows {
            let from = j * w;
            let to = if j + 1 == self.windows {
                total
            } else {
                from + w
            };
            while c + 1 < self.contact_changes.len() && self.contact_changes[c + 1].0 <= j {
                c += 1;
            }
            while r < self.whirls.len() && self.whirls[r].end <= from {
                r += 1;
            }
            let (mut forward, mut backward) = (0u64, 0u64);
            for run in self.whirls[r..].iter().take_while(|run| run.start < to) {
                let overlap = run.end.min(to).saturating_sub(run.start.max(from));
                if run.forward {
                    forward += overlap;
                } else {
                    backward += overlap;
                }
            }
            let span = to - from;
            let regime = if 2 * (forward + backward) < span {
                self.contact_changes[c].1
            } else if forward >= backward {
                Regime::ForwardWhirl
            } else {
                Regime::BackwardWhirl
            };
            if changes.last().is_none_or(|&(_, last)| last != regime) {
                changes.push((from, regime));
            }
        }
        let mut times = RegimeTimes::default();
        for (i, &(from, regime)) in changes.iter().enumerate() {
            let to = changes.get(i + 1).map_or(total, |c| c.0);
            // Segments ending at slots max(from, 1) .. to.
            times.add(regime, to.saturating_sub(from.max(1)) as f64 / self.fs_hz);
        }
        let fs = self.fs_hz;
        RegimeSummary {
            times,
            changes: changes
                .into_iter()
                .map(|(from, regime)| (from as f64 / fs, regime))
                .collect(),
            window_s: w as f64 / fs,
            whirls: self.whirls.iter().map(|r| whirl_record(r, fs)).collect(),
        }
    }
}

/// A whirl run as the record gives it. Its travel spans the samples from
/// its start to its last step (`end - 1`); the whirl frequency is the
/// travel over that time, and the spin ratio the travel over the spin
/// angle of the same samples.
fn whirl_record(r: &WhirlRun, fs_hz: f64) -> WhirlRunRecord {
    let turns = r.travel_rad / std::f64::consts::TAU;
    let travel_s = (r.end - r.start).saturating_sub(1).max(1) as f64 / fs_hz;
    WhirlRunRecord {
        since_event_start_s: r.start as f64 / fs_hz,
        duration_s: (r.end - r.start) as f64 / fs_hz,
        regime: if r.forward {
            Regime::ForwardWhirl
        } else {
            Regime::BackwardWhirl
        },
        turns,
        whirl_hz: turns / travel_s,
        spin_ratio: r.spin_rad.filter(|&s| s > 0.0).map(|s| r.travel_rad / s),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{PI, TAU};

    const FS: f64 = 10_000.0;
    const R: f64 = 250e-6;

    fn run(mut f: impl FnMut(f64) -> (f64, f64), seconds: f64) -> RegimeSummary {
        let mut c = RegimeClassifier::new(R, FS, RegimeParams::at_rate(FS));
        // `seconds` of segments: one sample more.
        for i in 0..=(seconds * FS) as u64 {
            let (x, y) = f(i as f64 / FS);
            c.push(x, y);
        }
        c.finish()
    }

    fn only(s: &RegimeSummary, r: Regime, seconds: f64) {
        assert!(
            (s.times.get(r) - seconds).abs() < 1e-9,
            "{r:?}: {:?}",
            s.times
        );
        assert_eq!(s.changes.len(), 1, "{:?}", s.changes);
    }

    #[test]
    fn whirl_directions() {
        let fwd = run(
            |t| (R * (TAU * 30.0 * t).cos(), R * (TAU * 30.0 * t).sin()),
            1.0,
        );
        only(&fwd, Regime::ForwardWhirl, 1.0);
        let back = run(
            |t| (R * (TAU * 120.0 * t).cos(), -R * (TAU * 120.0 * t).sin()),
            1.0,
        );
        only(&back, Regime::BackwardWhirl, 1.0);
        // Clockwise spin swaps them.
        let mut p = RegimeParams::at_rate(FS);
        p.spin_sign = -1.0;
        let mut c = RegimeClassifier::new(R, FS, p);
        for i in 0..10_000 {
            let t = i as f64 / FS;
            c.push(R * (TAU * 30.0 * t).cos(), R * (TAU * 30.0 * t).sin());
        }
        assert_eq!(c.finish().dominant(), Some(Regime::BackwardWhirl));
    }

    #[test]
    fn rocking_at_the_bottom() {
        // +-40 degrees about the bottom at 8 Hz, in contact throughout.
        let s = run(
            |t| {
                let a = -PI / 2.0 + 0.7 * (TAU * 8.0 * t).sin();
                (R * a.cos(), R * a.sin())
            },
            1.0,
        );
        only(&s, Regime::Rocking, 1.0);
    }

    #[test]
    fn bouncing_then_free() {
        // Impacts at 40 Hz with flights up to 30 % of the clearance.
        let s = run(
            |t| {
                if t < 0.5 {
                    (0.0, -R * (1.0 - 0.3 * (TAU * 20.0 * t).sin().abs()))
                } else {
                    (1e-6, 2e-6)
                }
            },
            1.0,
        );
        // The first window holds one segment less (the event's first sample
        // ends none), the last sample's lone window joins the free one; the
        // times sum to the event's 1 s.
        assert!((s.times.bouncing_s - 0.4999).abs() < 1e-9, "{:?}", s.times);
        assert!((s.times.free_s - 0.5001).abs() < 1e-9, "{:?}", s.times);
        assert!((s.times.bouncing_s + s.times.free_s - 1.0).abs() < 1e-12);
        assert_eq!(
            s.changes,
            vec![(0.0, Regime::Bouncing), (0.5, Regime::Free)]
        );
        assert_eq!(s.last(), Some(Regime::Free));
    }

    #[test]
    fn gaps_keep_time() {
        let mut c = RegimeClassifier::new(R, FS, RegimeParams::at_rate(FS));
        c.gaps(1250);
        for i in 0..250 {
            let a = TAU * 30.0 * i as f64 / FS;
            c.push(R * a.cos(), R * a.sin());
        }
        let s = c.finish();
        // 1500 slots, 1499 segments: the event's first sample starts it.
        assert!((s.times.free_s - 0.0999).abs() < 1e-12, "{:?}", s.times);
        let sum: f64 = Regime::ALL.iter().map(|&r| s.times.get(r)).sum();
        assert!((sum - 0.1499).abs() < 1e-12, "{:?}", s.times);
        // The gap ends in a landing: the last window is half in contact.
        assert_eq!(s.last(), Some(Regime::Rocking));
    }

    #[test]
    fn times_sum_to_the_event_duration() {
        // N samples span N - 1 segments, whatever N is against the window.
        for n in [1u64, 2, 3, 249, 250, 251, 499, 500, 501, 777, 1000, 10_001] {
            let mut c = RegimeClassifier::new(R, FS, RegimeParams::at_rate(FS));
            for i in 0..n {
                let a = TAU * 30.0 * i as f64 / FS;
                c.push(R * a.cos(), R * a.sin());
            }
            let t = c.finish().times;
            let sum: f64 = Regime::ALL.iter().map(|&r| t.get(r)).sum();
            assert!((sum - (n - 1) as f64 / FS).abs() < 1e-12, "{n}: {t:?}");
        }
    }

    #[test]
    fn a_short_last_window_joins_the_one_before() {
        let s = run(
            |t| (R * (TAU * 30.0 * t).cos(), R * (TAU * 30.0 * t).sin()),
            1.0001,
        );
        only(&s, Regime::ForwardWhirl, 1.0001);
    }

    #[test]
    fn noise_near_contact_is_not_bouncing() {
        // Rocking with 1 % clearance of noise on the radius.
        let mut state = 3u64;
        let s = run(
            move |t| {
                state = state.wrapping_mul(6364136223846793005).wrapping_add(1);
                let n = ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.02;
                let a = -PI / 2.0 + 0.3 * (TAU * 5.0 * t).sin();
                let e = 0.99 + n;
                (R * e * a.cos(), R * e * a.sin())
            },
            0.5,
        );
        only(&s, Regime::Rocking, 0.5);
    }
}
