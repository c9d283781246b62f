//! `touchdown bench soak` and its feed process `bench soak-feed`: the
//! arguments and the printing; the soak engine is crates/bench
//! (touchdown-bench, [`touchdown_bench::run_soak`]).

use crate::Failure;
use anyhow::Context as _;
use clap::Args;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use touchdown_bench::{BenchError, FaultChoice, SoakFeedOptions, SoakOptions, SoakReport};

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
    pub faults: Vec<FaultArg>,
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

#[derive(Args, Debug)]
pub struct FeedArgs {
    /// The plan (JSON, written by `touchdown bench soak`).
    #[arg(long, value_name = "FILE")]
    pub plan: PathBuf,
    /// The shared counter file.
    #[arg(long, value_name = "FILE")]
    pub counters: PathBuf,
    /// Start the sequence at 0 (a restarted source).
    #[arg(long, conflicts_with = "seq_offset")]
    pub restart_seq: bool,
    /// Otherwise seq = slot - this (the offset of the feed before: the
    /// sequence goes on counting slots across the restart).
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub seq_offset: u64,
}

/// A kind of process fault, as `--faults` names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FaultArg {
    PublisherKill,
    MonitorKill,
    Stall,
}

impl From<FaultArg> for FaultChoice {
    fn from(f: FaultArg) -> Self {
        match f {
            FaultArg::PublisherKill => FaultChoice::PublisherKill,
            FaultArg::MonitorKill => FaultChoice::MonitorKill,
            FaultArg::Stall => FaultChoice::Stall,
        }
    }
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
        status: if e
            .downcast_ref::<BenchError>()
            .is_some_and(|e| matches!(e, BenchError::MonitorConfig(_)))
        {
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

fn soak(args: &SoakArgs) -> anyhow::Result<()> {
    if let Some(d) = &args.dir {
        std::fs::create_dir_all(d).with_context(|| format!("--dir {}", d.display()))?;
    }
    let opts = SoakOptions {
        bin: std::env::current_exe()?,
        minutes: args.minutes,
        seed: args.seed,
        config: args.config.clone(),
        drop_every_s: args.drop_every_s,
        glitch_every_s: args.glitch_every_s,
        glitch_drop_fraction: args.glitch_drop_fraction,
        fault_every_s: args.fault_every_s,
        faults: args.faults.iter().map(|&f| f.into()).collect(),
        progress_every_s: args.progress_every_s,
        dir: args.dir.clone(),
    };
    // SAFETY: the handler only stores to an atomic (async-signal-safe).
    unsafe {
        libc::signal(libc::SIGINT, on_sigint as *const () as libc::sighandler_t);
    }
    let mut progress = |m: &str| noteln!("{m}");
    let report = touchdown_bench::run_soak(&opts, &mut progress, &INTERRUPTED)?;
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&report)?)?;
    } else {
        out!("{}", table(&report))?;
    }
    Ok(())
}

/// The feed process (`bench soak-feed`): runs until killed.
pub fn feed(args: &FeedArgs) -> anyhow::Result<()> {
    let opts = SoakFeedOptions {
        plan: args.plan.clone(),
        counters: args.counters.clone(),
        restart_seq: args.restart_seq,
        seq_offset: args.seq_offset,
    };
    let mut note = |m: &str| noteln!("{m}");
    Ok(touchdown_bench::run_soak_feed(&opts, &mut note)?)
}

/// A float as the JSON report writes it (shortest round trip, with a
/// `.0` on whole numbers; `null` when not finite), so that the table and
/// `--json` show a setting alike.
fn json_float(v: f64) -> String {
    serde_json::Number::from_f64(v).map_or("null".to_string(), |n| n.to_string())
}

/// An optional count as the JSON report writes it (`null`: none).
fn json_opt<T: std::fmt::Display>(v: Option<T>) -> String {
    v.map_or("null".to_string(), |v| v.to_string())
}

