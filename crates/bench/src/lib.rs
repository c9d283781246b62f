//! # touchdown-bench: the live path measured on this machine
//!
//! Two engines: the live benchmark ([`run_live`], below) and the soak
//! ([`run_soak`]: a monitor at its sampling rate for minutes under drops,
//! glitch bursts and process faults, with every drop's trip known in
//! advance; [`SoakReport`]).
//!
//! Latency, throughput and CPU of the live path with a real monitor
//! process (the `touchdown` binary, whose path the caller gives) and real
//! iceoryx2 services ([`run_live`], `touchdown bench live`):
//!
//! 0. **The machine's floor**: how late a thread sleeping to 100 us
//!    deadlines wakes up (as `cyclictest -i 100`), and the CPU a process
//!    costs that only wakes on a socket at 10 kHz.
//! 1. **10 kHz feed**: this process publishes a two-bearing feed at 10 kHz
//!    (absolute deadlines); the monitor's status gives the send -> decision
//!    latency of every sample, `/proc/PID/task/*/schedstat` its CPU time
//!    (blocking: also with captures armed).
//! 2. **Relevitate wake-up**: a feed that crosses the danger setpoint every
//!    30 samples (window 10, non-latching); this process's listener, in its
//!    publishing loop and then on a thread of its own, takes its wake-up
//!    time minus the send time of the crossing sample (carried in the
//!    alert, with the monitor's decision time). The control loop runs
//!    twice: through touchdown-feed (Rust) and through the C library's
//!    functions (`td_publisher_loan`/`_send`, `td_relevitate_wait`,
//!    `td_alerts_next`), as a C controller linked to `libtouchdown_feed`.
//! 3. **Lossless rate**: as fast as the monitor takes (publisher waits for
//!    room, one wake-up per 32 samples); no sample may be missing. Then
//!    paced feeds that never wait (a DAQ's: a sample finding the buffer
//!    full is dropped), 0.25 to 2 M samples/s in bursts every 100 us: the
//!    highest rate with none lost.
//! 4. **UDP bridge**: phases 2 and 3 through a `touchdown ingest udp`
//!    process on loopback.
//!
//! Each of 1 and 2 runs with the monitor blocking and busy-polling. The
//! figures come back as a [`LiveReport`]; progress goes to a callback.
//!
//! ## Example
//!
//! Every latency figure is a [`Quantiles`] of a fixed-bucket histogram
//! (250 ns buckets, the maximum exact), the monitor's own:
//!
//! ```
//! use touchdown_bench::Quantiles;
//! use touchdown_feed::Histogram;
//!
//! let mut h = Histogram::new();
//! // 990 wake-ups 30-31 us after their send, 10 late ones of 400 us.
//! for i in 0..990u64 {
//!     h.add(30_000 + i);
//! }
//! for _ in 0..10 {
//!     h.add(400_000);
//! }
//! let q = Quantiles::of(&h);
//! assert_eq!(q.n, 1000);
//! assert!((30.0..=31.0).contains(&q.p50_us), "{q:?}");
//! assert!(q.p99_us <= 31.0, "{q:?}");
//! assert_eq!(q.max_us, 400.0);
//! ```

#![warn(missing_docs)]

mod error;
mod feed;
mod floor;
mod latency;
mod procstat;
mod rate;
mod realtime;
mod relevitate;
mod report;
mod session;
mod soak;
mod spawn;
mod udp;

pub use error::{BenchError, Result};
pub use latency::Quantiles;
pub use realtime::set_fifo;
pub use report::{
    LiveReport, LosslessReport, ModeReport, PacedReport, PacedRun, UdpPacedRun, UdpReport,
};
pub use soak::{
    run_soak, run_soak_feed, DropVerdict, FaultAt, FaultChoice, InjectedFault, MissedDrop,
    MonitorSpan, RssReport, SoakDrops, SoakFaults, SoakFeedOptions, SoakOptions, SoakReport,
    SoakResets, SoakSamples, SoakTrips, TripNotOnTime, CAUGHT_WITHIN, MONITOR_RESTART_MS,
};
pub use spawn::Monitor;

use relevitate::Waiter;
use session::Session;
use std::path::PathBuf;

/// How to run `bench live`.
#[derive(Debug, Clone)]
pub struct LiveOptions {
    /// The touchdown binary (its `monitor` and `ingest udp` are started).
    pub bin: PathBuf,
    /// Length of the 10 kHz runs, s (the floor runs at most 3 s).
    pub seconds: f64,
    /// Relevitate trips to time.
    pub trips: u64,
    /// Samples in the lossless-rate run.
    pub samples: u64,
    /// Skip the busy-poll runs.
    pub blocking_only: bool,
    /// SCHED_FIFO priority of the monitor's sample loop and this process's
    /// publisher and listener (0: normal scheduling).
    pub fifo: i32,
    /// The monitor's PM QoS request, us (`runtime.cpu_dma_latency_us`).
    pub cpu_dma_latency_us: Option<u32>,
}

