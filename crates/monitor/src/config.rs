//! The monitor's configuration (TOML, `configs/monitor.toml`).
//!
//! Every key that is not in SI base units says its unit in its name
//! (`_per_s`, `_ms`, `_samples`, `_clearances`, `_hz`); the raw file is
//! [`MonitorFile`], checked into a [`MonitorConfig`] by [`MonitorConfig::from_toml`].

use serde::Deserialize;
use std::path::{Path, PathBuf};
use touchdown_feed::{ServiceNames, MAX_PLANES};

/// An invalid configuration.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    // The cause is part of the message (not a `source`), so a report that
    // prints the chain says it once.
    /// The file cannot be read.
    #[error("cannot read monitor config {path}: {error}")]
    Read {
        /// The file.
        path: PathBuf,
        /// Why it cannot be read.
        error: std::io::Error,
    },
    /// The file is not TOML of the monitor's keys.
    #[error("monitor config {path}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// Where and what, the key named.
        message: String,
    },
    /// A value is out of range or inconsistent with another.
    #[error("monitor config {path}: {message}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// The key and why.
        message: String,
    },
}

/// The file as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MonitorFile {
    /// Sampling rate of the feed, Hz.
    pub fs_hz: f64,
    /// Sliding-window length `n`, segments (default 1000).
    #[serde(default = "default_window")]
    pub window_samples: u64,
    /// How often the status is published, Hz (default 10).
    #[serde(default = "default_status_rate")]
    pub status_rate_hz: f64,
    /// `[services]`: the iceoryx2 service names.
    #[serde(default)]
    pub services: ServicesFile,
    /// `[[bearing]]`: the monitored backup bearings.
    pub bearing: Vec<BearingFile>,
    /// `[setpoints.vval]`, `[setpoints.vvala]`.
    pub setpoints: SetpointsFile,
    /// `[alarm]`: latching, voting, arming, inhibit, fault action.
    #[serde(default)]
    pub alarm: AlarmFile,
    /// `[channel]`: what makes a sample refused or a channel not OK.
    #[serde(default)]
    pub channel: ChannelFile,
    /// `[capture]`: drop logs around a trigger.
    #[serde(default)]
    pub capture: CaptureFile,
    /// `[log]`: the event log.
    #[serde(default)]
    pub log: LogFile,
    /// `[runtime]`: waiting, memory, latency, confinement.
    #[serde(default)]
    pub runtime: RuntimeFile,
    /// `[commands]`: the command socket and who may use it.
    #[serde(default)]
    pub commands: crate::commands::CommandsFile,
    /// `[outputs]`: alerts also sent elsewhere.
    #[serde(default)]
    pub outputs: crate::outputs::OutputsFile,
}

/// How the sample loop waits for samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum WaitMode {
    /// Block on the wake event's listener: ~0 % CPU
    /// between samples, a wake-up (~10-20 us) per sample.
    #[default]
    Blocking,
    /// Poll the subscriber in a loop: a few microseconds less latency, one
    /// core fully used. Only with a core to spare (pin it with CPUAffinity).
    BusyPoll,
}

/// `[runtime]` as written.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RuntimeFile {
    /// How the sample loop waits for samples (default blocking).
    #[serde(default)]
    pub wait: WaitMode,
    /// Lock all current and future memory (mlockall) so no page fault
    /// stalls the loop; needs CAP_IPC_LOCK or LimitMEMLOCK=infinity.
    #[serde(default)]
    pub lock_memory: bool,
    /// While the monitor runs, hold a PM QoS request that no core takes
    /// longer than this to wake from an idle state, us
    /// (`/dev/cpu_dma_latency`, what `cyclictest` and `tuned`'s
    /// latency-performance profile do; 0 keeps idle cores polling). A core
    /// in a deep idle state takes tens of us to wake, on every hop of the
    /// relevitate path. Needs write access to `/dev/cpu_dma_latency` (root,
    /// or a udev rule for the service's group). None: leave it to the system.
    #[serde(default)]
    pub cpu_dma_latency_us: Option<u32>,
    /// What to do when the shared state (`/dev/shm`, the iceoryx2 root
    /// directory) is open to other users ([`crate::exposure`]).
    #[serde(default)]
    pub unconfined: Unconfined,
}

