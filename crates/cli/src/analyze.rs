//! `touchdown analyze`: Vval, Vvala and the sliding maximum of a drop log.

use crate::logargs::LogArgs;
use crate::Failure;
use clap::Args;
use touchdown_droplog::{analyze, AnalysisReport, FsSource, NoObserver};

#[derive(Args, Debug)]
pub struct AnalyzeArgs {
    #[command(flatten)]
    pub log: LogArgs,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &AnalyzeArgs) -> Result<(), Failure> {
    let opts = args.log.options()?;
    let report = analyze(&args.log.log, &opts, &mut NoObserver)?;
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&report.to_json())?)?;
    } else {
        for w in &report.warnings {
            errln!("touchdown: warning: {w}")?;
        }
        out!("{}", table(&report))?;
    }
    Ok(())
}

fn opt(v: Option<f64>, prec: usize) -> String {
    v.map_or("-".into(), |v| format!("{v:.prec$}"))
}

/// The human-readable report.
pub fn table(r: &AnalysisReport) -> String {
    let mut out = String::new();
    let fs_from = match r.fs_source {
        FsSource::Given => "given".to_string(),
        FsSource::TimeColumn { intervals } => format!("from t over {intervals} intervals"),
    };
    let e = &r.event;
    out += &format!("{}\n", r.path.display());
    out += &format!("  sampling   {} Hz ({fs_from})\n", trim_float(r.fs_hz));
    out += &format!(
        "  event      t = {:.4} .. {:.4} s, {}s {}..{}, {} samples ({} segments)\n",
        e.start_s, e.end_s, r.row_unit, e.first_line, e.last_line, e.samples, e.segments
    );
    if let (Some(a), Some(b)) = (e.speed_rpm_start, e.speed_rpm_end) {
        out += &format!("  speed      {a:.0} -> {b:.0} rpm\n");
    }
    if r.bad_rows_skipped > 0 {
        out += &format!(
            "  skipped    {} bad rows as missing samples\n",
            r.bad_rows_skipped
        );
    }
    let window = r.bearings.first().map_or(0, |b| b.severity.window);
    out += &format!(
        "\n  {:<10} {:>10} {:>11} {:>17} {:>12} {:>10} {:>12}\n",
        "bearing", "clearance", "Vval(n)", "in window", "sliding max", "Vvala", "noise floor"
    );
    out += &format!(
        "  {:<10} {:>10} {:>11} {:>17} {:>12} {:>10} {:>12}\n",
        "", "um", "1/s", "s", "1/s", "1/s", "1/s"
    );
    for b in &r.bearings {
        let s = &b.severity;
        let at = s.vval_window_index.map_or("-".into(), |j| {
            let t0 = r.window_start_s(s.window, j);
            format!("{:.3}-{:.3}", t0, t0 + s.window as f64 / r.fs_hz)
        });
        out += &format!(
            "  {:<10} {:>10.1} {:>11.3} {:>17} {:>12.3} {:>10.3} {:>12}\n",
            b.name,
            s.clearance_m * 1e6,
            s.vval_per_s.unwrap_or(f64::NAN),
            at,
            s.vval_sliding_max_per_s,
            s.vvala_per_s.unwrap_or(f64::NAN),
            opt(b.noise_floor_per_s, 3),
        );
    }
    out += &format!(
        "\n  {:<10} {:>9} {:>9} {:>13} {:>14} {:>9}   (seconds per regime; final)\n",
        "regimes", "rocking", "bouncing", "forward whirl", "backward whirl", "free"
    );
    for b in &r.bearings {
        let t = &b.regimes.times;
        out += &format!(
            "  {:<10} {:>9.2} {:>9.2} {:>13.2} {:>14.2} {:>9.2}   {}\n",
            b.name,
            t.rocking_s,
            t.bouncing_s,
            t.forward_whirl_s,
            t.backward_whirl_s,
            t.free_s,
            b.regimes.last().map_or("-", |g| g.name())
        );
    }
    out += &format!(
        "\n  Vval(n): largest of {} tumbling windows of n = {window} segments ({} s); Vvala: whole event.\n",
        r.bearings.first().map_or(0, |b| b.severity.dval.len()),
        trim_float(window as f64 / r.fs_hz)
    );
    out
}

fn trim_float(v: f64) -> String {
    let s = format!("{v:.6}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}
