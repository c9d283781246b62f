//! Directional runs of the rotor centre round the clearance, while in
//! contact: the travel that tells whirl from rocking.
//!
//! A *run* is travel in one direction between two reversals. The angle of
//! the centre is unwrapped sample by sample while in contact (nowhere else:
//! near the bearing centre the angle means nothing), signed by the spin
//! (forward positive), and smoothed over [`SMOOTHING_S`] so that sensor
//! noise does not make reversals. A run in direction `d` goes on while the
//! angle stays within the reversal hysteresis of the farthest point it
//! reached; a retreat by more ends it there (the turning point) and starts
//! the run the other way from that point. A run whose travel reaches the
//! whirl angle is a whirl run, from its start: that is known only once the
//! travel passes the whirl angle, so the tracker reports whirl runs when
//! they end.
//!
//! A run also ends where it stops: when a whole window passes without a
//! step of progress (a quarter of the hysteresis), it ends at its last step,
//! so a whirl that dies out into a rotor sitting or rocking through a small
//! arc ends where the travel stopped, not where the next reversal happens to
//! come.

use super::RegimeParams;

/// Time constant of the exponential smoothing of the unwrapped angle, s.
/// Against sensor noise: white position noise of `s` clearances per axis
/// gives an angle noise of about `s` rad per sample, reduced by
/// `sqrt(a / (2 - a))` with `a = 1 - exp(-1 / (fs * SMOOTHING_S))` (0.32 at
/// 10 kHz); the smoothing lags the angle by `SMOOTHING_S`, which moves the
/// turning points by as much and does not change the travel.
pub const SMOOTHING_S: f64 = 0.5e-3;

/// The signed angle from `(px, py)` to `(x, y)` seen from the bearing
/// centre, in (-pi, pi]: `atan2(cross, dot)`. Per-sample turns are small, so
/// the usual case takes `atan(u)`, `u = cross/dot`, by its series
/// `u - u^3/3 + u^5/5 - u^7/7` (error below 3e-5 rad for `|u| < 0.3`);
/// larger turns take `atan2`. (A libm `atan2` per sample was a fifth of
/// `analyze`'s time.)
#[inline]
pub(super) fn turn(px: f64, py: f64, x: f64, y: f64) -> f64 {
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

/// [`turn`] where it takes the series, else NaN (where it takes `atan2`),
/// without a branch: the block path computes it for a block of samples at
/// once and [`turn`] only where this is NaN.
#[inline(always)]
pub(super) fn turn_by_series(px: f64, py: f64, x: f64, y: f64) -> f64 {
    let cross = px * y - py * x;
    let dot = px * x + py * y;
    let u = cross / dot;
    let u2 = u * u;
    // Constants as products: a literal division stays a division.
    const C3: f64 = 1.0 / 3.0;
    const C5: f64 = 1.0 / 5.0;
    const C7: f64 = 1.0 / 7.0;
    let t = u * (1.0 - u2 * (C3 - u2 * (C5 - u2 * C7)));
    // `&`, not `&&`: both tests on every sample, so the compiler selects
    // instead of branching (and vectorises a block).
    if (dot > 0.0) & (cross.abs() < 0.3 * dot) {
        t
    } else {
        f64::NAN
    }
}

/// A whirl run: samples `start..end` of the event.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct WhirlRun {
    pub start: u64,
    pub end: u64,
    /// With the spin.
    pub forward: bool,
    /// Travel round the clearance from its start to its last step of
    /// progress, rad (> 0, along the run's direction).
    pub travel_rad: f64,
    /// The rotor's spin angle over the same samples, rad, when the spin was
    /// known at every one of them.
    pub spin_rad: Option<f64>,
}

/// The rotor's spin angle so far: the sum of `|spin| / fs` over the
/// samples, and how many samples had no known spin.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(super) struct SpinAngle {
    pub rad: f64,
    pub unknown: u64,
}

impl SpinAngle {
    /// The spin angle from `from` to `self`, when known throughout.
    fn since(self, from: SpinAngle) -> Option<f64> {
        (self.unknown == from.unknown).then_some(self.rad - from.rad)
    }
}

/// A point of the smoothed angle (`p`, signed along a run's direction) at
/// sample `k`, with the spin angle there.
#[derive(Debug, Clone, Copy)]
struct Point {
    p: f64,
    k: u64,
    spin: SpinAngle,
}

impl Point {
    /// The whirl run from `start` to this point (its last step).
    fn run_from(self, start: Point, dir: f64) -> WhirlRun {
        WhirlRun {
            start: start.k,
            end: self.k + 1,
            forward: dir > 0.0,
            travel_rad: self.p - start.p,
            spin_rad: self.spin.since(start.spin),
        }
    }
}

#[derive(Debug, Clone, Copy)]
enum Phase {
    /// No swing beyond the hysteresis yet: the extremes both ways (the
    /// angle itself, not signed), and the last steps of progress either
    /// way.
    Open {
        hi: Point,
        lo: Point,
        hi_step: f64,
        lo_step: f64,
        progress_k: u64,
    },
    /// Travelling in direction `dir` (+1 forward, -1 backward): `p` is
    /// `dir` times the angle.
    Going {
        dir: f64,
        start: Point,
        /// The farthest point reached.
        far: Point,
        /// The last step of progress (the run's end if it ends now).
        step: Point,
        whirl: bool,
    },
}