/// What the monitor does at start when its shared state is not confined
/// to the rig (any local user could feed it samples or break its restart).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Unconfined {
    /// Refuse to start, naming what is open: for a rig whose confinement
    /// is in place (deploy/OPERATIONS.md), where an open shared state means
    /// something is wrong.
    Refuse,
    /// Start, and log a warning naming what is open (the default). A
    /// monitor that refuses to start protects the rotor from nothing: the
    /// drop it exists for is the larger hazard, so where the two disagree
    /// it runs, and says loudly that any local user could feed it.
    #[default]
    Warn,
}

fn default_window() -> u64 {
    1000
}
fn default_status_rate() -> f64 {
    10.0
}

/// `[services]` as written.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServicesFile {
    /// Prefix of all service names (default `touchdown`).
    pub prefix: Option<String>,
    /// The sample service's name (default `<prefix>/samples`).
    pub samples: Option<String>,
    /// The wake event's name (default `<prefix>/wake`).
    pub wake: Option<String>,
    /// The alert service's name (default `<prefix>/alerts`).
    pub alerts: Option<String>,
    /// The relevitate event's name (default `<prefix>/relevitate`).
    pub relevitate: Option<String>,
    /// The status service's name (default `<prefix>/status`).
    pub status: Option<String>,
}

/// One `[[bearing]]` as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BearingFile {
    /// Name (column prefix of captured logs), at most 16 bytes.
    pub name: String,
    /// Index of the bearing's plane in the sample message.
    pub plane: usize,
    /// Radial clearance, m.
    pub clearance_m: f64,
}

/// Setpoints per figure. `vval` is required; `vvala` optional.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SetpointsFile {
    /// Sliding-window Vval, 1/s.
    pub vval: FigureFile,
    /// Running Vvala since arming, 1/s.
    pub vvala: Option<FigureFile>,
}

/// One figure's `[setpoints.<figure>]` as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FigureFile {
    /// Alert (warning) setpoint, 1/s; omitted: no alert level.
    pub alert_per_s: Option<f64>,
    /// Danger setpoint, 1/s: its voted trip raises relevitate.
    pub danger_per_s: f64,
    /// Non-latching alarms clear below setpoint minus this, 1/s.
    #[serde(default)]
    pub hysteresis_per_s: f64,
    /// Consecutive samples above a setpoint before the alarm counts.
    #[serde(default)]
    pub delay_samples: u32,
}

/// When alarms are evaluated (`alarm.arming`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Arming {
    /// Armed from start.
    #[default]
    Always,
    /// Armed when the samples' AMB-on flag goes off (the drop); disarmed when
    /// it comes back on.
    AmbOff,
    /// Armed and disarmed by `touchdown monitor arm` / `disarm`.
    Command,
}

/// What a not-OK channel does to the vote (`alarm.fault_action`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum FaultAction {
    /// A not-OK channel is reported and leaves the vote (default).
    #[default]
    Alarm,
    /// Fail-safe: a not-OK channel (or a lost feed) votes danger.
    Relevitate,
}

/// `[alarm]` as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AlarmFile {
    /// Alarms and the trip hold until `touchdown monitor reset` (default
    /// true); false: they clear with hysteresis.
    #[serde(default = "yes")]
    pub latching: bool,
    /// Bearings that must be in danger for the trip (k of N; default 1:
    /// any one).
    #[serde(default = "one")]
    pub votes: usize,
    /// When alarms are evaluated (default always).
    #[serde(default)]
    pub arming: Arming,
    /// Start inhibited (bypassed): alarms reported, relevitate not raised.
    #[serde(default)]
    pub inhibit: bool,
    /// What a not-OK channel does (default: alarm, leave the vote).
    #[serde(default)]
    pub fault_action: FaultAction,
}

fn yes() -> bool {
    true
}
fn one() -> usize {
    1
}

impl Default for AlarmFile {
    fn default() -> Self {
        AlarmFile {
            latching: true,
            votes: 1,
            arming: Arming::Always,
            inhibit: false,
            fault_action: FaultAction::Alarm,
        }
    }
}

