//! The whirl regime of a rotor in its backup bearing, classified from positions
//! (the crate's front page, "Whirl regimes", says how).

mod classifier;
mod run;

pub use classifier::RegimeClassifier;
pub use run::SMOOTHING_S;

/// A regime of one window.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize),
    serde(rename_all = "snake_case")
)]
pub enum Regime {
    /// No contact (still levitated, or falling).
    Free,
    /// In contact, swinging back and forth through a limited arc at the
    /// bottom of the clearance, with reversals.
    Rocking,
    /// Impacts with flights in between (lift-offs from the race).
    Bouncing,
    /// Sustained travel round the clearance, in contact, in the spin
    /// direction.
    ForwardWhirl,
    /// Sustained travel round the clearance, in contact, against the spin
    /// (dry whirl, dry whip).
    BackwardWhirl,
}

impl Regime {
    /// Every regime, in the order of the JSON records.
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

/// Default window, s.
pub const DEFAULT_WINDOW_S: f64 = 0.05;
/// Default turns of travel that make a whirl.
pub const DEFAULT_WHIRL_TURNS: f64 = 1.0;
/// Default reversal hysteresis, rad (15 degrees).
pub const DEFAULT_REVERSAL_RAD: f64 = 15.0 * std::f64::consts::PI / 180.0;

/// Classifier settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RegimeParams {
    /// Window length, samples: the time resolution of the regimes.
    pub window: u64,
    /// Eccentricity ratio `|p|/r` counted as contact.
    pub contact_eccentricity: f64,
    /// +1 for counter-clockwise spin (the convention), -1 for clockwise.
    pub spin_sign: f64,
    /// Full turns of travel round the clearance in one direction, in
    /// contact and without a reversal, that make a whirl (> 0).
    pub whirl_turns: f64,
    /// Reversal hysteresis, rad: a run ends when the centre comes back by
    /// more than this from the farthest point it reached (in (0, pi)).
    pub reversal_rad: f64,
}

impl RegimeParams {
    /// 50 ms windows at `fs_hz`, contact at 0.95 clearance, CCW spin, a
    /// whirl from one full turn, 15 degrees of reversal hysteresis.
    pub fn at_rate(fs_hz: f64) -> Self {
        RegimeParams::with_window_s(fs_hz, DEFAULT_WINDOW_S)
    }

    /// The defaults with a window of `window_s` seconds (at least 2
    /// samples).
    pub fn with_window_s(fs_hz: f64, window_s: f64) -> Self {
        RegimeParams {
            window: ((window_s * fs_hz).round() as u64).max(2),
            contact_eccentricity: 0.95,
            spin_sign: 1.0,
            whirl_turns: DEFAULT_WHIRL_TURNS,
            reversal_rad: DEFAULT_REVERSAL_RAD,
        }
    }

    /// Checks the settings, naming the one that is impossible.
    pub fn check(&self) -> Result<(), String> {
        if self.window < 2 {
            return Err(format!(
                "regime window of {} samples: needs at least 2",
                self.window
            ));
        }
        if !(self.contact_eccentricity.is_finite()
            && self.contact_eccentricity > 0.1
            && self.contact_eccentricity <= 1.5)
        {
            return Err(format!(
                "contact eccentricity {}: must be in (0.1, 1.5] clearances",
                self.contact_eccentricity
            ));
        }
        if self.spin_sign != 1.0 && self.spin_sign != -1.0 {
            return Err(format!(
                "spin sign {}: must be +1 (counter-clockwise) or -1",
                self.spin_sign
            ));
        }
        if !(self.whirl_turns.is_finite() && self.whirl_turns > 0.0) {
            return Err(format!(
                "whirl turns {}: must be a number of turns > 0",
                self.whirl_turns
            ));
        }
        if !(self.reversal_rad > 0.0 && self.reversal_rad < std::f64::consts::PI) {
            return Err(format!(
                "reversal hysteresis {} rad: must be in (0, pi)",
                self.reversal_rad
            ));
        }
        Ok(())
    }
}

