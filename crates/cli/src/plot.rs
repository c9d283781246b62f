//! `touchdown plot orbit|vval|drop`: figures of a drop log.
//!
//! The instants a log records are marked on its figures: delevitation and
//! re-levitation where the AMB-state column (`amb_on`) goes from 1 to 0 and
//! from 0 to 1, and, on a monitor's capture (`drop-seq<N>-<bearing>-<level>`,
//! with a `seq` column), the trip on the row of sample `N`; the first six
//! such instants of a log.

use crate::logargs::{LogArgs, LogColumnsArgs};
use crate::Failure;
use anyhow::anyhow;
use clap::{Args, Subcommand, ValueEnum};
use std::path::{Path, PathBuf};
use touchdown_droplog::SampleObserver;
use touchdown_droplog::{analyze, for_each_row, AnalyzeOptions, Flow, LogSource, ReadPlan};
use touchdown_plot::{
    DropEvent, DropEventKind, DropTrace, OrbitOptions, OrbitTrace, OrbitUnits, TumblingWindow,
    VvalTrace,
};
use touchdown_plot::{PeakDecimator, StrideDecimator};

/// Points kept per bearing and trace, however long the log.
const MAX_POINTS: usize = 200_000;

/// Instants marked at most (the first ones), so that a log whose AMB state
/// flickers keeps a legend that fits.
const MAX_EVENTS: usize = 6;

#[derive(Subcommand, Debug)]
pub enum PlotCommand {
    /// Rotor-centre orbit of each bearing inside its clearance circle.
    Orbit(OrbitArgs),
    /// Sliding Vval over time per bearing, with the tumbling windows.
    Vval(VvalArgs),
    /// Contact force, inner-race speed and rotor speed over time per
    /// bearing, from a simulated drop's log (`<bearing>_normal_force_n`,
    /// `<bearing>_race_speed_rpm`, `speed_rpm`).
    Drop(DropArgs),
}

