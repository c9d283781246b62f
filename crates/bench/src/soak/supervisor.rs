//! The soak's run loop: this process as the supervisor of a monitor and a
//! feed process. It starts them, reads the monitor's alerts and status as a
//! controller and a dashboard would, injects the plan's faults (SIGKILL of
//! the feed or the monitor, SIGSTOP of the feed), restarts what died, resets
//! each trip with `touchdown monitor reset` and samples the monitor's VmRSS;
//! what it saw is kept for the report (slots outside the monitor's sight as
//! outages, the trips with their slots, each feed's sent slots).

use super::account;
use super::feed::{counter, Counters};
use super::plan::{Content, Fault, FaultKind, Plan, TripRule};
use super::report::Verdict;
use super::{SoakOptions, MONITOR_RESTART_MS};
use crate::error::bail;
use crate::{BenchError, Monitor, Result};
use std::collections::BTreeMap;
use std::os::unix::process::CommandExt as _;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;
use touchdown_feed::{alert_kind, monotonic_ns, status_flags, Alert, Ipc, Status};

/// How often the monitor's VmRSS is read, s.
pub(super) const RSS_EVERY_S: f64 = 2.0;
/// VmRSS of `pid`, kB.
pub(super) fn vm_rss_kb(pid: u32) -> Option<u64> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = text.lines().find(|l| l.starts_with("VmRSS:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// Whether `pid` is stopped (state T or t in /proc/PID/stat).
pub(super) fn is_stopped(pid: i32) -> bool {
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

pub(super) fn signal(pid: u32, sig: libc::c_int) {
    // SAFETY: kill(2) on our own, not yet reaped child.
    unsafe {
        libc::kill(pid as i32, sig);
    }
}

/// A monitor's counters at one of its status messages.
#[derive(Debug, Clone, Copy)]
pub(super) struct Seen {
    pub(super) received: u64,
    pub(super) missing: u64,
    pub(super) feed_losses: u64,
    pub(super) trips: u64,
    /// Slot of its last sample.
    pub(super) slot: u64,
}

/// One monitor process.
pub(super) struct Life {
    pub(super) pid: u32,
    pub(super) first: Option<Seen>,
    pub(super) last: Option<Seen>,
}

/// One feed process: it sent slots `first_slot..end`, with seq = slot -
/// offset.
pub(super) struct Epoch {
    pub(super) counters: Counters,
    /// The counter file, removed with the epoch.
    pub(super) path: PathBuf,
    pub(super) first_slot: Option<u64>,
    pub(super) offset: u64,
    pub(super) end: Option<u64>,
    pub(super) sent: u64,
    pub(super) restart_seq: bool,
}

impl Drop for Epoch {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

impl Epoch {
    /// Slots sent so far: `first..end` (end exclusive).
    pub(super) fn range(&self) -> Option<(u64, u64)> {
        let first = self.first_slot?;
        Some((
            first,
            self.end.unwrap_or_else(|| self.counters.get(counter::DONE)),
        ))
    }

    /// The slots sent so far, as [`account::Span`].
    pub(super) fn sent_span(&self) -> Option<account::Span> {
        let (first, end) = self.range()?;
        Some(account::Span {
            first,
            end,
            offset: self.offset,
        })
    }

    /// The slots it may have sent: a running feed's one being sent counts
    /// (the monitor may have it before DONE says so).
    pub(super) fn reach_span(&self) -> Option<account::Span> {
        let s = self.sent_span()?;
        let end = match self.end {
            Some(end) => end,
            None => s.end.max(self.counters.get(counter::IN_FLIGHT)),
        };
        Some(account::Span { end, ..s })
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub(super) enum OutageKind {
    MonitorDown,
    PublisherDown,
    FeedStalled,
    /// Tripped and not yet reset.
    Tripped,
}

/// Slots `from..=to` (to None: still going on).
#[derive(Debug, Clone, Copy)]
pub(super) struct Outage {
    pub(super) kind: OutageKind,
    pub(super) from: u64,
    pub(super) to: Option<u64>,
}

#[derive(Debug, Clone, Copy)]
pub(super) struct TripSeen {
    pub(super) slot: Option<u64>,
    pub(super) seq: u64,
    pub(super) at_s: f64,
    /// The trip's cause as its alert gives it.
    pub(super) bearing: u32,
    pub(super) figure: u32,
    pub(super) fault: u32,
    pub(super) value: f64,
}

impl TripSeen {
    /// What tripped, when it was not a bearing's Vval on a sound feed: a
    /// feed or channel fault the soak injected votes danger (fail-safe, or
    /// whatever the fault action for a wrong time base or a sequence
    /// storm), which protects and is not a missed or spurious trip.
    pub(super) fn protective_cause(&self) -> Option<&'static str> {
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

pub(super) struct Reset {
    /// Send once the monitor has seen this slot.
    pub(super) after_slot: u64,
    pub(super) child: Option<(Child, u64)>,
    pub(super) sent_ns: Option<u64>,
    pub(super) retry_ns: u64,
}

#[derive(Default)]
pub(super) struct FaultCounts {
    pub(super) publisher_kills: u64,
    pub(super) publisher_restarts_seq_continuing: u64,
    pub(super) publisher_restarts_seq_restarting: u64,
    pub(super) publisher_kills_in_doubt: u64,
    pub(super) monitor_kills: u64,
    pub(super) feed_stalls: u64,
    pub(super) feed_stall_ms_total: u64,
    pub(super) skipped_overlapping: u64,
}

pub(super) struct Supervisor<'a> {
    pub(super) opts: &'a SoakOptions,
    /// Set (by a SIGINT handler, say) to end the run early.
    pub(super) interrupted: &'a AtomicBool,
    pub(super) dir: PathBuf,
    pub(super) cfg_path: PathBuf,
    pub(super) plan_path: PathBuf,
    pub(super) plan: Plan,
    pub(super) rule: TripRule,
    pub(super) trips_expected: Vec<Option<u64>>,
    pub(super) faults: Vec<Fault>,
    pub(super) next_fault: usize,
    pub(super) period_ns: f64,
    pub(super) end_ns: u64,
    pub(super) exe: PathBuf,
    pub(super) _node: iceoryx2::node::Node<Ipc>,
    pub(super) _alert_svc: touchdown_feed::PubSub<Alert>,
    pub(super) _status_svc: touchdown_feed::PubSub<Status>,
    pub(super) alerts: iceoryx2::port::subscriber::Subscriber<Ipc, Alert, ()>,
    pub(super) statuses: iceoryx2::port::subscriber::Subscriber<Ipc, Status, ()>,
    pub(super) monitor: Option<Monitor>,
    pub(super) monitor_killed: bool,
    pub(super) monitor_restart_ns: Option<u64>,
    pub(super) monitor_restarts: u64,
    pub(super) monitor_unplanned_exits: u64,
    pub(super) lives: Vec<Life>,
    pub(super) feed: Option<(Child, usize)>,
    pub(super) feed_restart: Option<(u64, bool)>,
    pub(super) feed_unplanned_exits: u64,
    pub(super) stall_until_ns: Option<u64>,
    pub(super) epochs: Vec<Epoch>,
    pub(super) outages: Vec<Outage>,
    pub(super) trips: Vec<TripSeen>,
    pub(super) alert_counts: BTreeMap<&'static str, u64>,
    pub(super) reset: Option<Reset>,
    pub(super) resets_sent: u64,
    pub(super) resets_failed: u64,
    pub(super) rss: Vec<(f64, u32, u64)>,
    pub(super) fault_counts: FaultCounts,
    /// Slots from t0 to the end of the run.
    pub(super) ran_slots: u64,
    /// Killed, and not restarted before the end.
    pub(super) monitor_down_at_end: bool,
    /// Last slot before each feed-lost alert.
    pub(super) feed_lost_slots: Vec<u64>,
    pub(super) watchdog_ms: f64,
    /// A stall is over and the feed is catching up on it.
    pub(super) stall_catching_up: bool,
    /// Statuses whose last sample was the one a feed was sending (stopped
    /// between its send and its DONE counter): placed against DONE they
    /// would have fallen to an older feed's slots.
    pub(super) statuses_on_the_slot_being_sent: u64,
}

impl Supervisor<'_> {
    pub(super) fn slot_at(&self, ns: u64) -> u64 {
        (ns.saturating_sub(self.plan.t0_ns) as f64 / self.period_ns) as u64
    }

    /// The slot a sequence number seen now belongs to: that of the newest
    /// feed that sent it (or is sending it).
    pub(super) fn slot_of(&self, seq: u64) -> Option<u64> {
        let spans: Vec<_> = self.epochs.iter().filter_map(Epoch::reach_span).collect();
        account::slot_of(&spans, seq)
    }

    /// The last slot any monitor reported.
    pub(super) fn seen_slot(&self) -> u64 {
        self.lives
            .iter()
            .filter_map(|l| l.last)
            .map(|s| s.slot)
            .max()
            .unwrap_or(0)
    }

    pub(super) fn monitor_pid(&self) -> Option<u32> {
        self.monitor.as_ref().map(|m| m.child.id())
    }

    pub(super) fn start_monitor(&mut self) -> Result<()> {
        let log = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(self.dir.join("monitor.log"))?;
        let m = Monitor::start(&self.exe, &self.cfg_path, log.into())?;
        self.lives.push(Life {
            pid: m.child.id(),
            first: None,
            last: None,
        });
        self.monitor = Some(m);
        Ok(())
    }

    pub(super) fn start_feed(&mut self, restart_seq: bool) -> Result<()> {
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
    pub(super) fn kill_feed(&mut self) -> bool {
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

    pub(super) fn end_epoch(&mut self, e: usize) {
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
    pub(super) fn feed_late(&self) -> (u64, f64, u64) {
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

    pub(super) fn open(&mut self, kind: OutageKind, from: u64) {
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

    pub(super) fn close(&mut self, kind: OutageKind, to: u64) {
        for o in self.outages.iter_mut() {
            if o.kind == kind && o.to.is_none() {
                o.to = Some(to.max(o.from));
            }
        }
    }

    pub(super) fn run(&mut self, slots: u64, progress: &mut dyn FnMut(&str)) -> Result<()> {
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
                return Err(BenchError::NotStarted {
                    what: "the monitor did not report within 10 s".into(),
                    log: self.dir.join("monitor.log"),
                    log_kept: self.opts.dir.is_some(),
                });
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
                    return Err(BenchError::NotStarted {
                        what: format!("the feed process exited ({st}) before it started"),
                        log: self.dir.join("feed.log"),
                        log_kept: self.opts.dir.is_some(),
                    });
                }
            }
            if monotonic_ns() - started > 10_000_000_000 {
                bail!("the feed process did not start within 10 s");
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        self.plan.t0_ns = self.epochs[0].counters.get(counter::T0);
        self.end_ns = self.plan.t0_ns + (slots as f64 * self.period_ns) as u64;
        let tmp = self.plan_path.with_extension("json.tmp");
        std::fs::write(&tmp, serde_json::to_string(&self.plan)?)?;
        std::fs::rename(&tmp, &self.plan_path)?;
        let mut next_rss = self.plan.t0_ns;
        let progress_ns = (self.opts.progress_every_s * 1e9) as u64;
        let mut next_progress = self.plan.t0_ns + progress_ns;
        loop {
            let now = monotonic_ns();
            if now >= self.end_ns || self.interrupted.load(Ordering::Relaxed) {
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
                progress(&self.progress(now));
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

    pub(super) fn poll_epochs(&mut self) {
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

    pub(super) fn poll_statuses(&mut self) {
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

    pub(super) fn schedule_reset(&mut self, trip_slot: u64) {
        let content = Content::new(&self.plan);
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

    pub(super) fn poll_alerts(&mut self, now: u64) {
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

    pub(super) fn supervise_monitor(&mut self, now: u64) -> Result<()> {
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

    pub(super) fn supervise_feed(&mut self, now: u64) -> Result<()> {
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

    pub(super) fn inject(&mut self, now: u64) {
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

    pub(super) fn drive_reset(&mut self, now: u64) {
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

    pub(super) fn progress(&self, now: u64) -> String {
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
            self.opts.minutes,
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
