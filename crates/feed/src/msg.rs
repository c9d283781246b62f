//! The messages. All `#[repr(C)]`, fixed size, no pointers, no padding that
//! could carry garbage (fields are ordered 8-byte first, and every struct
//! spells out its padding), `Copy`.
//!
//! **Versioning:** the `type_name` of each message ends in `/v<N>`. Change
//! any field, its type, its order or a constant such as [`MAX_PLANES`] and
//! you must bump `N`: an old peer then fails to open the service with
//! [`crate::FeedError::IncompatibleMessage`] (iceoryx2 also compares size and
//! alignment, so a forgotten bump that changes the size still fails safely).

use iceoryx2::prelude::ZeroCopySend;

/// Bearing planes a sample can carry.
pub const MAX_PLANES: usize = 4;
/// Bytes of a bearing name (UTF-8, zero padded).
pub const NAME_LEN: usize = 16;

/// iceoryx2 type name of [`Sample`]; `/v<N>` is the layout's version, as in
/// every type name here.
pub const SAMPLE_TYPE: &str = "touchdown::Sample/v1";
/// iceoryx2 type name of [`Alert`].
pub const ALERT_TYPE: &str = "touchdown::Alert/v2";
/// iceoryx2 type name of [`Status`].
pub const STATUS_TYPE: &str = "touchdown::Status/v2";

/// Bits of [`Sample::flags`].
pub mod sample_flags {
    /// The AMBs are on (levitating). Its falling edge is the drop, which can
    /// arm the monitor.
    pub const AMB_ON: u32 = 1;
}

/// One acquisition instant.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("touchdown::Sample/v1")]
pub struct Sample {
    /// Sequence number: +1 per acquisition instant; a jump is missing samples.
    pub seq: u64,
    /// Acquisition time in the source's time base, seconds.
    pub t_s: f64,
    /// CLOCK_MONOTONIC at send, ns (set by [`crate::SamplePublisher::send`]);
    /// for latency measurement only.
    pub sent_ns: u64,
    /// Rotor speed, rpm (NaN: unknown).
    pub speed_rpm: f64,
    /// [`sample_flags`].
    pub flags: u32,
    /// Planes in use, `0..=MAX_PLANES`.
    pub planes: u32,
    /// `(x, y)` of the rotor's geometric centre per plane, relative to the
    /// backup bearing's centre, metres.
    pub xy_m: [[f64; 2]; MAX_PLANES],
}

impl Sample {
    /// An all-zero sample with `planes` planes.
    pub fn new(seq: u64, t_s: f64, speed_rpm: f64, amb_on: bool, planes: u32) -> Self {
        Sample {
            seq,
            t_s,
            sent_ns: 0,
            speed_rpm,
            flags: if amb_on { sample_flags::AMB_ON } else { 0 },
            planes,
            xy_m: [[0.0; 2]; MAX_PLANES],
        }
    }

    /// The AMB is on (levitating) at this sample ([`sample_flags::AMB_ON`]).
    pub fn amb_on(&self) -> bool {
        self.flags & sample_flags::AMB_ON != 0
    }
}

/// Which figure an alert is about.
pub mod figure {
    /// Sliding-window Vval, 1/s.
    pub const VVAL: u32 = 1;
    /// Running Vvala since arming, 1/s.
    pub const VVALA: u32 = 2;
    /// The channel (sensor/feed) of the bearing, not a figure.
    pub const CHANNEL: u32 = 3;
    /// The feed as a whole (watchdog).
    pub const FEED: u32 = 4;

    /// The name of figure `f` ("vval", ...), for logs and tables.
    pub fn name(f: u32) -> &'static str {
        match f {
            VVAL => "vval",
            VVALA => "vvala",
            CHANNEL => "channel",
            FEED => "feed",
            _ => "?",
        }
    }
}

/// Alarm levels.
pub mod level {
    /// No alarm.
    pub const NONE: u32 = 0;
    /// The alert (warning) setpoint.
    pub const ALERT: u32 = 1;
    /// The danger setpoint: its voted trip raises relevitate.
    pub const DANGER: u32 = 2;

    /// The name of level `l` ("alert", "danger", ...).
    pub fn name(l: u32) -> &'static str {
        match l {
            NONE => "none",
            ALERT => "alert",
            DANGER => "danger",
            _ => "?",
        }
    }
}

