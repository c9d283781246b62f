//! # touchdown-severity: the Vval rotor-drop severity indicator
//!
//! Samples `(x_i, y_i)` are the rotor's geometric centre at one backup-bearing
//! plane, relative to the bearing centre, in metres, at a constant rate `fs`.
//! `r` is that bearing's radial clearance. The definitions (touchdown
//! docs/design.md section 2, normative):
//!
//! * segment length `s_i = sqrt((x_{i+1}-x_i)^2 + (y_{i+1}-y_i)^2)`;
//! * `Dval(k, n) = (1/r) * sum_{i=k}^{k+n-1} s_i` (clearance radii travelled);
//! * tumbling windows at `k = 0, n, 2n, ...` (complete ones only):
//!   `Vval(n) = (fs/n) * max_j Dval(j*n, n)` in 1/s;
//! * `Vvala = (fs/M) * (1/r) * sum_{i=0}^{M-1} s_i` over the `M = N-1` segments
//!   of an event;
//! * sliding Vval: after each sample, `fs/(n*r)` times the sum of the last `n`
//!   segments; running Vvala: Vvala of the samples seen since arming.
//!
//! Segment lengths are accumulated as exact fixed-point numbers
//! ([`FixedRadii`], 2^-64 clearance radius per unit, in a `u128`), so a
//! sliding sum that adds the newest segment and subtracts the oldest never
//! drifts: after any number of updates it is bit-for-bit the sum of the
//! quantised segments in the window, and a tumbling window's Dval is the very
//! same number as the sliding sum on the sample that completes it.
//!
//! Missing samples (a gap in sequence numbers) keep the time base: windows
//! count sample *slots*; the bridging segment goes in the slot of the sample
//! that arrived; missing slots have zero length. A gap of more missing slots
//! than the window resets the sliding window, is reported as a feed
//! interruption, and its bridging segment is not counted (the motion across it
//! is unknown). Non-finite or absurd positions are refused with a
//! [`SampleError`] and never enter a sum.
//!
//! Two consumers, two types: [`EventSeverity`] scores a whole logged or
//! simulated event (tumbling Vval with the list of Dval values, Vvala, the
//! maximum sliding Vval); [`LiveSeverity`] is the allocation-free per-sample
//! engine of the live monitor (sliding Vval and running Vvala, O(1)).
//! [`EventSeverity::push_run`] and [`RegimeClassifier::push_run`] take the
//! samples of a log a block at a time, to the figures of one sample after
//! another bit for bit.
//!
//! # Example
//!
//! A rotor centre whirling round a circle of radius `a` at `f` turns per
//! second, sampled at `fs`, travels `2 pi a f` metres per second, so its
//! sliding Vval is `2 pi a f / r` (each segment is the chord
//! `2 a sin(pi f / fs)`, within 5e-5 of the arc here):
//!
//! ```
//! use std::f64::consts::{PI, TAU};
//! use touchdown_severity::LiveSeverity;
//!
//! let (r, a, f, fs, n) = (250e-6, 200e-6, 50.0, 10_000.0, 1000);
//! let mut live = LiveSeverity::new(r, n, fs)?;
//! for k in 0..=2 * n {
//!     let phi = TAU * f * k as f64 / fs;
//!     live.push(k, a * phi.cos(), a * phi.sin())?;
//! }
//! let expected = 2.0 * PI * a * f / r; // 251.3 1/s
//! assert!((live.vval_per_s() / expected - 1.0).abs() < 1e-4);
//! assert!((live.vvala_per_s() / expected - 1.0).abs() < 1e-4);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! # Whirl regimes
//!
//! What the rotor is doing in its backup bearing ([`Regime`], classified by
//! [`RegimeClassifier`]).
//!
//! An engineer reads these regimes from an orbit plot after a drop (the
//! terms of the rotor-drop literature):
//!
//! * **free**: no contact (still levitated, or falling);
//! * **bouncing**: impacts with flights in between (lift-offs from the
//!   race);
//! * **rocking** (oscillation at the bottom, "pendulum" motion): in contact,
//!   swinging back and forth through a limited arc, with reversals;
//! * **forward whirl** (rolling or sliding whirl): sustained travel round
//!   the clearance, in contact, in the spin direction;
//! * **backward whirl** (dry whirl, dry whip when it locks to the rolling
//!   speed): the same against the spin, the destructive one.
//!
//! The classifier works on positions alone, so it applies to logs and
//! simulations alike; the spin direction says which way is forward
//! (counter-clockwise positive, as in the published drop studies:
//! [`RegimeParams::spin_sign`]).
//!
//! * **Contact**: eccentricity `e = |p|/r >= contact_eccentricity` (default
//!   0.95, allowing for sensor offset and bearing compliance). Contact lasts
//!   until a *lift-off*, a fall below `contact_eccentricity - 0.1`
//!   (hysteresis, so that noise does not count).
//! * **Whirl** is told by the travel round the clearance, however slow: the
//!   angle of the centre is unwrapped while in contact and cut into *runs*,
//!   travel in one direction between reversals (a reversal is a retreat by
//!   more than [`RegimeParams::reversal_rad`], default 15 degrees, from the
//!   farthest point of the run, on the angle smoothed over
//!   [`SMOOTHING_S`], so that noise does not end a run; a run also ends
//!   where it stops, when a window passes without a quarter of the
//!   hysteresis of progress). A run that travels
//!   [`RegimeParams::whirl_turns`] full turns (default 1) without a
//!   reversal, a lift-off or a stop is a whirl run, **from its start**: the
//!   rotor was whirling before the turn was complete. Less travel is
//!   rocking, whatever the whirl rate (a whirl of 3 Hz and one of 50 Hz are
//!   both whirl; a 270-degree swing and back is not).
//! * **Windows** give the regimes their time resolution (default 50 ms,
//!   [`RegimeParams::window`]). Each window is, in this order of
//!   precedence: **whirl** when whirl runs cover at least half of it
//!   (forward or backward, whichever covers more); **free** with no sample
//!   in contact; **bouncing** with a flight in it (a lift-off and a landing)
//!   and contact in under 90 % of it; **rocking** when in contact (not
//!   whirling) at least half of it; else free. So the changes of regime fall
//!   on window boundaries, within about a window of the instant the orbit
//!   changes (a whirl from the reversal or landing it started at); a single
//!   landing or lift-off is a change between free and contact, not yet a
//!   bounce.
//!
//! The classification streams: O(1) work per sample and memory of O(1) plus
//! one entry per change of regime. Because a run is known to be a whirl
//! only once it has travelled its turns, the labels of the windows are
//! settled when the event is finished ([`RegimeClassifier::finish`]).
//!
//! # Quoting input and thread counts
//!
//! Error messages of every crate of the workspace quote the input they refuse
//! through [`quote`] (at most [`QUOTE_MAX_CHARS`] characters, then the
//! length), [`clip`] and [`list`]; worker-thread counts (`--threads N`) are
//! bounded by [`resolve_threads`] (four per core, at most [`THREADS_CEILING`]).
//!
//! This crate does no I/O and depends on nothing but `std` (and, with the
//! feature `serde`, on serde for the regime record).

