//! `touchdown ingest`: the bridges of `touchdown-ingest` (UDP datagrams,
//! CSV lines on standard input) into the sample feed.

use crate::Failure;
use clap::{Args, Subcommand};
use std::path::Path;
use std::time::Duration;
use touchdown_droplog::{AnalyzeOptions, BearingSpec, LengthUnit};
use touchdown_feed::ServiceNames;
use touchdown_ingest::{Counters, Event, IngestError};

#[derive(Subcommand, Debug)]
pub enum IngestCommand {
    /// Samples from UDP datagrams ("TDS1", LE u32 count, then the samples in
    /// the Sample layout, little-endian) into <PREFIX>/samples.
    Udp(UdpArgs),
    /// Samples from CSV lines on standard input (a header row, then a row
    /// per instant; columns mapped as in `touchdown analyze`).
    Stdin(StdinArgs),
}

#[derive(Args, Debug)]
pub struct UdpArgs {
    /// Address to receive on, HOST:PORT (port 0: any free one, printed).
    #[arg(long, value_name = "HOST:PORT")]
    pub bind: String,
    /// Report the counters on standard error every S seconds (0: only at
    /// the end).
    #[arg(long, value_name = "S", default_value_t = 10.0)]
    pub report_s: f64,
    #[command(flatten)]
    pub common: Common,
}

#[derive(Args, Debug)]
pub struct Common {
    /// Service-name prefix (services <PREFIX>/samples and <PREFIX>/wake).
    #[arg(long, value_name = "PREFIX", default_value = touchdown_feed::DEFAULT_PREFIX)]
    pub prefix: String,
    /// At the end, print the counters as one JSON object on standard output.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug)]
pub struct StdinArgs {
    /// A bearing given explicitly: NAME=XCOL,YCOL (repeatable). Without it,
    /// bearings are the column pairs <name>_x, <name>_y (optional unit
    /// suffix _m, _mm or _um). Bearings are the sample's planes, in order.
    #[arg(long = "bearing", value_name = "NAME=XCOL,YCOL")]
    pub bearings: Vec<BearingSpec>,
    /// Unit of position columns that carry no unit suffix.
    #[arg(long, value_name = "m|mm|um", default_value = "m")]
    pub length_unit: LengthUnit,
    /// Sampling rate, Hz: row k is at k/HZ s when there is no time column.
    #[arg(long = "fs", value_name = "HZ")]
    pub fs_hz: Option<f64>,
    /// Name of the time column (default `t`; a suffix _ms or _us sets its unit).
    #[arg(long, value_name = "NAME")]
    pub time_column: Option<String>,
    /// The AMB-state column (1 levitated, 0 off; default `amb_on` if present).
    #[arg(long, value_name = "NAME")]
    pub amb_column: Option<String>,
    /// Field delimiter (one character; `tab` for a tab).
    #[arg(long, value_name = "CHAR", default_value = ",")]
    pub delimiter: String,
    #[command(flatten)]
    pub common: Common,
}

fn failure(e: IngestError) -> Failure {
    Failure {
        status: if e.is_bad_input() { 2 } else { 1 },
        error: e.into(),
    }
}

pub fn run(cmd: &IngestCommand) -> Result<(), Failure> {
    touchdown_replay::stop_on_signals();
    touchdown_feed::quiet_iceoryx2_logs();
    let common = match cmd {
        IngestCommand::Udp(a) => &a.common,
        IngestCommand::Stdin(a) => &a.common,
    };
    let names = ServiceNames::with_prefix(&common.prefix);
    let what = match cmd {
        IngestCommand::Udp(_) => "ingest udp",
        IngestCommand::Stdin(_) => "ingest stdin",
    };
    // Malformed input is reported one line each for the first ten, then
    // once per thousand: a flood must not drown the report.
    let on = |e: Event<'_>| match e {
        Event::Report { counters, last } => {
            let _ = errln!(
                "{what}: {}{}",
                if last { "at the end: " } else { "" },
                counters.text()
            );
        }
        Event::Malformed {
            from,
            why,
            counters,
        } => {
            let n = counters.malformed;
            if n <= 10 || n % 1000 == 0 {
                let _ = errln!(
                    "{what}: refused (not published), from {from}: {why} [{n} refused so far]"
                );
            }
        }
    };
    let counters = match cmd {
        IngestCommand::Udp(a) => {
            let report_every = Duration::try_from_secs_f64(a.report_s)
                .map_err(|_| anyhow::anyhow!("--report-s {}: must be >= 0 s", a.report_s))?;
            let mut bridge = touchdown_ingest::UdpBridge::bind(&a.bind, &names).map_err(failure)?;
            errln!(
                "{what}: listening on {} (receive buffer {} bytes), publishing into {}",
                bridge.local_addr(),
                bridge.receive_buffer(),
                names.samples
            )?;
            bridge
                .run(report_every, touchdown_replay::stop_requested, on)
                .map_err(failure)?
        }
        IngestCommand::Stdin(a) => {
            let opts = AnalyzeOptions {
                bearings: a.bearings.clone(),
                length_unit: a.length_unit,
                fs_hz: a.fs_hz,
                time_column: a.time_column.clone(),
                amb_column: a.amb_column.clone(),
                delimiter: crate::logargs::delimiter(&a.delimiter)?,
                ..AnalyzeOptions::default()
            };
            touchdown_ingest::run_stdin(
                Path::new("-"),
                &opts,
                &names,
                touchdown_replay::stop_requested,
                on,
            )
            .map_err(failure)?
        }
    };
    if common.json {
        outln!("{}", serde_json::to_string_pretty(&json(&counters))?)?;
    }
    Ok(())
}

fn json(c: &Counters) -> serde_json::Value {
    serde_json::json!({
        "received": c.received,
        "malformed": c.malformed,
        "published": c.published,
        "undelivered": c.undelivered,
        "missing": c.missing,
        "backwards": c.backwards,
        "last_seq": c.last_seq,
    })
}
