//! The alarm logic: a pure, allocation-free state machine (no IPC, no
//! clock of its own, no I/O), modelled on API 670 machinery-protection
//! monitors.
//!
//! Per bearing: sliding Vval and running Vvala from
//! [`touchdown_severity::LiveSeverity`]; per figure an *alert* and a
//! *danger* [`Level`] with a delay (consecutive samples above the setpoint
//! before it counts), latching until reset, or non-latching with hysteresis.
//! Across bearings: the danger **vote** (k of N bearings) makes the **trip**,
//! and the trip raises relevitate (unless inhibited). The first alarm raised
//! since the last reset is the **first-out**.
//!
//! The Vval setpoint test is done on the exact fixed-point window sum
//! (`dval >= threshold`, [`LiveSeverity::vval_threshold`]), so the monitor
//! trips on exactly the sample where the offline engine's sliding Vval first
//! reaches the setpoint; no per-sample float conversion is involved.
//!
//! **Channel OK** (per bearing): a non-finite coordinate, a position more than
//! `range_clearances` clearances from the centre, a flat-lined sensor, a feed
//! interruption (a sequence gap longer than the window, DESIGN section 2:
//! the window restarts and stays not-OK until it has refilled), or a lost
//! feed (watchdog) make the channel not OK. Refused samples (non-finite, out
//! of range) never enter a sum: the next good sample bridges the gap as
//! DESIGN section 2 prescribes. A not-OK channel leaves the vote (so a broken
//! sensor cannot trip relevitate on its own) unless the fault action is
//! fail-safe ([`FaultAction::Relevitate`]), where it votes danger.
//!
//! **Arming**: alarms are evaluated only while armed. Arming restarts the
//! running Vvala and the sliding window (the arming sample is the event's
//! first); latches survive arming and disarming, only a reset clears them.
//!
//! **Inhibit** (bypass): everything is evaluated and reported, the trip is
//! recorded, but relevitate is not raised ([`alert_kind::TRIP_INHIBITED`]).
//! Lifting the inhibit while the trip stands raises relevitate then: the
//! danger condition is latched and was never acted on.

use crate::config::{Arming, FaultAction, FigureSetpoints, MonitorConfig};
use touchdown_feed::{
    alert_kind, bearing_flags as bf, figure, level, status_flags, BearingStatus, Sample, Status,
    MAX_PLANES,
};
use touchdown_severity::{noise_floor_per_s, FixedRadii, LiveSeverity, NoiseEstimator, Step};

pub use touchdown_feed::alert_kind::TRIP_INHIBITED;

/// Consecutive samples whose acquisition time disagrees with the configured
/// rate before it is reported.
pub const TIMEBASE_RUN: u32 = 100;
/// Relative disagreement of a sample interval that counts.
pub const TIMEBASE_TOLERANCE: f64 = 0.05;

/// `u32::MAX`: not about one bearing.
pub const NO_BEARING: u32 = u32::MAX;

/// One alarm transition, as reported in alerts and the event log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AlarmEvent {
    /// [`alert_kind`] or [`TRIP_INHIBITED`].
    pub kind: u32,
    pub bearing: u32,
    /// [`figure`].
    pub figure: u32,
    /// [`level`].
    pub level: u32,
    /// The figure's value, 1/s; channel faults: the offending coordinate, m.
    pub value: f64,
    /// The setpoint, 1/s.
    pub setpoint: f64,
    /// Window of the figure, segments (Vvala: segments since arming).
    pub window: u64,
    /// Channel fault bits.
    pub fault: u32,
    /// This raise is the first-out since the last reset.
    pub first_out: bool,
}

impl AlarmEvent {
    fn new(kind: u32) -> Self {
        AlarmEvent {
            kind,
            bearing: NO_BEARING,
            figure: 0,
            level: level::NONE,
            value: 0.0,
            setpoint: 0.0,
            window: 0,
            fault: 0,
            first_out: false,
        }
    }
}

/// Events of one sample, tick or command (fixed capacity, no allocation).
pub const MAX_EVENTS: usize = 40;

