//! The soak's verdicts and its report: each drop scored against its
//! expected trip, each trip classed, the samples accounted per monitor
//! process, the faults and the monitor's RSS, as `bench soak --json` prints
//! them (the field names are the JSON keys, in their order).

use super::account;
use super::plan::FaultKind;
use super::supervisor::{Epoch, Outage, OutageKind, Supervisor, TripSeen, RSS_EVERY_S};
use super::CAUGHT_WITHIN;
use serde::Serialize;
use std::collections::BTreeMap;
use std::sync::atomic::Ordering;

/// Everything a soak saw.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct SoakReport {
    /// Length of the run, minutes (shorter than asked when interrupted).
    pub minutes: f64,
    /// Length asked for, minutes.
    pub minutes_asked: f64,
    /// Ended early (Ctrl-C).
    pub interrupted: bool,
    /// Seed of the drops, glitches, faults and sensor noise.
    pub seed: u64,
    /// The monitor's sampling rate, Hz.
    pub fs_hz: f64,
    /// The monitor config soaked (`configs/monitor.toml`: the shipped one).
    pub config: String,
    /// The sliding window, samples.
    pub window_samples: u64,
    /// The danger setpoint, /s.
    pub danger_per_s: f64,
    /// The samples sent, received and lost.
    pub samples: SoakSamples,
    /// The drops and their verdicts.
    pub drops: SoakDrops,
    /// The relevitate trips and their classes.
    pub trips: SoakTrips,
    /// The glitch bursts and process faults injected.
    pub faults: SoakFaults,
    /// Monitors started again after they died.
    pub monitor_restarts: u64,
    /// Monitors that died without being killed.
    pub monitor_unplanned_exits: u64,
    /// A killed monitor not yet restarted when the run ended.
    pub monitor_down_at_end: bool,
    /// Feeds that died without being killed.
    pub feed_unplanned_exits: u64,
    /// Feed processes started after the first.
    pub feed_restarts: usize,
    /// Of them, with the sequence restarting at 0.
    pub feed_restarts_seq_restarting: usize,
    /// The `touchdown monitor reset` commands.
    pub resets: SoakResets,
    /// Alerts read, by kind (`relevitate`, `feed-lost`, ...).
    pub alerts: BTreeMap<String, u64>,
    /// The monitor's VmRSS.
    pub rss: RssReport,
}

/// The samples of a soak, counted per slot.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct SoakSamples {
    /// Sample slots of the run.
    pub slots: u64,
    /// Samples the feeds sent (their counters, exact across SIGKILLs).
    pub sent: u64,
    /// Slots not sent: the publisher was down.
    pub not_sent_publisher_down: u64,
    /// Samples the monitors received (each one's last status).
    pub received_by_monitor: u64,
    /// Samples the monitors counted missing.
    pub monitor_missing: u64,
    /// Feed losses the monitors counted.
    pub monitor_feed_losses: u64,
    /// Feed-lost alerts read.
    pub feed_lost_alerts: usize,
    /// Of them, with no publisher kill or stall within a watchdog time.
    pub feed_lost_alerts_not_injected: usize,
    /// Their last samples' times, s.
    pub feed_lost_not_injected_after_t_s: Vec<f64>,
    /// Episodes of sends later than half the watchdog time the soak did not
    /// inject (the feed process starved of CPU).
    pub feed_late_episodes_not_injected: u64,
    /// The latest of those sends, ms after its due time.
    pub feed_late_max_ms: f64,
    /// Its slot's time, s.
    pub feed_late_max_at_s: f64,
    /// Half the monitor's watchdog time, ms.
    pub feed_late_threshold_ms: f64,
    /// Samples sent between a monitor's first and last status.
    pub sent_while_observed: u64,
    /// Samples the monitors received in those spans.
    pub received_while_observed: u64,
    /// Sent minus received in those spans: lost between feed and monitor.
    pub lost_outside_injected: i64,
    /// Samples sent outside them (a monitor killed, restarting).
    pub sent_not_observed: u64,
    /// Feeds whose sent count is not their span of slots (a bug of the
    /// soak).
    pub feed_count_mismatches: usize,
    /// Each monitor process's span.
    pub by_monitor: Vec<MonitorSpan>,
    /// Statuses whose last sample was the one a feed was sending (stopped
    /// between its send and its counter update).
    pub statuses_on_the_slot_being_sent: u64,
}