/// What an [`Alert`] reports.
pub mod alert_kind {
    /// A setpoint was exceeded (after its delay).
    pub const RAISED: u32 = 1;
    /// A non-latching alarm cleared (below setpoint minus hysteresis).
    pub const CLEARED: u32 = 2;
    /// The voted danger trip: relevitate was notified on this sample.
    pub const RELEVITATE: u32 = 3;
    /// A channel became not OK (`fault` tells why).
    pub const CHANNEL_FAULT: u32 = 4;
    /// A channel is OK again.
    pub const CHANNEL_OK: u32 = 5;
    /// The feed watchdog expired: no sample in time.
    pub const FEED_LOST: u32 = 6;
    /// Samples arrive again.
    pub const FEED_RESTORED: u32 = 7;
    /// Latches were reset by command.
    pub const RESET: u32 = 8;
    /// Armed (arming state changed).
    pub const ARMED: u32 = 9;
    /// Disarmed (arming state changed).
    pub const DISARMED: u32 = 10;
    /// Inhibit (bypass) set.
    pub const INHIBITED: u32 = 11;
    /// Inhibit lifted.
    pub const UNINHIBITED: u32 = 12;
    /// The voted danger trip happened while inhibited: relevitate was not
    /// raised.
    pub const TRIP_INHIBITED: u32 = 13;
    /// The samples' acquisition times disagree with the configured sampling
    /// rate by more than the tolerance (`value`: the rate they show, Hz;
    /// `setpoint`: the configured one): Vval is scaled by the rate, so the
    /// figures are off. The feed is not OK until the rate agrees again.
    pub const TIMEBASE: u32 = 14;
    /// The sample sequence went back: the source restarted (a new time
    /// base; the windows restart). `value`: the new sequence number;
    /// `window`: restarts so far. Restarts that follow each other within
    /// a second of samples make the feed not OK (two sources on one feed).
    pub const SEQUENCE_RESTART: u32 = 15;

    /// The name of alert kind `k` ("raised", ...), for logs and tables.
    pub fn name(k: u32) -> &'static str {
        match k {
            RAISED => "raised",
            CLEARED => "cleared",
            RELEVITATE => "relevitate",
            CHANNEL_FAULT => "channel-fault",
            CHANNEL_OK => "channel-ok",
            FEED_LOST => "feed-lost",
            FEED_RESTORED => "feed-restored",
            RESET => "reset",
            ARMED => "armed",
            DISARMED => "disarmed",
            INHIBITED => "inhibited",
            UNINHIBITED => "uninhibited",
            TRIP_INHIBITED => "trip-inhibited",
            TIMEBASE => "timebase",
            SEQUENCE_RESTART => "sequence-restart",
            _ => "?",
        }
    }
}

/// An alarm transition.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("touchdown::Alert/v2")]
pub struct Alert {
    /// Sequence number of the sample that caused it (for an alert raised
    /// by the watchdog, feed lost, or by a command: the last sample
    /// received).
    pub seq: u64,
    /// That sample's acquisition time, s.
    pub t_s: f64,
    /// That sample's `sent_ns` (latency measurement); 0 for an alert no
    /// sample raised (the watchdog's, a command's).
    pub sample_sent_ns: u64,
    /// CLOCK_MONOTONIC when the monitor decided, just before publishing this
    /// alert (and, for a trip, notifying `relevitate`), ns; for an alert
    /// raised by a command, when the monitor acted on the command. For an
    /// alert a sample raised, `decided_ns - sample_sent_ns` is the monitor's
    /// share of a relevitate's latency, the rest is the notification.
    pub decided_ns: u64,
    /// The figure's value, 1/s (channel faults: the offending coordinate, m).
    pub value: f64,
    /// The setpoint it was compared with, 1/s.
    pub setpoint: f64,
    /// The window of the figure, segments (Vvala: segments since arming).
    pub window: u64,
    /// Bearing index in the monitor config (`u32::MAX`: not a bearing).
    pub bearing: u32,
    /// [`figure`].
    pub figure: u32,
    /// [`level`].
    pub level: u32,
    /// [`alert_kind`].
    pub kind: u32,
    /// Channel fault bits ([`bearing_flags`] `FAULT_*`) for channel alerts.
    pub fault: u32,
    /// 1 if this is the first-out alarm since the last reset.
    pub first_out: u32,
    /// Bearing of the first-out alarm since the last reset (`u32::MAX`:
    /// none yet, or not about one bearing).
    pub first_out_bearing: u32,
    /// Figure ([`figure`]) of the first-out alarm (0: none).
    pub first_out_figure: u32,
    /// Level ([`level`]) of the first-out alarm (0: none).
    pub first_out_level: u32,
    /// Padding, zero.
    pub _pad: u32,
    /// Name of `bearing`, UTF-8, zero padded.
    pub bearing_name: [u8; NAME_LEN],
}