/// What one call into the [`AlarmLogic`] decided.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// Notify relevitate now (the trip event is `events()[trip_index]`).
    pub relevitate: bool,
    /// Index of the trip event in `events()`.
    pub trip_index: Option<usize>,
    events: [AlarmEvent; MAX_EVENTS],
    len: usize,
    /// Events that did not fit (never expected; counted).
    pub overflow: u32,
}

impl Outcome {
    fn new() -> Self {
        Outcome {
            relevitate: false,
            trip_index: None,
            events: [AlarmEvent::new(0); MAX_EVENTS],
            len: 0,
            overflow: 0,
        }
    }

    fn clear(&mut self) {
        self.relevitate = false;
        self.trip_index = None;
        self.len = 0;
        self.overflow = 0;
    }

    fn push(&mut self, e: AlarmEvent) -> Option<usize> {
        if self.len < MAX_EVENTS {
            self.events[self.len] = e;
            self.len += 1;
            Some(self.len - 1)
        } else {
            self.overflow += 1;
            None
        }
    }

    pub fn events(&self) -> &[AlarmEvent] {
        &self.events[..self.len]
    }

    /// The trip event, if this call tripped.
    pub fn trip(&self) -> Option<&AlarmEvent> {
        self.trip_index.map(|i| &self.events[i])
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

/// What a [`Level`] did on one value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Transition {
    None,
    Raised,
    Cleared,
}

/// One setpoint with its delay and latching/hysteresis, over values of type
/// `T` (exact [`FixedRadii`] window sums for Vval, `f64` 1/s for Vvala).
#[derive(Debug, Clone, Copy)]
pub struct Level<T> {
    /// Raised at `value >= set` held for `delay + 1` consecutive samples.
    set: T,
    /// Non-latching: cleared at `value < clear` (setpoint minus hysteresis).
    clear: T,
    delay: u32,
    run: u32,
    active: bool,
}

impl<T: PartialOrd + Copy> Level<T> {
    pub fn new(set: T, clear: T, delay: u32) -> Self {
        Level {
            set,
            clear,
            delay,
            run: 0,
            active: false,
        }
    }

    pub fn is_active(&self) -> bool {
        self.active
    }

    /// Evaluates one sample's value.
    #[inline]
    pub fn update(&mut self, value: T, latching: bool) -> Transition {
        if value >= self.set {
            self.run = self.run.saturating_add(1);
        } else {
            self.run = 0;
        }
        if !self.active {
            if self.run > self.delay {
                self.active = true;
                return Transition::Raised;
            }
        } else if !latching && value < self.clear {
            self.active = false;
            return Transition::Cleared;
        }
        Transition::None
    }

    /// Reset: a latched alarm clears unless its condition still holds (above
    /// the setpoint for longer than the delay).
    pub fn reset(&mut self) -> Transition {
        if self.active && self.run <= self.delay {
            self.active = false;
            return Transition::Cleared;
        }
        Transition::None
    }

    /// Forgets the consecutive-sample count (a new event).
    pub fn restart_delay(&mut self) {
        self.run = 0;
    }
}

/// Alert and danger levels of one figure, with their setpoints in 1/s.
#[derive(Debug, Clone, Copy)]
struct FigureAlarms<T> {
    levels: [Option<Level<T>>; 2],
    setpoints: [f64; 2],
}

impl<T: PartialOrd + Copy> FigureAlarms<T> {
    fn new(s: &FigureSetpoints, conv: impl Fn(f64) -> T) -> Self {
        let mk = |sp: f64| Level::new(conv(sp), conv(sp - s.hysteresis_per_s), s.delay_samples);
        FigureAlarms {
            levels: [s.alert_per_s.map(mk), Some(mk(s.danger_per_s))],
            setpoints: [s.alert_per_s.unwrap_or(f64::NAN), s.danger_per_s],
        }
    }

    fn danger(&self) -> bool {
        self.levels[1].is_some_and(|l| l.is_active())
    }