/// What one monitor process watched, between its first and last status.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct MonitorSpan {
    /// Its process id.
    pub pid: u32,
    /// Time of its first status's last sample, s.
    pub first_status_t_s: f64,
    /// Time of its last status's last sample, s.
    pub last_status_t_s: f64,
    /// Samples the feeds sent in between.
    pub sent: u64,
    /// Samples it received in between.
    pub received: u64,
    /// Sent minus received.
    pub lost: i64,
}

/// The drops of a soak and their verdicts.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct SoakDrops {
    /// Drops started within the run.
    pub total: usize,
    /// Of them, scoreable (no outage in their decisive window).
    pub scoreable: usize,
    /// Tripped early on the Vval, no sample refused in the window.
    pub tripped_early: usize,
    /// Tripped within [`CAUGHT_WITHIN`] samples of the expected trip.
    pub caught: usize,
    /// Caught early, samples refused in the window.
    pub caught_early_refused: usize,
    /// Tripped early on an injected feed or channel fault.
    pub protective: usize,
    /// Caught on the expected sample itself.
    pub caught_on_the_expected_sample: usize,
    /// Not caught.
    pub missed: usize,
    /// Of them, with a glitch burst in the decisive window.
    pub missed_with_glitch_burst: usize,
    /// Drops not scoreable, by reason.
    pub not_scoreable: BTreeMap<String, usize>,
    /// The missed drops.
    pub missed_trips: Vec<MissedDrop>,
    /// Every drop with its verdict.
    pub list: Vec<DropVerdict>,
}

/// A missed drop.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct MissedDrop {
    /// Its index in the plan.
    pub drop: usize,
    /// The sequence number of the expected trip's sample (None: not sent).
    pub expected_trip_seq: Option<u64>,
    /// Time of the expected trip, s.
    pub expected_trip_t_s: f64,
    /// Trip slot minus expected trip slot (None: no trip).
    pub trip_delay_samples: Option<i64>,
    /// A glitch burst in its decisive window.
    pub glitch_burst: bool,
}

/// One drop and its verdict.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct DropVerdict {
    /// Its index in the plan.
    pub drop: usize,
    /// Time of its first sample, s.
    pub start_t_s: f64,
    /// Time of the expected trip, s (None: never reaches the setpoint).
    pub expected_trip_t_s: Option<f64>,
    /// The sequence number of the expected trip's sample.
    pub expected_trip_seq: Option<u64>,
    /// `caught`, `caught early, samples refused in its window`,
    /// `protective: CAUSE`, `early`, `missed` or why it is not scoreable.
    pub verdict: String,
    /// Trip slot minus expected trip slot (None: no trip).
    pub trip_delay_samples: Option<i64>,
    /// A glitch burst in its decisive window.
    pub glitch_burst: bool,
}

/// The relevitate trips of a soak, by class.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct SoakTrips {
    /// Relevitate alerts read.
    pub total: usize,
    /// Within [`CAUGHT_WITHIN`] samples of a drop's expected trip.
    pub on_time: u64,
    /// Later than that, during the drop or a window after it.
    pub late: u64,
    /// Earlier, samples of the bearing refused in the window.
    pub early_refused: u64,
    /// Earlier, on the Vval with no sample refused.
    pub early: u64,
    /// On an injected feed or channel fault.
    pub protective: u64,
    /// Not on a drop and not protective.
    pub spurious: u64,
    /// The trips not on time, with their causes.
    pub not_on_time: Vec<TripNotOnTime>,
    /// Trips the monitors counted (their last statuses).
    pub monitor_status_trips: u64,
}

/// A trip not on time.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct TripNotOnTime {
    /// `late`, `early_refused`, `early`, `protective` or `spurious`.
    pub class: String,
    /// The sequence number its alert names.
    pub seq: u64,
    /// Its slot (None: in no feed's slots).
    pub slot: Option<u64>,
    /// Its slot's time, s.
    pub t_s: Option<f64>,
    /// When its alert was read, s after slot 0.
    pub seen_at_s: f64,
    /// `vval`, or the feed or channel fault that tripped it.
    pub cause: String,
    /// The bearing its alert names (None: not one bearing).
    pub bearing: Option<u32>,
    /// The figure's value in the alert.
    pub value: f64,
    /// The alert's fault bits, hexadecimal.
    pub fault_bits: String,
    /// Samples of the bearing refused in the window before it.
    pub refused_samples_in_window: bool,
    /// The last fault injected within 2 s before it.
    pub fault_injected_before: Option<InjectedFault>,
}

