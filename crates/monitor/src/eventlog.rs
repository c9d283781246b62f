//! The event log: `tracing` events, human-readable or JSON lines, written by
//! their own thread so that the sample loop never waits for a terminal or a
//! disk.

use crate::alarm::{AlarmEvent, NO_BEARING};
use crate::commands::Refusal;
use crate::config::{LogFile, LogFormat, MonitorConfig};
use crate::daemon::LogMsg;
use crossbeam_channel::Receiver;
use touchdown_feed::{alert_kind, command_kind, figure, level};

/// Installs the global `tracing` subscriber for the monitor: human or JSON
/// lines, to standard error or the configured file. `RUST_LOG` filters
/// (default `info`).
pub fn init(log: &LogFile) -> std::io::Result<()> {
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
    let latency_us = latency_ns as f64 * 1e-3;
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
            "channel not OK"
        ),
        alert_kind::CHANNEL_OK => tracing::info!(kind, bearing, seq, t_s, "channel OK"),
        alert_kind::FEED_LOST => tracing::warn!(
            kind,
            silent_s = e.value,
            last_seq = seq,
            "feed lost: no sample within the watchdog time"
        ),
        alert_kind::FEED_RESTORED => tracing::info!(kind, seq, t_s, "feed restored"),
        alert_kind::TIMEBASE => tracing::error!(
            kind,
            feed_rate_hz = e.value,
            configured_fs_hz = e.setpoint,
            seq,
            "the feed's acquisition times disagree with fs_hz: Vval figures are mis-scaled"
        ),
        _ => tracing::info!(kind, seq, "monitor state changed"),
    }
}

/// The event-log thread: until the sending side closes. It polls its
/// queue (every 10 ms while events come, backing off to 100 ms while none
/// do) instead of blocking on it: a blocked receiver would be woken (a
/// futex call) by the sample loop's send right after a relevitate
/// notification, and would then compete for a core with the controller that
/// is waking up.
pub(crate) fn log_thread(rx: Receiver<LogMsg>, cfg: &MonitorConfig) {
    use std::time::Duration;
    let mut period = crate::poll::PollPeriod::new(
        Duration::from_millis(10),
        Duration::from_millis(100),
        rx.capacity(),
    );
    loop {
        period.sleep();
        let mut n = 0;
        loop {
            match rx.try_recv() {
                Ok(m) => {
                    log_one(cfg, m);
                    n += 1;
                }
                Err(crossbeam_channel::TryRecvError::Empty) => break,
                Err(crossbeam_channel::TryRecvError::Disconnected) => return,
            }
        }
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

fn log_one(cfg: &MonitorConfig, m: LogMsg) {
    match m {
        LogMsg::Alarm {
            event,
            seq,
            t_s,
            latency_ns,
        } => emit(cfg, &event, seq, t_s, latency_ns),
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