    fn alert(&self) -> bool {
        self.levels[0].is_some_and(|l| l.is_active())
    }
}

#[derive(Debug, Clone)]
struct BearingState {
    plane: usize,
    range_m2: f64,
    engine: LiveSeverity,
    vval: FigureAlarms<FixedRadii>,
    vvala: Option<FigureAlarms<f64>>,
    fault: u32,
    good_run: u64,
    flat_run: u64,
    last_xy: Option<[f64; 2]>,
    faults: u64,
    missing: u64,
    interruptions: u64,
    /// The window restarted after an interruption and has not refilled.
    refilling: bool,
    dval: FixedRadii,
    dval_max: FixedRadii,
    window_full: bool,
    /// Sensor noise from the levitated baseline (samples with AMB on).
    noise: NoiseEstimator,
    clearance_m: f64,
    name: [u8; touchdown_feed::NAME_LEN],
}

impl BearingState {
    fn ok(&self) -> bool {
        self.fault == 0
    }
    fn danger(&self) -> bool {
        self.vval.danger() || self.vvala.as_ref().is_some_and(|f| f.danger())
    }
}

/// An invalid engine parameter from the config.
#[derive(Debug, thiserror::Error)]
#[error("bearing {bearing}: {error}")]
pub struct EngineError {
    pub bearing: String,
    pub error: touchdown_severity::ConfigError,
}

/// The monitor's decision logic over all bearings.
#[derive(Debug, Clone)]
pub struct AlarmLogic {
    bearings: Vec<BearingState>,
    latching: bool,
    votes: usize,
    arming: Arming,
    fault_action: FaultAction,
    flatline_samples: u64,
    flatline_tol_m: f64,
    ok_after: u64,
    watchdog_ns: u64,
    window: u64,
    armed: bool,
    inhibited: bool,
    tripped: bool,
    trip_notified: bool,
    first_out: Option<(u32, u32, u32)>,
    last_seq: Option<u64>,
    last_t_s: f64,
    last_rx_ns: u64,
    feed_seen: bool,
    feed_lost: bool,
    received: u64,
    missing: u64,
    faults: u64,
    alerts: u64,
    dangers: u64,
    trips: u64,
    resets: u64,
    feed_losses: u64,
    fs_hz: f64,
    timebase_run: u32,
    timebase_errors: u64,
    timebase_reported: bool,
    out: Outcome,
}

impl AlarmLogic {
    /// Builds the engines (the only allocation: one window ring per bearing).
    pub fn new(cfg: &MonitorConfig) -> Result<Self, EngineError> {
        let mut bearings = Vec::with_capacity(cfg.bearings.len());
        for b in &cfg.bearings {
            let engine = LiveSeverity::new(b.clearance_m, cfg.window, cfg.fs_hz).map_err(|e| {
                EngineError {
                    bearing: b.name.clone(),
                    error: e,
                }
            })?;
            let vval = FigureAlarms::new(&cfg.vval, |sp| engine.vval_threshold(sp.max(0.0)));
            let vvala = cfg.vvala.as_ref().map(|s| FigureAlarms::new(s, |sp| sp));
            let range = cfg.channel.range_clearances * b.clearance_m;
            bearings.push(BearingState {
                plane: b.plane,
                range_m2: range * range,
                engine,
                vval,
                vvala,
                fault: 0,
                good_run: 0,
                flat_run: 0,
                last_xy: None,
                faults: 0,
                missing: 0,
                interruptions: 0,
                refilling: false,
                dval: FixedRadii::ZERO,
                dval_max: FixedRadii::ZERO,
                window_full: false,
                noise: NoiseEstimator::new(),
                clearance_m: b.clearance_m,
                name: touchdown_feed::msg::name_field(&b.name),
            });
        }
        Ok(AlarmLogic {
            bearings,
            latching: cfg.latching,
            votes: cfg.votes,
            arming: cfg.arming,
            fault_action: cfg.fault_action,
            flatline_samples: cfg.channel.flatline_samples,
            flatline_tol_m: cfg.channel.flatline_tolerance_m,
            ok_after: cfg.channel.ok_after_samples,
            watchdog_ns: (cfg.channel.watchdog_ms * 1e6) as u64,
            window: cfg.window,
            armed: cfg.arming == Arming::Always,
            inhibited: cfg.inhibit,
            tripped: false,
            trip_notified: false,
            first_out: None,
            last_seq: None,
            last_t_s: f64::NAN,
            last_rx_ns: 0,
            feed_seen: false,
            feed_lost: false,
            received: 0,
            missing: 0,
            faults: 0,
            alerts: 0,
            dangers: 0,
            trips: 0,
            resets: 0,
            feed_losses: 0,
            fs_hz: cfg.fs_hz,
            timebase_run: 0,
            timebase_errors: 0,
            timebase_reported: false,
            out: Outcome::new(),
        })
    }