/// A process fault before a trip.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct InjectedFault {
    /// `publisher-kill, seq restarting`, `publisher-kill, seq continuing`,
    /// `monitor-kill` or `stall`.
    pub kind: String,
    /// When, s.
    pub at_s: f64,
}

/// The faults a soak injected.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct SoakFaults {
    /// Glitch bursts within the run.
    pub glitch_bursts: usize,
    /// Of them, on a drop's danger crossing.
    pub glitch_bursts_during_drops: usize,
    /// Of them, one sample in eight.
    pub glitch_bursts_one_in_8: usize,
    /// Of them, runs of consecutive samples.
    pub glitch_runs: usize,
    /// Samples glitched.
    pub glitched_samples: u64,
    /// Feed SIGKILLs.
    pub publisher_kills: u64,
    /// Of them, restarted with the sequence continuing.
    pub publisher_restarts_seq_continuing: u64,
    /// Of them, restarted with the sequence at 0.
    pub publisher_restarts_seq_restarting: u64,
    /// Feed SIGKILLs not known to fall between two sends.
    pub publisher_kills_not_between_sends: u64,
    /// Monitor SIGKILLs.
    pub monitor_kills: u64,
    /// Feed stalls (SIGSTOP).
    pub feed_stalls: u64,
    /// Their length in all, ms.
    pub feed_stall_ms_total: u64,
    /// Faults skipped: due while an earlier one was not over.
    pub skipped_overlapping: u64,
    /// The faults due, in order.
    pub list: Vec<FaultAt>,
}

/// A fault due.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct FaultAt {
    /// When, s.
    pub at_s: f64,
    /// Its kind, as in [`InjectedFault::kind`].
    pub kind: String,
}

/// The `touchdown monitor reset` commands of a soak.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct SoakResets {
    /// Sent and acknowledged.
    pub sent: u64,
    /// Failed (retried).
    pub failed: u64,
}

