//! `touchdown bench soak`: the monitor as a rig meets it, for minutes.
//!
//! This process is the supervisor. It starts a real `touchdown monitor`
//! (private service prefix, a config in a temporary directory) and a feed
//! process (`touchdown bench soak-feed`) that publishes a levitated
//! baseline at the monitor's sampling rate with a drop every few seconds,
//! and glitch bursts (out-of-range and NaN positions) in it. Every drop's
//! trip sample is known in advance ([`plan::expected_trip`]: LiveSeverity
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
//! counted per slot (see [`plan`]): what the feed sent ([`feed::Counters`],
//! exact across SIGKILLs) against what each monitor counted between its
//! first and last status.

mod account;
pub(crate) mod feed;
mod plan;

pub use feed::FeedArgs;

use crate::Failure;
use anyhow::Context as _;
use clap::Args;
use feed::{counter, Counters};
use plan::{Fault, FaultKind, Plan, Rates, TripRule};
use std::collections::BTreeMap;
use std::os::unix::process::CommandExt as _;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;
use touchdown_bench::Monitor;
use touchdown_feed::{alert_kind, monotonic_ns, status_flags, Alert, Ipc, Status};
use touchdown_monitor::Arming;
use touchdown_monitor::MonitorConfig;

/// A drop is caught when the monitor trips within this many samples of the
/// expected trip (5 ms at 10 kHz).
pub const CAUGHT_WITHIN: u64 = 50;
/// Delay before a dead monitor is started again (systemd `RestartSec`).
pub const MONITOR_RESTART_MS: u64 = 200;
/// How often the monitor's VmRSS is read, s.
const RSS_EVERY_S: f64 = 2.0;

/// The config the soak runs unless `--config` says otherwise.
const SHIPPED_CONFIG: &str = include_str!("../../../configs/monitor.toml");

#[derive(Args, Debug)]
pub struct SoakArgs {
    /// Length of the run, minutes (fractions allowed: 0.2 for a quick run).
    #[arg(long, value_name = "M", default_value_t = 10.0)]
    pub minutes: f64,
    /// Seed of the drops, glitches and faults (and of the sensor noise).
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub seed: u64,
    /// Monitor config to soak (default: configs/monitor.toml as shipped);
    /// its service prefix and capture directory are replaced by private ones.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Mean time between drop starts, s (each interval 0.5-1.5 times it,
    /// at least the 1 s drop plus 1.5 s).
    #[arg(long, value_name = "S", default_value_t = 5.0)]
    pub drop_every_s: f64,
    /// Mean time between glitch bursts, s.
    #[arg(long, value_name = "S", default_value_t = 1.0)]
    pub glitch_every_s: f64,
    /// Fraction of drops with a glitch burst on their danger crossing.
    #[arg(long, value_name = "F", default_value_t = 0.5)]
    pub glitch_drop_fraction: f64,
    /// Mean time between process faults (publisher kill, monitor kill, feed
    /// stall, in turns of a random order), s.
    #[arg(long, value_name = "S", default_value_t = 6.0)]
    pub fault_every_s: f64,
    /// The process faults to inject (comma-separated; `--faults
    /// publisher-kill,stall` keeps the monitor alive for its RSS trend).
    #[arg(
        long,
        value_name = "KINDS",
        value_delimiter = ',',
        default_value = "publisher-kill,monitor-kill,stall"
    )]
    pub faults: Vec<plan::FaultChoice>,
    /// Progress line every this many seconds (on standard error).
    #[arg(long, value_name = "S", default_value_t = 10.0)]
    pub progress_every_s: f64,
    /// Keep the run's files (config, plan, monitor and feed logs, captures)
    /// in this directory instead of a temporary one.
    #[arg(long, value_name = "DIR")]
    pub dir: Option<PathBuf>,
    /// One JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &SoakArgs) -> Result<(), Failure> {
    let bad = |m: String| Failure {
        status: 2,
        error: anyhow::anyhow!(m),
    };
    let positive = |v: f64| v.is_finite() && v > 0.0;
    for (name, v) in [
        ("--minutes", args.minutes),
        ("--drop-every-s", args.drop_every_s),
        ("--glitch-every-s", args.glitch_every_s),
        ("--fault-every-s", args.fault_every_s),
        ("--progress-every-s", args.progress_every_s),
    ] {
        if !positive(v) {
            return Err(bad(format!("{name} {v}: must be a finite number > 0")));
        }
    }
    if !(0.0..=1.0).contains(&args.glitch_drop_fraction) {
        return Err(bad(format!(
            "--glitch-drop-fraction {}: must be 0..=1",
            args.glitch_drop_fraction
        )));
    }
    soak(args).map_err(|e| Failure {
        status: if e.downcast_ref::<touchdown_monitor::ConfigError>().is_some() {
            2
        } else {
            1
        },
        error: e,
    })
}

static INTERRUPTED: AtomicBool = AtomicBool::new(false);

extern "C" fn on_sigint(_: libc::c_int) {
    INTERRUPTED.store(true, Ordering::Relaxed);
}

/// The monitor config with this run's prefix and capture directory.
fn write_config(args: &SoakArgs, dir: &Path, prefix: &str) -> anyhow::Result<PathBuf> {
    let (text, from) = match &args.config {
        Some(p) => (
            std::fs::read_to_string(p)
                .with_context(|| format!("monitor config {}", p.display()))?,
            p.display().to_string(),
        ),
        None => (SHIPPED_CONFIG.to_string(), "configs/monitor.toml".into()),
    };
    let mut table: toml::Table = text
        .parse()
        .with_context(|| format!("monitor config {from}"))?;
    let mut services = toml::Table::new();
    services.insert("prefix".into(), prefix.into());
    table.insert("services".into(), services.into());
    let capture = table
        .entry("capture")
        .or_insert_with(|| toml::Table::new().into());
    if let Some(c) = capture.as_table_mut() {
        c.insert(
            "dir".into(),
            dir.join("captures").display().to_string().into(),
        );
    }
    // Its own command socket beside the config, and (like `bench live`'s
    // monitor) allowed to run where the shared memory is not confined to a
    // rig: the soak runs on development machines too.
    let mut commands = toml::Table::new();
    commands.insert(
        "socket".into(),
        dir.join("monitor.sock").display().to_string().into(),
    );
    table.insert("commands".into(), commands.into());
    let runtime = table
        .entry("runtime")
        .or_insert_with(|| toml::Table::new().into());
    if let Some(r) = runtime.as_table_mut() {
        r.insert("unconfined".into(), "warn".into());
    }
    let path = dir.join("monitor.toml");
    std::fs::write(
        &path,
        format!(
            "# {from}, services, captures and the command socket moved for `touchdown bench soak`\n{}",
            toml::to_string(&table)?
        ),
    )?;
    Ok(path)
}

/// The rule the soak scores, from the monitor's config; refuses configs
/// whose trips it cannot predict.
fn trip_rule(cfg: &MonitorConfig) -> anyhow::Result<TripRule> {
    if cfg.vvala.is_some() {
        anyhow::bail!(
            "the soak predicts sliding-Vval trips only; remove [setpoints.vvala] from the config"
        );
    }
    if cfg.inhibit {
        anyhow::bail!("alarm.inhibit = true: the monitor would never raise relevitate");
    }
    let arm_on_drop = match cfg.arming {
        Arming::Always => false,
        Arming::AmbOff => true,
        Arming::Command => anyhow::bail!(
            "alarm.arming = \"command\": the soak does not arm the monitor; use \"always\" or \"amb-off\""
        ),
    };
    Ok(TripRule {
        window: cfg.window,
        danger_per_s: cfg.vval.danger_per_s,
        delay_samples: cfg.vval.delay_samples,
        votes: cfg.votes,
        arm_on_drop,
    })
}