    pub fn is_tripped(&self) -> bool {
        self.tripped
    }
    pub fn is_armed(&self) -> bool {
        self.armed
    }
    pub fn is_feed_lost(&self) -> bool {
        self.feed_lost
    }
    /// Fault bits of bearing `b`.
    pub fn channel_fault(&self, b: usize) -> u32 {
        self.bearings.get(b).map_or(0, |s| s.fault)
    }
    /// Sliding Vval of bearing `b`, 1/s.
    pub fn vval_per_s(&self, b: usize) -> f64 {
        self.bearings
            .get(b)
            .map_or(f64::NAN, |s| s.engine.vval_of(s.dval))
    }
    /// Running Vvala of bearing `b`, 1/s.
    pub fn vvala_per_s(&self, b: usize) -> f64 {
        self.bearings
            .get(b)
            .map_or(f64::NAN, |s| s.engine.vvala_per_s())
    }
    /// The outcome of the last call.
    pub fn outcome(&self) -> &Outcome {
        &self.out
    }
    /// Sequence number and time of the last sample (0, NaN before any).
    pub fn last_sample(&self) -> (u64, f64) {
        (self.last_seq.unwrap_or(0), self.last_t_s)
    }
    /// Samples received.
    pub fn fill_received(&self) -> u64 {
        self.received
    }
    /// Trips so far.
    pub fn trips(&self) -> u64 {
        self.trips
    }
    /// First-out since the last reset: (bearing, figure, level).
    pub fn first_out(&self) -> Option<(u32, u32, u32)> {
        self.first_out
    }

    fn begin(&mut self) {
        self.out.clear();
    }

    fn arm_engines(&mut self) {
        for b in &mut self.bearings {
            b.engine.arm();
            b.last_xy = None;
            b.flat_run = 0;
            b.dval = FixedRadii::ZERO;
            b.dval_max = FixedRadii::ZERO;
            b.window_full = false;
            b.refilling = false;
            for l in b.vval.levels.iter_mut().flatten() {
                l.restart_delay();
            }
            if let Some(f) = &mut b.vvala {
                for l in f.levels.iter_mut().flatten() {
                    l.restart_delay();
                }
            }
        }
    }

    fn set_armed(&mut self, armed: bool) {
        if armed == self.armed {
            return;
        }
        self.armed = armed;
        if armed {
            self.arm_engines();
        }
        self.out.push(AlarmEvent::new(if armed {
            alert_kind::ARMED
        } else {
            alert_kind::DISARMED
        }));
    }