/// Bits of [`BearingStatus::flags`] and of [`Alert::fault`].
///
/// Two kinds of trouble are told apart:
///
/// * **Refused samples** (`GLITCH_*`, bits 16..24): a sample that is not a
///   rotor position (non-finite, out of range, a spike, its plane missing)
///   is refused: a missing slot that the next good sample bridges, so the
///   figures go on. A channel that refuses now and then stays **OK** and
///   keeps its vote; the bits say what was refused within the last window.
/// * **Not OK** (`FAULT_*`, bits 8..16): a sustained fault. Too many refused
///   samples (more than `channel.bad_fraction` of the window, or
///   `channel.bad_run_samples` in a row: then the kinds refused are set as
///   `FAULT_*` bits), a flat-lined sensor, a lost or interrupted feed, a feed
///   at the wrong rate, or a sequence that keeps restarting. A not-OK
///   channel leaves the vote unless it was in danger when it faulted (it then
///   keeps its danger vote until reset) or the fault action is fail-safe.
pub mod bearing_flags {
    /// Vval above its alert setpoint.
    pub const VVAL_ALERT: u32 = 1 << 0;
    /// Vval above its danger setpoint.
    pub const VVAL_DANGER: u32 = 1 << 1;
    /// Vvala above its alert setpoint.
    pub const VVALA_ALERT: u32 = 1 << 2;
    /// Vvala above its danger setpoint.
    pub const VVALA_DANGER: u32 = 1 << 3;
    /// The channel is OK (no `FAULT_*` bit set).
    pub const CHANNEL_OK: u32 = 1 << 4;
    /// The sliding window spans `n` slots.
    pub const WINDOW_FULL: u32 = 1 << 5;
    /// The bearing keeps its danger vote while its channel is not OK: it was
    /// in danger when the channel faulted (cleared by reset).
    pub const DANGER_HELD: u32 = 1 << 6;
    /// Not OK: sustained non-finite coordinates.
    pub const FAULT_NON_FINITE: u32 = 1 << 8;
    /// Not OK: sustained coordinates beyond the configured multiple of the
    /// clearance.
    pub const FAULT_RANGE: u32 = 1 << 9;
    /// Not OK: the sensor is flat-lined (identical samples for too long).
    pub const FAULT_FLATLINE: u32 = 1 << 10;
    /// Not OK: feed interruption (gap longer than the window) or lost feed.
    pub const FAULT_FEED: u32 = 1 << 11;
    /// Not OK: the plane is not in the samples (`planes` too small).
    pub const FAULT_MISSING_PLANE: u32 = 1 << 12;
    /// Not OK: sustained spikes (steps faster than
    /// `channel.spike_clearances_per_sample`).
    pub const FAULT_SPIKE: u32 = 1 << 13;
    /// Not OK: the feed's rate, measured from its acquisition times,
    /// disagrees with `fs_hz` by more than `channel.rate_tolerance`.
    pub const FAULT_RATE: u32 = 1 << 14;
    /// Not OK: the sample sequence keeps restarting (two sources, or a
    /// source that resets its counter).
    pub const FAULT_SEQUENCE: u32 = 1 << 15;
    /// All not-OK bits.
    pub const FAULT_MASK: u32 = 0xff << 8;
    /// Refused within the last window (channel still OK): non-finite.
    pub const GLITCH_NON_FINITE: u32 = FAULT_NON_FINITE << 8;
    /// Refused within the last window: out of range.
    pub const GLITCH_RANGE: u32 = FAULT_RANGE << 8;
    /// Refused within the last window: plane missing.
    pub const GLITCH_MISSING_PLANE: u32 = FAULT_MISSING_PLANE << 8;
    /// Refused within the last window: a spike.
    pub const GLITCH_SPIKE: u32 = FAULT_SPIKE << 8;
    /// All refused-sample bits.
    pub const GLITCH_MASK: u32 = 0xff << 16;
}