#[derive(Debug, Clone, Copy)]
struct Run {
    prev: (f64, f64),
    /// Unwrapped, spin-signed angle since the run's first sample, rad.
    theta: f64,
    /// `theta` smoothed.
    smooth: f64,
    phase: Phase,
}

/// Tracks the runs of one bearing; O(1) per sample.
#[derive(Debug, Clone)]
pub(super) struct RunTracker {
    spin_sign: f64,
    reversal: f64,
    step: f64,
    whirl_angle: f64,
    alpha: f64,
    /// Samples without progress that end a run.
    stall: u64,
    run: Option<Run>,
}

fn open(p: f64, k: u64, spin: SpinAngle) -> Phase {
    Phase::Open {
        hi: Point { p, k, spin },
        lo: Point { p, k, spin },
        hi_step: p,
        lo_step: p,
        progress_k: k,
    }
}

impl RunTracker {
    pub fn new(params: &RegimeParams, fs_hz: f64) -> Self {
        RunTracker {
            spin_sign: params.spin_sign,
            reversal: params.reversal_rad,
            step: 0.25 * params.reversal_rad,
            whirl_angle: params.whirl_turns * std::f64::consts::TAU,
            alpha: 1.0 - (-1.0 / (fs_hz * SMOOTHING_S)).exp(),
            stall: params.window,
            run: None,
        }
    }

    /// Whether a run is going on.
    pub fn running(&self) -> bool {
        self.run.is_some()
    }

    /// A sample in contact at sample `k` of the event, with the spin angle
    /// up to it; a whirl run that ends here goes to `out`.
    #[inline]
    pub fn contact(&mut self, k: u64, x: f64, y: f64, spin: SpinAngle, out: &mut Vec<WhirlRun>) {
        self.contact_turning(k, x, y, |px, py| turn(px, py, x, y), spin, out);
    }

    /// [`RunTracker::contact`] with the turn from the run's previous
    /// sample `(px, py)` to `(x, y)` given by `turned(px, py)`, which must
    /// be [`turn`]`(px, py, x, y)` (the block path has it already).
    #[inline(always)]
    pub fn contact_turning(
        &mut self,
        k: u64,
        x: f64,
        y: f64,
        turned: impl FnOnce(f64, f64) -> f64,
        spin: SpinAngle,
        out: &mut Vec<WhirlRun>,
    ) {
        let Some(run) = &mut self.run else {
            self.run = Some(Run {
                prev: (x, y),
                theta: 0.0,
                smooth: 0.0,
                phase: open(0.0, k, spin),
            });
            return;
        };
        run.theta += turned(run.prev.0, run.prev.1) * self.spin_sign;
        run.prev = (x, y);
        run.smooth += self.alpha * (run.theta - run.smooth);
        let s = run.smooth;
        let next = match &mut run.phase {
            Phase::Open {
                hi,
                lo,
                hi_step,
                lo_step,
                progress_k,
            } => {
                if s > hi.p {
                    *hi = Point { p: s, k, spin };
                }
                if s < lo.p {
                    *lo = Point { p: s, k, spin };
                }
                if s > *hi_step + self.step {
                    *hi_step = s;
                    *progress_k = k;
                }
                if s < *lo_step - self.step {
                    *lo_step = s;
                    *progress_k = k;
                }
                if s - lo.p > self.reversal {
                    Some(going(1.0, *lo, s, k, spin))
                } else if hi.p - s > self.reversal {
                    Some(going(-1.0, Point { p: -hi.p, ..*hi }, -s, k, spin))
                } else if k - *progress_k > self.stall {
                    Some(open(s, k, spin))
                } else {
                    None
                }
            }
            Phase::Going {
                dir,
                start,
                far,
                step,
                whirl,
            } => {
                let p = *dir * s;
                if p > far.p {
                    *far = Point { p, k, spin };
                }
                if p > step.p + self.step {
                    *step = Point { p, k, spin };
                }
                if !*whirl && far.p - start.p >= self.whirl_angle {
                    *whirl = true;
                }
                let ended = step.run_from(*start, *dir);
                let next = if far.p - p > self.reversal {
                    // Turned back at `far`: the run the other way starts there.
                    let back = Point { p: -far.p, ..*far };
                    Some(going(-*dir, back, -p, k, spin))
                } else if k - step.k > self.stall {
                    Some(open(s, k, spin))
                } else {
                    None
                };
                if next.is_some() && *whirl {
                    out.push(ended);
                }
                next
            }
        };
        if let Some(phase) = next {
            run.phase = phase;
        }
    }