    /// Processes one sample received at `now_ns` (monotonic). Allocation-free.
    pub fn on_sample(&mut self, s: &Sample, now_ns: u64) -> &Outcome {
        self.begin();
        self.received += 1;
        self.last_rx_ns = now_ns;
        self.feed_seen = true;
        let before: [u32; MAX_PLANES] = core::array::from_fn(|i| self.fault_of(i));
        let mut new_epoch = false;
        if let Some(last) = self.last_seq {
            if s.seq <= last {
                // A sequence that does not increase is a new source (a
                // restarted replay or DAQ): a new time base.
                new_epoch = true;
            } else {
                self.missing += s.seq - last - 1;
            }
        }
        if self.feed_lost || new_epoch {
            self.feed_lost = false;
            let mut e = AlarmEvent::new(alert_kind::FEED_RESTORED);
            e.figure = figure::FEED;
            self.out.push(e);
        }
        if new_epoch {
            self.arm_engines();
            self.timebase_run = 0;
            self.timebase_reported = false;
        } else if let Some(last) = self.last_seq {
            self.check_timebase(s, last);
        }
        // A sample lifts the watchdog's feed fault (not that of a window
        // still refilling after an interruption).
        for b in &mut self.bearings {
            if !b.refilling {
                b.fault &= !bf::FAULT_FEED;
            }
        }
        self.last_seq = Some(s.seq);
        self.last_t_s = s.t_s;
        if self.arming == Arming::AmbOff {
            self.set_armed(!s.amb_on());
        }
        let latching = self.latching;
        let armed = self.armed;
        let window = self.window;
        let amb_on = s.amb_on();
        let (flat_n, tol, ok_after) = (self.flatline_samples, self.flatline_tol_m, self.ok_after);
        let mut any_refused = false;
        let mut deciding: Option<AlarmEvent> = None;
        for (bi, b) in self.bearings.iter_mut().enumerate() {
            if b.plane >= s.planes as usize {
                b.fault |= bf::FAULT_MISSING_PLANE;
                any_refused = true;
                continue;
            }
            b.fault &= !bf::FAULT_MISSING_PLANE;
            let [x, y] = s.xy_m[b.plane];
            let refused = if !(x.is_finite() && y.is_finite()) {
                Some(bf::FAULT_NON_FINITE)
            } else if x * x + y * y > b.range_m2 {
                Some(bf::FAULT_RANGE)
            } else {
                None
            };
            let update = match refused {
                Some(bit) => Err(bit),
                None => b.engine.push(s.seq, x, y).map_err(|_| bf::FAULT_RANGE),
            };
            let u = match update {
                Err(bit) => {
                    b.noise.gap();
                    b.fault |= bit;
                    b.good_run = 0;
                    b.faults += 1;
                    any_refused = true;
                    continue;
                }
                Ok(u) => u,
            };
            b.good_run += 1;
            if b.good_run >= ok_after {
                b.fault &= !(bf::FAULT_NON_FINITE | bf::FAULT_RANGE);
            }
            if amb_on {
                if !matches!(u.step, Step::Segment { missing: 0, .. }) {
                    b.noise.gap();
                }
                b.noise.push(x, y);
            }
            match u.step {
                Step::Segment { missing, .. } => b.missing += missing,
                Step::Interrupted { missing } => {
                    b.missing += missing;
                    b.interruptions += 1;
                    b.refilling = true;
                }
                Step::Start => {}
            }
            b.window_full = u.window_full;
            if u.window_full && b.refilling {
                // Refilled: the sliding Vval is whole again.
                b.refilling = false;
                b.fault &= !bf::FAULT_FEED;
            }
            if b.refilling {
                // The window restarted after an interruption: until it has
                // refilled, the sliding Vval under-reads.
                b.fault |= bf::FAULT_FEED;
            }
            if let Some([lx, ly]) = b.last_xy {
                if (x - lx).abs() <= tol && (y - ly).abs() <= tol {
                    b.flat_run += 1;
                } else {
                    b.flat_run = 0;
                }
            }
            b.last_xy = Some([x, y]);
            if flat_n > 0 && b.flat_run >= flat_n {
                b.fault |= bf::FAULT_FLATLINE;
            } else {
                b.fault &= !bf::FAULT_FLATLINE;
            }
            b.dval = u.dval;
            if u.dval > b.dval_max {
                b.dval_max = u.dval;
            }
            if !armed {
                continue;
            }
            // Vval levels, on the exact window sum.
            for li in 0..2 {
                let Some(l) = b.vval.levels[li].as_mut() else {
                    continue;
                };
                let t = l.update(u.dval, latching);
                if t != Transition::None {
                    let mut e = transition_event(t, bi, figure::VVAL, li);
                    e.value = b.engine.vval_of(u.dval);
                    e.setpoint = b.vval.setpoints[li];
                    e.window = window;
                    note(
                        &mut self.first_out,
                        &mut self.alerts,
                        &mut self.dangers,
                        &mut e,
                        &mut deciding,
                    );
                    self.out.push(e);
                }
            }
            if let Some(fa) = b.vvala.as_mut() {
                let segs = b.engine.segments();
                // Vvala over less than one window is not yet a figure (a
                // single segment would be a rate of its own).
                if segs >= window {
                    let vvala = b.engine.vvala_per_s();
                    for li in 0..2 {
                        let Some(l) = fa.levels[li].as_mut() else {
                            continue;
                        };
                        let t = l.update(vvala, latching);
                        if t != Transition::None {
                            let mut e = transition_event(t, bi, figure::VVALA, li);
                            e.value = vvala;
                            e.setpoint = fa.setpoints[li];
                            e.window = segs;
                            note(
                                &mut self.first_out,
                                &mut self.alerts,
                                &mut self.dangers,
                                &mut e,
                                &mut deciding,
                            );
                            self.out.push(e);
                        }
                    }
                }
            }
        }
        if any_refused {
            self.faults += 1;
        }
        self.channel_events(&before, s);
        self.vote(deciding);
        &self.out
    }