#[derive(Args, Debug)]
pub struct DropArgs {
    /// The drop log (`touchdown simulate --out`; CSV, .csv.gz, .csv.zst,
    /// .parquet, ...): `t`, `speed_rpm`, the bearings' `<name>_x`,
    /// `<name>_y`, `<name>_normal_force_n`, `<name>_race_speed_rpm`, and
    /// `amb_on`.
    pub log: PathBuf,
    /// Output file, .png or .svg.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Figure title (default: the log's file name).
    #[arg(long)]
    pub title: Option<String>,
    /// Also print one JSON object: the file written and the bearings
    /// plotted.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug)]
pub struct OrbitArgs {
    #[command(flatten)]
    pub log: LogColumnsArgs,
    /// Output file, .png or .svg.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Axis units.
    #[arg(long, value_enum, default_value_t = Units::Um)]
    pub units: Units,
    /// Figure title (default: the log's file name).
    #[arg(long)]
    pub title: Option<String>,
    /// Draw each orbit relative to its bearing's housing (the rotor centre
    /// less the housing's displacement, from the columns
    /// `<bearing>_housing_x_m`, `<bearing>_housing_y_m` that `touchdown
    /// simulate --out` writes), so that an orbit outside the clearance
    /// circle is penetration.
    #[arg(long)]
    pub relative_to_housing: bool,
    /// Also print one JSON object: the file written, the log's rate and
    /// its bearings.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug)]
pub struct VvalArgs {
    #[command(flatten)]
    pub log: LogArgs,
    /// Output file, .png or .svg.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Draw a setpoint line at this Vval, 1/s.
    #[arg(long, value_name = "PER_S", allow_hyphen_values = true)]
    pub setpoint: Option<f64>,
    /// Figure title (default: the log's file name).
    #[arg(long)]
    pub title: Option<String>,
    /// Also print one JSON object: the file written, the log's rate and
    /// its bearings.
    #[arg(long)]
    pub json: bool,
}

#[derive(ValueEnum, Clone, Copy, Debug)]
pub enum Units {
    /// Micrometres.
    Um,
    /// Clearance radii.
    Clearance,
}

/// Collects bounded, decimated traces per bearing while the log streams
/// past: `(t, x, y)` for orbits, `(t, sliding Dval)` for Vval once the
/// window is full (scaled to 1/s once the rate is known).
#[derive(Default)]
struct Traces {
    orbit: Vec<StrideDecimator<(f64, f64, f64)>>,
    vval: Vec<PeakDecimator>,
    want_orbit: bool,
}

impl SampleObserver for Traces {
    fn sample(&mut self, t_s: f64, bearing: usize, x_m: f64, y_m: f64, sliding_dval: Option<f64>) {
        if self.want_orbit {
            if bearing == self.orbit.len() {
                self.orbit.push(StrideDecimator::new(MAX_POINTS));
            }
            self.orbit[bearing].push((t_s, x_m, y_m));
        } else {
            if bearing == self.vval.len() {
                self.vval.push(PeakDecimator::new(MAX_POINTS));
            }
            if let Some(d) = sliding_dval {
                self.vval[bearing].push(t_s, d);
            }
        }
    }
}

fn title(given: &Option<String>, log: &std::path::Path, what: &str) -> String {
    given.clone().unwrap_or_else(|| {
        let name = log
            .file_name()
            .map_or("log".into(), |n| n.to_string_lossy().to_string());
        format!("{name}: {what}")
    })
}

/// The capture of a monitor's trip: the sample's sequence number, the
/// bearing and the level, from the capture's name
/// (`drop-seq16102-bb_right-danger.csv`, `-2` ... added to a name in use).
fn capture_trip(log: &Path) -> Option<(u64, String, String)> {
    let name = log.file_name()?.to_str()?;
    let rest = name.strip_prefix("drop-seq")?;
    let digits = rest.chars().take_while(char::is_ascii_digit).count();
    let seq = rest[..digits].parse().ok()?;
    let rest = rest[digits..].strip_prefix('-')?;
    let stem = rest.split_once('.').map_or(rest, |(s, _)| s);
    // A trailing `-2` keeps a name unique; it is not part of the level.
    let stem = match stem.rsplit_once('-') {
        Some((head, n)) if !n.is_empty() && n.chars().all(|c| c.is_ascii_digit()) => head,
        _ => stem,
    };
    let (bearing, level) = stem.rsplit_once('-')?;
    Some((seq, bearing.to_string(), level.to_string()))
}

/// A bearing's drop-plot samples while they stream past, decimated:
/// (t s, rotor rpm, normal force N, inner-race rpm).
pub(crate) type DropPoints = StrideDecimator<(f64, f64, f64, f64)>;

/// The drop-plot traces of the bearings `names` from their samples; rows
/// with a value that is not a number are left out.
pub(crate) fn drop_traces<'a>(
    names: impl Iterator<Item = &'a str>,
    points: Vec<DropPoints>,
) -> Vec<DropTrace> {
    names
        .zip(points)
        .map(|(name, d)| {
            let pts: Vec<(f64, f64, f64, f64)> = d
                .into_vec()
                .into_iter()
                .filter(|p| p.1.is_finite() && p.2.is_finite() && p.3.is_finite())
                .collect();
            DropTrace {
                bearing: name.to_string(),
                t_s: pts.iter().map(|p| p.0).collect(),
                rotor_speed_rpm: pts.iter().map(|p| p.1).collect(),
                normal_force_n: pts.iter().map(|p| p.2).collect(),
                race_speed_rpm: pts.iter().map(|p| p.3).collect(),
            }
        })
        .collect()
}

/// What a second pass over a log gives the figures: its instants, and the
/// time series of `plot drop` (decimated).
#[derive(Default)]
struct LogExtras {
    events: Vec<DropEvent>,
    /// Per bearing, for `plot drop`.
    drop: Vec<DropPoints>,
}

/// Reads `log` once more for the instants it records (see the module
/// documentation) and, with `drop`, each bearing's normal force and
/// inner-race speed and the rotor speed. A log on standard input cannot be
/// read twice: no instants.
fn log_extras(log: &Path, opts: &AnalyzeOptions, drop: bool) -> Result<LogExtras, Failure> {
    let mut extras = LogExtras::default();
    if log == Path::new("-") {
        return Ok(extras);
    }
    let src = LogSource::open(log, opts.delimiter)?;
    let mut opts = opts.clone();
    if opts.clearances.all_m.is_none() {
        // The mapping's checks want a clearance; nothing here uses it.
        opts.clearances.all_m = Some(1.0);
    }
    let lay = touchdown_droplog::layout(&src, &opts)?;
    let header = src.header.clone();
    let mut columns = Vec::new();
    let mut lenient = Vec::new();
    let mut slot = |c: Option<usize>, soft: bool| {
        c.map(|c| {
            columns.push(c);
            if soft {
                lenient.push(c);
            }
            columns.len() - 1
        })
    };
    let t_slot = slot(lay.t_col.map(|(c, _)| c), false);
    let t_scale = lay.t_col.map_or(1.0, |(_, k)| k);
    let amb_slot = slot(lay.amb_col, true);
    let trip = capture_trip(log);
    let seq_slot = slot(trip.as_ref().and_then(|_| header.find("seq")), true);
    let mut drop_slots = Vec::new();
    if drop {
        let speed = lay.speed_col.ok_or_else(|| {
            anyhow!(
                "{}: plot drop needs the rotor speed (a speed_rpm column)",
                log.display()
            )
        })?;
        let speed_slot = slot(Some(speed), true);
        for b in &lay.bearings {
            let find = |what: &str| {
                let name = format!("{}_{what}", b.name);
                header.find(&name).ok_or_else(|| {
                    anyhow!(
                        "{}: plot drop needs the column {name} (touchdown simulate --out writes it)",
                        log.display()
                    )
                })
            };
            let force = slot(Some(find("normal_force_n")?), true);
            let race = slot(Some(find("race_speed_rpm")?), true);
            drop_slots.push((speed_slot, force, race));
            extras.drop.push(StrideDecimator::new(MAX_POINTS));
        }
    }
    let (Some(t_slot), true) = (t_slot, amb_slot.is_some() || seq_slot.is_some() || drop) else {
        return Ok(extras);
    };
    let plan = ReadPlan::with_lenient(&header, src.delimiter, &columns, &lenient);
    let mut amb_prev: Option<bool> = None;
    for_each_row(src, &plan, 0, |row| {
        let Ok(v) = row.values else {
            return Ok(Flow::Continue);
        };
        let t = v[t_slot] * t_scale;
        let room = extras.events.len() < MAX_EVENTS;
        if let Some(k) = amb_slot {
            let a = v[k];
            if a.is_finite() {
                let on = a >= 0.5;
                match amb_prev {
                    Some(true) if !on && room => extras.events.push(DropEvent {
                        kind: DropEventKind::Delevitation,
                        t_s: t,
                        detail: String::new(),
                    }),
                    Some(false) if on && room => extras.events.push(DropEvent {
                        kind: DropEventKind::Relevitation,
                        t_s: t,
                        detail: String::new(),
                    }),
                    _ => {}
                }
                amb_prev = Some(on);
            }
        }
        if let (Some(k), Some((seq, bearing, level))) = (seq_slot, &trip) {
            if room && v[k] == *seq as f64 {
                extras.events.push(DropEvent {
                    kind: DropEventKind::Trip,
                    t_s: t,
                    detail: format!("{bearing}, {level}"),
                });
            }
        }
        for ((speed, force, race), d) in drop_slots.iter().zip(&mut extras.drop) {
            let get = |k: &Option<usize>| k.map_or(f64::NAN, |k| v[k]);
            d.push((t, get(speed), get(force), get(race)));
        }
        Ok(Flow::Continue)
    })?;
    Ok(extras)
}

/// Where a log has its bearings' housing displacements, for `plot orbit
/// --relative-to-housing`: the time column and its factor to seconds, and
/// per bearing of the log (in its order) the columns `<bearing>_housing_x`,
/// `<bearing>_housing_y` (unit suffix `_m`, `_mm`, `_um`, else the log's
/// length unit).
struct HousingColumns {
    t_col: (usize, f64),
    housings: Vec<touchdown_droplog::BearingColumns>,
}

/// The housing columns of `log`, or what it lacks (checked before the log
/// is read).
fn housing_columns(log: &Path, opts: &AnalyzeOptions) -> Result<HousingColumns, Failure> {
    if log == Path::new("-") {
        return Err(anyhow!(
            "plot orbit --relative-to-housing reads a log file, not standard input"
        )
        .into());
    }
    let src = LogSource::open(log, opts.delimiter)?;
    let mut lay_opts = opts.clone();
    if lay_opts.clearances.all_m.is_none() {
        // The mapping's checks want a clearance; nothing here uses it.
        lay_opts.clearances.all_m = Some(1.0);
    }
    let lay = touchdown_droplog::layout(&src, &lay_opts)?;
    let (mut housings, mut missing) = (Vec::new(), Vec::new());
    for b in &lay.bearings {
        match touchdown_droplog::housing_columns(&src.header, &b.name, opts.length_unit) {
            Ok(h) => housings.push(h),
            Err([x, y]) => {
                missing.push(format!("{x}_m"));
                missing.push(format!("{y}_m"));
            }
        }
    }
    if !missing.is_empty() {
        return Err(anyhow!(
            "{}: --relative-to-housing needs the housing's displacement, the columns {} (touchdown simulate --out writes them)",
            log.display(),
            missing.join(", ")
        )
        .into());
    }
    let t_col = lay.t_col.ok_or_else(|| {
        anyhow!(
            "{}: --relative-to-housing needs a time column to find the orbit's rows",
            log.display()
        )
    })?;
    Ok(HousingColumns { t_col, housings })
}

/// Takes the housing's displacement out of each orbit of `traces` (one per
/// bearing of the log, in its order): reads `log` once more for the
/// columns `cols` on the rows of the orbit's samples, found by their time.
fn subtract_housings(
    log: &Path,
    opts: &AnalyzeOptions,
    cols: &HousingColumns,
    traces: &mut [OrbitTrace],
) -> Result<(), Failure> {
    let src = LogSource::open(log, opts.delimiter)?;
    let (t_col, t_scale) = cols.t_col;
    let mut columns = vec![t_col];
    for h in &cols.housings {
        columns.push(h.x);
        columns.push(h.y);
    }
    let plan = ReadPlan::with_lenient(&src.header, src.delimiter, &columns, &[]);
    let mut next = vec![0usize; traces.len()];
    for_each_row(src, &plan, 0, |row| {
        let Ok(v) = row.values else {
            return Ok(Flow::Continue);
        };
        let t = v[0] * t_scale;
        let mut done = true;
        for (b, (trace, k)) in traces.iter_mut().zip(&mut next).enumerate() {
            if trace.t_s.get(*k) == Some(&t) {
                let h = &cols.housings[b];
                trace.x_m[*k] -= v[1 + 2 * b] * h.x_unit.to_metres();
                trace.y_m[*k] -= v[2 + 2 * b] * h.y_unit.to_metres();
                *k += 1;
            }
            done &= *k == trace.t_s.len();
        }
        Ok(if done { Flow::Stop } else { Flow::Continue })
    })?;
    if let Some((trace, k)) = traces
        .iter()
        .zip(&next)
        .find(|(trace, k)| **k < trace.t_s.len())
    {
        return Err(anyhow!(
            "{}: bearing {}: no housing displacement on the row of t = {} s",
            log.display(),
            trace.bearing,
            trace.t_s[*k]
        )
        .into());
    }
    Ok(())
}

/// `plot drop`.
fn run_drop(a: &DropArgs) -> Result<(), Failure> {
    touchdown_plot::OutputFormat::from_path(&a.out)?;
    if a.log == Path::new("-") {
        return Err(anyhow!("plot drop reads a log file, not standard input").into());
    }
    let opts = AnalyzeOptions::default();
    let extras = log_extras(&a.log, &opts, true)?;
    let src = LogSource::open(&a.log, opts.delimiter)?;
    let mut lay_opts = opts.clone();
    lay_opts.clearances.all_m = Some(1.0);
    let lay = touchdown_droplog::layout(&src, &lay_opts)?;
    let traces = drop_traces(lay.bearings.iter().map(|b| b.name.as_str()), extras.drop);
    touchdown_plot::drop_plot(
        &a.out,
        &title(&a.title, &a.log, "contact force and speeds"),
        &traces,
        &extras.events,
    )?;
    errln!("touchdown: wrote {}", a.out.display())?;
    if a.json {
        let v = serde_json::json!({
            "out": a.out.display().to_string(),
            "bearings": lay.bearings.iter().map(|b| b.name.as_str()).collect::<Vec<_>>(),
        });
        outln!("{}", serde_json::to_string_pretty(&v)?)?;
    }
    Ok(())
}

pub fn run(cmd: &PlotCommand) -> Result<(), Failure> {
    let (log, out, want_orbit, json) = match cmd {
        PlotCommand::Orbit(a) => (&a.log.log, &a.out, true, a.json),
        PlotCommand::Vval(a) => (&a.log.log, &a.out, false, a.json),
        PlotCommand::Drop(a) => return run_drop(a),
    };
    // Refuse a bad output name before reading a long log.
    touchdown_plot::OutputFormat::from_path(out)?;
    let opts = match cmd {
        PlotCommand::Orbit(a) => a.log.columns.options()?,
        PlotCommand::Vval(a) => a.log.options()?,
        PlotCommand::Drop(_) => AnalyzeOptions::default(),
    };
    let housing = match cmd {
        PlotCommand::Orbit(a) if a.relative_to_housing => Some(housing_columns(log, &opts)?),
        _ => None,
    };
    let mut traces = Traces {
        want_orbit,
        ..Traces::default()
    };
    let report = analyze(log, &opts, &mut traces)?;
    for w in &report.warnings {
        errln!("touchdown: warning: {w}")?;
    }
    let fs = report.fs_hz;
    let events = log_extras(log, &opts, false)?.events;
    match cmd {
        PlotCommand::Drop(_) => {}
        PlotCommand::Orbit(a) => {
            let mut traces: Vec<OrbitTrace> = report
                .bearings
                .iter()
                .zip(traces.orbit)
                .map(|(b, d)| {
                    let pts = d.into_vec();
                    OrbitTrace {
                        bearing: b.name.clone(),
                        clearance_m: b.severity.clearance_m,
                        t_s: pts.iter().map(|p| p.0).collect(),
                        x_m: pts.iter().map(|p| p.1).collect(),
                        y_m: pts.iter().map(|p| p.2).collect(),
                    }
                })
                .collect();
            if let Some(cols) = &housing {
                subtract_housings(log, &opts, cols, &mut traces)?;
            }
            let units = match a.units {
                Units::Um => OrbitUnits::Micrometres,
                Units::Clearance => OrbitUnits::Clearance,
            };
            let what = if a.relative_to_housing {
                "rotor-centre orbits, relative to the housings"
            } else {
                "rotor-centre orbits"
            };
            touchdown_plot::orbit_plot_with(
                out,
                &title(&a.title, log, what),
                &traces,
                &OrbitOptions {
                    units,
                    events,
                    relative_to_housing: a.relative_to_housing,
                },
            )?;
        }
        PlotCommand::Vval(a) => {
            let traces: Vec<VvalTrace> = report
                .bearings
                .iter()
                .zip(traces.vval)
                .map(|(b, d)| {
                    let s = &b.severity;
                    let scale = fs / s.window as f64;
                    let pts = d.into_vec();
                    let win_s = s.window as f64 / fs;
                    VvalTrace {
                        bearing: b.name.clone(),
                        t_s: pts.iter().map(|p| p.0).collect(),
                        sliding_per_s: pts.iter().map(|p| p.1 * scale).collect(),
                        windows: s
                            .dval
                            .iter()
                            .enumerate()
                            .map(|(j, d)| TumblingWindow {
                                t_start_s: report.event.start_s + j as f64 * win_s,
                                t_end_s: report.event.start_s + (j + 1) as f64 * win_s,
                                vval_per_s: d * scale,
                            })
                            .collect(),
                    }
                })
                .collect();
            let what = format!(
                "Vval (n = {} at {} Hz)",
                report.bearings.first().map_or(0, |b| b.severity.window),
                fs
            );
            touchdown_plot::vval_plot_with(
                out,
                &title(&a.title, log, &what),
                &traces,
                a.setpoint,
                &events,
            )?;
        }
    }
    errln!("touchdown: wrote {}", out.display())?;
    if json {
        let bearings: Vec<serde_json::Value> = report
            .bearings
            .iter()
            .map(|b| {
                serde_json::json!({
                    "name": b.name,
                    "clearance_m": b.severity.clearance_m,
                })
            })
            .collect();
        let v = serde_json::json!({
            "out": out.display().to_string(),
            "fs_hz": fs,
            "bearings": bearings,
        });
        outln!("{}", serde_json::to_string_pretty(&v)?)?;
    }
    Ok(())
}