/// Channel and feed supervision. A refused sample (not a rotor position) is
/// a missing slot that the next good sample bridges; the channel goes not
/// OK only on a sustained fault (see [`touchdown_feed::bearing_flags`]).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChannelFile {
    /// A position farther from the bearing centre than this many clearances
    /// is not a rotor position: refused (default 3).
    #[serde(default = "default_range")]
    pub range_clearances: f64,
    /// A position farther from the last accepted one than this many
    /// clearances per sample slot is a spike: refused (default 0.5, i.e.
    /// 1.25 m/s for a 250 um clearance at 10 kHz, some 10 times faster than
    /// a rotor centre moves in whirl; 0 disables).
    #[serde(default = "default_spike")]
    pub spike_clearances_per_sample: f64,
    /// The channel is not OK when more than this fraction of the last
    /// `window_samples` samples were refused (default 0.5).
    #[serde(default = "default_bad_fraction")]
    pub bad_fraction: f64,
    /// ... or when this many samples in a row were refused (default 20; at
    /// most the window: a longer run would empty the window unnoticed, so
    /// it is cut to `window_samples`).
    #[serde(default = "default_bad_run")]
    pub bad_run_samples: u32,
    /// Identical consecutive positions (within `flatline_tolerance_m`) for
    /// this many samples: flat-lined sensor (default 500; 0 disables).
    #[serde(default = "default_flatline")]
    pub flatline_samples: u64,
    /// Tolerance of the flat-line test, m (default 0: bit-identical).
    #[serde(default)]
    pub flatline_tolerance_m: f64,
    /// Good samples in a row, after a sustained fault of refused samples has
    /// ended, before the channel is OK again (default 10).
    #[serde(default = "default_ok_after")]
    pub ok_after_samples: u64,
    /// The feed is not OK when its rate, measured from the acquisition
    /// times over 40 ms of samples, differs from `fs_hz` by more than this
    /// fraction (default 0.01).
    #[serde(default = "default_rate_tolerance")]
    pub rate_tolerance: f64,
    /// No sample for this long: feed lost, ms (default 50).
    #[serde(default = "default_watchdog")]
    pub watchdog_ms: f64,
}

fn default_range() -> f64 {
    touchdown_severity::PLAUSIBLE_RANGE_CLEARANCES
}
fn default_spike() -> f64 {
    0.5
}
fn default_bad_fraction() -> f64 {
    0.5
}
fn default_bad_run() -> u32 {
    20
}
fn default_flatline() -> u64 {
    500
}
fn default_ok_after() -> u64 {
    10
}
fn default_rate_tolerance() -> f64 {
    0.01
}
fn default_watchdog() -> f64 {
    50.0
}

impl Default for ChannelFile {
    fn default() -> Self {
        ChannelFile {
            range_clearances: default_range(),
            spike_clearances_per_sample: default_spike(),
            bad_fraction: default_bad_fraction(),
            bad_run_samples: default_bad_run(),
            flatline_samples: default_flatline(),
            flatline_tolerance_m: 0.0,
            ok_after_samples: default_ok_after(),
            rate_tolerance: default_rate_tolerance(),
            watchdog_ms: default_watchdog(),
        }
    }
}

/// What starts a capture (`capture.on`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum CaptureOn {
    /// Any raised alarm, alert or danger.
    Alert,
    /// A danger-level alarm (default).
    #[default]
    Danger,
    /// Nothing: no captures, no capture thread.
    Never,
}

/// `[capture]` as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaptureFile {
    /// Directory for captured drop logs (relative: to the working directory).
    #[serde(default = "default_capture_dir")]
    pub dir: PathBuf,
    /// What starts a capture (default: a danger-level alarm).
    #[serde(default)]
    pub on: CaptureOn,
    /// Span kept before the trigger, s (default 0.5).
    #[serde(default = "default_pre")]
    pub pre_trigger_s: f64,
    /// Span recorded after the trigger, s (default 1).
    #[serde(default = "default_post")]
    pub post_trigger_s: f64,
    /// File format of the captured logs: `csv` (default) or `parquet`
    /// (units in the column metadata).
    #[serde(default)]
    pub format: CaptureFormat,
}

/// File format of captured drop logs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum CaptureFormat {
    /// CSV text (default).
    #[default]
    Csv,
    /// Parquet, units in the column metadata.
    Parquet,
}

impl CaptureFormat {
    /// The drop-log writer's format.
    pub fn write_format(self) -> touchdown_droplog::WriteFormat {
        match self {
            CaptureFormat::Csv => touchdown_droplog::WriteFormat::Csv,
            CaptureFormat::Parquet => touchdown_droplog::WriteFormat::Parquet,
        }
    }
}

fn default_capture_dir() -> PathBuf {
    PathBuf::from("captures")
}
fn default_pre() -> f64 {
    0.5
}
fn default_post() -> f64 {
    1.0
}

impl Default for CaptureFile {
    fn default() -> Self {
        CaptureFile {
            dir: default_capture_dir(),
            on: CaptureOn::Danger,
            pre_trigger_s: default_pre(),
            post_trigger_s: default_post(),
            format: CaptureFormat::Csv,
        }
    }
}