    /// Compares the acquisition-time step with `slots / fs`; reports a
    /// sustained disagreement once per feed epoch (a source with no time
    /// base, NaN or constant times, is not checked).
    fn check_timebase(&mut self, s: &Sample, last_seq: u64) {
        let dt = s.t_s - self.last_t_s;
        if !dt.is_finite() || dt == 0.0 {
            return;
        }
        let slots = (s.seq - last_seq) as f64;
        let expect = slots / self.fs_hz;
        if (dt - expect).abs() > TIMEBASE_TOLERANCE * expect {
            self.timebase_errors += 1;
            self.timebase_run += 1;
            if self.timebase_run >= TIMEBASE_RUN && !self.timebase_reported {
                self.timebase_reported = true;
                let mut e = AlarmEvent::new(alert_kind::TIMEBASE);
                e.figure = figure::FEED;
                e.value = slots / dt;
                e.setpoint = self.fs_hz;
                self.out.push(e);
            }
        } else {
            self.timebase_run = 0;
        }
    }

    fn fault_of(&self, b: usize) -> u32 {
        self.bearings.get(b).map_or(0, |s| s.fault)
    }

    /// Reports channel fault transitions since `before`.
    fn channel_events(&mut self, before: &[u32; MAX_PLANES], s: &Sample) {
        for (bi, b) in self.bearings.iter().enumerate() {
            let (old, new) = (before[bi], b.fault);
            if old == new {
                continue;
            }
            let kind = if new == 0 {
                alert_kind::CHANNEL_OK
            } else if new & !old != 0 {
                alert_kind::CHANNEL_FAULT
            } else {
                // Fewer faults, still not OK: not worth an alert.
                continue;
            };
            let mut e = AlarmEvent::new(kind);
            e.bearing = bi as u32;
            e.figure = figure::CHANNEL;
            e.fault = new;
            // The coordinate that offended (the larger or the non-finite
            // one); for other faults the sample's x.
            let [x, y] = s.xy_m[b.plane];
            e.value = if !x.is_finite() || x.abs() >= y.abs() {
                x
            } else {
                y
            };
            self.out.push(e);
        }
    }

    /// Danger votes now, and the first bearing that votes by its fault.
    fn count_votes(&self) -> (usize, Option<usize>) {
        let fail_safe = self.fault_action == FaultAction::Relevitate;
        let mut votes = 0;
        let mut fault_vote: Option<usize> = None;
        for (bi, b) in self.bearings.iter().enumerate() {
            if b.ok() {
                if b.danger() {
                    votes += 1;
                }
            } else if fail_safe {
                votes += 1;
                fault_vote.get_or_insert(bi);
            }
        }
        (votes, fault_vote)
    }

