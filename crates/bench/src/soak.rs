//! The soak (`touchdown bench soak`): the monitor as a rig meets it, for
//! minutes.
//!
//! This process is the supervisor. It starts a real `touchdown monitor`
//! (private service prefix, a config in a temporary directory) and a feed
//! process (`touchdown bench soak-feed`) that publishes a levitated
//! baseline at the monitor's sampling rate with a drop every few seconds,
//! and glitch bursts (out-of-range and NaN positions) in it. Every drop's
//! trip sample is known in advance (`plan::expected_trip`: LiveSeverity
//! on the clean samples, as the monitor's logic does). Meanwhile the
//! supervisor SIGKILLs and restarts the feed (its sequence continuing or
//! restarting at 0), SIGKILLs the monitor and restarts it 200 ms later (as
//! systemd's `Restart=always` would), and stalls the feed (SIGSTOP) for
//! longer than the watchdog. It reads the monitor's alerts and status as a
//! controller and a dashboard would, resets each trip with `touchdown
//! monitor reset` once the drop is over, and samples the monitor's VmRSS.
//!
//! A drop is **caught** when a relevitate alert names a sample within
//! [`CAUGHT_WITHIN`] samples of its expected trip; when one came during the
//! drop before that it is **caught early, samples refused in its window**
//! (the Vval, with samples of that bearing refused in the window),
//! **protective** (a feed or channel fault, named by the alert's fault
//! bits) or **tripped early** (neither); **missed** otherwise;
//! one whose decisive window (the window before the expected trip and the
//! 50 samples after it) met a monitor outage, a dead or stalled feed or a
//! monitor still tripped from before is **not scoreable**. Samples are
//! counted per slot (see `plan`): what the feed sent (`feed::Counters`,
//! exact across SIGKILLs) against what each monitor counted between its
//! first and last status.

mod account;
mod config;
mod feed;
mod plan;
mod report;
mod supervisor;

pub use feed::{run_soak_feed, SoakFeedOptions};
pub use plan::FaultChoice;
pub use report::{
    DropVerdict, FaultAt, InjectedFault, MissedDrop, MonitorSpan, RssReport, SoakDrops, SoakFaults,
    SoakReport, SoakResets, SoakSamples, SoakTrips, TripNotOnTime,
};

use crate::error::failed;
use crate::Result;
use plan::{Plan, Rates};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use supervisor::{FaultCounts, Supervisor};
use touchdown_monitor::MonitorConfig;

/// A drop is caught when the monitor trips within this many samples of the
/// expected trip (5 ms at 10 kHz).
pub const CAUGHT_WITHIN: u64 = 50;
/// Delay before a dead monitor is started again (systemd `RestartSec`).
pub const MONITOR_RESTART_MS: u64 = 200;

/// How to run a soak (`touchdown bench soak`).
#[derive(Debug, Clone)]
pub struct SoakOptions {
    /// The touchdown binary (its `monitor`, `monitor reset` and `bench
    /// soak-feed` are started).
    pub bin: PathBuf,
    /// Length of the run, minutes.
    pub minutes: f64,
    /// Seed of the drops, glitches and faults (and of the sensor noise).
    pub seed: u64,
    /// Monitor config to soak (None: configs/monitor.toml as shipped); its
    /// service prefix and capture directory are replaced by private ones.
    pub config: Option<PathBuf>,
    /// Mean time between drop starts, s (each interval 0.5-1.5 times it, at
    /// least the 1 s drop plus 1.5 s).
    pub drop_every_s: f64,
    /// Mean time between glitch bursts, s.
    pub glitch_every_s: f64,
    /// Fraction of drops with a glitch burst on their danger crossing.
    pub glitch_drop_fraction: f64,
    /// Mean time between process faults, s.
    pub fault_every_s: f64,
    /// The process faults to inject, in turns of a random order.
    pub faults: Vec<FaultChoice>,
    /// Time between progress lines, s.
    pub progress_every_s: f64,
    /// An existing directory to keep the run's files in (config, plan,
    /// monitor and feed logs, captures); None: a temporary one, removed at
    /// the end.
    pub dir: Option<PathBuf>,
}

