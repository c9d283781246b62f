//! The event log: `tracing` events, human-readable or JSON lines, written by
//! their own thread so that the sample loop never waits for a terminal or a
//! disk.

use crate::alarm::{AlarmEvent, NO_BEARING};
use crate::commands::Refusal;
use crate::config::{LogFile, LogFormat, MonitorConfig};
use crate::daemon::LogMsg;
use crossbeam_channel::Receiver;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use touchdown_feed::{alert_kind, bearing_flags, command_kind, figure, level};

/// Installs the global `tracing` subscriber for the monitor: human or JSON
/// lines, to standard error or the configured file. `RUST_LOG` filters
/// (default `info`).
pub fn init_event_log(log: &LogFile) -> std::io::Result<()> {
    use tracing_subscriber::EnvFilter;
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new("info"));
    let builder = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_target(false)
        .with_ansi(false);
    let result = match (&log.file, log.format) {
        (Some(path), format) => {
            let file = std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(path)?;
            let w = std::sync::Mutex::new(file);
            match format {
                LogFormat::Json => builder.json().with_writer(w).try_init(),
                LogFormat::Human => builder.with_writer(w).try_init(),
            }
        }
        (None, LogFormat::Json) => builder.json().with_writer(std::io::stderr).try_init(),
        (None, LogFormat::Human) => builder.with_writer(std::io::stderr).try_init(),
    };
    // Already installed (tests, or a host program): keep that one.
    let _ = result;
    Ok(())
}

fn kind_name(k: u32) -> &'static str {
    alert_kind::name(k)
}

fn emit(cfg: &MonitorConfig, e: &AlarmEvent, seq: u64, t_s: f64, latency_ns: u64) {
    let bearing = match e.bearing {
        NO_BEARING => "-",
        b => cfg
            .bearings
            .get(b as usize)
            .map_or("?", |b| b.name.as_str()),
    };
    let kind = kind_name(e.kind);
    let fig = figure::name(e.figure);
    let lvl = level::name(e.level);
    // To 0.1 us: the clock's resolution is finer, the figure's meaning not.
    let latency_us = (latency_ns as f64 / 100.0).round() / 10.0;
    match e.kind {
        alert_kind::RELEVITATE => tracing::error!(
            kind,
            bearing,
            figure = fig,
            value = e.value,
            setpoint = e.setpoint,
            seq,
            t_s,
            window = e.window,
            fault = e.fault,
            latency_us,
            "RELEVITATE"
        ),
        alert_kind::TRIP_INHIBITED => tracing::warn!(
            kind,
            bearing,
            figure = fig,
            value = e.value,
            setpoint = e.setpoint,
            seq,
            t_s,
            "danger trip while inhibited: relevitate not raised"
        ),
        alert_kind::RAISED => tracing::warn!(
            kind,
            bearing,
            figure = fig,
            level = lvl,
            value = e.value,
            setpoint = e.setpoint,
            seq,
            t_s,
            window = e.window,
            first_out = e.first_out,
            "alarm raised"
        ),
        alert_kind::CLEARED if e.bearing == NO_BEARING => {
            tracing::info!(kind, seq, t_s, "trip cleared")
        }
        alert_kind::CLEARED => tracing::info!(
            kind,
            bearing,
            figure = fig,
            level = lvl,
            seq,
            t_s,
            "alarm cleared"
        ),
        alert_kind::CHANNEL_FAULT => tracing::warn!(
            kind,
            bearing,
            fault = format_args!("{:#x}", e.fault),
            value = e.value,
            seq,
            t_s,
            "{}",
            if e.fault & bearing_flags::FAULT_MASK != 0 {
                "channel not OK"
            } else {
                "channel refusing samples (each bridged by the next good one; still OK and voting)"
            }
        ),
        alert_kind::CHANNEL_OK => tracing::info!(
            kind,
            bearing,
            fault = format_args!("{:#x}", e.fault),
            seq,
            t_s,
            "channel OK"
        ),
        alert_kind::SEQUENCE_RESTART => tracing::warn!(
            kind,
            seq,
            previous_seq = e.setpoint,
            restarts = e.window,
            "sample sequence went back: the source restarted (windows restart)"
        ),
        alert_kind::FEED_LOST => tracing::warn!(
            kind,
            // To 0.1 ms: the watchdog's own resolution, not float noise.
            silent_s = (e.value * 1e4).round() / 1e4,
            last_seq = seq,
            "feed lost: no sample within the watchdog time"
        ),
        alert_kind::FEED_RESTORED => tracing::info!(kind, seq, t_s, "feed restored"),
        alert_kind::TIMEBASE => tracing::error!(
            kind,
            feed_rate_hz = e.value,
            configured_fs_hz = e.setpoint,
            seq,
            "the feed's acquisition times disagree with fs_hz (Vval would be mis-scaled): feed not OK"
        ),
        _ => tracing::info!(kind, seq, "monitor state changed"),
    }
}

/// Lines of one event kind printed per second at most; the rest are
/// counted, and the count is printed when the second is over. Relevitate,
/// inhibited trips and commands are always printed.
pub const LINES_PER_KIND_PER_S: u32 = 20;