    /// Counts the danger votes and trips or clears.
    fn vote(&mut self, deciding: Option<AlarmEvent>) {
        let (votes, fault_vote) = self.count_votes();
        if !self.tripped && self.armed && votes >= self.votes {
            self.tripped = true;
            self.trips += 1;
            let mut e = match deciding {
                Some(d) => d,
                None => {
                    let mut e = AlarmEvent::new(0);
                    e.bearing = fault_vote.map_or(NO_BEARING, |b| b as u32);
                    e.figure = if self.feed_lost {
                        figure::FEED
                    } else {
                        figure::CHANNEL
                    };
                    e.fault = fault_vote.map_or(0, |b| self.bearings[b].fault);
                    e
                }
            };
            e.level = level::DANGER;
            e.first_out = false;
            if self.inhibited {
                e.kind = TRIP_INHIBITED;
                self.trip_notified = false;
            } else {
                e.kind = alert_kind::RELEVITATE;
                self.trip_notified = true;
                self.out.relevitate = true;
            }
            self.out.trip_index = self.out.push(e);
        } else if self.tripped && !self.latching && votes < self.votes {
            self.tripped = false;
            let mut e = AlarmEvent::new(alert_kind::CLEARED);
            e.level = level::DANGER;
            self.out.push(e);
        }
    }

    /// The watchdog: call periodically (at least 4 times per watchdog time).
    /// Reports a lost feed once, and votes it if fail-safe.
    pub fn on_tick(&mut self, now_ns: u64) -> &Outcome {
        self.begin();
        if self.feed_seen
            && !self.feed_lost
            && now_ns.saturating_sub(self.last_rx_ns) > self.watchdog_ns
        {
            self.feed_lost = true;
            self.feed_losses += 1;
            let mut e = AlarmEvent::new(alert_kind::FEED_LOST);
            e.figure = figure::FEED;
            e.value = now_ns.saturating_sub(self.last_rx_ns) as f64 * 1e-9;
            self.out.push(e);
            for (bi, b) in self.bearings.iter_mut().enumerate() {
                let was_ok = b.fault == 0;
                b.fault |= bf::FAULT_FEED;
                if was_ok {
                    let mut e = AlarmEvent::new(alert_kind::CHANNEL_FAULT);
                    e.bearing = bi as u32;
                    e.figure = figure::CHANNEL;
                    e.fault = b.fault;
                    self.out.push(e);
                }
            }
            self.vote(None);
        }
        &self.out
    }

    /// Executes a command ([`touchdown_feed::command_kind`]).
    pub fn on_command(&mut self, kind: u32) -> &Outcome {
        use touchdown_feed::command_kind as ck;
        self.begin();
        match kind {
            ck::RESET => {
                self.resets += 1;
                for (bi, b) in self.bearings.iter_mut().enumerate() {
                    for (li, l) in b.vval.levels.iter_mut().enumerate() {
                        if l.as_mut().is_some_and(|l| l.reset() == Transition::Cleared) {
                            self.out.push(transition_event(
                                Transition::Cleared,
                                bi,
                                figure::VVAL,
                                li,
                            ));
                        }
                    }
                    if let Some(f) = b.vvala.as_mut() {
                        for (li, l) in f.levels.iter_mut().enumerate() {
                            if l.as_mut().is_some_and(|l| l.reset() == Transition::Cleared) {
                                self.out.push(transition_event(
                                    Transition::Cleared,
                                    bi,
                                    figure::VVALA,
                                    li,
                                ));
                            }
                        }
                    }
                }
                self.first_out = None;
                self.out.push(AlarmEvent::new(alert_kind::RESET));
                // The trip stands while its vote still holds (reset clears
                // only what is no longer present); it is not raised again.
                if self.tripped && self.count_votes().0 < self.votes {
                    self.tripped = false;
                    self.trip_notified = false;
                    let mut e = AlarmEvent::new(alert_kind::CLEARED);
                    e.level = level::DANGER;
                    self.out.push(e);
                }
            }
            ck::ARM => self.set_armed(true),
            ck::DISARM => self.set_armed(false),
            ck::INHIBIT if !self.inhibited => {
                self.inhibited = true;
                self.out.push(AlarmEvent::new(alert_kind::INHIBITED));
            }
            ck::UNINHIBIT if self.inhibited => {
                self.inhibited = false;
                self.out.push(AlarmEvent::new(alert_kind::UNINHIBITED));
                if self.tripped && !self.trip_notified {
                    let mut e = AlarmEvent::new(alert_kind::RELEVITATE);
                    e.level = level::DANGER;
                    self.trip_notified = true;
                    self.out.relevitate = true;
                    self.out.trip_index = self.out.push(e);
                }
            }
            _ => {}
        }
        &self.out
    }