/// How the event log writes its lines (`log.format`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum LogFormat {
    /// Human-readable lines (default).
    #[default]
    Human,
    /// One JSON object per line.
    Json,
}

/// `[log]` as written.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LogFile {
    /// Line format (default human).
    #[serde(default)]
    pub format: LogFormat,
    /// Event log file (default: standard error).
    pub file: Option<PathBuf>,
}

/// Setpoints of one figure, checked.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FigureSetpoints {
    /// Alert (warning) setpoint, 1/s (`None`: no alert level).
    pub alert_per_s: Option<f64>,
    /// Danger setpoint, 1/s.
    pub danger_per_s: f64,
    /// Non-latching alarms clear below setpoint minus this, 1/s.
    pub hysteresis_per_s: f64,
    /// Consecutive samples above a setpoint before the alarm counts.
    pub delay_samples: u32,
}

/// One monitored backup bearing, checked.
#[derive(Debug, Clone, PartialEq)]
pub struct Bearing {
    /// Name (column prefix of captured logs), at most 16 bytes.
    pub name: String,
    /// Index of its plane in the sample message.
    pub plane: usize,
    /// Radial clearance, m.
    pub clearance_m: f64,
}

/// A checked configuration.
#[derive(Debug, Clone)]
pub struct MonitorConfig {
    /// Sampling rate of the feed, Hz.
    pub fs_hz: f64,
    /// Sliding-window length `n`, segments.
    pub window: u64,
    /// Status publication rate, Hz.
    pub status_rate_hz: f64,
    /// The iceoryx2 service names, resolved.
    pub services: ServiceNames,
    /// The monitored backup bearings.
    pub bearings: Vec<Bearing>,
    /// Setpoints of the sliding-window Vval.
    pub vval: FigureSetpoints,
    /// Setpoints of the running Vvala, if it is monitored.
    pub vvala: Option<FigureSetpoints>,
    /// Alarms and the trip hold until reset.
    pub latching: bool,
    /// Bearings in danger that make the trip (k of N).
    pub votes: usize,
    /// When alarms are evaluated.
    pub arming: Arming,
    /// Start inhibited (bypassed).
    pub inhibit: bool,
    /// What a not-OK channel does to the vote.
    pub fault_action: FaultAction,
    /// `[channel]`.
    pub channel: ChannelFile,
    /// `[capture]`.
    pub capture: CaptureFile,
    /// `[log]`.
    pub log: LogFile,
    /// `[runtime]`.
    pub runtime: RuntimeFile,
    /// Who may command the monitor, and where it listens.
    pub commands: crate::commands::CommandAccess,
    /// `[outputs]`, resolved.
    pub outputs: crate::outputs::Outputs,
}

