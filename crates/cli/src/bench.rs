//! `touchdown bench live|soak`: the arguments and the printing; the
//! benchmark engines are crates/bench (touchdown-bench); the soak's
//! arguments and table are in [`crate::soak`].

use crate::Failure;
use clap::{Args, Subcommand};
use touchdown_bench::{LiveOptions, LiveReport, Quantiles};

#[derive(Subcommand, Debug)]
pub enum BenchCommand {
    /// Latency publish -> decision and -> relevitate wake-up, lossless rate, CPU at 10 kHz.
    Live(LiveArgs),
    /// Soak test: a monitor at 10 kHz for minutes, drops and injected faults; drops caught, missed trips, lost samples, RSS.
    Soak(crate::soak::SoakArgs),
    /// The soak's feed process (started by `bench soak`).
    #[command(hide = true)]
    SoakFeed(crate::soak::FeedArgs),
}

#[derive(Args, Debug)]
pub struct LiveArgs {
    /// Length of the 10 kHz run, s.
    #[arg(long, value_name = "S", default_value_t = 5.0)]
    pub seconds: f64,
    /// Relevitate trips to time.
    #[arg(long, value_name = "N", default_value_t = 1000)]
    pub trips: u64,
    /// Samples in the lossless-rate run.
    #[arg(long, value_name = "N", default_value_t = 2_000_000)]
    pub samples: u64,
    /// Skip the busy-poll runs.
    #[arg(long)]
    pub blocking_only: bool,
    /// Run the monitor's sample loop and this process's publisher and
    /// listener at SCHED_FIFO with this priority (as deploy/ does; needs
    /// root or CAP_SYS_NICE). 0: normal scheduling.
    #[arg(long, value_name = "PRIO", default_value_t = 0)]
    pub fifo: i32,
    /// Have the monitor hold a PM QoS request that no core takes longer
    /// than this to wake from idle, us (its `runtime.cpu_dma_latency_us`;
    /// needs write access to /dev/cpu_dma_latency). 0 keeps idle cores
    /// polling.
    #[arg(long, value_name = "US")]
    pub cpu_dma_latency_us: Option<u32>,
    /// One JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

pub fn run(cmd: &BenchCommand) -> Result<(), Failure> {
    match cmd {
        BenchCommand::Live(args) => live(args).map_err(|e| Failure {
            status: 1,
            error: e,
        }),
        BenchCommand::Soak(args) => crate::soak::run(args),
        BenchCommand::SoakFeed(args) => crate::soak::feed(args).map_err(|e| Failure {
            status: 1,
            error: e,
        }),
    }
}

fn live(args: &LiveArgs) -> anyhow::Result<()> {
    let opts = LiveOptions {
        bin: std::env::current_exe()?,
        seconds: args.seconds,
        trips: args.trips,
        samples: args.samples,
        blocking_only: args.blocking_only,
        fifo: args.fifo,
        cpu_dma_latency_us: args.cpu_dma_latency_us,
    };
    let mut progress = |m: &str| {
        // A progress line that cannot be written must not stop the run.
        let _ = errln!("bench: {m}");
    };
    let report = touchdown_bench::run_live(&opts, &mut progress)?;
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&report)?)?;
    } else {
        print_live(&report)?;
    }
    Ok(())
}

/// One latency row of the table.
fn row(what: &str, q: &Quantiles) -> Result<(), crate::output::WriteError> {
    outln!(
        "  {what:<38} median {:>7.1} us  p99 {:>7.1} us  p99.9 {:>7.1} us  max {:>8.1} us  (n = {})",
        q.p50_us, q.p99_us, q.p999_us, q.max_us, q.n
    )
}

/// The table of `bench live`.
fn print_live(r: &LiveReport) -> Result<(), crate::output::WriteError> {
    outln!("this machine:")?;
    row(
        "timer wake-up lateness at 10 kHz",
        &r.timer_wakeup_lateness_at_10khz,
    )?;
    outln!(
        "  a process that only wakes on a socket at 10 kHz: {:.1} % of one core",
        r.socket_wakeup_cpu_percent_at_10khz
    )?;
    for (mode, m) in std::iter::once(("blocking", &r.blocking))
        .chain(r.busy_poll.as_ref().map(|m| ("busy-poll", m)))
    {
        outln!("monitor {mode}:")?;
        row("send -> decision at 10 kHz", &m.decision_latency)?;
        row("crossing send -> relevitate wake-up", &m.relevitate_wakeup)?;
        row(
            "  of which send -> monitor's decision",
            &m.relevitate_sent_to_decision,
        )?;
        row(
            "  of which decision -> wake-up",
            &m.relevitate_decision_to_wakeup,
        )?;
        row(
            "  the same, listener on its own thread",
            &m.relevitate_wakeup_listener_thread,
        )?;
        row(
            "the control loop through the C library",
            &m.relevitate_wakeup_c_library,
        )?;
        row(
            "  of which send -> monitor's decision",
            &m.relevitate_sent_to_decision_c_library,
        )?;
        row(
            "  of which decision -> wake-up",
            &m.relevitate_decision_to_wakeup_c_library,
        )?;
        outln!(
            "  monitor CPU at 10 kHz: {:.1} % of one core; missing samples: {}",
            m.monitor_cpu_percent_at_10khz,
            m.missing_at_10khz
        )?;
        if let Some(cpu) = m.monitor_cpu_percent_at_10khz_captures_armed {
            outln!(
                "  the same with captures armed (pre-trigger ring fed): {cpu:.1} %; missing samples: {}",
                m.missing_at_10khz_captures_armed.unwrap_or(0)
            )?;
        }
    }
    let u = &r.udp_bridge;
    outln!("UDP bridge (ingest udp on loopback, monitor blocking):")?;
    row(
        "crossing UDP send -> relevitate wake-up",
        &u.relevitate_wakeup,
    )?;
    row(
        "  of which UDP send -> bridge publish",
        &u.udp_send_to_bridge_publish,
    )?;
    outln!(
        "  paced through the bridge (a datagram every 100 us, 1 s per rate): highest rate with none lost {:.2} M samples/s{}",
        u.highest_lossless_rate_hz * 1e-6,
        u.paced
            .last()
            .filter(|p| p.rate_hz != u.highest_lossless_rate_hz)
            .map_or(String::new(), |p| format!(
                " (at {:.2} M/s: {} lost before the monitor, {} missing at it, of {})",
                p.rate_hz * 1e-6,
                p.lost_before_monitor,
                p.missing,
                p.sent
            ))
    )?;
    let l = &r.lossless;
    outln!(
        "lossless: {:.0} samples/s sustained ({} received, {} missing; publisher waits for room, one wake-up per 32 samples)",
        l.samples_per_s,
        l.received,
        l.missing
    )?;
    let p = &r.paced_without_backpressure;
    outln!(
        "paced, dropping when full (bursts every 100 us, one wake-up each, 1 s per rate): highest rate with none lost {:.2} M samples/s{}",
        p.highest_lossless_rate_hz * 1e-6,
        p.runs
            .last()
            .filter(|r| r.missing > 0)
            .map_or(String::new(), |r| format!(
                " ({} lost of {} at {:.2} M/s)",
                r.missing,
                r.sent,
                r.rate_hz * 1e-6
            ))
    )?;
    Ok(())
}