#![warn(missing_docs)]

mod error;
mod event;
mod fixed;
mod live;
mod noise;
mod quote;
mod regime;
mod segment;
mod threads;
mod window;

pub use error::{ConfigError, SampleError};
pub use event::{EventReport, EventSeverity, EventUpdate};
pub use fixed::{FixedRadii, MAX_POSITION_RADII};
pub use live::{LiveSeverity, LiveUpdate};
pub use noise::{noise_floor_per_s, NoiseEstimator};
pub use quote::{clip, line_column, list, quote, Quoted, LIST_MAX_ITEMS, QUOTE_MAX_CHARS};
pub use regime::{
    Regime, RegimeChange, RegimeClassifier, RegimeParams, RegimeRecord, RegimeSummary, RegimeTimes,
    WhirlRunRecord, DEFAULT_REVERSAL_RAD, DEFAULT_WHIRL_TURNS, DEFAULT_WINDOW_S, SMOOTHING_S,
};
pub use segment::{SegmentTracker, Step};
pub use threads::{cores, max_threads, resolve_threads, THREADS_CEILING};
pub use window::{SlidingWindow, TumblingWindows, MAX_WINDOW};

/// Positions farther than this many clearances from the bearing centre are
/// not a rotor in its backup bearing: the rotor centre cannot leave the
/// clearance circle (1) by more than the contact's penetration and the
/// housing's travel on its support, a fraction of a clearance. Three leaves
/// room for both and for sensor offsets, and still catches a wrong length
/// unit (a factor of 1000) or a wrong clearance. The live monitor refuses a
/// position beyond it as a sensor fault (its default
/// `channel.range_clearances`), and `touchdown analyze` warns about every
/// logged sample beyond it: the same bound for the same question.
pub const PLAUSIBLE_RANGE_CLEARANCES: f64 = 3.0;

/// Checks a clearance radius: finite and > 0 metres.
pub fn check_clearance(clearance_m: f64) -> Result<f64, ConfigError> {
    if clearance_m.is_finite() && clearance_m > 0.0 {
        Ok(clearance_m)
    } else {
        Err(ConfigError::Clearance(clearance_m))
    }
}

/// Checks a sampling rate: finite and > 0 Hz.
pub fn check_sampling_rate(fs_hz: f64) -> Result<f64, ConfigError> {
    if fs_hz.is_finite() && fs_hz > 0.0 {
        Ok(fs_hz)
    } else {
        Err(ConfigError::SamplingRate(fs_hz))
    }
}

/// Converts a window sum of segment lengths (in clearance radii) into a Vval
/// figure in 1/s: `fs/n * Dval`.
pub fn vval_from_dval(dval: f64, window: u64, fs_hz: f64) -> f64 {
    dval * fs_hz / window as f64
}
