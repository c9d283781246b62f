//! `touchdown replay`: a recorded drop as a live feed.

use crate::logargs::LogMapping;
use crate::Failure;
use clap::Args;
use std::path::PathBuf;
use std::time::Duration;
use touchdown_feed::ServiceNames;
use touchdown_replay::{LogFileSource, ReplayError, ReplayOptions, ReplayReport};

#[derive(Args, Debug)]
pub struct ReplayArgs {
    /// The drop log to replay (column mapping as in `touchdown analyze`).
    #[arg(long, value_name = "FILE")]
    pub log: PathBuf,
    #[command(flatten)]
    pub mapping: LogMapping,
    /// Service-name prefix (services <PREFIX>/samples and <PREFIX>/wake).
    #[arg(long, value_name = "PREFIX", default_value = touchdown_feed::DEFAULT_PREFIX)]
    pub prefix: String,
    /// Time scale: 2 replays twice as fast as recorded.
    #[arg(long, value_name = "X", default_value_t = 1.0)]
    pub rate: f64,
    /// As fast as the subscriber takes (lossless), not in real time.
    #[arg(long)]
    pub unpaced: bool,
    /// Start again at the end, until interrupted (sequence numbers and time
    /// keep counting).
    #[arg(long = "loop")]
    pub looped: bool,
    /// Wait for this many subscribers (e.g. the monitor) before starting.
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub wait_for: usize,
    /// How long to wait for them, s.
    #[arg(long, value_name = "S", default_value_t = 10.0)]
    pub wait_timeout: f64,
    /// Stop after N samples.
    #[arg(long, value_name = "N")]
    pub max_samples: Option<u64>,
    /// Samples before this time (s, log time) carry the AMB-on flag, later
    /// ones not: the drop, for monitors armed on AMB-off.
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub amb_off_at: Option<f64>,
    /// Print the report as one JSON object.
    #[arg(long)]
    pub json: bool,
}

fn failure(e: ReplayError) -> Failure {
    Failure {
        status: if e.is_bad_input() { 2 } else { 1 },
        error: e.into(),
    }
}

pub fn run(args: &ReplayArgs) -> Result<(), Failure> {
    let opts = args.mapping.options()?;
    if !(args.wait_timeout.is_finite() && args.wait_timeout >= 0.0) {
        return Err(anyhow::anyhow!("--wait-timeout {}: must be >= 0 s", args.wait_timeout).into());
    }
    touchdown_replay::stop_on_signals();
    let mut source = LogFileSource::open(&args.log, &opts).map_err(failure)?;
    let ropts = ReplayOptions {
        names: ServiceNames::with_prefix(&args.prefix),
        rate: args.rate,
        paced: !args.unpaced,
        looped: args.looped,
        wait_for: args.wait_for,
        wait_timeout: Duration::from_secs_f64(args.wait_timeout),
        max_samples: args.max_samples,
        amb_off_at_s: args.amb_off_at,
    };
    let fs = touchdown_replay::Source::fs_hz(&source);
    let report = touchdown_replay::replay(&mut source, &ropts).map_err(failure)?;
    // The offline figures of the last pass (complete passes only), to set
    // beside what the monitor saw.
    let offline: Vec<(String, f64, Option<f64>)> = source
        .report()
        .map(|a| {
            a.bearings
                .iter()
                .map(|b| {
                    (
                        b.name.clone(),
                        b.severity.vval_sliding_max_per_s,
                        b.severity.vval_per_s,
                    )
                })
                .collect()
        })
        .unwrap_or_default();
    if args.json {
        let mut v = to_json(&report, fs);
        v["offline"] = serde_json::json!(offline
            .iter()
            .map(|(n, m, t)| serde_json::json!({"bearing": n, "vval_sliding_max": m, "vval": t}))
            .collect::<Vec<_>>());
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        eprint!("{}", text(&report, fs));
        for (n, m, t) in &offline {
            eprintln!(
                "replay: offline, bearing {n}: sliding Vval max {m:.3} /s, tumbling Vval {} /s (window {})",
                t.map_or("-".into(), |t| format!("{t:.3}")),
                args.mapping.window
            );
        }
    }
    Ok(())
}

fn to_json(r: &ReplayReport, fs: f64) -> serde_json::Value {
    let num = |v: f64| {
        if v.is_finite() {
            serde_json::json!(v)
        } else {
            serde_json::Value::Null
        }
    };
    serde_json::json!({
        "fs_hz": fs,
        "sent": r.sent,
        "undelivered": r.undelivered,
        "loops": r.loops,
        "duration_s": r.duration_s,
        "achieved_rate_hz": num(r.achieved_rate_hz),
        "target_rate_hz": num(r.target_rate_hz),
        "lateness_p50_us": num(r.lateness_p50_us),
        "lateness_p99_us": num(r.lateness_p99_us),
        "lateness_max_us": num(r.lateness_max_us),
        "late": r.late,
        "interrupted": r.interrupted,
    })
}

fn text(r: &ReplayReport, fs: f64) -> String {
    let mut s = format!(
        "replay: {} samples in {:.3} s ({} loop(s)), {:.1} samples/s",
        r.sent, r.duration_s, r.loops, r.achieved_rate_hz
    );
    if r.target_rate_hz.is_finite() {
        s += &format!(
            " (target {:.1}, log fs {fs} Hz); send time minus deadline: median {:.0} us, p99 {:.0} us, max {:.0} us; {} sends later than one period",
            r.target_rate_hz, r.lateness_p50_us, r.lateness_p99_us, r.lateness_max_us, r.late
        );
    } else {
        s += " (unpaced)";
    }
    if r.undelivered > 0 {
        s += &format!("; {} samples reached no subscriber", r.undelivered);
    }
    if r.interrupted {
        s += "; interrupted";
    }
    s.push('\n');
    s
}