/// The monitor's VmRSS over a soak.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct RssReport {
    /// Time between readings, s.
    pub every_s: f64,
    /// Readings.
    pub samples: usize,
    /// Monitor processes read.
    pub processes: usize,
    /// The first reading, kB.
    pub first_kb: Option<u64>,
    /// The largest, kB.
    pub max_kb: Option<u64>,
    /// The last, kB.
    pub last_kb: Option<u64>,
    /// Least-squares slope within each monitor process, kB/min.
    pub slope_kb_per_min: Option<f64>,
    /// The slope leaves out each process's warm-up.
    pub slope_after_warm_up: bool,
    /// The warm-up left out, min.
    pub warm_up_min: f64,
    /// The longest-lived process's span of readings, min.
    pub longest_process_min: f64,
    /// The readings: (s after slot 0, pid, kB).
    pub series: Vec<(f64, u32, u64)>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Verdict {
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
pub(super) struct DropScore {
    pub(super) index: usize,
    pub(super) start: u64,
    pub(super) expected: Option<u64>,
    pub(super) verdict: Verdict,
    /// Trip slot minus expected trip slot.
    pub(super) delay: Option<i64>,
    pub(super) glitched: bool,
}

impl Supervisor<'_> {
    /// Drop `i`, scored with the monitor's view up to slot `upto`; None:
    /// not over yet (with `end`: the run ended first, not scoreable).
    pub(super) fn score(&self, i: usize, upto: u64, end: bool) -> Option<DropScore> {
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
    pub(super) fn early_verdict(&self, t: &TripSeen, early: i64) -> Verdict {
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
    pub(super) fn refused_before(&self, slot: u64, bearing: u32) -> bool {
        let from = slot.saturating_sub(self.rule.window);
        self.plan.glitches.iter().any(|g| {
            g.start <= slot && g.end() > from && (bearing >= 32 || g.bearings & (1 << bearing) != 0)
        })
    }

    /// The last fault injected at or before `slot`, if within 2 s of it.
    pub(super) fn fault_before(&self, slot: u64) -> Option<InjectedFault> {
        let f = self.faults[..self.next_fault]
            .iter()
            .rev()
            .find(|f| f.at_slot <= slot)?;
        let fs = self.plan.fs_hz;
        (slot - f.at_slot <= (2.0 * fs) as u64).then(|| InjectedFault {
            kind: fault_name(&f.kind).to_string(),
            at_s: f.at_slot as f64 / fs,
        })
    }

    pub(super) fn seq_of(&self, slot: u64) -> Option<u64> {
        self.epochs.iter().find_map(|e| {
            let (first, end) = e.range()?;
            (first..end).contains(&slot).then(|| slot - e.offset)
        })
    }
}

impl Supervisor<'_> {
    /// The report of the run so far.
    pub(super) fn report(&self) -> SoakReport {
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
            lives.push(MonitorSpan {
                pid: l.pid,
                first_status_t_s: a.slot as f64 / fs,
                last_status_t_s: b.slot as f64 / fs,
                sent: o.sent,
                received: o.received,
                lost: o.lost(),
            });
        }
        let upto = self.seen_slot() + 1;
        let scores: Vec<DropScore> = (0..self.plan.drops.len())
            .filter(|&i| self.plan.drops[i] < last_slot)
            .filter_map(|i| self.score(i, upto, true))
            .collect();
        let count = |v: Verdict| scores.iter().filter(|s| s.verdict == v).count();
        let not_scoreable: BTreeMap<String, usize> = [
            "monitor down",
            "publisher down",
            "feed stalled",
            "still tripped",
            "run ended",
            "never reaches the setpoint",
        ]
        .into_iter()
        .map(|r| (r.to_string(), count(Verdict::NotScoreable(r))))
        .collect();
        let missed: Vec<_> = scores
            .iter()
            .filter(|s| s.verdict == Verdict::Missed)
            .map(|s| {
                let c = s.expected.unwrap_or(s.start);
                MissedDrop {
                    drop: s.index,
                    expected_trip_seq: self.seq_of(c),
                    expected_trip_t_s: c as f64 / fs,
                    trip_delay_samples: s.delay,
                    glitch_burst: s.glitched,
                }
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
                not_on_time.push(TripNotOnTime {
                    class: class.to_string(),
                    seq: t.seq,
                    slot: t.slot,
                    t_s: t.slot.map(|s| s as f64 / fs),
                    seen_at_s: t.at_s,
                    cause: t.protective_cause().unwrap_or("vval").to_string(),
                    bearing: (t.bearing < 32).then_some(t.bearing),
                    value: t.value,
                    fault_bits: format!("{:#x}", t.fault),
                    refused_samples_in_window: t
                        .slot
                        .is_some_and(|s| self.refused_before(s, t.bearing)),
                    fault_injected_before: t.slot.and_then(|s| self.fault_before(s)),
                });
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
                !self.outages.iter().any(|o: &Outage| {
                    matches!(o.kind, OutageKind::PublisherDown | OutageKind::FeedStalled)
                        && o.from <= s + watchdog_slots
                        && o.to.is_none_or(|t| t + watchdog_slots >= s)
                })
            })
            .map(|&s| s as f64 / fs)
            .collect();
        let drop_list: Vec<_> = scores
            .iter()
            .map(|s| DropVerdict {
                drop: s.index,
                start_t_s: s.start as f64 / fs,
                expected_trip_t_s: s.expected.map(|c| c as f64 / fs),
                expected_trip_seq: s.expected.and_then(|c| self.seq_of(c)),
                verdict: match s.verdict {
                    Verdict::Caught => "caught".to_string(),
                    Verdict::CaughtEarlyRefused => {
                        "caught early, samples refused in its window".to_string()
                    }
                    Verdict::Protective(cause) => format!("protective: {cause}"),
                    Verdict::Early => "early".to_string(),
                    Verdict::Missed => "missed".to_string(),
                    Verdict::NotScoreable(r) => r.to_string(),
                },
                trip_delay_samples: s.delay,
                glitch_burst: s.glitched,
            })
            .collect();
        let f = &self.fault_counts;
        let (late_episodes, late_max_ms, late_max_slot) = self.feed_late();
        SoakReport {
            minutes: last_slot as f64 / fs / 60.0,
            minutes_asked: self.opts.minutes,
            interrupted: self.interrupted.load(Ordering::Relaxed),
            seed: self.plan.seed,
            fs_hz: fs,
            config: self
                .opts
                .config
                .as_ref()
                .map_or("configs/monitor.toml".into(), |p| p.display().to_string()),
            window_samples: self.rule.window,
            danger_per_s: self.rule.danger_per_s,
            samples: SoakSamples {
                slots: last_slot,
                sent,
                not_sent_publisher_down: last_slot.saturating_sub(sent),
                received_by_monitor: received,
                monitor_missing: missing,
                monitor_feed_losses: feed_losses,
                feed_lost_alerts: self.feed_lost_slots.len(),
                feed_lost_alerts_not_injected: unexplained_feed_losses.len(),
                feed_lost_not_injected_after_t_s: unexplained_feed_losses,
                feed_late_episodes_not_injected: late_episodes,
                feed_late_max_ms: late_max_ms,
                feed_late_max_at_s: late_max_slot as f64 / fs,
                feed_late_threshold_ms: self.plan.late_ns as f64 * 1e-6,
                sent_while_observed: observed_sent,
                received_while_observed: observed_received,
                lost_outside_injected: observed_sent as i64 - observed_received as i64,
                sent_not_observed: sent.saturating_sub(observed_sent),
                feed_count_mismatches: epoch_mismatch,
                by_monitor: lives,
                statuses_on_the_slot_being_sent: self.statuses_on_the_slot_being_sent,
            },
            drops: SoakDrops {
                total: scores.len(),
                scoreable: scores
                    .iter()
                    .filter(|s| !matches!(s.verdict, Verdict::NotScoreable(_)))
                    .count(),
                tripped_early: count(Verdict::Early),
                caught: count(Verdict::Caught),
                caught_early_refused: count(Verdict::CaughtEarlyRefused),
                protective: scores
                    .iter()
                    .filter(|s| matches!(s.verdict, Verdict::Protective(_)))
                    .count(),
                caught_on_the_expected_sample: scores
                    .iter()
                    .filter(|s| s.verdict == Verdict::Caught && s.delay == Some(0))
                    .count(),
                missed: count(Verdict::Missed),
                missed_with_glitch_burst: scores
                    .iter()
                    .filter(|s| s.verdict == Verdict::Missed && s.glitched)
                    .count(),
                not_scoreable,
                missed_trips: missed,
                list: drop_list,
            },
            trips: SoakTrips {
                total: self.trips.len(),
                on_time: classes["on_time"],
                late: classes["late"],
                early_refused: classes["early_refused"],
                early: classes["early"],
                protective: classes["protective"],
                spurious: classes["spurious"],
                not_on_time,
                monitor_status_trips: status_trips,
            },
            faults: SoakFaults {
                glitch_bursts: glitches.len(),
                glitch_bursts_during_drops: glitches.iter().filter(|g| g.during_drop).count(),
                glitch_bursts_one_in_8: glitches.iter().filter(|g| g.every > 1).count(),
                glitch_runs: glitches.iter().filter(|g| g.every == 1).count(),
                glitched_samples: glitches.iter().map(|g| g.samples()).sum::<u64>(),
                publisher_kills: f.publisher_kills,
                publisher_restarts_seq_continuing: f.publisher_restarts_seq_continuing,
                publisher_restarts_seq_restarting: f.publisher_restarts_seq_restarting,
                publisher_kills_not_between_sends: f.publisher_kills_in_doubt,
                monitor_kills: f.monitor_kills,
                feed_stalls: f.feed_stalls,
                feed_stall_ms_total: f.feed_stall_ms_total,
                skipped_overlapping: f.skipped_overlapping,
                list: self.faults[..self.next_fault]
                    .iter()
                    .map(|f| FaultAt {
                        at_s: f.at_slot as f64 / fs,
                        kind: fault_name(&f.kind).to_string(),
                    })
                    .collect(),
            },
            monitor_restarts: self.monitor_restarts,
            monitor_unplanned_exits: self.monitor_unplanned_exits,
            monitor_down_at_end: self.monitor_down_at_end,
            feed_unplanned_exits: self.feed_unplanned_exits,
            feed_restarts: self.epochs.len().saturating_sub(1),
            feed_restarts_seq_restarting: self.epochs.iter().filter(|e| e.restart_seq).count(),
            resets: SoakResets {
                sent: self.resets_sent,
                failed: self.resets_failed,
            },
            alerts: self
                .alert_counts
                .iter()
                .map(|(k, v)| (k.to_string(), *v))
                .collect(),
            rss: rss_summary(&self.rss),
        }
    }
}