/// One bearing's part of the status.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
pub struct BearingStatus {
    /// Sliding Vval, 1/s.
    pub vval_per_s: f64,
    /// Running Vvala since arming, 1/s.
    pub vvala_per_s: f64,
    /// Largest sliding Vval since arming, 1/s.
    pub vval_max_per_s: f64,
    /// Vval floor of the sensor noise, `fs * sigma * sqrt(pi) / r`, 1/s,
    /// with `sigma` estimated while the AMBs were on (levitated baseline);
    /// NaN before there is one.
    pub noise_floor_per_s: f64,
    /// Samples refused as faulty.
    pub faults: u64,
    /// Missing sample slots (sequence gaps).
    pub missing: u64,
    /// Gaps longer than the window.
    pub interruptions: u64,
    /// [`bearing_flags`].
    pub flags: u32,
    /// Padding, zero.
    pub _pad: u32,
    /// The bearing's name, UTF-8, zero-padded ([`name_str`]).
    pub name: [u8; NAME_LEN],
}

/// Bits of [`Status::flags`].
pub mod status_flags {
    /// Samples arrive within the watchdog time.
    pub const FEED_OK: u32 = 1 << 0;
    /// The monitor is armed: alarms are evaluated.
    pub const ARMED: u32 = 1 << 1;
    /// Inhibit (bypass): alarms are evaluated and reported, relevitate is
    /// not raised.
    pub const INHIBITED: u32 = 1 << 2;
    /// The voted danger trip is active (latched or not yet cleared).
    pub const TRIPPED: u32 = 1 << 3;
    /// Alarms latch until reset.
    pub const LATCHING: u32 = 1 << 4;
    /// Channel faults raise relevitate (fail-safe).
    pub const FAIL_SAFE: u32 = 1 << 5;
}

/// The monitor's periodic state.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("touchdown::Status/v2")]
pub struct Status {
    /// Status messages sent by this monitor (+1 each).
    pub count: u64,
    /// CLOCK_MONOTONIC at send, ns.
    pub sent_ns: u64,
    /// Seconds since the monitor started.
    pub uptime_s: f64,
    /// Sequence number of the last sample received.
    pub last_seq: u64,
    /// Acquisition time of the last sample received, s.
    pub last_t_s: f64,
    /// Samples received.
    pub received: u64,
    /// Missing sample slots (sequence gaps), over the whole feed.
    pub missing: u64,
    /// Samples with at least one faulty channel.
    pub faults: u64,
    /// Alert-level raises.
    pub alerts: u64,
    /// Danger-level raises.
    pub dangers: u64,
    /// Relevitate trips.
    pub trips: u64,
    /// Resets.
    pub resets: u64,
    /// Feed-lost episodes.
    pub feed_losses: u64,
    /// Rate checks (every 10 ms of samples, over the last 40 ms) whose
    /// measured rate disagreed with `fs_hz` beyond the tolerance.
    pub timebase_errors: u64,
    /// The feed's rate measured from its acquisition times over the last
    /// 40 ms of samples, Hz (NaN before there is one).
    pub measured_rate_hz: f64,
    /// Times the sample sequence went back (a source restarted).
    pub sequence_restarts: u64,
    /// Event-log lines not printed because their kind came faster than the
    /// log's rate limit (counted per kind in the log itself).
    pub suppressed_log_events: u64,
    /// Items dropped because the capture, event-log or UDP-output
    /// (`[outputs] udp`) queue was full.
    pub dropped_log_events: u64,
    /// Sample send -> monitor decision latency since start: median, ns.
    pub decision_p50_ns: u64,
    /// Sample send -> decision latency: p99, ns.
    pub decision_p99_ns: u64,
    /// Sample send -> decision latency: p99.9, ns.
    pub decision_p999_ns: u64,
    /// Sample send -> decision latency: maximum, ns.
    pub decision_max_ns: u64,
    /// Samples whose send -> decision latency was measured.
    pub decision_count: u64,
    /// [`status_flags`].
    pub flags: u32,
    /// Bearings configured (entries of `bearing` in use).
    pub bearings: u32,
    /// Bearing of the first-out alarm since the last reset (`u32::MAX`:
    /// none).
    pub first_out_bearing: u32,
    /// Figure ([`figure`]) of the first-out alarm (0: none).
    pub first_out_figure: u32,
    /// Level ([`level`]) of the first-out alarm (0: none).
    pub first_out_level: u32,
    /// Process id of the monitor.
    pub pid: u32,
    /// Per bearing, the first `bearings` entries.
    pub bearing: [BearingStatus; MAX_PLANES],
}