/// VmRSS of `pid`, kB.
fn vm_rss_kb(pid: u32) -> Option<u64> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = text.lines().find(|l| l.starts_with("VmRSS:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// Whether `pid` is stopped (state T or t in /proc/PID/stat).
fn is_stopped(pid: i32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .ok()
        .and_then(|s| {
            let after = s.rfind(')')?;
            s[after + 1..]
                .split_whitespace()
                .next()
                .map(|st| st == "T" || st == "t")
        })
        .unwrap_or(false)
}

fn signal(pid: u32, sig: libc::c_int) {
    // SAFETY: kill(2) on our own, not yet reaped child.
    unsafe {
        libc::kill(pid as i32, sig);
    }
}

/// A monitor's counters at one of its status messages.
#[derive(Debug, Clone, Copy)]
struct Seen {
    received: u64,
    missing: u64,
    feed_losses: u64,
    trips: u64,
    /// Slot of its last sample.
    slot: u64,
}

/// One monitor process.
struct Life {
    pid: u32,
    first: Option<Seen>,
    last: Option<Seen>,
}

/// One feed process: it sent slots `first_slot..end`, with seq = slot -
/// offset.
struct Epoch {
    counters: Counters,
    /// The counter file, removed with the epoch.
    path: PathBuf,
    first_slot: Option<u64>,
    offset: u64,
    end: Option<u64>,
    sent: u64,
    restart_seq: bool,
}

impl Drop for Epoch {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

impl Epoch {
    /// Slots sent so far: `first..end` (end exclusive).
    fn range(&self) -> Option<(u64, u64)> {
        let first = self.first_slot?;
        Some((
            first,
            self.end.unwrap_or_else(|| self.counters.get(counter::DONE)),
        ))
    }

    /// The slots sent so far, as [`account::Span`].
    fn sent_span(&self) -> Option<account::Span> {
        let (first, end) = self.range()?;
        Some(account::Span {
            first,
            end,
            offset: self.offset,
        })
    }

    /// The slots it may have sent: a running feed's one being sent counts
    /// (the monitor may have it before DONE says so).
    fn reach_span(&self) -> Option<account::Span> {
        let s = self.sent_span()?;
        let end = match self.end {
            Some(end) => end,
            None => s.end.max(self.counters.get(counter::IN_FLIGHT)),
        };
        Some(account::Span { end, ..s })
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum OutageKind {
    MonitorDown,
    PublisherDown,
    FeedStalled,
    /// Tripped and not yet reset.
    Tripped,
}

/// Slots `from..=to` (to None: still going on).
#[derive(Debug, Clone, Copy)]
struct Outage {
    kind: OutageKind,
    from: u64,
    to: Option<u64>,
}

#[derive(Debug, Clone, Copy)]
struct TripSeen {
    slot: Option<u64>,
    seq: u64,
    at_s: f64,
    /// The trip's cause as its alert gives it.
    bearing: u32,
    figure: u32,
    fault: u32,
    value: f64,
}

impl TripSeen {
    /// What tripped, when it was not a bearing's Vval on a sound feed: a
    /// feed or channel fault the soak injected votes danger (fail-safe, or
    /// whatever the fault action for a wrong time base or a sequence
    /// storm), which protects and is not a missed or spurious trip.
    fn protective_cause(&self) -> Option<&'static str> {
        use touchdown_feed::{bearing_flags as bf, figure};
        Some(if self.fault & bf::FAULT_SEQUENCE != 0 {
            "sequence restarting again within 1 s"
        } else if self.fault & bf::FAULT_RATE != 0 {
            "feed rate off"
        } else if self.fault & bf::FAULT_FEED != 0 {
            "feed lost"
        } else if self.fault & bf::FAULT_MASK != 0 {
            "channel not OK"
        } else if self.figure != figure::VVAL {
            figure::name(self.figure)
        } else {
            return None;
        })
    }
}

struct Reset {
    /// Send once the monitor has seen this slot.
    after_slot: u64,
    child: Option<(Child, u64)>,
    sent_ns: Option<u64>,
    retry_ns: u64,
}

#[derive(Default)]
struct FaultCounts {
    publisher_kills: u64,
    publisher_restarts_seq_continuing: u64,
    publisher_restarts_seq_restarting: u64,
    publisher_kills_in_doubt: u64,
    monitor_kills: u64,
    feed_stalls: u64,
    feed_stall_ms_total: u64,
    skipped_overlapping: u64,
}

struct Supervisor<'a> {
    args: &'a SoakArgs,
    dir: PathBuf,
    cfg_path: PathBuf,
    plan_path: PathBuf,
    plan: Plan,
    rule: TripRule,
    trips_expected: Vec<Option<u64>>,
    faults: Vec<Fault>,
    next_fault: usize,
    period_ns: f64,
    end_ns: u64,
    exe: PathBuf,
    _node: iceoryx2::node::Node<Ipc>,
    _alert_svc: touchdown_feed::PubSub<Alert>,
    _status_svc: touchdown_feed::PubSub<Status>,
    alerts: iceoryx2::port::subscriber::Subscriber<Ipc, Alert, ()>,
    statuses: iceoryx2::port::subscriber::Subscriber<Ipc, Status, ()>,
    monitor: Option<Monitor>,
    monitor_killed: bool,
    monitor_restart_ns: Option<u64>,
    monitor_restarts: u64,
    monitor_unplanned_exits: u64,
    lives: Vec<Life>,
    feed: Option<(Child, usize)>,
    feed_restart: Option<(u64, bool)>,
    feed_unplanned_exits: u64,
    stall_until_ns: Option<u64>,
    epochs: Vec<Epoch>,
    outages: Vec<Outage>,
    trips: Vec<TripSeen>,
    alert_counts: BTreeMap<&'static str, u64>,
    reset: Option<Reset>,
    resets_sent: u64,
    resets_failed: u64,
    rss: Vec<(f64, u32, u64)>,
    fault_counts: FaultCounts,
    /// Slots from t0 to the end of the run.
    ran_slots: u64,
    /// Killed, and not restarted before the end.
    monitor_down_at_end: bool,
    /// Last slot before each feed-lost alert.
    feed_lost_slots: Vec<u64>,
    watchdog_ms: f64,
    /// A stall is over and the feed is catching up on it.
    stall_catching_up: bool,
    /// Statuses whose last sample was the one a feed was sending (stopped
    /// between its send and its DONE counter): placed against DONE they
    /// would have fallen to an older feed's slots.
    statuses_on_the_slot_being_sent: u64,
}

fn soak(args: &SoakArgs) -> anyhow::Result<()> {
    touchdown_feed::quiet_iceoryx2_logs();
    // Removed at the end unless --dir names a directory to keep.
    let temp;
    let dir = match &args.dir {
        Some(d) => {
            std::fs::create_dir_all(d).with_context(|| format!("--dir {}", d.display()))?;
            d.clone()
        }
        None => {
            temp = tempfile::tempdir()?;
            temp.path().to_path_buf()
        }
    };
    let prefix = format!("touchdown-soak-{}", std::process::id());
    let cfg_path = write_config(args, &dir, &prefix)?;
    let cfg = MonitorConfig::load(&cfg_path)?;
    let rule = trip_rule(&cfg)?;
    let node = touchdown_feed::node(&format!("touchdown-soak-{}", std::process::id()), false)?;
    let alert_svc = touchdown_feed::open_alerts(&node, &cfg.services.alerts)?;
    let status_svc = touchdown_feed::open_status(&node, &cfg.services.status)?;
    let alerts = alert_svc
        .subscriber_builder()
        .create()
        .map_err(|e| anyhow::anyhow!("alert subscriber: {e:?}"))?;
    let statuses = status_svc
        .subscriber_builder()
        .create()
        .map_err(|e| anyhow::anyhow!("status subscriber: {e:?}"))?;
    let slots = (args.minutes * 60.0 * cfg.fs_hz).round() as u64;
    let base = Plan {
        prefix,
        fs_hz: cfg.fs_hz,
        t0_ns: 0,
        seed: args.seed,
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
        faults: args.faults.clone(),
        drop_every_s: args.drop_every_s,
        glitch_every_s: args.glitch_every_s,
        fault_every_s: args.fault_every_s,
        glitch_drop_fraction: args.glitch_drop_fraction,
        watchdog_ms: cfg.channel.watchdog_ms,
    };
    let (plan, trips_expected, faults) = plan::draw(base, &rule, &rates, slots)?;
    let mut sup = Supervisor {
        args,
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
        exe: std::env::current_exe()?,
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
    // SAFETY: the handler only stores to an atomic (async-signal-safe).
    unsafe {
        libc::signal(libc::SIGINT, on_sigint as *const () as libc::sighandler_t);
    }
    let result = sup.run(slots);
    // Whatever happened, no child outlives the soak.
    sup.kill_feed();
    drop(sup.monitor.take());
    result?;
    let report = sup.report();
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&report)?)?;
    } else {
        out!("{}", table(&report))?;
    }
    Ok(())
}

impl Supervisor<'_> {
    fn slot_at(&self, ns: u64) -> u64 {
        (ns.saturating_sub(self.plan.t0_ns) as f64 / self.period_ns) as u64
    }

    /// The slot a sequence number seen now belongs to: that of the newest
    /// feed that sent it (or is sending it).
    fn slot_of(&self, seq: u64) -> Option<u64> {
        let spans: Vec<_> = self.epochs.iter().filter_map(Epoch::reach_span).collect();
        account::slot_of(&spans, seq)
    }

    /// The last slot any monitor reported.
    fn seen_slot(&self) -> u64 {
        self.lives
            .iter()
            .filter_map(|l| l.last)
            .map(|s| s.slot)
            .max()
            .unwrap_or(0)
    }

    fn monitor_pid(&self) -> Option<u32> {
        self.monitor.as_ref().map(|m| m.child.id())
    }

    fn start_monitor(&mut self) -> anyhow::Result<()> {
        let log = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(self.dir.join("monitor.log"))?;
        let m = Monitor::start(&std::env::current_exe()?, &self.cfg_path, log.into())?;
        self.lives.push(Life {
            pid: m.child.id(),
            first: None,
            last: None,
        });
        self.monitor = Some(m);
        Ok(())
    }

    fn start_feed(&mut self, restart_seq: bool) -> anyhow::Result<()> {
        // On tmpfs: in a shared mapping of a file on a disk file system, a
        // store to a page under writeback may wait for the disk (stable
        // pages), and the feed with it.
        let shm = Path::new("/dev/shm");
        let name = format!(
            "touchdown-soak-{}-feed-{}.counters",
            std::process::id(),
            self.epochs.len()
        );
        let path = if shm.is_dir() {
            shm.join(name)
        } else {
            self.dir.join(name)
        };
        let counters = Counters::open(&path, true)?;
        let log = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(self.dir.join("feed.log"))?;
        let mut cmd = Command::new(&self.exe);
        cmd.args(["bench", "soak-feed", "--plan"])
            .arg(&self.plan_path)
            .arg("--counters")
            .arg(&path);
        if restart_seq {
            cmd.arg("--restart-seq");
        } else {
            // The sequence goes on from the last feed's.
            let offset = self.epochs.last().map_or(0, |e| e.offset);
            cmd.arg("--seq-offset").arg(offset.to_string());
        }
        let child = cmd
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(log)
            .process_group(0)
            .spawn()?;
        self.epochs.push(Epoch {
            counters,
            path,
            first_slot: None,
            offset: 0,
            end: None,
            sent: 0,
            restart_seq,
        });
        self.feed = Some((child, self.epochs.len() - 1));
        Ok(())
    }

    /// SIGKILLs the feed between two sends (stopped first, and let go on
    /// until it is stopped outside a send), so its counters say exactly
    /// which slots it sent. Returns whether that succeeded.
    fn kill_feed(&mut self) -> bool {
        let Some((mut child, e)) = self.feed.take() else {
            return true;
        };
        let pid = child.id();
        if self.stall_until_ns.take().is_some() {
            self.close(OutageKind::FeedStalled, self.slot_at(monotonic_ns()) + 5);
        }
        let c = &self.epochs[e].counters;
        c.set(counter::STALL_INJECTED, 1);
        let mut exact = false;
        for _ in 0..50 {
            signal(pid, libc::SIGSTOP);
            for _ in 0..500 {
                if is_stopped(pid as i32) {
                    break;
                }
                std::thread::sleep(Duration::from_micros(100));
            }
            if c.get(counter::IN_FLIGHT) == c.get(counter::DONE) {
                exact = true;
                break;
            }
            signal(pid, libc::SIGCONT);
            std::thread::sleep(Duration::from_micros(300));
        }
        let _ = child.kill();
        let _ = child.wait();
        self.end_epoch(e);
        exact
    }

    fn end_epoch(&mut self, e: usize) {
        let ep = &mut self.epochs[e];
        if ep.counters.get(counter::READY) == 1 {
            ep.first_slot = Some(ep.counters.get(counter::FIRST_SLOT));
            ep.offset = ep.counters.get(counter::OFFSET);
            ep.end = Some(ep.counters.get(counter::DONE));
            ep.sent = ep.counters.get(counter::SENT);
        }
    }

    /// Episodes of late sends the supervisor did not inject, and the
    /// latest, ms.
    fn feed_late(&self) -> (u64, f64, u64) {
        self.epochs.iter().fold((0, 0.0, 0), |(n, max, at), e| {
            let ms = e.counters.get(counter::LATE_MAX_NS) as f64 * 1e-6;
            (
                n + e.counters.get(counter::LATE_EPISODES),
                f64::max(max, ms),
                if ms > max {
                    e.counters.get(counter::LATE_MAX_SLOT)
                } else {
                    at
                },
            )
        })
    }

    fn open(&mut self, kind: OutageKind, from: u64) {
        if !self
            .outages
            .iter()
            .any(|o| o.kind == kind && o.to.is_none())
        {
            self.outages.push(Outage {
                kind,
                from,
                to: None,
            });
        }
    }

    fn close(&mut self, kind: OutageKind, to: u64) {
        for o in self.outages.iter_mut() {
            if o.kind == kind && o.to.is_none() {
                o.to = Some(to.max(o.from));
            }
        }
    }

    fn run(&mut self, slots: u64) -> anyhow::Result<()> {
        self.start_monitor()?;
        // Its first status: it is up.
        let pid = self.monitor_pid();
        let start = monotonic_ns();
        loop {
            if let Ok(Some(s)) = self.statuses.receive() {
                if Some(s.pid) == pid {
                    break;
                }
            }
            if monotonic_ns() - start > 10_000_000_000 {
                anyhow::bail!(
                    "the monitor did not report within 10 s (its log: {}{})",
                    self.dir.join("monitor.log").display(),
                    if self.args.dir.is_none() {
                        ", removed: run with --dir DIR to keep it"
                    } else {
                        ""
                    }
                );
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        // The first feed starts the clock when it is ready to send; the
        // plan with that clock is what its successors read.
        self.plan.t0_ns = 0;
        std::fs::write(&self.plan_path, serde_json::to_string(&self.plan)?)?;
        self.start_feed(false)?;
        let started = monotonic_ns();
        while self.epochs[0].counters.get(counter::READY) != 1 {
            if let Some((c, _)) = &mut self.feed {
                if let Ok(Some(st)) = c.try_wait() {
                    anyhow::bail!(
                        "the feed process exited ({st}) before it started (its log: {}{})",
                        self.dir.join("feed.log").display(),
                        if self.args.dir.is_none() {
                            ", removed: run with --dir DIR to keep it"
                        } else {
                            ""
                        }
                    );
                }
            }
            if monotonic_ns() - started > 10_000_000_000 {
                anyhow::bail!("the feed process did not start within 10 s");
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        self.plan.t0_ns = self.epochs[0].counters.get(counter::T0);
        self.end_ns = self.plan.t0_ns + (slots as f64 * self.period_ns) as u64;
        let tmp = self.plan_path.with_extension("json.tmp");
        std::fs::write(&tmp, serde_json::to_string(&self.plan)?)?;
        std::fs::rename(&tmp, &self.plan_path)?;
        let mut next_rss = self.plan.t0_ns;
        let progress_ns = (self.args.progress_every_s * 1e9) as u64;
        let mut next_progress = self.plan.t0_ns + progress_ns;
        loop {
            let now = monotonic_ns();
            if now >= self.end_ns || INTERRUPTED.load(Ordering::Relaxed) {
                break;
            }
            self.poll_epochs();
            self.poll_statuses();
            self.poll_alerts(now);
            self.supervise_monitor(now)?;
            self.supervise_feed(now)?;
            self.inject(now);
            self.drive_reset(now);
            if now >= next_rss {
                next_rss += (RSS_EVERY_S * 1e9) as u64;
                if let Some(pid) = self.monitor_pid() {
                    if let Some(kb) = vm_rss_kb(pid) {
                        let t = now.saturating_sub(self.plan.t0_ns) as f64 * 1e-9;
                        self.rss.push((t, pid, kb));
                    }
                }
            }
            if now >= next_progress {
                next_progress += progress_ns;
                noteln!("{}", self.progress(now));
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        // The end: the feed stops between two sends; the monitor gets a
        // moment to take and report its last samples.
        self.ran_slots = self.slot_at(monotonic_ns());
        self.monitor_down_at_end = self.monitor_killed || self.monitor_restart_ns.is_some();
        self.poll_epochs();
        if !self.kill_feed() {
            self.fault_counts.publisher_kills_in_doubt += 1;
        }
        let last = self
            .epochs
            .iter()
            .filter_map(|e| e.range())
            .map(|r| r.1)
            .max();
        let wait_until = monotonic_ns() + 1_000_000_000;
        while monotonic_ns() < wait_until {
            self.poll_statuses();
            self.poll_alerts(monotonic_ns());
            let seen = self.lives.last().and_then(|l| l.last).map(|s| s.slot + 1);
            if self.monitor.is_none() || seen >= last {
                break;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        Ok(())
    }

    fn poll_epochs(&mut self) {
        let Some(e) = self.feed.as_ref().map(|f| f.1) else {
            return;
        };
        let ep = &mut self.epochs[e];
        if ep.first_slot.is_none() && ep.counters.get(counter::READY) == 1 {
            ep.first_slot = Some(ep.counters.get(counter::FIRST_SLOT));
            ep.offset = ep.counters.get(counter::OFFSET);
            let first = ep.first_slot.unwrap_or(0);
            self.close(OutageKind::PublisherDown, first);
        }
    }

    fn poll_statuses(&mut self) {
        while let Ok(Some(st)) = self.statuses.receive() {
            let st: Status = *st;
            if st.received == 0 {
                continue;
            }
            let Some(slot) = self.slot_of(st.last_seq) else {
                continue;
            };
            let sent: Vec<_> = self.epochs.iter().filter_map(Epoch::sent_span).collect();
            if account::slot_of(&sent, st.last_seq) != Some(slot) {
                self.statuses_on_the_slot_being_sent += 1;
            }
            let Some(li) = self.lives.iter().rposition(|l| l.pid == st.pid) else {
                continue;
            };
            let seen = Seen {
                received: st.received,
                missing: st.missing,
                feed_losses: st.feed_losses,
                trips: st.trips,
                slot,
            };
            if self.lives[li].first.is_none() {
                self.lives[li].first = Some(seen);
                self.close(OutageKind::MonitorDown, slot);
            }
            self.lives[li].last = Some(seen);
            let tripped = st.flags & status_flags::TRIPPED != 0;
            let trip_open = self
                .outages
                .iter()
                .find(|o| o.kind == OutageKind::Tripped && o.to.is_none())
                .map(|o| o.from);
            match (tripped, trip_open) {
                // Reset (or cleared): only a status made after the trip's
                // own sample tells.
                (false, Some(from)) if slot >= from => {
                    self.close(OutageKind::Tripped, slot);
                    if self.reset.as_ref().is_some_and(|r| r.child.is_none()) {
                        self.reset = None;
                    }
                }
                // Tripped without its alert (lost or not yet read): reset
                // it all the same.
                (true, None) => {
                    self.open(OutageKind::Tripped, slot);
                    self.schedule_reset(slot);
                }
                _ => {}
            }
        }
    }

    fn schedule_reset(&mut self, trip_slot: u64) {
        let content = plan::Content::new(&self.plan);
        let over = content.drop_at(trip_slot).map_or(trip_slot, |(i, _)| {
            self.plan.drops[i] + self.plan.drop_samples
        });
        let after_slot = over.max(trip_slot) + self.rule.window + 500;
        match &mut self.reset {
            Some(r) => r.after_slot = r.after_slot.max(after_slot),
            None => {
                self.reset = Some(Reset {
                    after_slot,
                    child: None,
                    sent_ns: None,
                    retry_ns: 0,
                })
            }
        }
    }

    fn poll_alerts(&mut self, now: u64) {
        while let Ok(Some(a)) = self.alerts.receive() {
            let a: Alert = *a;
            *self
                .alert_counts
                .entry(alert_kind::name(a.kind))
                .or_default() += 1;
            if a.kind == alert_kind::FEED_LOST {
                let slot = self.slot_of(a.seq).unwrap_or_else(|| self.slot_at(now));
                self.feed_lost_slots.push(slot);
            }
            if a.kind != alert_kind::RELEVITATE {
                continue;
            }
            let slot = self.slot_of(a.seq);
            self.trips.push(TripSeen {
                slot,
                seq: a.seq,
                at_s: now.saturating_sub(self.plan.t0_ns) as f64 * 1e-9,
                bearing: a.bearing,
                figure: a.figure,
                fault: a.fault,
                value: a.value,
            });
            let s = slot.unwrap_or_else(|| self.slot_at(now));
            self.open(OutageKind::Tripped, s);
            self.schedule_reset(s);
        }
    }

    fn supervise_monitor(&mut self, now: u64) -> anyhow::Result<()> {
        if let Some(m) = &mut self.monitor {
            if let Ok(Some(_)) = m.child.try_wait() {
                if !self.monitor_killed {
                    self.monitor_unplanned_exits += 1;
                    self.open(
                        OutageKind::MonitorDown,
                        self.slot_at(now).saturating_sub(20),
                    );
                }
                self.monitor = None;
                self.monitor_killed = false;
                self.monitor_restart_ns = Some(now + MONITOR_RESTART_MS * 1_000_000);
                // A new monitor starts untripped.
                self.close(OutageKind::Tripped, self.slot_at(now));
                if let Some(mut r) = self.reset.take() {
                    if let Some((mut c, _)) = r.child.take() {
                        let _ = c.kill();
                        let _ = c.wait();
                    }
                }
            }
        }
        if self.monitor_restart_ns.is_some_and(|t| now >= t) {
            self.monitor_restart_ns = None;
            self.start_monitor()?;
            self.monitor_restarts += 1;
        }
        Ok(())
    }

    fn supervise_feed(&mut self, now: u64) -> anyhow::Result<()> {
        if let Some((c, e)) = &mut self.feed {
            if let Ok(Some(_)) = c.try_wait() {
                let e = *e;
                self.feed = None;
                self.end_epoch(e);
                self.feed_unplanned_exits += 1;
                let from = self.epochs[e].end.unwrap_or(self.slot_at(now));
                self.open(OutageKind::PublisherDown, from);
                self.feed_restart = Some((now + 200_000_000, false));
            }
        }
        if let Some((t, restart_seq)) = self.feed_restart {
            if now >= t {
                self.feed_restart = None;
                self.start_feed(restart_seq)?;
            }
        }
        if let Some(t) = self.stall_until_ns {
            if now >= t {
                self.stall_until_ns = None;
                if let Some((c, _)) = &self.feed {
                    signal(c.id(), libc::SIGCONT);
                }
                self.close(OutageKind::FeedStalled, self.slot_at(now) + 5);
                self.stall_catching_up = true;
            }
        }
        // The feed has caught up on the stall: lateness is its own again.
        if self.stall_catching_up {
            let slot = self.slot_at(now);
            if let Some((_, e)) = &self.feed {
                let c = &self.epochs[*e].counters;
                if c.get(counter::DONE) + 2 >= slot {
                    c.set(counter::STALL_INJECTED, 0);
                    self.stall_catching_up = false;
                }
            } else {
                self.stall_catching_up = false;
            }
        }
        Ok(())
    }

    fn inject(&mut self, now: u64) {
        let slot = self.slot_at(now);
        while let Some(f) = self.faults.get(self.next_fault).copied() {
            if f.at_slot > slot {
                break;
            }
            self.next_fault += 1;
            let feed_ready = self
                .feed
                .as_ref()
                .is_some_and(|(_, e)| self.epochs[*e].first_slot.is_some())
                && self.stall_until_ns.is_none();
            let fc = &mut self.fault_counts;
            match f.kind {
                FaultKind::PublisherKill {
                    down_ms,
                    restart_seq,
                } if feed_ready => {
                    fc.publisher_kills += 1;
                    if restart_seq {
                        fc.publisher_restarts_seq_restarting += 1;
                    } else {
                        fc.publisher_restarts_seq_continuing += 1;
                    }
                    if !self.kill_feed() {
                        self.fault_counts.publisher_kills_in_doubt += 1;
                    }
                    let from = self.epochs.last().and_then(|e| e.end).unwrap_or(slot);
                    self.open(OutageKind::PublisherDown, from);
                    self.feed_restart = Some((now + down_ms * 1_000_000, restart_seq));
                }
                FaultKind::MonitorKill
                    if self.monitor.is_some() && self.monitor_restart_ns.is_none() =>
                {
                    fc.monitor_kills += 1;
                    if let Some(m) = &mut self.monitor {
                        let _ = m.child.kill();
                    }
                    self.monitor_killed = true;
                    self.open(OutageKind::MonitorDown, slot.saturating_sub(20));
                }
                FaultKind::Stall { ms } if feed_ready => {
                    fc.feed_stalls += 1;
                    fc.feed_stall_ms_total += ms;
                    if let Some((c, e)) = &self.feed {
                        self.epochs[*e].counters.set(counter::STALL_INJECTED, 1);
                        signal(c.id(), libc::SIGSTOP);
                    }
                    self.stall_until_ns = Some(now + ms * 1_000_000);
                    self.open(OutageKind::FeedStalled, slot.saturating_sub(5));
                }
                _ => fc.skipped_overlapping += 1,
            }
        }
    }

    fn drive_reset(&mut self, now: u64) {
        let seen = self.lives.last().and_then(|l| l.last).map_or(0, |s| s.slot);
        let Some(r) = &mut self.reset else {
            return;
        };
        if let Some((c, started)) = &mut r.child {
            let done = match c.try_wait() {
                Ok(Some(st)) => Some(st.success()),
                Ok(None) if now - *started > 10_000_000_000 => {
                    let _ = c.kill();
                    let _ = c.wait();
                    Some(false)
                }
                Ok(None) => None,
                Err(_) => Some(false),
            };
            match done {
                Some(true) => {
                    self.resets_sent += 1;
                    r.sent_ns = Some(now);
                    r.child = None;
                }
                Some(false) => {
                    self.resets_failed += 1;
                    r.retry_ns = now + 500_000_000;
                    r.child = None;
                }
                None => {}
            }
            return;
        }
        // Sent, and still tripped a second later: send it again.
        if r.sent_ns.is_some_and(|t| now - t > 1_000_000_000) {
            r.sent_ns = None;
        }
        if r.sent_ns.is_none() && seen >= r.after_slot && now >= r.retry_ns {
            let spawned = Command::new(&self.exe)
                .args(["monitor", "reset", "--config"])
                .arg(&self.cfg_path)
                .stdin(Stdio::null())
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .process_group(0)
                .spawn();
            match spawned {
                Ok(c) => r.child = Some((c, now)),
                Err(_) => {
                    self.resets_failed += 1;
                    r.retry_ns = now + 500_000_000;
                }
            }
        }
    }

    fn progress(&self, now: u64) -> String {
        let t = now.saturating_sub(self.plan.t0_ns) as f64 / 60e9;
        let sent: u64 = self
            .epochs
            .iter()
            .map(|e| {
                e.end
                    .map_or_else(|| e.counters.get(counter::SENT), |_| e.sent)
            })
            .sum();
        let upto = self.seen_slot();
        let scores: Vec<_> = (0..self.plan.drops.len())
            .filter_map(|i| self.score(i, upto, false))
            .collect();
        let missed = scores
            .iter()
            .filter(|s| s.verdict == Verdict::Missed)
            .count();
        let caught = scores
            .iter()
            .filter(|s| s.verdict == Verdict::Caught)
            .count();
        let f = &self.fault_counts;
        format!(
            "soak: {t:.2}/{:.2} min  sent {sent}  drops {} (caught {caught}, missed {missed})  trips {}  faults: kills {}+{}, stalls {}  RSS {}",
            self.args.minutes,
            scores.len(),
            self.trips.len(),
            f.publisher_kills,
            f.monitor_kills,
            f.feed_stalls,
            self.rss
                .last()
                .map_or("-".into(), |r| format!("{:.1} MB", r.2 as f64 / 1024.0))
        )
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Verdict {
    Caught,
    /// Tripped on the bearing's Vval during the drop, more than
    /// [`CAUGHT_WITHIN`] samples but at most a window before the expected
    /// trip, with samples of that bearing refused (glitched) in the window
    /// before the trip. The prediction runs on the clean samples; the
    /// monitor's window has holes where it refused samples, and its figure
    /// can cross sooner: a refused run is bridged by one segment, counted
    /// whole while its end is in the window (so a bridge at the window's
    /// old edge adds the path before the edge), and a full window with
    /// holes is decided on the larger of its exact sum and its intact
    /// segments' estimate. Both err towards tripping. Caught, counted
    /// apart.
    CaughtEarlyRefused,
    /// Tripped during the drop before the expected trip on a feed or
    /// channel fault (see [`TripSeen::protective_cause`]): it protected.
    Protective(&'static str),
    /// Tripped during the drop, more than [`CAUGHT_WITHIN`] samples before
    /// the expected trip, on the bearing's Vval with no sample of it
    /// refused in its window: not what the clean samples predict; counted
    /// apart, not as missed.
    Early,
    Missed,
    NotScoreable(&'static str),
}

#[derive(Debug, Clone, Copy)]
struct DropScore {
    index: usize,
    start: u64,
    expected: Option<u64>,
    verdict: Verdict,
    /// Trip slot minus expected trip slot.
    delay: Option<i64>,
    glitched: bool,
}

impl Supervisor<'_> {
    /// Drop `i`, scored with the monitor's view up to slot `upto`; None:
    /// not over yet (with `end`: the run ended first, not scoreable).
    fn score(&self, i: usize, upto: u64, end: bool) -> Option<DropScore> {
        let start = self.plan.drops[i];
        let expected = self.trips_expected[i];
        let mut s = DropScore {
            index: i,
            start,
            expected,
            verdict: Verdict::NotScoreable("never reaches the setpoint"),
            delay: None,
            glitched: false,
        };
        let Some(c) = expected else {
            return (upto >= start + self.plan.drop_samples || end).then_some(s);
        };
        let hi = c + CAUGHT_WITHIN;
        if hi >= upto {
            if !end {
                return None;
            }
            s.verdict = Verdict::NotScoreable("run ended");
            return Some(s);
        }
        let lo = if self.rule.arm_on_drop {
            start
        } else {
            c.saturating_sub(self.rule.window + 10)
        };
        let hits = |o: &Outage| o.from <= hi && o.to.is_none_or(|t| t >= lo);
        let mut reasons: Vec<OutageKind> = self
            .outages
            .iter()
            .filter(|o| hits(o) && (o.kind != OutageKind::Tripped || o.from < start))
            .map(|o| o.kind)
            .collect();
        reasons.sort();
        s.glitched = self
            .plan
            .glitches
            .iter()
            .any(|g| g.start <= hi && g.end() > lo);
        let window_end = start + self.plan.drop_samples + self.rule.window;
        let trip = self
            .trips
            .iter()
            .find(|t| t.slot.is_some_and(|t| t >= start && t <= window_end));
        s.delay = trip.and_then(|t| t.slot).map(|t| t as i64 - c as i64);
        s.verdict = match reasons.first() {
            Some(OutageKind::MonitorDown) => Verdict::NotScoreable("monitor down"),
            Some(OutageKind::PublisherDown) => Verdict::NotScoreable("publisher down"),
            Some(OutageKind::FeedStalled) => Verdict::NotScoreable("feed stalled"),
            Some(OutageKind::Tripped) => Verdict::NotScoreable("still tripped"),
            None => match (s.delay, trip) {
                (Some(d), _) if d.unsigned_abs() <= CAUGHT_WITHIN => Verdict::Caught,
                (Some(d), Some(t)) if d < 0 => self.early_verdict(t, d),
                _ => Verdict::Missed,
            },
        };
        Some(s)
    }

    /// The verdict on a trip `early` samples (negative) before a drop's
    /// expected one. Refused samples explain it when samples of the
    /// tripping bearing were refused in the window before the trip and it
    /// came at most a window early (the holes change the window's figure
    /// by its own path, not by more than a window's worth).
    fn early_verdict(&self, t: &TripSeen, early: i64) -> Verdict {
        match t.protective_cause() {
            Some(cause) => Verdict::Protective(cause),
            None if early.unsigned_abs() <= self.rule.window
                && t.slot.is_some_and(|s| self.refused_before(s, t.bearing)) =>
            {
                Verdict::CaughtEarlyRefused
            }
            None => Verdict::Early,
        }
    }

    /// Whether samples of `bearing` were glitched (refused by its channel)
    /// in the window that ends at `slot`.
    fn refused_before(&self, slot: u64, bearing: u32) -> bool {
        let from = slot.saturating_sub(self.rule.window);
        self.plan.glitches.iter().any(|g| {
            g.start <= slot && g.end() > from && (bearing >= 32 || g.bearings & (1 << bearing) != 0)
        })
    }

    /// The last fault injected at or before `slot`, if within 2 s of it.
    fn fault_before(&self, slot: u64) -> Option<serde_json::Value> {
        let f = self.faults[..self.next_fault]
            .iter()
            .rev()
            .find(|f| f.at_slot <= slot)?;
        let fs = self.plan.fs_hz;
        (slot - f.at_slot <= (2.0 * fs) as u64).then(|| {
            serde_json::json!({
                "kind": fault_name(&f.kind),
                "at_s": f.at_slot as f64 / fs,
            })
        })
    }

    fn seq_of(&self, slot: u64) -> Option<u64> {
        self.epochs.iter().find_map(|e| {
            let (first, end) = e.range()?;
            (first..end).contains(&slot).then(|| slot - e.offset)
        })
    }

    fn report(&self) -> serde_json::Value {
        use serde_json::json;
        let fs = self.plan.fs_hz;
        let last_slot = self.ran_slots;
        let sent: u64 = self.epochs.iter().map(|e| e.sent).sum();
        let epoch_mismatch = self
            .epochs
            .iter()
            .filter(|e| e.range().is_some_and(|(a, b)| b - a != e.sent))
            .count();
        let (mut received, mut missing, mut feed_losses, mut status_trips) = (0, 0, 0, 0);
        let (mut observed_sent, mut observed_received) = (0u64, 0u64);
        let sent_spans: Vec<_> = self.epochs.iter().filter_map(Epoch::sent_span).collect();
        let mut lives = vec![];
        for l in &self.lives {
            let (Some(a), Some(b)) = (l.first, l.last) else {
                continue;
            };
            received += b.received;
            missing += b.missing;
            feed_losses += b.feed_losses;
            status_trips += b.trips;
            let watched = account::Watched {
                first_slot: a.slot,
                first_received: a.received,
                last_slot: b.slot,
                last_received: b.received,
            };
            let o = account::observed(&watched, &sent_spans);
            observed_sent += o.sent;
            observed_received += o.received;
            lives.push(json!({
                "pid": l.pid,
                "first_status_t_s": a.slot as f64 / fs,
                "last_status_t_s": b.slot as f64 / fs,
                "sent": o.sent,
                "received": o.received,
                "lost": o.lost(),
            }));
        }
        let upto = self.seen_slot() + 1;
        let scores: Vec<DropScore> = (0..self.plan.drops.len())
            .filter(|&i| self.plan.drops[i] < last_slot)
            .filter_map(|i| self.score(i, upto, true))
            .collect();
        let count = |v: Verdict| scores.iter().filter(|s| s.verdict == v).count();
        let not_scoreable: BTreeMap<&str, usize> = [
            "monitor down",
            "publisher down",
            "feed stalled",
            "still tripped",
            "run ended",
            "never reaches the setpoint",
        ]
        .into_iter()
        .map(|r| (r, count(Verdict::NotScoreable(r))))
        .collect();
        let missed: Vec<_> = scores
            .iter()
            .filter(|s| s.verdict == Verdict::Missed)
            .map(|s| {
                let c = s.expected.unwrap_or(s.start);
                json!({
                    "drop": s.index,
                    "expected_trip_seq": self.seq_of(c),
                    "expected_trip_t_s": c as f64 / fs,
                    "trip_delay_samples": s.delay,
                    "glitch_burst": s.glitched,
                })
            })
            .collect();
        // Trips: on a drop (from its start to a window after its end) or not.
        let on_drop = |slot: u64| {
            self.plan
                .drops
                .iter()
                .zip(&self.trips_expected)
                .find(|(d, _)| {
                    slot >= **d && slot <= **d + self.plan.drop_samples + self.rule.window
                })
        };
        // Each trip's class; those not on time listed with their cause.
        let mut classes: BTreeMap<&str, u64> = [
            "on_time",
            "late",
            "early_refused",
            "early",
            "protective",
            "spurious",
        ]
        .into_iter()
        .map(|c| (c, 0))
        .collect();
        let mut not_on_time = vec![];
        for t in &self.trips {
            let class = match t.slot.and_then(on_drop) {
                Some((_, Some(c))) => {
                    let d = t.slot.unwrap_or(0) as i64 - *c as i64;
                    if d.unsigned_abs() <= CAUGHT_WITHIN {
                        "on_time"
                    } else if d > 0 {
                        "late"
                    } else {
                        match self.early_verdict(t, d) {
                            Verdict::Protective(_) => "protective",
                            Verdict::CaughtEarlyRefused => "early_refused",
                            _ => "early",
                        }
                    }
                }
                _ if t.protective_cause().is_some() => "protective",
                _ => "spurious",
            };
            *classes.entry(class).or_default() += 1;
            if class != "on_time" {
                not_on_time.push(json!({
                    "class": class,
                    "seq": t.seq,
                    "slot": t.slot,
                    "t_s": t.slot.map(|s| s as f64 / fs),
                    "seen_at_s": t.at_s,
                    "cause": t.protective_cause().unwrap_or("vval"),
                    "bearing": (t.bearing < 32).then_some(t.bearing),
                    "value": t.value,
                    "fault_bits": format!("{:#x}", t.fault),
                    "refused_samples_in_window": t.slot.is_some_and(|s| self.refused_before(s, t.bearing)),
                    "fault_injected_before": t.slot.and_then(|s| self.fault_before(s)),
                }));
            }
        }
        let glitches: Vec<_> = self
            .plan
            .glitches
            .iter()
            .filter(|g| g.start < last_slot)
            .collect();
        // Feed losses the faults did not cause: no publisher down or stall
        // began within a watchdog time of the last sample before it.
        let watchdog_slots = 2 * (self.watchdog_ms * fs / 1e3) as u64 + 20;
        let unexplained_feed_losses: Vec<f64> = self
            .feed_lost_slots
            .iter()
            .filter(|&&s| {
                !self.outages.iter().any(|o| {
                    matches!(o.kind, OutageKind::PublisherDown | OutageKind::FeedStalled)
                        && o.from <= s + watchdog_slots
                        && o.to.is_none_or(|t| t + watchdog_slots >= s)
                })
            })
            .map(|&s| s as f64 / fs)
            .collect();
        let drop_list: Vec<_> = scores
            .iter()
            .map(|s| {
                json!({
                    "drop": s.index,
                    "start_t_s": s.start as f64 / fs,
                    "expected_trip_t_s": s.expected.map(|c| c as f64 / fs),
                    "expected_trip_seq": s.expected.and_then(|c| self.seq_of(c)),
                    "verdict": match s.verdict {
                        Verdict::Caught => "caught".to_string(),
                        Verdict::CaughtEarlyRefused => "caught early, samples refused in its window".to_string(),
                        Verdict::Protective(cause) => format!("protective: {cause}"),
                        Verdict::Early => "early".to_string(),
                        Verdict::Missed => "missed".to_string(),
                        Verdict::NotScoreable(r) => r.to_string(),
                    },
                    "trip_delay_samples": s.delay,
                    "glitch_burst": s.glitched,
                })
            })
            .collect();
        let f = &self.fault_counts;
        json!({
            "minutes": last_slot as f64 / fs / 60.0,
            "minutes_asked": self.args.minutes,
            "interrupted": INTERRUPTED.load(Ordering::Relaxed),
            "seed": self.plan.seed,
            "fs_hz": fs,
            "config": self.args.config.as_ref().map_or("configs/monitor.toml".into(), |p| p.display().to_string()),
            "window_samples": self.rule.window,
            "danger_per_s": self.rule.danger_per_s,
            "samples": {
                "slots": last_slot,
                "sent": sent,
                "not_sent_publisher_down": last_slot.saturating_sub(sent),
                "received_by_monitor": received,
                "monitor_missing": missing,
                "monitor_feed_losses": feed_losses,
                "feed_lost_alerts": self.feed_lost_slots.len(),
                "feed_lost_alerts_not_injected": unexplained_feed_losses.len(),
                "feed_lost_not_injected_after_t_s": unexplained_feed_losses,
                "feed_late_episodes_not_injected": self.feed_late().0,
                "feed_late_max_ms": self.feed_late().1,
                "feed_late_max_at_s": self.feed_late().2 as f64 / fs,
                "feed_late_threshold_ms": self.plan.late_ns as f64 * 1e-6,
                "sent_while_observed": observed_sent,
                "received_while_observed": observed_received,
                "lost_outside_injected": observed_sent as i64 - observed_received as i64,
                "sent_not_observed": sent.saturating_sub(observed_sent),
                "feed_count_mismatches": epoch_mismatch,
                "by_monitor": lives,
                "statuses_on_the_slot_being_sent": self.statuses_on_the_slot_being_sent,
            },
            "drops": {
                "total": scores.len(),
                "scoreable": scores.iter().filter(|s| !matches!(s.verdict, Verdict::NotScoreable(_))).count(),
                "tripped_early": count(Verdict::Early),
                "caught": count(Verdict::Caught),
                "caught_early_refused": count(Verdict::CaughtEarlyRefused),
                "protective": scores.iter().filter(|s| matches!(s.verdict, Verdict::Protective(_))).count(),
                "caught_on_the_expected_sample": scores.iter().filter(|s| s.verdict == Verdict::Caught && s.delay == Some(0)).count(),
                "missed": count(Verdict::Missed),
                "missed_with_glitch_burst": scores.iter().filter(|s| s.verdict == Verdict::Missed && s.glitched).count(),
                "not_scoreable": not_scoreable,
                "missed_trips": missed,
                "list": drop_list,
            },
            "trips": {
                "total": self.trips.len(),
                "on_time": classes["on_time"],
                "late": classes["late"],
                "early_refused": classes["early_refused"],
                "early": classes["early"],
                "protective": classes["protective"],
                "spurious": classes["spurious"],
                "not_on_time": not_on_time,
                "monitor_status_trips": status_trips,
            },
            "faults": {
                "glitch_bursts": glitches.len(),
                "glitch_bursts_during_drops": glitches.iter().filter(|g| g.during_drop).count(),
                "glitch_bursts_one_in_8": glitches.iter().filter(|g| g.every > 1).count(),
                "glitch_runs": glitches.iter().filter(|g| g.every == 1).count(),
                "glitched_samples": glitches.iter().map(|g| g.samples()).sum::<u64>(),
                "publisher_kills": f.publisher_kills,
                "publisher_restarts_seq_continuing": f.publisher_restarts_seq_continuing,
                "publisher_restarts_seq_restarting": f.publisher_restarts_seq_restarting,
                "publisher_kills_not_between_sends": f.publisher_kills_in_doubt,
                "monitor_kills": f.monitor_kills,
                "feed_stalls": f.feed_stalls,
                "feed_stall_ms_total": f.feed_stall_ms_total,
                "skipped_overlapping": f.skipped_overlapping,
                "list": self.faults[..self.next_fault].iter().map(|f| json!({
                    "at_s": f.at_slot as f64 / fs,
                    "kind": fault_name(&f.kind),
                })).collect::<Vec<_>>(),
            },
            "monitor_restarts": self.monitor_restarts,
            "monitor_unplanned_exits": self.monitor_unplanned_exits,
            "monitor_down_at_end": self.monitor_down_at_end,
            "feed_unplanned_exits": self.feed_unplanned_exits,
            "feed_restarts": self.epochs.len().saturating_sub(1),
            "feed_restarts_seq_restarting": self.epochs.iter().filter(|e| e.restart_seq).count(),
            "resets": {"sent": self.resets_sent, "failed": self.resets_failed},
            "alerts": self.alert_counts,
            "rss": rss_summary(&self.rss),
        })
    }
}

fn fault_name(k: &FaultKind) -> &'static str {
    match k {
        FaultKind::PublisherKill {
            restart_seq: true, ..
        } => "publisher-kill, seq restarting",
        FaultKind::PublisherKill { .. } => "publisher-kill, seq continuing",
        FaultKind::MonitorKill => "monitor-kill",
        FaultKind::Stall { .. } => "stall",
    }
}

/// A monitor's first half minute (its pages being touched for the first
/// time) is left out of the RSS slope where a process lived long enough.
const RSS_WARM_UP_MIN: f64 = 0.5;

/// First, max and last VmRSS, and the slope: least squares within each
/// monitor process (a restart starts a new line, not a step), after each
/// one's warm-up where at least 3 readings follow it, kB/min.
fn rss_summary(rss: &[(f64, u32, u64)]) -> serde_json::Value {
    let mut by_pid: BTreeMap<u32, Vec<(f64, f64)>> = BTreeMap::new();
    for &(t, pid, kb) in rss {
        by_pid.entry(pid).or_default().push((t / 60.0, kb as f64));
    }
    let warm: Vec<Vec<(f64, f64)>> = by_pid
        .values()
        .map(|p| {
            let t0 = p.first().map_or(0.0, |f| f.0);
            p.iter()
                .copied()
                .filter(|q| q.0 - t0 >= RSS_WARM_UP_MIN)
                .collect::<Vec<_>>()
        })
        .filter(|p| p.len() >= 3)
        .collect();
    let excludes_warm_up = !warm.is_empty();
    let lines: Vec<Vec<(f64, f64)>> = if excludes_warm_up {
        warm
    } else {
        by_pid.values().cloned().collect()
    };
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for pts in &lines {
        let n = pts.len() as f64;
        let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
        let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
        sxy += pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>();
        sxx += pts.iter().map(|p| (p.0 - mx) * (p.0 - mx)).sum::<f64>();
    }
    let longest_min = by_pid
        .values()
        .map(|p| p.last().map_or(0.0, |l| l.0) - p.first().map_or(0.0, |f| f.0))
        .fold(0.0, f64::max);
    serde_json::json!({
        "every_s": RSS_EVERY_S,
        "samples": rss.len(),
        "processes": by_pid.len(),
        "first_kb": rss.first().map(|r| r.2),
        "max_kb": rss.iter().map(|r| r.2).max(),
        "last_kb": rss.last().map(|r| r.2),
        "slope_kb_per_min": if sxx > 0.0 { Some(sxy / sxx) } else { None },
        "slope_after_warm_up": excludes_warm_up,
        "warm_up_min": RSS_WARM_UP_MIN,
        "longest_process_min": longest_min,
        "series": rss.iter().map(|r| serde_json::json!([r.0, r.1, r.2])).collect::<Vec<_>>(),
    })
}

/// The report as a table.
fn table(r: &serde_json::Value) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let (sm, d, t, f, rss) = (
        &r["samples"],
        &r["drops"],
        &r["trips"],
        &r["faults"],
        &r["rss"],
    );
    let mb = |v: &serde_json::Value| {
        v.as_f64()
            .map_or("-".to_string(), |kb| format!("{:.1} MB", kb / 1024.0))
    };
    let _ = writeln!(
        s,
        "soak: {:.2} min at {:.0} Hz, seed {}{}, monitor config {} (window {}, danger {} /s)",
        r["minutes"].as_f64().unwrap_or(0.0),
        r["fs_hz"].as_f64().unwrap_or(f64::NAN),
        r["seed"],
        if r["interrupted"] == true {
            " (interrupted)"
        } else {
            ""
        },
        r["config"].as_str().unwrap_or("?"),
        r["window_samples"],
        r["danger_per_s"],
    );
    let _ = writeln!(
        s,
        "samples      sent {} of {} slots ({} not sent while the publisher was down); received by the monitor {} (missing {}, feed losses {}, of which {} not injected)",
        sm["sent"], sm["slots"], sm["not_sent_publisher_down"], sm["received_by_monitor"], sm["monitor_missing"], sm["monitor_feed_losses"], sm["feed_lost_alerts_not_injected"]
    );
    let _ = writeln!(
        s,
        "             the feed itself late by more than {} ms (not injected): {} times, at most {:.1} ms",
        sm["feed_late_threshold_ms"], sm["feed_late_episodes_not_injected"], sm["feed_late_max_ms"].as_f64().unwrap_or(0.0)
    );
    let _ = writeln!(
        s,
        "             lost outside the injected losses: {} (of {} sent between a monitor's first and last status; {} sent outside them: monitor killed, restarting)",
        sm["lost_outside_injected"], sm["sent_while_observed"], sm["sent_not_observed"]
    );
    let ns = &d["not_scoreable"];
    let reasons: Vec<String> = ns
        .as_object()
        .map(|o| {
            o.iter()
                .filter(|(_, v)| v.as_u64().unwrap_or(0) > 0)
                .map(|(k, v)| format!("{k} {v}"))
                .collect()
        })
        .unwrap_or_default();
    let _ = writeln!(
        s,
        "drops        {}: {} scoreable, caught {} ({} on the expected sample), caught early, samples refused in its window {}, protective {}, tripped early {}, MISSED {} ({} with a glitch burst); not scoreable {}",
        d["total"],
        d["scoreable"],
        d["caught"],
        d["caught_on_the_expected_sample"],
        d["caught_early_refused"],
        d["protective"],
        d["tripped_early"],
        d["missed"],
        d["missed_with_glitch_burst"],
        if reasons.is_empty() {
            "0".to_string()
        } else {
            reasons.join(", ")
        }
    );
    for m in d["missed_trips"].as_array().into_iter().flatten() {
        let fs = r["fs_hz"].as_f64().unwrap_or(f64::NAN);
        let delay = m["trip_delay_samples"]
            .as_i64()
            .map_or("no trip".to_string(), |n| {
                format!("tripped {n} samples ({:.1} ms) off", n as f64 * 1e3 / fs)
            });
        let _ = writeln!(
            s,
            "  missed     drop {} at {:.3} s: expected trip seq {}, {delay}{}",
            m["drop"],
            m["expected_trip_t_s"].as_f64().unwrap_or(0.0),
            m["expected_trip_seq"],
            if m["glitch_burst"] == true {
                "; glitch burst in its window"
            } else {
                ""
            }
        );
    }
    // The scoreable drops not caught on time, with why.
    for x in d["list"].as_array().into_iter().flatten() {
        let v = x["verdict"].as_str().unwrap_or("?");
        if !(v == "early" || v.starts_with("protective") || v.starts_with("caught early")) {
            continue;
        }
        let fs = r["fs_hz"].as_f64().unwrap_or(f64::NAN);
        let n = x["trip_delay_samples"].as_i64().unwrap_or(0);
        let _ = writeln!(
            s,
            "  early      drop {} at {:.3} s: expected trip {:.4} s, tripped {} samples ({:.1} ms) before it: {v}",
            x["drop"],
            x["start_t_s"].as_f64().unwrap_or(0.0),
            x["expected_trip_t_s"].as_f64().unwrap_or(0.0),
            -n,
            -n as f64 * 1e3 / fs,
        );
    }
    let _ = writeln!(
        s,
        "trips        {}: on time {}, late {}, early with samples refused in the window {}, protective {}, early {}, spurious {}; the monitors' own count {}",
        t["total"], t["on_time"], t["late"], t["early_refused"], t["protective"], t["early"], t["spurious"], t["monitor_status_trips"]
    );
    for x in t["not_on_time"].as_array().into_iter().flatten() {
        if x["class"] == "on_time" || x["class"] == "late" {
            continue;
        }
        let fault = x["fault_injected_before"]
            .as_object()
            .map_or(String::new(), |f| {
                format!(
                    "; {} injected at {:.3} s",
                    f["kind"].as_str().unwrap_or("?"),
                    f["at_s"].as_f64().unwrap_or(0.0)
                )
            });
        let _ = writeln!(
            s,
            "  {:<10} at {}: {}{}{}",
            x["class"].as_str().unwrap_or("?").replace('_', " "),
            x["t_s"]
                .as_f64()
                .map_or("?".to_string(), |t| format!("{t:.4} s")),
            x["cause"].as_str().unwrap_or("?"),
            if x["refused_samples_in_window"] == true {
                "; samples refused in its window"
            } else {
                ""
            },
            fault
        );
    }
    let _ = writeln!(
        s,
        "faults       glitch bursts {} ({} one-in-8, {} runs; {} on drops; {} samples), publisher kills {} (seq continuing {}, restarting {}), monitor kills {}, feed stalls {} ({} ms in all); {} skipped (overlapping)",
        f["glitch_bursts"], f["glitch_bursts_one_in_8"], f["glitch_runs"], f["glitch_bursts_during_drops"], f["glitched_samples"],
        f["publisher_kills"], f["publisher_restarts_seq_continuing"], f["publisher_restarts_seq_restarting"],
        f["monitor_kills"], f["feed_stalls"], f["feed_stall_ms_total"], f["skipped_overlapping"]
    );
    let _ = writeln!(
        s,
        "processes    monitor restarts {} (unplanned exits {}), feed restarts {} (unplanned exits {}); resets sent {}, failed {}",
        r["monitor_restarts"], r["monitor_unplanned_exits"], r["feed_restarts"], r["feed_unplanned_exits"], r["resets"]["sent"], r["resets"]["failed"]
    );
    let _ = writeln!(
        s,
        "monitor RSS  first {}, max {}, last {}, slope {} within processes{} ({} readings every {} s, {} processes, longest {:.2} min)",
        mb(&rss["first_kb"]),
        mb(&rss["max_kb"]),
        mb(&rss["last_kb"]),
        rss["slope_kb_per_min"]
            .as_f64()
            .map_or("-".to_string(), |k| format!("{:+.3} MB/min", k / 1024.0)),
        if rss["slope_after_warm_up"] == true {
            format!(", after each one's first {} min", rss["warm_up_min"])
        } else {
            ", warm-up included".to_string()
        },
        rss["samples"],
        rss["every_s"],
        rss["processes"],
        rss["longest_process_min"].as_f64().unwrap_or(0.0),
    );
    // Over time: the last reading of each minute.
    let mut by_minute: BTreeMap<u64, f64> = BTreeMap::new();
    for p in rss["series"].as_array().into_iter().flatten() {
        if let (Some(t), Some(kb)) = (p[0].as_f64(), p[2].as_f64()) {
            by_minute.insert((t / 60.0) as u64, kb);
        }
    }
    if by_minute.len() > 1 {
        let row: Vec<String> = by_minute
            .iter()
            .map(|(m, kb)| format!("{}: {:.1}", m + 1, kb / 1024.0))
            .collect();
        let _ = writeln!(s, "             MB at the end of minute {}", row.join(", "));
    }
    s
}