    /// Fills `st` with the current state (counters, figures, flags).
    pub fn fill_status(&self, st: &mut Status) {
        st.last_seq = self.last_seq.unwrap_or(0);
        st.last_t_s = self.last_t_s;
        st.received = self.received;
        st.missing = self.missing;
        st.faults = self.faults;
        st.alerts = self.alerts;
        st.dangers = self.dangers;
        st.trips = self.trips;
        st.resets = self.resets;
        st.feed_losses = self.feed_losses;
        st.timebase_errors = self.timebase_errors;
        let mut flags = 0;
        if self.feed_seen && !self.feed_lost {
            flags |= status_flags::FEED_OK;
        }
        if self.armed {
            flags |= status_flags::ARMED;
        }
        if self.inhibited {
            flags |= status_flags::INHIBITED;
        }
        if self.tripped {
            flags |= status_flags::TRIPPED;
        }
        if self.latching {
            flags |= status_flags::LATCHING;
        }
        if self.fault_action == FaultAction::Relevitate {
            flags |= status_flags::FAIL_SAFE;
        }
        st.flags = flags;
        st.bearings = self.bearings.len() as u32;
        let (fb, ff, fl) = self.first_out.unwrap_or((NO_BEARING, 0, 0));
        st.first_out_bearing = fb;
        st.first_out_figure = ff;
        st.first_out_level = fl;
        for (i, b) in self.bearings.iter().enumerate() {
            let mut f = b.fault;
            if b.ok() {
                f |= bf::CHANNEL_OK;
            }
            if b.window_full {
                f |= bf::WINDOW_FULL;
            }
            if b.vval.alert() {
                f |= bf::VVAL_ALERT;
            }
            if b.vval.danger() {
                f |= bf::VVAL_DANGER;
            }
            if let Some(v) = &b.vvala {
                if v.alert() {
                    f |= bf::VVALA_ALERT;
                }
                if v.danger() {
                    f |= bf::VVALA_DANGER;
                }
            }
            st.bearing[i] = BearingStatus {
                vval_per_s: b.engine.vval_of(b.dval),
                vvala_per_s: b.engine.vvala_per_s(),
                vval_max_per_s: b.engine.vval_of(b.dval_max),
                noise_floor_per_s: b.noise.sigma_m().map_or(f64::NAN, |sg| {
                    noise_floor_per_s(sg, self.fs_hz, b.clearance_m)
                }),
                faults: b.faults,
                missing: b.missing,
                interruptions: b.interruptions,
                flags: f,
                _pad: 0,
                name: b.name,
            };
        }
    }

    /// Bearing name field of bearing `b`.
    pub fn bearing_name(&self, b: u32) -> [u8; touchdown_feed::NAME_LEN] {
        self.bearings
            .get(b as usize)
            .map_or([0; touchdown_feed::NAME_LEN], |s| s.name)
    }
}

fn transition_event(t: Transition, bearing: usize, fig: u32, li: usize) -> AlarmEvent {
    let mut e = AlarmEvent::new(if t == Transition::Raised {
        alert_kind::RAISED
    } else {
        alert_kind::CLEARED
    });
    e.bearing = bearing as u32;
    e.figure = fig;
    e.level = if li == 0 { level::ALERT } else { level::DANGER };
    e
}

/// Bookkeeping of a raise: counters, first-out, the deciding danger raise.
fn note(
    first_out: &mut Option<(u32, u32, u32)>,
    alerts: &mut u64,
    dangers: &mut u64,
    e: &mut AlarmEvent,
    deciding: &mut Option<AlarmEvent>,
) {
    if e.kind != alert_kind::RAISED {
        return;
    }
    if e.level == level::DANGER {
        *dangers += 1;
        deciding.get_or_insert(*e);
    } else {
        *alerts += 1;
    }
    if first_out.is_none() {
        *first_out = Some((e.bearing, e.figure, e.level));
        e.first_out = true;
    }
}

#[cfg(test)]
mod tests;