/// Runs a soak: draws the plan, starts the monitor and the feed, supervises
/// them until the run's end or until `interrupted` is set (a SIGINT
/// handler's flag, say), and returns the report. A progress line goes to
/// `progress` every [`SoakOptions::progress_every_s`]. No child process
/// outlives it.
pub fn run_soak(
    opts: &SoakOptions,
    progress: &mut dyn FnMut(&str),
    interrupted: &AtomicBool,
) -> Result<SoakReport> {
    touchdown_feed::quiet_iceoryx2_logs();
    // Removed at the end unless a directory to keep is given.
    let temp;
    let dir = match &opts.dir {
        Some(d) => d.clone(),
        None => {
            temp = tempfile::tempdir()?;
            temp.path().to_path_buf()
        }
    };
    let prefix = format!("touchdown-soak-{}", std::process::id());
    let cfg_path = config::write_config(opts, &dir, &prefix)?;
    let cfg = MonitorConfig::load(&cfg_path)?;
    let rule = config::trip_rule(&cfg)?;
    let node = touchdown_feed::node(&format!("touchdown-soak-{}", std::process::id()), false)?;
    let alert_svc = touchdown_feed::open_alerts(&node, &cfg.services.alerts)?;
    let status_svc = touchdown_feed::open_status(&node, &cfg.services.status)?;
    let alerts = alert_svc
        .subscriber_builder()
        .create()
        .map_err(|e| failed!("alert subscriber: {e:?}"))?;
    let statuses = status_svc
        .subscriber_builder()
        .create()
        .map_err(|e| failed!("status subscriber: {e:?}"))?;
    let slots = (opts.minutes * 60.0 * cfg.fs_hz).round() as u64;
    let base = Plan {
        prefix,
        fs_hz: cfg.fs_hz,
        t0_ns: 0,
        seed: opts.seed,
        bearings: cfg
            .bearings
            .iter()
            .map(|b| plan::Bearing {
                plane: b.plane,
                clearance_m: b.clearance_m,
            })
            .collect(),
        late_ns: (cfg.channel.watchdog_ms * 0.5e6) as u64,
        drop_samples: 0,
        drops: vec![],
        glitches: vec![],
    };
    let rates = Rates {
        faults: opts.faults.clone(),
        drop_every_s: opts.drop_every_s,
        glitch_every_s: opts.glitch_every_s,
        fault_every_s: opts.fault_every_s,
        glitch_drop_fraction: opts.glitch_drop_fraction,
        watchdog_ms: cfg.channel.watchdog_ms,
    };
    let (plan, trips_expected, faults) = plan::draw(base, &rule, &rates, slots)?;
    let mut sup = Supervisor {
        opts,
        interrupted,
        plan_path: dir.join("plan.json"),
        dir,
        cfg_path,
        plan,
        rule,
        trips_expected,
        faults,
        next_fault: 0,
        period_ns: 1e9 / cfg.fs_hz,
        end_ns: 0,
        exe: opts.bin.clone(),
        _node: node,
        _alert_svc: alert_svc,
        _status_svc: status_svc,
        alerts,
        statuses,
        monitor: None,
        monitor_killed: false,
        monitor_restart_ns: None,
        monitor_restarts: 0,
        monitor_unplanned_exits: 0,
        lives: vec![],
        feed: None,
        feed_restart: None,
        feed_unplanned_exits: 0,
        stall_until_ns: None,
        epochs: vec![],
        outages: vec![],
        trips: vec![],
        alert_counts: BTreeMap::new(),
        reset: None,
        resets_sent: 0,
        resets_failed: 0,
        rss: vec![],
        fault_counts: FaultCounts::default(),
        ran_slots: 0,
        monitor_down_at_end: false,
        feed_lost_slots: vec![],
        watchdog_ms: cfg.channel.watchdog_ms,
        stall_catching_up: false,
        statuses_on_the_slot_being_sent: 0,
    };
    let result = sup.run(slots, progress);
    // Whatever happened, no child outlives the soak.
    sup.kill_feed();
    drop(sup.monitor.take());
    result?;
    Ok(sup.report())
}
