//! What the rotor is doing in its backup bearing: the whirl regime.
//!
//! An engineer reads four regimes from an orbit plot after a drop (the
//! terms of the rotor-drop literature):
//!
//! * **rocking**: in contact at the bottom, swinging back and forth through a
//!   limited arc;
//! * **bouncing**: repeated impacts with flight phases in between;
//! * **forward whirl**: rolling or sliding round the clearance in the spin
//!   direction;
//! * **backward whirl**: whirling round the clearance against the spin, the
//!   destructive one (dry whip).
//!
//! The classifier works on positions alone, so it applies to logs and
//! simulations alike. The event is cut into windows (default 50 ms); in each:
//!
//! * contact: eccentricity `e = |p|/r >= contact_eccentricity` (default
//!   0.95, allowing for sensor offset and bearing compliance); a *lift-off* is
//!   a fall below `contact_eccentricity - 0.1` after contact (hysteresis keeps
//!   noise from counting);
//! * no contact in the window: **free** (levitated or in flight);
//! * at least one lift-off and contact in under 90 % of the window:
//!   **bouncing**;
//! * otherwise the net angle travelled by the rotor centre, signed by the
//!   spin direction (counter-clockwise positive, as in the published drop
//!   studies): at least half a turn per window forward is **forward whirl**,
//!   backward is **backward whirl**, less is **rocking**.
//!
//! Angles are unwrapped only while `e >= 0.5`, so the centre wandering near
//! the bearing centre adds nothing.

/// The signed angle from `(px, py)` to `(x, y)` seen from the bearing
/// centre, in (-pi, pi]: `atan2(cross, dot)`. Per-sample turns are small, so
/// the usual case takes `atan(u)`, `u = cross/dot`, by its series
/// `u - u^3/3 + u^5/5 - u^7/7` (error below 3e-5 rad for `|u| < 0.3`);
/// larger turns take `atan2`. (A libm `atan2` per sample was a fifth of
/// `analyze`'s time.)
#[inline]
fn turn(px: f64, py: f64, x: f64, y: f64) -> f64 {
    let cross = px * y - py * x;
    let dot = px * x + py * y;
    if dot > 0.0 && cross.abs() < 0.3 * dot {
        let u = cross / dot;
        let u2 = u * u;
        // Constants as products: a literal division stays a division.
        const C3: f64 = 1.0 / 3.0;
        const C5: f64 = 1.0 / 5.0;
        const C7: f64 = 1.0 / 7.0;
        u * (1.0 - u2 * (C3 - u2 * (C5 - u2 * C7)))
    } else {
        cross.atan2(dot)
    }
}

/// A regime of one window.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Regime {
    Free,
    Rocking,
    Bouncing,
    ForwardWhirl,
    BackwardWhirl,
}

impl Regime {
    pub const ALL: [Regime; 5] = [
        Regime::Free,
        Regime::Rocking,
        Regime::Bouncing,
        Regime::ForwardWhirl,
        Regime::BackwardWhirl,
    ];

    /// Snake-case name (as in JSON keys).
    pub fn name(self) -> &'static str {
        match self {
            Regime::Free => "free",
            Regime::Rocking => "rocking",
            Regime::Bouncing => "bouncing",
            Regime::ForwardWhirl => "forward_whirl",
            Regime::BackwardWhirl => "backward_whirl",
        }
    }
}

/// Classifier settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RegimeParams {
    /// Window length, samples.
    pub window: u64,
    /// Eccentricity ratio `|p|/r` counted as contact.
    pub contact_eccentricity: f64,
    /// +1 for counter-clockwise spin (the convention), -1 for clockwise.
    pub spin_sign: f64,
}

impl RegimeParams {
    /// 50 ms windows at `fs_hz`, contact at 0.95 clearance, CCW spin.
    pub fn at_rate(fs_hz: f64) -> Self {
        RegimeParams {
            window: ((0.05 * fs_hz).round() as u64).max(2),
            contact_eccentricity: 0.95,
            spin_sign: 1.0,
        }
    }
}

/// Time spent in each regime.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RegimeTimes {
    pub free_s: f64,
    pub rocking_s: f64,
    pub bouncing_s: f64,
    pub forward_whirl_s: f64,
    pub backward_whirl_s: f64,
}

impl RegimeTimes {
    pub fn get(&self, r: Regime) -> f64 {
        match r {
            Regime::Free => self.free_s,
            Regime::Rocking => self.rocking_s,
            Regime::Bouncing => self.bouncing_s,
            Regime::ForwardWhirl => self.forward_whirl_s,
            Regime::BackwardWhirl => self.backward_whirl_s,
        }
    }

    fn add(&mut self, r: Regime, dt: f64) {
        match r {
            Regime::Free => self.free_s += dt,
            Regime::Rocking => self.rocking_s += dt,
            Regime::Bouncing => self.bouncing_s += dt,
            Regime::ForwardWhirl => self.forward_whirl_s += dt,
            Regime::BackwardWhirl => self.backward_whirl_s += dt,
        }
    }
}

/// Streaming regime classification of one bearing, O(1) memory plus one
/// entry per change of regime.
#[derive(Debug, Clone)]
pub struct RegimeClassifier {
    params: RegimeParams,
    inv_clearance: f64,
    fs_hz: f64,
    // Window accumulators.
    samples: u64,
    contact: u64,
    liftoffs: u64,
    net_angle: f64,
    in_contact: bool,
    /// The previous position (for the angle turned), while `e >= 0.5`.
    prev_angle: Option<(f64, f64)>,
    // Results.
    windows: u64,
    times: RegimeTimes,
    changes: Vec<(u64, Regime)>,
}