/// The report as a table.
fn table(r: &SoakReport) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let (sm, d, t, f, rss) = (&r.samples, &r.drops, &r.trips, &r.faults, &r.rss);
    let mb = |kb: Option<u64>| {
        kb.map_or("-".to_string(), |kb| {
            format!("{:.1} MB", kb as f64 / 1024.0)
        })
    };
    let fs = r.fs_hz;
    let _ = writeln!(
        s,
        "soak: {:.2} min at {:.0} Hz, seed {}{}, monitor config {} (window {}, danger {} /s)",
        r.minutes,
        fs,
        r.seed,
        if r.interrupted { " (interrupted)" } else { "" },
        r.config,
        r.window_samples,
        json_float(r.danger_per_s),
    );
    let _ = writeln!(
        s,
        "samples      sent {} of {} slots ({} not sent while the publisher was down); received by the monitor {} (missing {}, feed losses {}, of which {} not injected)",
        sm.sent, sm.slots, sm.not_sent_publisher_down, sm.received_by_monitor, sm.monitor_missing, sm.monitor_feed_losses, sm.feed_lost_alerts_not_injected
    );
    let _ = writeln!(
        s,
        "             the feed itself late by more than {} ms (not injected): {} times, at most {:.1} ms",
        json_float(sm.feed_late_threshold_ms), sm.feed_late_episodes_not_injected, sm.feed_late_max_ms
    );
    let _ = writeln!(
        s,
        "             lost outside the injected losses: {} (of {} sent between a monitor's first and last status; {} sent outside them: monitor killed, restarting)",
        sm.lost_outside_injected, sm.sent_while_observed, sm.sent_not_observed
    );
    let reasons: Vec<String> = d
        .not_scoreable
        .iter()
        .filter(|(_, &n)| n > 0)
        .map(|(k, n)| format!("{k} {n}"))
        .collect();
    let _ = writeln!(
        s,
        "drops        {}: {} scoreable, caught {} ({} on the expected sample), caught early, samples refused in its window {}, protective {}, tripped early {}, MISSED {} ({} with a glitch burst); not scoreable {}",
        d.total,
        d.scoreable,
        d.caught,
        d.caught_on_the_expected_sample,
        d.caught_early_refused,
        d.protective,
        d.tripped_early,
        d.missed,
        d.missed_with_glitch_burst,
        if reasons.is_empty() {
            "0".to_string()
        } else {
            reasons.join(", ")
        }
    );
    for m in &d.missed_trips {
        let delay = m.trip_delay_samples.map_or("no trip".to_string(), |n| {
            format!("tripped {n} samples ({:.1} ms) off", n as f64 * 1e3 / fs)
        });
        let _ = writeln!(
            s,
            "  missed     drop {} at {:.3} s: expected trip seq {}, {delay}{}",
            m.drop,
            m.expected_trip_t_s,
            json_opt(m.expected_trip_seq),
            if m.glitch_burst {
                "; glitch burst in its window"
            } else {
                ""
            }
        );
    }
    // The scoreable drops not caught on time, with why.
    for x in &d.list {
        let v = x.verdict.as_str();
        if !(v == "early" || v.starts_with("protective") || v.starts_with("caught early")) {
            continue;
        }
        let n = x.trip_delay_samples.unwrap_or(0);
        let _ = writeln!(
            s,
            "  early      drop {} at {:.3} s: expected trip {:.4} s, tripped {} samples ({:.1} ms) before it: {v}",
            x.drop,
            x.start_t_s,
            x.expected_trip_t_s.unwrap_or(0.0),
            -n,
            -n as f64 * 1e3 / fs,
        );
    }
    let _ = writeln!(
        s,
        "trips        {}: on time {}, late {}, early with samples refused in the window {}, protective {}, early {}, spurious {}; the monitors' own count {}",
        t.total, t.on_time, t.late, t.early_refused, t.protective, t.early, t.spurious, t.monitor_status_trips
    );
    for x in &t.not_on_time {
        if x.class == "on_time" || x.class == "late" {
            continue;
        }
        let fault = x.fault_injected_before.as_ref().map_or(String::new(), |f| {
            format!("; {} injected at {:.3} s", f.kind, f.at_s)
        });
        let _ = writeln!(
            s,
            "  {:<10} at {}: {}{}{}",
            x.class.replace('_', " "),
            x.t_s.map_or("?".to_string(), |t| format!("{t:.4} s")),
            x.cause,
            if x.refused_samples_in_window {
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
        f.glitch_bursts, f.glitch_bursts_one_in_8, f.glitch_runs, f.glitch_bursts_during_drops, f.glitched_samples,
        f.publisher_kills, f.publisher_restarts_seq_continuing, f.publisher_restarts_seq_restarting,
        f.monitor_kills, f.feed_stalls, f.feed_stall_ms_total, f.skipped_overlapping
    );
    let _ = writeln!(
        s,
        "processes    monitor restarts {} (unplanned exits {}), feed restarts {} (unplanned exits {}); resets sent {}, failed {}",
        r.monitor_restarts, r.monitor_unplanned_exits, r.feed_restarts, r.feed_unplanned_exits, r.resets.sent, r.resets.failed
    );
    let _ = writeln!(
        s,
        "monitor RSS  first {}, max {}, last {}, slope {} within processes{} ({} readings every {} s, {} processes, longest {:.2} min)",
        mb(rss.first_kb),
        mb(rss.max_kb),
        mb(rss.last_kb),
        rss.slope_kb_per_min
            .map_or("-".to_string(), |k| format!("{:+.3} MB/min", k / 1024.0)),
        if rss.slope_after_warm_up {
            format!(", after each one's first {} min", json_float(rss.warm_up_min))
        } else {
            ", warm-up included".to_string()
        },
        rss.samples,
        json_float(rss.every_s),
        rss.processes,
        rss.longest_process_min,
    );
    // Over time: the last reading of each minute.
    let mut by_minute: BTreeMap<u64, u64> = BTreeMap::new();
    for &(t, _, kb) in rss.series.iter().filter(|p| p.0.is_finite()) {
        by_minute.insert((t / 60.0) as u64, kb);
    }
    if by_minute.len() > 1 {
        let row: Vec<String> = by_minute
            .iter()
            .map(|(m, &kb)| format!("{}: {:.1}", m + 1, kb as f64 / 1024.0))
            .collect();
        let _ = writeln!(s, "             MB at the end of minute {}", row.join(", "));
    }
    s
}