/// Time spent in each regime.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RegimeTimes {
    /// Time free, s.
    pub free_s: f64,
    /// Time rocking, s.
    pub rocking_s: f64,
    /// Time bouncing, s.
    pub bouncing_s: f64,
    /// Time in forward whirl, s.
    pub forward_whirl_s: f64,
    /// Time in backward whirl, s.
    pub backward_whirl_s: f64,
}

impl RegimeTimes {
    /// Time in regime `r`, s.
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

/// The regimes of an event.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RegimeSummary {
    /// Time in each regime, s.
    pub times: RegimeTimes,
    /// `(time from the event start, regime)` at each change, s: the first
    /// at 0, each at the start of the window where the regime begins.
    pub changes: Vec<(f64, Regime)>,
    /// The classification window, s.
    pub window_s: f64,
    /// Every whirl run, in order (a run counts towards a window's regime
    /// where it covers at least half of it, so a short run between two
    /// others may show in no window's regime).
    pub whirls: Vec<WhirlRunRecord>,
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

    /// The record that `analyze --json` and `simulate --json` print.
    pub fn record(&self) -> RegimeRecord {
        let t = &self.times;
        RegimeRecord {
            rocking_s: t.rocking_s,
            bouncing_s: t.bouncing_s,
            forward_whirl_s: t.forward_whirl_s,
            backward_whirl_s: t.backward_whirl_s,
            free_s: t.free_s,
            dominant: self.dominant(),
            final_regime: self.last(),
            window_s: self.window_s,
            changes: self
                .changes
                .iter()
                .map(|&(t, regime)| RegimeChange {
                    since_event_start_s: t,
                    regime,
                })
                .collect(),
            whirls: self.whirls.clone(),
        }
    }
}

/// The regime record of one bearing over an event, as the JSON outputs
/// give it (feature `serde`): seconds per regime, the dominant and the
/// final regime (null for an empty event), the window, and the changes.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct RegimeRecord {
    /// Time rocking, s.
    pub rocking_s: f64,
    /// Time bouncing, s.
    pub bouncing_s: f64,
    /// Time in forward whirl, s.
    pub forward_whirl_s: f64,
    /// Time in backward whirl, s.
    pub backward_whirl_s: f64,
    /// Time free, s.
    pub free_s: f64,
    /// The regime of the most time (`None`: an empty event).
    pub dominant: Option<Regime>,
    /// The regime at the event's end (JSON `final`; `None`: an empty event).
    #[cfg_attr(feature = "serde", serde(rename = "final"))]
    pub final_regime: Option<Regime>,
    /// The classification window, s.
    pub window_s: f64,
    /// Every change of regime, the first at 0 s.
    pub changes: Vec<RegimeChange>,
    /// Every whirl run with its whirl frequency and its ratio to the spin.
    pub whirls: Vec<WhirlRunRecord>,
}

/// One whirl run: travel of at least [`RegimeParams::whirl_turns`] turns
/// round the clearance in one direction, in contact, without a reversal,
/// lift-off or stop. Its whirl frequency over the spin tells a synchronous
/// whirl (the contact force turning with the unbalance, ratio 1) from a
/// whirl at a natural frequency of the rotor on its bearings (below 1, and
/// staying at its frequency as the spin changes) and from dry whip (backward
/// at the rolling ratio, the spin times the contact radius over the
/// clearance).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct WhirlRunRecord {
    /// Where the run starts (its first sample), s from the event's start.
    pub since_event_start_s: f64,
    /// From its start to its last step of progress, s.
    pub duration_s: f64,
    /// `forward_whirl` (with the spin) or `backward_whirl`.
    pub regime: Regime,
    /// Turns travelled round the clearance (> 0).
    pub turns: f64,
    /// Mean whirl frequency over the run, Hz (> 0, whichever direction).
    pub whirl_hz: f64,
    /// Whirl frequency over the mean spin frequency of the same samples
    /// (both > 0); `None` (JSON null) when the spin was not known at every
    /// sample of the run (a log without a speed column).
    pub spin_ratio: Option<f64>,
}

/// A change of regime. The time base is the event's start: delevitation for
/// `simulate` (and for `analyze --start delevitation`), the `--start` sample
/// for `analyze`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct RegimeChange {
    /// Seconds from the event's first sample.
    pub since_event_start_s: f64,
    /// The regime from then on.
    pub regime: Regime,
}