/// The name of a fault kind in the report.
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
fn rss_summary(rss: &[(f64, u32, u64)]) -> RssReport {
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
    RssReport {
        every_s: RSS_EVERY_S,
        samples: rss.len(),
        processes: by_pid.len(),
        first_kb: rss.first().map(|r| r.2),
        max_kb: rss.iter().map(|r| r.2).max(),
        last_kb: rss.last().map(|r| r.2),
        slope_kb_per_min: if sxx > 0.0 { Some(sxy / sxx) } else { None },
        slope_after_warm_up: excludes_warm_up,
        warm_up_min: RSS_WARM_UP_MIN,
        longest_process_min: longest_min,
        series: rss.to_vec(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The JSON keys of `bench soak --json`, in their order, with one item
    /// in each list (the maps `not_scoreable` and `alerts` empty): those
    /// scripts and the soak's tests read.
    #[test]
    fn the_json_keys_are_those_of_bench_soak_json_in_their_order() {
        let r = SoakReport {
            samples: SoakSamples {
                by_monitor: vec![MonitorSpan::default()],
                ..SoakSamples::default()
            },
            drops: SoakDrops {
                missed_trips: vec![MissedDrop::default()],
                list: vec![DropVerdict::default()],
                ..SoakDrops::default()
            },
            trips: SoakTrips {
                not_on_time: vec![TripNotOnTime {
                    fault_injected_before: Some(InjectedFault::default()),
                    ..TripNotOnTime::default()
                }],
                ..SoakTrips::default()
            },
            faults: SoakFaults {
                list: vec![FaultAt::default()],
                ..SoakFaults::default()
            },
            ..SoakReport::default()
        };
        let json = serde_json::to_string(&r).unwrap();
        let keys: Vec<&str> = json
            .split('"')
            .collect::<Vec<_>>()
            .windows(2)
            .filter(|w| w[1].starts_with(':'))
            .map(|w| w[0])
            .collect();
        let expected = concat!(
            "minutes minutes_asked interrupted seed fs_hz config window_samples danger_per_s ",
            "samples slots sent not_sent_publisher_down received_by_monitor monitor_missing ",
            "monitor_feed_losses feed_lost_alerts feed_lost_alerts_not_injected ",
            "feed_lost_not_injected_after_t_s feed_late_episodes_not_injected ",
            "feed_late_max_ms feed_late_max_at_s feed_late_threshold_ms sent_while_observed ",
            "received_while_observed lost_outside_injected sent_not_observed ",
            "feed_count_mismatches by_monitor pid first_status_t_s last_status_t_s sent ",
            "received lost statuses_on_the_slot_being_sent drops total scoreable ",
            "tripped_early caught caught_early_refused protective ",
            "caught_on_the_expected_sample missed missed_with_glitch_burst not_scoreable ",
            "missed_trips drop expected_trip_seq expected_trip_t_s trip_delay_samples ",
            "glitch_burst list drop start_t_s expected_trip_t_s expected_trip_seq verdict ",
            "trip_delay_samples glitch_burst trips total on_time late early_refused early ",
            "protective spurious not_on_time class seq slot t_s seen_at_s cause bearing value ",
            "fault_bits refused_samples_in_window fault_injected_before kind at_s ",
            "monitor_status_trips faults glitch_bursts glitch_bursts_during_drops ",
            "glitch_bursts_one_in_8 glitch_runs glitched_samples publisher_kills ",
            "publisher_restarts_seq_continuing publisher_restarts_seq_restarting ",
            "publisher_kills_not_between_sends monitor_kills feed_stalls feed_stall_ms_total ",
            "skipped_overlapping list at_s kind monitor_restarts monitor_unplanned_exits ",
            "monitor_down_at_end feed_unplanned_exits feed_restarts ",
            "feed_restarts_seq_restarting resets sent failed alerts rss every_s samples ",
            "processes first_kb max_kb last_kb slope_kb_per_min slope_after_warm_up ",
            "warm_up_min longest_process_min series ",
        );
        assert_eq!(keys.join(" "), expected.trim_end());
    }
}
