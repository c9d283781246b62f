//! The figures of `bench live`, as its `--json` prints them (the field
//! names are the JSON keys, in their order).

use crate::latency::Quantiles;
use serde::Serialize;

/// Everything `bench live` measured.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LiveReport {
    /// How late a thread sleeping to 100 us deadlines wakes (as
    /// `cyclictest -i 100`): the floor of every wake-up of the live path.
    pub timer_wakeup_lateness_at_10khz: Quantiles,
    /// CPU of a process that only wakes on a socket at 10 kHz, % of one
    /// core: the floor of a wake-up per sample in another process.
    pub socket_wakeup_cpu_percent_at_10khz: f64,
    /// The runs with the monitor blocking on its samples.
    pub blocking: ModeReport,
    /// The runs with the monitor busy-polling (`None`: skipped).
    #[serde(rename = "busy-poll", skip_serializing_if = "Option::is_none")]
    pub busy_poll: Option<ModeReport>,
    /// Paced feeds that drop a sample finding the buffer full.
    pub paced_without_backpressure: PacedReport,
    /// The feed as fast as the monitor takes it (the publisher waits for
    /// room).
    pub lossless: LosslessReport,
    /// The same paths through `touchdown ingest udp` on loopback.
    pub udp_bridge: UdpReport,
}

/// The runs of one monitor wait mode (blocking or busy-poll).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModeReport {
    /// Sample sent -> the monitor's decision on it, at 10 kHz.
    pub decision_latency: Quantiles,
    /// Crossing sample sent -> relevitate wake-up of a listener in the
    /// publishing control loop.
    pub relevitate_wakeup: Quantiles,
    /// Of it, sent -> the monitor's decision.
    pub relevitate_sent_to_decision: Quantiles,
    /// Of it, the monitor's decision -> the listener's wake-up.
    pub relevitate_decision_to_wakeup: Quantiles,
    /// The same control loop through the C library's functions.
    pub relevitate_wakeup_c_library: Quantiles,
    /// Of it, sent -> the monitor's decision.
    pub relevitate_sent_to_decision_c_library: Quantiles,
    /// Of it, the monitor's decision -> the wake-up.
    pub relevitate_decision_to_wakeup_c_library: Quantiles,
    /// Crossing sample sent -> wake-up of a listener on a thread of its own.
    pub relevitate_wakeup_listener_thread: Quantiles,
    /// The monitor's CPU at 10 kHz, % of one core.
    pub monitor_cpu_percent_at_10khz: f64,
    /// The same with captures armed (the pre-trigger ring fed), % of one
    /// core (`None`: not run, busy-poll).
    pub monitor_cpu_percent_at_10khz_captures_armed: Option<f64>,
    /// Samples the monitor counted missing at 10 kHz.
    pub missing_at_10khz: u64,
    /// Of the captures-armed run (`None`: not run); not in `--json`.
    #[serde(skip)]
    pub missing_at_10khz_captures_armed: Option<u64>,
    /// The publisher's lateness to its 10 kHz deadlines, p99, us.
    pub publisher_lateness_p99_us: f64,
}

/// One paced feed without back-pressure.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PacedRun {
    /// Samples per second, in bursts every 100 us.
    pub rate_hz: f64,
    /// Samples published.
    pub sent: u64,
    /// Samples the monitor received.
    pub received: u64,
    /// Samples the monitor counted missing.
    pub missing: u64,
}

/// The paced feeds without back-pressure, at rising rates until one loses
/// samples.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PacedReport {
    /// The runs, in the order run.
    pub runs: Vec<PacedRun>,
    /// The highest rate with none lost, samples/s (0: none).
    pub highest_lossless_rate_hz: f64,
}

/// The feed with back-pressure, as fast as the monitor takes it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LosslessReport {
    /// The rate sustained, samples/s (to within one buffer of 1024 samples).
    pub samples_per_s: f64,
    /// Samples the monitor received.
    pub received: u64,
    /// Samples the monitor counted missing.
    pub missing: u64,
}

/// One paced feed through the UDP bridge.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct UdpPacedRun {
    /// Samples per second, one datagram every 100 us.
    pub rate_hz: f64,
    /// Samples sent.
    pub sent: u64,
    /// Samples lost before the monitor: the bridge's missing and malformed,
    /// and those after its last published sequence number.
    pub lost_before_monitor: u64,
    /// Samples the monitor received.
    pub received: u64,
    /// Samples the monitor counted missing.
    pub missing: u64,
}

/// The live path through `touchdown ingest udp` on loopback (monitor
/// blocking).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct UdpReport {
    /// Crossing sample's UDP send -> relevitate wake-up in the control loop.
    pub relevitate_wakeup: Quantiles,
    /// Of it, UDP send -> the bridge's publish.
    pub udp_send_to_bridge_publish: Quantiles,
    /// Paced feeds at rising rates until one loses samples.
    pub paced: Vec<UdpPacedRun>,
    /// The highest rate with none lost, samples/s (0: none).
    pub highest_lossless_rate_hz: f64,
}