impl MonitorConfig {
    /// Reads and checks the file at `path`.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|error| ConfigError::Read {
            path: path.to_path_buf(),
            error,
        })?;
        Self::from_toml(&text, path)
    }

    /// Parses and checks `text` (`path` names it in errors).
    pub fn from_toml(text: &str, path: &Path) -> Result<Self, ConfigError> {
        // Where, and the parser's message clipped: never the whole line,
        // which may be megabytes long.
        let at = |e: &toml::de::Error| {
            let message = touchdown_severity::clip(e.message().trim());
            match e.span() {
                Some(span) => {
                    let (line, column) = touchdown_severity::line_column(text, span.start);
                    format!("line {line}, column {column}: {message}")
                }
                None => message,
            }
        };
        let de = toml::Deserializer::parse(text).map_err(|e| ConfigError::Parse {
            path: path.to_path_buf(),
            message: at(&e),
        })?;
        let file: MonitorFile =
            serde_path_to_error::deserialize(de).map_err(|e| ConfigError::Parse {
                path: path.to_path_buf(),
                message: format!(
                    "{}: {}",
                    touchdown_severity::clip(&e.path().to_string()),
                    at(e.inner())
                ),
            })?;
        Self::check(file, path)
    }

    fn check(f: MonitorFile, path: &Path) -> Result<Self, ConfigError> {
        let bad = |message: String| ConfigError::Invalid {
            path: path.to_path_buf(),
            message,
        };
        let pos = |v: f64| v.is_finite() && v > 0.0;
        if !pos(f.fs_hz) {
            return Err(bad(format!("fs_hz = {}: must be > 0 Hz", f.fs_hz)));
        }
        if !(1..=touchdown_severity::MAX_WINDOW).contains(&f.window_samples) {
            return Err(bad(format!(
                "window_samples = {}: must be 1..={}",
                f.window_samples,
                touchdown_severity::MAX_WINDOW
            )));
        }
        if !pos(f.status_rate_hz) || f.status_rate_hz > 1000.0 {
            return Err(bad(format!(
                "status_rate_hz = {}: must be > 0 and <= 1000 Hz",
                f.status_rate_hz
            )));
        }
        if f.bearing.is_empty() || f.bearing.len() > MAX_PLANES {
            return Err(bad(format!(
                "{} [[bearing]] entries: need 1..={MAX_PLANES}",
                f.bearing.len()
            )));
        }
        let mut bearings = vec![];
        for b in &f.bearing {
            if b.name.is_empty()
                || b.name.len() > touchdown_feed::NAME_LEN
                || !b
                    .name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
            {
                return Err(bad(format!(
                    "bearing name {}: 1..=16 characters of A-Z a-z 0-9 - _",
                    touchdown_severity::quote(&b.name)
                )));
            }
            if bearings.iter().any(|o: &Bearing| o.name == b.name) {
                return Err(bad(format!("bearing {:?} appears twice", b.name)));
            }
            if b.plane >= MAX_PLANES {
                return Err(bad(format!(
                    "bearing {:?}: plane = {}: a sample carries planes 0 to {}",
                    b.name,
                    b.plane,
                    MAX_PLANES - 1
                )));
            }
            if !pos(b.clearance_m) {
                return Err(bad(format!(
                    "bearing {:?}: clearance_m = {}: must be > 0 m",
                    b.name, b.clearance_m
                )));
            }
            bearings.push(Bearing {
                name: b.name.clone(),
                plane: b.plane,
                clearance_m: b.clearance_m,
            });
        }
        let figure = |name: &str, s: &FigureFile| -> Result<FigureSetpoints, ConfigError> {
            if !pos(s.danger_per_s) {
                return Err(bad(format!(
                    "setpoints.{name}.danger_per_s = {}: must be > 0 1/s",
                    s.danger_per_s
                )));
            }
            if let Some(a) = s.alert_per_s {
                if !pos(a) || a > s.danger_per_s {
                    return Err(bad(format!(
                        "setpoints.{name}.alert_per_s = {a}: must be > 0 and <= danger_per_s ({})",
                        s.danger_per_s
                    )));
                }
            }
            let lowest = s.alert_per_s.unwrap_or(s.danger_per_s);
            if !(s.hysteresis_per_s.is_finite()
                && s.hysteresis_per_s >= 0.0
                && s.hysteresis_per_s < lowest)
            {
                return Err(bad(format!(
                    "setpoints.{name}.hysteresis_per_s = {}: must be >= 0 and below the lowest setpoint ({lowest})",
                    s.hysteresis_per_s
                )));
            }
            Ok(FigureSetpoints {
                alert_per_s: s.alert_per_s,
                danger_per_s: s.danger_per_s,
                hysteresis_per_s: s.hysteresis_per_s,
                delay_samples: s.delay_samples,
            })
        };
        let vval = figure("vval", &f.setpoints.vval)?;
        let vvala = f
            .setpoints
            .vvala
            .as_ref()
            .map(|s| figure("vvala", s))
            .transpose()?;
        if f.alarm.votes == 0 || f.alarm.votes > bearings.len() {
            return Err(bad(format!(
                "alarm.votes = {}: must be 1..={} (the number of bearings)",
                f.alarm.votes,
                bearings.len()
            )));
        }
        let c = &f.channel;
        if !(c.range_clearances.is_finite() && c.range_clearances >= 1.0) {
            return Err(bad(format!(
                "channel.range_clearances = {}: must be >= 1 (clearances)",
                c.range_clearances
            )));
        }
        if !(c.spike_clearances_per_sample.is_finite() && c.spike_clearances_per_sample >= 0.0) {
            return Err(bad(format!(
                "channel.spike_clearances_per_sample = {}: must be >= 0 (0: off)",
                c.spike_clearances_per_sample
            )));
        }
        if !(c.bad_fraction.is_finite() && c.bad_fraction > 0.0 && c.bad_fraction < 1.0) {
            return Err(bad(format!(
                "channel.bad_fraction = {}: must be > 0 and < 1",
                c.bad_fraction
            )));
        }
        if c.bad_run_samples == 0 {
            return Err(bad(
                "channel.bad_run_samples = 0: must be at least 1".to_string()
            ));
        }
        if !(c.rate_tolerance.is_finite() && c.rate_tolerance > 0.0 && c.rate_tolerance < 0.5) {
            return Err(bad(format!(
                "channel.rate_tolerance = {}: must be > 0 and < 0.5",
                c.rate_tolerance
            )));
        }
        if !(c.flatline_tolerance_m.is_finite() && c.flatline_tolerance_m >= 0.0) {
            return Err(bad(format!(
                "channel.flatline_tolerance_m = {}: must be >= 0 m",
                c.flatline_tolerance_m
            )));
        }
        if !pos(c.watchdog_ms) {
            return Err(bad(format!(
                "channel.watchdog_ms = {}: must be > 0 ms",
                c.watchdog_ms
            )));
        }
        let cap = &f.capture;
        if !(cap.pre_trigger_s.is_finite()
            && cap.pre_trigger_s >= 0.0
            && cap.post_trigger_s.is_finite()
            && cap.post_trigger_s >= 0.0
            && (cap.pre_trigger_s + cap.post_trigger_s) * f.fs_hz <= 1e8)
        {
            return Err(bad(format!(
                "capture.pre_trigger_s = {}, post_trigger_s = {}: must be >= 0 s and together at most 1e8 samples",
                cap.pre_trigger_s, cap.post_trigger_s
            )));
        }
        let s = &f.services;
        let mut services = ServiceNames::with_prefix(
            s.prefix
                .as_deref()
                .unwrap_or(touchdown_feed::DEFAULT_PREFIX),
        );
        for (slot, v) in [
            (&mut services.samples, &s.samples),
            (&mut services.wake, &s.wake),
            (&mut services.alerts, &s.alerts),
            (&mut services.relevitate, &s.relevitate),
            (&mut services.status, &s.status),
        ] {
            if let Some(v) = v {
                *slot = v.clone();
            }
        }
        Ok(MonitorConfig {
            fs_hz: f.fs_hz,
            window: f.window_samples,
            status_rate_hz: f.status_rate_hz,
            services,
            bearings,
            vval,
            vvala,
            latching: f.alarm.latching,
            votes: f.alarm.votes,
            arming: f.alarm.arming,
            inhibit: f.alarm.inhibit,
            fault_action: f.alarm.fault_action,
            channel: f.channel,
            capture: f.capture,
            log: f.log,
            runtime: f.runtime,
            commands: crate::commands::CommandAccess::from_file(
                &f.commands,
                s.prefix
                    .as_deref()
                    .unwrap_or(touchdown_feed::DEFAULT_PREFIX),
            )
            .map_err(bad)?,
            outputs: crate::outputs::Outputs::from_file(&f.outputs).map_err(bad)?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_config_is_valid() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/monitor.toml");
        let c = MonitorConfig::load(&path).unwrap();
        assert_eq!(c.bearings.len(), 2);
        assert_eq!(c.window, 1000);
        assert_eq!(c.services.relevitate, "touchdown/relevitate");
        assert!(c.latching);
    }

    #[test]
    fn errors_name_the_key() {
        let base = "fs_hz = 1000\n[[bearing]]\nname = \"de\"\nplane = 0\nclearance_m = 1e-3\n[setpoints.vval]\ndanger_per_s = 10\n";
        let p = Path::new("m.toml");
        assert!(MonitorConfig::from_toml(base, p).is_ok());
        let e = MonitorConfig::from_toml(&base.replace("danger_per_s", "danger"), p)
            .unwrap_err()
            .to_string();
        assert!(e.contains("danger"), "{e}");
        let e = MonitorConfig::from_toml(&format!("{base}[alarm]\nvotes = 2\n"), p)
            .unwrap_err()
            .to_string();
        assert!(e.contains("alarm.votes"), "{e}");
        let e = MonitorConfig::from_toml(&format!("{base}alert_per_s = 20\n"), p)
            .unwrap_err()
            .to_string();
        assert!(e.contains("alert_per_s"), "{e}");
        // A short window with the default run of refused samples is valid.
        assert!(MonitorConfig::from_toml(&format!("window_samples = 10\n{base}"), p).is_ok());
        let e = MonitorConfig::from_toml(&base.replace("1e-3", "-1"), p)
            .unwrap_err()
            .to_string();
        assert!(e.contains("clearance_m"), "{e}");
    }
}