impl RegimeClassifier {
    /// `clearance_m` > 0 and `fs_hz` > 0, checked by the caller.
    pub fn new(clearance_m: f64, fs_hz: f64, params: RegimeParams) -> Self {
        RegimeClassifier {
            params,
            inv_clearance: 1.0 / clearance_m,
            fs_hz,
            samples: 0,
            contact: 0,
            liftoffs: 0,
            net_angle: 0.0,
            in_contact: false,
            prev_angle: None,
            windows: 0,
            times: RegimeTimes::default(),
            changes: Vec::new(),
        }
    }

    /// The next sample (metres); non-finite ones count as a break.
    #[inline]
    pub fn push(&mut self, x: f64, y: f64) {
        if !(x.is_finite() && y.is_finite()) {
            self.prev_angle = None;
            return;
        }
        // Compared as squares: no square root per sample.
        let e2 = (x * x + y * y) * self.inv_clearance * self.inv_clearance;
        let ec = self.params.contact_eccentricity;
        let lift = (ec - 0.1).max(0.0);
        if e2 >= ec * ec {
            self.contact += 1;
            self.in_contact = true;
        } else if self.in_contact && e2 < lift * lift {
            self.in_contact = false;
            self.liftoffs += 1;
        }
        if e2 >= 0.25 {
            if let Some((px, py)) = self.prev_angle {
                self.net_angle += turn(px, py, x, y);
            }
            self.prev_angle = Some((x, y));
        } else {
            self.prev_angle = None;
        }
        self.samples += 1;
        if self.samples == self.params.window {
            self.close_window();
        }
    }

    /// A missing sample: angle unwrapping restarts, time goes on.
    pub fn gap(&mut self) {
        self.gaps(1);
    }

    /// `k` missing samples, in O(1 + k / window).
    pub fn gaps(&mut self, mut k: u64) {
        self.prev_angle = None;
        while k > 0 {
            let room = self.params.window - self.samples;
            let take = room.min(k);
            self.samples += take;
            k -= take;
            if self.samples == self.params.window {
                self.close_window();
            }
        }
    }

    fn classify(&self) -> Regime {
        if self.contact == 0 {
            return Regime::Free;
        }
        let frac = self.contact as f64 / self.samples as f64;
        if self.liftoffs > 0 && frac < 0.9 {
            return Regime::Bouncing;
        }
        let net = self.net_angle * self.params.spin_sign;
        if net >= std::f64::consts::PI {
            Regime::ForwardWhirl
        } else if net <= -std::f64::consts::PI {
            Regime::BackwardWhirl
        } else {
            Regime::Rocking
        }
    }

    /// Time of the open window: one sampling interval per segment ending in
    /// it, so the first window, whose first sample starts the event, holds
    /// one segment less, and the times of an event of N samples sum to its
    /// duration (N - 1) / fs, as Vval counts it.
    fn window_time(&self) -> f64 {
        let segments = if self.windows == 0 {
            self.samples.saturating_sub(1)
        } else {
            self.samples
        };
        segments as f64 / self.fs_hz
    }

    fn close_window(&mut self) {
        let r = self.classify();
        self.times.add(r, self.window_time());
        if self.changes.last().is_none_or(|&(_, last)| last != r) {
            self.changes.push((self.windows, r));
        }
        self.windows += 1;
        self.samples = 0;
        self.contact = 0;
        self.liftoffs = 0;
        self.net_angle = 0.0;
    }

    /// Closes the last partial window and returns the times. A partial
    /// window of at least half the length is classified on its own; a shorter
    /// one is too short to judge and joins the regime before it.
    pub fn finish(mut self) -> RegimeSummary {
        if self.samples > 0 {
            match self.changes.last() {
                Some(&(_, last)) if 2 * self.samples < self.params.window => {
                    self.times.add(last, self.window_time());
                }
                _ => self.close_window(),
            }
        }
        let window_s = self.params.window as f64 / self.fs_hz;
        RegimeSummary {
            times: self.times,
            changes: self
                .changes
                .into_iter()
                .map(|(w, r)| (w as f64 * window_s, r))
                .collect(),
            window_s,
        }
    }
}

/// The regimes of an event.
#[derive(Debug, Clone, PartialEq)]
pub struct RegimeSummary {
    pub times: RegimeTimes,
    /// `(time from the event start, regime)` at each change.
    pub changes: Vec<(f64, Regime)>,
    pub window_s: f64,
}

impl RegimeSummary {
    /// The regime the event ended in.
    pub fn last(&self) -> Option<Regime> {
        self.changes.last().map(|c| c.1)
    }

    /// The regime with the most time (ties: the first in [`Regime::ALL`]).
    pub fn dominant(&self) -> Option<Regime> {
        Regime::ALL
            .into_iter()
            .filter(|&r| self.times.get(r) > 0.0)
            .reduce(|a, b| {
                if self.times.get(b) > self.times.get(a) {
                    b
                } else {
                    a
                }
            })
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
    fn turns_match_atan2() {
        for k in 0..2000 {
            let a0 = k as f64 * 0.0137;
            for d in [
                -3.0, -1.0, -0.31, -0.2, -0.05, 0.0, 1e-6, 0.1, 0.29, 0.5, 2.0, 3.1,
            ] {
                let (r0, r1) = (1.0 + 0.1 * (k % 7) as f64, 0.8);
                let got = turn(
                    r0 * a0.cos(),
                    r0 * a0.sin(),
                    r1 * (a0 + d).cos(),
                    r1 * (a0 + d).sin(),
                );
                assert!((got - d).abs() < 5e-5, "{a0} {d}: {got}");
            }
        }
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
        assert!(
            (s.times.get(Regime::Free)
                + s.times.get(Regime::Rocking)
                + s.times.get(Regime::ForwardWhirl)
                - 0.1499)
                .abs()
                < 1e-12
        );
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