/// Runs `bench live`: the phases in order, each announced through
/// `progress` (`10 kHz feed, monitor blocking, 5 s ...`).
pub fn run_live(opts: &LiveOptions, progress: &mut dyn FnMut(&str)) -> Result<LiveReport> {
    touchdown_feed::quiet_iceoryx2_logs();
    let mut b = Session {
        bin: opts.bin.clone(),
        dir: tempfile::tempdir()?,
        node: touchdown_feed::node(&format!("touchdown-bench-{}", std::process::id()), false)?,
        run: 0,
        fifo: opts.fifo,
        cpu_dma_latency_us: opts.cpu_dma_latency_us,
    };
    set_fifo(0, opts.fifo)?;
    let floor_s = opts.seconds.min(3.0);
    progress(&format!("timer wake-up floor, {floor_s} s ..."));
    let floor = floor::timer_floor(floor_s)?;
    let cpu_floor = floor::wakeup_cpu_floor(floor_s)?;
    let mut modes = vec![false];
    if !opts.blocking_only {
        modes.push(true);
    }
    let mut reports = Vec::new();
    for &busy in &modes {
        let mode = if busy { "busy-poll" } else { "blocking" };
        progress(&format!(
            "10 kHz feed, monitor {mode}, {} s ...",
            opts.seconds
        ));
        let f = feed::feed_10khz(&mut b, opts.seconds, busy, false)?;
        let fc = if busy {
            None
        } else {
            progress(&format!(
                "10 kHz feed, monitor {mode}, captures armed, {} s ...",
                opts.seconds
            ));
            Some(feed::feed_10khz(&mut b, opts.seconds, busy, true)?)
        };
        progress(&format!(
            "relevitate wake-up, listener in the control loop, monitor {mode}, {} trips ...",
            opts.trips
        ));
        let r = relevitate::relevitate_wakeup(&mut b, opts.trips, busy, Waiter::ControlLoop)?;
        progress(&format!(
            "relevitate wake-up, the same control loop through the C library, monitor {mode}, {} trips ...",
            opts.trips
        ));
        let rc = relevitate::relevitate_wakeup(&mut b, opts.trips, busy, Waiter::CLibrary)?;
        progress(&format!(
            "relevitate wake-up, listener on its own thread, monitor {mode}, {} trips ...",
            opts.trips
        ));
        let rt = relevitate::relevitate_wakeup(&mut b, opts.trips, busy, Waiter::Thread)?;
        reports.push(ModeReport {
            decision_latency: f.decision,
            relevitate_wakeup: r[0],
            relevitate_sent_to_decision: r[1],
            relevitate_decision_to_wakeup: r[2],
            relevitate_wakeup_c_library: rc[0],
            relevitate_sent_to_decision_c_library: rc[1],
            relevitate_decision_to_wakeup_c_library: rc[2],
            relevitate_wakeup_listener_thread: rt[0],
            monitor_cpu_percent_at_10khz: f.cpu_percent,
            monitor_cpu_percent_at_10khz_captures_armed: fc.as_ref().map(|f| f.cpu_percent),
            missing_at_10khz: f.missing,
            missing_at_10khz_captures_armed: fc.as_ref().map(|f| f.missing),
            publisher_lateness_p99_us: f.lateness_p99_us,
        });
    }
    progress(&format!("lossless rate, {} samples ...", opts.samples));
    let (rate, received, missing) = rate::lossless(&mut b, opts.samples)?;
    progress("paced feed without back-pressure, 1 s per rate ...");
    let mut paced = vec![];
    let mut highest_ok = 0.0;
    for rate_hz in [250e3, 500e3, 1e6, 1.5e6, 2e6] {
        let (sent, got, lost) = rate::paced_lossless(&mut b, rate_hz, 1.0)?;
        paced.push(PacedRun {
            rate_hz,
            sent,
            received: got,
            missing: lost,
        });
        if lost > 0 || got < sent {
            break;
        }
        highest_ok = rate_hz;
    }
    let udp_bridge = udp::run(&mut b, opts.trips, progress)?;
    let mut reports = reports.into_iter();
    let blocking = reports
        .next()
        .ok_or_else(|| error::failed!("no blocking run"))?;
    Ok(LiveReport {
        timer_wakeup_lateness_at_10khz: floor,
        socket_wakeup_cpu_percent_at_10khz: cpu_floor,
        blocking,
        busy_poll: reports.next(),
        paced_without_backpressure: PacedReport {
            runs: paced,
            highest_lossless_rate_hz: highest_ok,
        },
        lossless: LosslessReport {
            samples_per_s: rate,
            received,
            missing,
        },
        udp_bridge,
    })
}