/// The event log's rate limit per alert kind: a storm (a feed restarting
/// on every sample) is counted, not printed.
#[derive(Debug)]
pub(crate) struct RateLimit {
    since: Instant,
    printed: [u32; 32],
    suppressed: [u64; 32],
    /// All suppressed lines so far (shown in the status).
    total: Arc<AtomicU64>,
}

impl RateLimit {
    pub(crate) fn new(total: Arc<AtomicU64>) -> Self {
        RateLimit {
            since: Instant::now(),
            printed: [0; 32],
            suppressed: [0; 32],
            total,
        }
    }

    /// Whether a line of `kind` may be printed at `now`.
    pub(crate) fn admit(&mut self, kind: u32, now: Instant) -> bool {
        self.roll(now);
        if matches!(kind, alert_kind::RELEVITATE | alert_kind::TRIP_INHIBITED) {
            return true;
        }
        let k = (kind as usize).min(31);
        if self.printed[k] < LINES_PER_KIND_PER_S {
            self.printed[k] += 1;
            true
        } else {
            self.suppressed[k] += 1;
            self.total.fetch_add(1, Ordering::Relaxed);
            false
        }
    }

    /// Ends the second if it is over: prints what was suppressed in it.
    pub(crate) fn roll(&mut self, now: Instant) {
        if now.duration_since(self.since) < Duration::from_secs(1) {
            return;
        }
        self.since = now;
        for (k, n) in self.suppressed.iter_mut().enumerate() {
            if *n > 0 {
                tracing::warn!(
                    kind = alert_kind::name(k as u32),
                    suppressed = *n,
                    "event-log lines of this kind not printed in the last second (rate limit)"
                );
                *n = 0;
            }
        }
        self.printed = [0; 32];
    }
}

/// The event-log thread: until the sending side closes. It polls its
/// queue (every 10 ms while events come, backing off to 100 ms while none
/// do) instead of blocking on it: a blocked receiver would be woken (a
/// futex call) by the sample loop's send right after a relevitate
/// notification, and would then compete for a core with the controller that
/// is waking up.
pub(crate) fn log_thread(rx: Receiver<LogMsg>, cfg: &MonitorConfig, suppressed: Arc<AtomicU64>) {
    let mut period = crate::poll::PollPeriod::new(
        Duration::from_millis(10),
        Duration::from_millis(100),
        rx.capacity(),
    );
    let mut limit = RateLimit::new(suppressed);
    loop {
        period.sleep();
        let mut n = 0;
        loop {
            match rx.try_recv() {
                Ok(m) => {
                    log_one(cfg, m, &mut limit);
                    n += 1;
                }
                Err(crossbeam_channel::TryRecvError::Empty) => break,
                Err(crossbeam_channel::TryRecvError::Disconnected) => {
                    limit.roll(Instant::now() + Duration::from_secs(1));
                    return;
                }
            }
        }
        limit.roll(Instant::now());
        period.taken(n);
    }
}

fn command_name(kind: u32) -> &'static str {
    match kind {
        command_kind::RESET => "reset",
        command_kind::ARM => "arm",
        command_kind::DISARM => "disarm",
        command_kind::INHIBIT => "inhibit",
        command_kind::UNINHIBIT => "uninhibit",
        _ => "unknown",
    }
}

fn log_one(cfg: &MonitorConfig, m: LogMsg, limit: &mut RateLimit) {
    match m {
        LogMsg::Alarm {
            event,
            seq,
            t_s,
            latency_ns,
        } => {
            if limit.admit(event.kind, Instant::now()) {
                emit(cfg, &event, seq, t_s, latency_ns)
            }
        }
        LogMsg::Command { kind, uid, pid } => {
            tracing::info!(command = command_name(kind), uid, pid, "command applied");
        }
        LogMsg::CommandRefused {
            kind,
            uid,
            gid,
            pid,
            refusal,
            suppressed,
        } => {
            let why = match refusal {
                Refusal::NotAllowed => "sender not in commands.allowed_users/allowed_groups",
                Refusal::Unknown => "unknown command",
                Refusal::QueueFull => "command queue full",
            };
            tracing::warn!(
                command = command_name(kind),
                uid,
                gid,
                pid,
                reason = why,
                not_logged_before = suppressed,
                "command refused"
            );
        }
        LogMsg::ReceiveError => {
            tracing::warn!("receiving a sample failed; retrying at the next wake-up")
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_storm_is_counted_not_printed() {
        let total = Arc::new(AtomicU64::new(0));
        let mut limit = RateLimit::new(total.clone());
        let t0 = Instant::now();
        let printed = (0..1000)
            .filter(|_| limit.admit(alert_kind::CHANNEL_FAULT, t0))
            .count();
        assert_eq!(printed, LINES_PER_KIND_PER_S as usize);
        assert_eq!(total.load(Ordering::Relaxed), 1000 - 20);
        // Other kinds have their own budget; relevitate is never held back.
        assert!(limit.admit(alert_kind::FEED_LOST, t0));
        assert!((0..100).all(|_| limit.admit(alert_kind::RELEVITATE, t0)));
        // The next second prints again.
        assert!(limit.admit(alert_kind::CHANNEL_FAULT, t0 + Duration::from_millis(1100)));
    }
}
