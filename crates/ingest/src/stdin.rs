//! `touchdown ingest stdin`: CSV lines (a header row, then one row per
//! acquisition instant) from a pipe into the sample feed, each row
//! published as soon as its line arrives.
//!
//! The columns map as in `touchdown analyze` ([`touchdown_droplog::layout`]:
//! `--bearing NAME=XCOL,YCOL` or the `<name>_x`/`<name>_y` pairs, unit
//! suffixes and `--length-unit`, the time column and its unit, `speed_rpm`,
//! the AMB-state column); bearings are planes in that order. Row `k` (from
//! 0, counting refused rows) is sample `seq = k`; its time is the time
//! column's, or `k / fs` without one. A row with a field that is not a
//! number is refused (counted, reported with its line and column, not
//! published): the monitor sees the missing slot as a gap. The AMB-state
//! column is read leniently, as `analyze` does: a field that does not parse
//! keeps the last state.

use crate::{Counters, Event, IngestError};
use std::io::BufRead;
use std::path::Path;
use touchdown_droplog::parse_number;
use touchdown_droplog::LogSource;
use touchdown_droplog::{AnalyzeOptions, LogError, SettingError};
use touchdown_feed::{sample_flags, Backpressure, Sample, SamplePublisher, ServiceNames};

/// Reads the header and rows of `path` (`-`: standard input) and publishes
/// them into `names` until the end of the input or `stop()`.
pub fn run_stdin(
    path: &Path,
    opts: &AnalyzeOptions,
    names: &ServiceNames,
    stop: impl Fn() -> bool,
    mut on: impl FnMut(Event<'_>),
) -> Result<Counters, IngestError> {
    let src = LogSource::open(path, opts.delimiter)?;
    // The bridge computes no figure: clearances only satisfy the mapping's
    // checks (the monitor has its own).
    let mut opts = opts.clone();
    if opts.clearances.all_m.is_none() {
        opts.clearances.all_m = Some(1.0);
    }
    let lay = touchdown_droplog::layout(&src, &opts)?;
    if lay.bearings.len() > touchdown_feed::MAX_PLANES {
        return Err(IngestError::Input(format!(
            "{} bearings, a sample carries at most {}",
            lay.bearings.len(),
            touchdown_feed::MAX_PLANES
        )));
    }
    // `layout` refused a log with neither a time column nor a rate.
    let fs = opts.fs_hz;
    if let Some(f) = fs {
        if !(f.is_finite() && (1e-3..=1e9).contains(&f)) {
            return Err(LogError::from(SettingError::SampleRate(f)).into());
        }
    }
    let header = src.header.clone();
    let delimiter = src.delimiter as char;
    let mut line_no = header.line;
    let node = touchdown_feed::node(
        &format!("touchdown-ingest-stdin-{}", std::process::id()),
        false,
    )?;
    let publisher = SamplePublisher::new(&node, names, Backpressure::Discard)?;
    let rest = src.into_rest().ok_or_else(|| {
        IngestError::Input("ingest stdin reads CSV lines, not a binary log format".into())
    })?;
    let mut input = std::io::BufReader::new(rest);
    let mut counters = Counters::default();
    let mut sample = Sample::new(0, 0.0, f64::NAN, false, lay.bearings.len() as u32);
    let mut line = String::new();
    let mut row = 0u64;
    while !stop() {
        line.clear();
        let n = input.read_line(&mut line).map_err(|e| {
            IngestError::Input(format!("{}: line {}: {e}", path.display(), line_no + 1))
        })?;
        if n == 0 {
            break;
        }
        line_no += 1;
        let text = line.trim_end_matches(['\r', '\n']);
        if text.trim().is_empty() || text.starts_with('#') {
            continue;
        }
        counters.received += 1;
        let seq = row;
        row += 1;
        let fields: Vec<&str> = text.split(delimiter).collect();
        let number = |col: usize| -> Result<f64, String> {
            let name = &header.names[col];
            match fields.get(col) {
                None => Err(format!(
                    "{} fields, no column {} ({name})",
                    fields.len(),
                    col + 1
                )),
                Some(f) => parse_number(f.as_bytes()).map_err(|non_finite| {
                    format!(
                        "column {} ({name}): {:?} is {}",
                        col + 1,
                        f,
                        if non_finite {
                            "not finite"
                        } else {
                            "not a number"
                        }
                    )
                }),
            }
        };
        let parsed = (|| -> Result<(), String> {
            sample.t_s = match (lay.t_col, fs) {
                (Some((c, scale)), _) => number(c)? * scale,
                (None, Some(f)) => seq as f64 / f,
                (None, None) => unreachable!("checked above"),
            };
            for (p, b) in lay.bearings.iter().enumerate() {
                sample.xy_m[p] = [
                    number(b.x)? * b.x_unit.to_metres(),
                    number(b.y)? * b.y_unit.to_metres(),
                ];
            }
            sample.speed_rpm = match lay.speed_col {
                Some(c) => number(c)?,
                None => f64::NAN,
            };
            if let Some(c) = lay.amb_col {
                if let Some(Ok(v)) = fields.get(c).map(|f| parse_number(f.as_bytes())) {
                    sample.flags = if v != 0.0 {
                        sample.flags | sample_flags::AMB_ON
                    } else {
                        sample.flags & !sample_flags::AMB_ON
                    };
                }
            }
            Ok(())
        })();
        match parsed {
            Ok(()) => {
                sample.seq = seq;
                counters.sequence(seq);
                if publisher.send(sample)? == 0 {
                    counters.undelivered += 1;
                }
                counters.published += 1;
            }
            Err(why) => {
                counters.malformed += 1;
                on(Event::Malformed {
                    from: format!("{} line {line_no}", path.display()),
                    why,
                    counters: &counters,
                });
            }
        }
    }
    on(Event::Report {
        counters: &counters,
        last: true,
    });
    Ok(counters)
}