/// The commands a monitor takes (over its command socket, by name:
/// `touchdown_monitor::send_command`).
pub mod command_kind {
    /// Clear latched alarms and the trip (only those no longer above their
    /// setpoints stay clear) and the first-out.
    pub const RESET: u32 = 1;
    /// Arm (for `arming = "command"`): restart running Vvala.
    pub const ARM: u32 = 2;
    /// Disarm (for `arming = "command"`).
    pub const DISARM: u32 = 3;
    /// Inhibit (bypass) relevitate; reported in status and alerts.
    pub const INHIBIT: u32 = 4;
    /// Lift the inhibit: a standing trip not yet acted on raises relevitate now.
    pub const UNINHIBIT: u32 = 5;

    /// The command named `s` ("reset", "arm", ...), if it is one.
    pub fn parse(s: &str) -> Option<u32> {
        Some(match s {
            "reset" => RESET,
            "arm" => ARM,
            "disarm" => DISARM,
            "inhibit" => INHIBIT,
            "uninhibit" => UNINHIBIT,
            _ => return None,
        })
    }
}

/// `name` as a zero-padded fixed-size field (cut at a char boundary).
pub fn name_field(name: &str) -> [u8; NAME_LEN] {
    let mut out = [0u8; NAME_LEN];
    let mut end = name.len().min(NAME_LEN);
    while !name.is_char_boundary(end) {
        end -= 1;
    }
    out[..end].copy_from_slice(&name.as_bytes()[..end]);
    out
}

/// The text of a zero-padded name field.
pub fn name_str(field: &[u8; NAME_LEN]) -> &str {
    let end = field.iter().position(|&b| b == 0).unwrap_or(NAME_LEN);
    std::str::from_utf8(&field[..end]).unwrap_or("?")
}

impl Alert {
    /// The `bearing_name` field as text (empty: not about one bearing).
    pub fn bearing_name(&self) -> &str {
        name_str(&self.bearing_name)
    }
}

impl BearingStatus {
    /// All zero: no figures, no counts, no name.
    pub const ZERO: BearingStatus = BearingStatus {
        vval_per_s: 0.0,
        vvala_per_s: 0.0,
        vval_max_per_s: 0.0,
        noise_floor_per_s: f64::NAN,
        faults: 0,
        missing: 0,
        interruptions: 0,
        flags: 0,
        _pad: 0,
        name: [0; NAME_LEN],
    };

    /// The bearing's name as text.
    pub fn name(&self) -> &str {
        name_str(&self.name)
    }
}

impl Status {
    /// All counters zero, no bearings.
    pub fn zeroed() -> Self {
        Status {
            count: 0,
            sent_ns: 0,
            uptime_s: 0.0,
            last_seq: 0,
            last_t_s: 0.0,
            received: 0,
            missing: 0,
            faults: 0,
            alerts: 0,
            dangers: 0,
            trips: 0,
            resets: 0,
            feed_losses: 0,
            timebase_errors: 0,
            measured_rate_hz: f64::NAN,
            sequence_restarts: 0,
            suppressed_log_events: 0,
            dropped_log_events: 0,
            decision_p50_ns: 0,
            decision_p99_ns: 0,
            decision_p999_ns: 0,
            decision_max_ns: 0,
            decision_count: 0,
            flags: 0,
            bearings: 0,
            first_out_bearing: u32::MAX,
            first_out_figure: 0,
            first_out_level: 0,
            pid: 0,
            bearing: [BearingStatus::ZERO; MAX_PLANES],
        }
    }
}