    /// The samples of a block in contact while the run goes on in one
    /// direction and nothing else happens, as [`RunTracker::contact`] (and
    /// the classifier's contact count) of each in turn: per sample `j`, the
    /// eccentricity squared `e2[j]`, the turn from the sample before
    /// `turns[j]`, the spin angle's step `spin_step[j]` (NaN: unknown), the
    /// position `(xs[j], ys[j])`, at sample `k0 + j` of the event. Stops
    /// before the first sample that lifts off (below `lift2`), whose turn
    /// is not given (NaN), or that ends the run or turns it back; returns
    /// how many it took, and counts those at or above `contact2` in
    /// `contact`. Nothing is taken unless the run is travelling.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub fn go_on(
        &mut self,
        e2: &[f64],
        turns: &[f64],
        spin_step: &[f64],
        xs: &[f64],
        ys: &[f64],
        contact2: f64,
        lift2: f64,
        k0: u64,
        spin: &mut SpinAngle,
        contact: &mut u64,
    ) -> usize {
        let Some(Run {
            prev,
            theta,
            smooth,
            phase:
                Phase::Going {
                    dir,
                    start,
                    far,
                    step,
                    whirl,
                },
        }) = &mut self.run
        else {
            return 0;
        };
        let (sign, alpha, reversal, step_rad, whirl_angle, stall) = (
            self.spin_sign,
            self.alpha,
            self.reversal,
            self.step,
            self.whirl_angle,
            self.stall,
        );
        let (dir, start) = (*dir, *start);
        let (mut th, mut sm, mut fa, mut st, mut wh) = (*theta, *smooth, *far, *step, *whirl);
        let (mut sp, mut n_contact) = (*spin, 0u64);
        let n = e2
            .len()
            .min(turns.len())
            .min(spin_step.len())
            .min(xs.len())
            .min(ys.len());
        let mut j = 0;
        while j < n {
            let (e, t, d) = (e2[j], turns[j], spin_step[j]);
            let touching = e >= contact2;
            if (!touching & (e < lift2)) | t.is_nan() {
                break;
            }
            let k = k0 + j as u64;
            let th1 = th + t * sign;
            let sm1 = sm + alpha * (th1 - sm);
            let p = dir * sm1;
            // `contact`'s tests on the farthest point and the last step
            // after their update, from the values before it: a point
            // updated here is `p` at `k`, so neither a reversal (> 0 back
            // from it) nor a stall.
            let farther = p > fa.p;
            let stepped = p > st.p + step_rad;
            if (!farther & (fa.p - p > reversal)) | (!stepped & (k - st.k > stall)) {
                break;
            }
            // The spin angle's step: `d` or, unknown (NaN), none (adding
            // 0 to the angle, which is never -0, leaves its bits).
            let known = !d.is_nan();
            sp.rad += if known { d } else { 0.0 };
            sp.unknown += !known as u64;
            (th, sm) = (th1, sm1);
            if farther {
                fa = Point { p, k, spin: sp };
            }
            if stepped {
                st = Point { p, k, spin: sp };
            }
            wh |= fa.p - start.p >= whirl_angle;
            n_contact += touching as u64;
            j += 1;
        }
        if j > 0 {
            *prev = (xs[j - 1], ys[j - 1]);
            (*theta, *smooth, *far, *step, *whirl) = (th, sm, fa, st, wh);
            *spin = sp;
            *contact += n_contact;
        }
        j
    }

    /// The contact ended (lift-off, a break in the samples, the end of the
    /// event): the run ends at its last step of progress.
    pub fn end(&mut self, out: &mut Vec<WhirlRun>) {
        if let Some(Run {
            phase:
                Phase::Going {
                    dir,
                    start,
                    step,
                    whirl: true,
                    ..
                },
            ..
        }) = self.run.take()
        {
            out.push(step.run_from(start, dir));
        }
    }
}

/// A run in direction `dir` from `start` (its `p` already signed along
/// `dir`), now at `p` at sample `k` with the spin angle `spin`.
fn going(dir: f64, start: Point, p: f64, k: u64, spin: SpinAngle) -> Phase {
    Phase::Going {
        dir,
        start,
        far: Point { p, k, spin },
        step: Point { p, k, spin },
        whirl: false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_series_and_its_fallback_are_the_turn() {
        let mut k = 0u64;
        for a in 0..720 {
            let a0 = a as f64 * 0.00873;
            for d in [
                -3.0, -0.31, -0.29, -1e-3, 0.0, 1e-9, 0.07, 0.299, 0.3, 0.301, 1.6, 3.1,
            ] {
                k += 1;
                let (r0, r1) = (1e-4 * (1.0 + 0.01 * (k % 13) as f64), 0.97e-4);
                let (px, py) = (r0 * a0.cos(), r0 * a0.sin());
                let (x, y) = (r1 * (a0 + d).cos(), r1 * (a0 + d).sin());
                let series = turn_by_series(px, py, x, y);
                let atan2 = (px * y - py * x).atan2(px * x + py * y);
                let t = if series.is_nan() { atan2 } else { series };
                assert_eq!(t.to_bits(), turn(px, py, x, y).to_bits(), "{a0} {d}");
            }
        }
        assert!(turn_by_series(0.0, 0.0, 1.0, 0.0).is_nan());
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
}
