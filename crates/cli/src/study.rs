//! `touchdown study`: parametric studies over the drop simulator.
//!
//! `run` runs a study file (or one shard of it) on all cores into a results
//! folder, resuming what an earlier invocation left; `merge` joins shards'
//! folders; `plot` draws a results folder.
//!
//! A run of a study is the drop of `touchdown simulate`: the study's rig
//! (or the rig of `--rig`, which replaces it for the whole study) with the
//! run's rig values set by key path (as `--set`), the `[scenario]`
//! table with the run's `scenario.*` values as the [`DropSpec`], and, when
//! the study has `replicates > 1`, replicate `k` of it as member `k` of
//! `simulate --ensemble` ([`DropSpec::replicate`]). Its metrics are
//! [`DropSummary::metrics`]: per backup bearing `<name>.vval`, `.vvala`,
//! `.vval_sliding_max`, `.first_contact_s`, `.max_penetration_m`,
//! `.max_normal_force_n`, the regime times (`.rocking_s`, `.bouncing_s`,
//! `.forward_whirl_s`, `.backward_whirl_s`, `.free_s`), `.speed_match_s`,
//! `.final_race_speed_rpm`, then `final_speed_rpm`; a figure that does not
//! exist (never touched, never matched) is an empty cell.

use crate::Failure;
use anyhow::anyhow;
use clap::{Args, Subcommand};
use std::path::{Path, PathBuf};
use std::time::Instant;
use toml::{Table, Value};
use touchdown_sim::{apply, rig_with_overrides};
use touchdown_sim::{run_drop, DropSpec, DropSummary, Rig};
use touchdown_study::value_text;
use touchdown_study::SCENARIO_PREFIX;
use touchdown_study::{run_study, Plan, Run, Shard, ShardSource, StudyError, StudySpec};

#[derive(Subcommand, Debug)]
pub enum StudyCommand {
    /// Check a study file as `run` does (every run's rig and drop), and
    /// say what it would run, without running anything.
    Check(CheckArgs),
    /// Run a study file (or one shard of it) on all cores, writing each
    /// finished drop to DIR/results.csv at once; a second invocation skips
    /// the runs already there, so an interrupted study resumes.
    Run(RunArgs),
    /// Join the results folders of a study's shards into one, checking that
    /// every run is there exactly once.
    Merge(MergeArgs),
    /// Heat maps (two or more axes) or line plots (one axis, or zipped) of a
    /// results folder, one figure per metric.
    Plot(PlotArgs),
}

#[derive(Args, Debug)]
pub struct RunArgs {
    /// The study file (see configs/studies/).
    pub study: PathBuf,
    /// The results folder (manifest.toml, results.csv). `{shard}` in it
    /// becomes `I-of-N`, so that the shards of an array get one folder
    /// each from one command line.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Run only shard I of N (1-based; runs with index % N == I-1), or
    /// `auto/N`: shard K+1 of N for the 0-based array index K in
    /// SLURM_ARRAY_TASK_ID (Slurm job array) or JOB_COMPLETION_INDEX
    /// (Kubernetes Indexed Job). Without it, the whole study (refused
    /// inside an array task).
    #[arg(long, value_name = "I/N|auto/N")]
    pub shard: Option<String>,
    /// Worker threads (0: all cores). Results do not depend on it.
    #[arg(long, value_name = "N", default_value_t = 0, value_parser = crate::threads_arg)]
    pub threads: usize,
    /// No progress on stderr (a bar when stderr is a terminal, else a
    /// line every --progress-interval-s and one at the end).
    #[arg(long)]
    pub no_progress: bool,
    /// Seconds between progress lines when stderr is not a terminal
    /// (default 5; for tests and scripts).
    #[arg(long, value_name = "S", value_parser = crate::progress_interval_arg)]
    pub progress_interval_s: Option<f64>,
    /// One JSON object on stdout at the end instead of the summary
    /// (progress stays on stderr).
    #[arg(long)]
    pub json: bool,
    /// Run the study on this rig file instead of the one its `rig =` names
    /// (the axes must address keys of this rig). The results folder's
    /// manifest records both.
    #[arg(long, value_name = "RIG.toml")]
    pub rig: Option<PathBuf>,
    /// Also write the results table as Parquet (`results.parquet`, units
    /// in the column metadata); `csv` (the default): results.csv only.
    #[arg(long, value_name = "csv|parquet", default_value = "csv")]
    pub format: touchdown_droplog::WriteFormat,
}

#[derive(Args, Debug)]
pub struct CheckArgs {
    /// The study file.
    pub study: PathBuf,
    /// Check it on this rig file instead of the one its `rig =` names.
    #[arg(long, value_name = "RIG.toml")]
    pub rig: Option<PathBuf>,
    /// One JSON object instead of the summary.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug)]
pub struct MergeArgs {
    /// The shards' results folders.
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// The merged folder.
    #[arg(long)]
    pub out: PathBuf,
    /// Also write the results table as Parquet (`results.parquet`, units
    /// in the column metadata); `csv` (the default): results.csv only.
    #[arg(long, value_name = "csv|parquet", default_value = "csv")]
    pub format: touchdown_droplog::WriteFormat,
    /// One JSON object instead of the summary.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug)]
pub struct PlotArgs {
    /// A results folder (of `study run` or `study merge`).
    pub dir: PathBuf,
    /// Output file, .png or .svg; with several metrics, FIG-<metric>.png each.
    #[arg(long, value_name = "FIG")]
    pub out: PathBuf,
    /// Plot only this metric (repeatable; default all).
    #[arg(long = "metric", value_name = "NAME")]
    pub metrics: Vec<String>,
    /// Also print one JSON object: the results folder and the files
    /// written.
    #[arg(long)]
    pub json: bool,
}

fn bad(msg: impl std::fmt::Display) -> Failure {
    Failure {
        status: 2,
        error: anyhow!("{msg}"),
    }
}

/// The scenario rule of study files: the table must be a [`DropSpec`].
fn check_scenario(t: &Table) -> Result<(), String> {
    DropSpec::from_table(t).map(|_| ())
}

/// What one run simulates.
struct Prepared {
    rig: Rig,
    drop: DropSpec,
}

/// The rig and drop of every run of the study, so that a combination of
/// values the rig or the scenario refuses stops the study before any run
/// (the study file's check tries each value on its own).
///
/// The drops' seed is the `[scenario]`'s `seed`, or else the study's
/// `seed`; giving both is refused.
fn prepare(spec: &StudySpec, plan: &Plan) -> Result<Vec<Prepared>, String> {
    let file: Table = spec.text.parse().map_err(|e| format!("{e}"))?;
    let mut scenario = spec.scenario.clone();
    let seed_axis = plan.axes.iter().any(|a| a == "scenario.seed");
    match (
        file.contains_key("seed"),
        scenario.contains_key("seed") || seed_axis,
    ) {
        (true, true) => {
            return Err(
                "seed is given twice (at the top, and in [scenario] or as the axis scenario.seed): give it once"
                    .into(),
            )
        }
        (true, false) => {
            let seed = i64::try_from(spec.seed)
                .map_err(|_| format!("seed = {} does not fit a TOML integer", spec.seed))?;
            scenario.insert("seed".into(), Value::Integer(seed));
        }
        _ => {}
    }
    let describe = |run: &Run| {
        plan.axes
            .iter()
            .zip(&run.values)
            .map(|(a, v)| format!("{a} = {}", value_text(v)))
            .collect::<Vec<_>>()
            .join(", ")
    };
    plan.runs
        .iter()
        .map(|run| {
            let mut table = scenario.clone();
            let mut sets = Vec::new();
            for (path, v) in plan.axes.iter().zip(&run.values) {
                match path.strip_prefix(SCENARIO_PREFIX) {
                    Some(key) => {
                        apply(&mut table, key, v).map_err(|e| format!("axis {path}: {e}"))?;
                    }
                    None => sets.push((path.clone(), v.clone())),
                }
            }
            let what = || format!("run {} ({})", run.index, describe(run));
            let drop =
                DropSpec::from_table(&table).map_err(|e| format!("{}: [scenario]: {e}", what()))?;
            let drop = if spec.replicates > 1 {
                drop.replicate(run.replicate as u64)
            } else {
                drop
            };
            let rig = rig_with_overrides(&spec.rig_text, &sets)
                .map_err(|e| format!("{}: rig {}: {e}", what(), spec.rig_path.display()))?;
            drop.check_on(&rig)
                .map_err(|e| format!("{}: [scenario]: {e}", what()))?;
            Ok(Prepared { rig, drop })
        })
        .collect()
}

/// `--out` with `{shard}` replaced by `I-of-N`.
fn out_dir(out: &Path, shard: Shard) -> Result<PathBuf, Failure> {
    let text = out
        .to_str()
        .ok_or_else(|| bad(format!("--out {}: not valid UTF-8", out.display())))?;
    Ok(PathBuf::from(text.replace(
        "{shard}",
        &format!("{}-of-{}", shard.index, shard.count),
    )))
}

/// The metrics of one drop in the order of `names`.
fn metrics_in_order(summary: &DropSummary, names: &[String]) -> Result<Vec<f64>, String> {
    let got = summary.metrics();
    if got.len() == names.len() && got.iter().zip(names).all(|((n, _), m)| n == m) {
        return Ok(got.into_iter().map(|(_, v)| v).collect());
    }
    let got: Vec<String> = got.into_iter().map(|(n, _)| n).collect();
    Err(format!(
        "the drop gave metrics {} instead of the study's {} (a run changed the backup bearings?)",
        got.join(","),
        names.join(",")
    ))
}

/// Reads and checks a study file, on `rig` instead of its own when given:
/// I/O errors exit 1, the rest 2.
fn read_study(path: &Path, rig: Option<&Path>) -> Result<StudySpec, Failure> {
    StudySpec::from_file_on(path, rig, &check_scenario).map_err(|e| match e {
        StudyError::Io { .. } => Failure {
            status: 1,
            error: e.into(),
        },
        StudyError::Invalid { .. } => bad(e),
    })
}

fn check_cmd(a: &CheckArgs) -> Result<(), Failure> {
    let spec = read_study(&a.study, a.rig.as_deref())?;
    let plan = Plan::of(&spec);
    let prepared = prepare(&spec, &plan).map_err(|e| bad(format!("{}: {e}", a.study.display())))?;
    let shape: Vec<String> = spec
        .axes
        .iter()
        .map(|x| x.values.len().to_string())
        .collect();
    let combine = match spec.combine {
        touchdown_study::Combine::Grid if shape.len() == 1 => format!("{} points", shape[0]),
        touchdown_study::Combine::Grid => format!("{} grid", shape.join(" x ")),
        touchdown_study::Combine::Zip => format!("{} zipped", shape[0]),
    };
    let simulated: f64 = prepared
        .iter()
        .map(|p| p.drop.delevitation_s + p.drop.duration_s)
        .sum();
    // To the millisecond: a sum of run lengths, not float noise.
    let simulated = (simulated * 1e3).round() / 1e3;
    let names = DropSummary::metric_names(&prepared[0].rig);
    let bearings: Vec<&str> = prepared[0]
        .rig
        .backup_bearings
        .iter()
        .map(|b| b.name.as_str())
        .collect();
    let figures: Vec<&str> = bearings
        .first()
        .map(|b| {
            names
                .iter()
                .filter_map(|n| n.strip_prefix(b).and_then(|n| n.strip_prefix('.')))
                .collect()
        })
        .unwrap_or_default();
    if a.json {
        let axes: Vec<serde_json::Value> = spec
            .axes
            .iter()
            .map(|x| {
                serde_json::json!({
                    "path": x.path,
                    "values": serde_json::to_value(&x.values).unwrap_or_default(),
                    "logarithmic": x.logarithmic,
                })
            })
            .collect();
        let report = serde_json::json!({
            "study": spec.name,
            "file": a.study.display().to_string(),
            "runs": plan.runs.len(),
            "combine": match spec.combine {
                touchdown_study::Combine::Grid => "grid",
                touchdown_study::Combine::Zip => "zip",
            },
            "replicates": spec.replicates,
            "rig": spec.rig_path.display().to_string(),
            "study_rig": spec.replaced_rig_path.as_ref().map(|p| p.display().to_string()),
            "axes": axes,
            "simulated_s": simulated,
            "backup_bearings": bearings,
            "metrics": names,
        });
        outln!("{}", serde_json::to_string_pretty(&report)?)?;
        return Ok(());
    }
    outln!(
        "study \"{}\" ({}): {} runs ({combine}, {} replicate{} each), rig {}{}",
        spec.name,
        a.study.display(),
        plan.runs.len(),
        spec.replicates,
        if spec.replicates == 1 { "" } else { "s" },
        spec.rig_path.display(),
        instead(&spec)
    )?;
    for x in &spec.axes {
        let shown: Vec<String> = if x.values.len() <= 6 {
            x.values.iter().map(value_text).collect()
        } else {
            let n = x.values.len();
            vec![
                value_text(&x.values[0]),
                value_text(&x.values[1]),
                "...".into(),
                value_text(&x.values[n - 1]),
            ]
        };
        outln!(
            "  {}: {} values{}: {}",
            x.path,
            x.values.len(),
            if x.logarithmic { ", logarithmic" } else { "" },
            shown.join(", ")
        )?;
    }
    outln!(
        "  {simulated} s simulated in all; {} metrics per run: per backup bearing ({}) {}; and final_speed_rpm",
        names.len(),
        bearings.join(", "),
        figures.join(", "),
    )?;
    Ok(())
}

/// ` (instead of the study's RIG)` when the study runs on another rig.
fn instead(spec: &StudySpec) -> String {
    spec.replaced_rig_path.as_ref().map_or(String::new(), |p| {
        format!(" (instead of the study's {})", p.display())
    })
}

fn run_cmd(a: &RunArgs) -> Result<(), Failure> {
    let spec = read_study(&a.study, a.rig.as_deref())?;
    let env = |k: &str| std::env::var(k).ok();
    let (shard, source) = Shard::resolve(a.shard.as_deref(), &env)
        .map_err(|e| bad(crate::flags::shard_message(&e)))?;
    let out = out_dir(&a.out, shard)?;
    let mut plan = Plan::of(&spec);
    let prepared = prepare(&spec, &plan).map_err(|e| bad(format!("{}: {e}", a.study.display())))?;
    // The table's seed column holds each drop's own seed (what
    // `touchdown simulate --seed` takes to repeat it).
    for (run, p) in plan.runs.iter_mut().zip(&prepared) {
        run.seed = p.drop.seed;
    }
    let names = DropSummary::metric_names(&prepared[0].rig);
    let start = Instant::now();
    let progress = touchdown_study::ProgressMode::new(a.no_progress, a.progress_interval_s);
    let summary = run_study(
        &spec,
        &plan,
        &out,
        shard,
        a.threads,
        &names,
        progress,
        |run: &Run| {
            let p = &prepared[run.index];
            let s = run_drop(&p.rig, &p.drop, |_| {}).map_err(|e| e.to_string())?;
            metrics_in_order(&s, &names)
        },
    )?;
    let wall = start.elapsed().as_secs_f64();
    let threads = if a.threads == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        a.threads
    };
    let from = match &source {
        ShardSource::Whole => String::new(),
        ShardSource::Given => format!(", shard {shard}"),
        ShardSource::Env { variable, value } => format!(", shard {shard} ({variable}={value})"),
    };
    let rate = if summary.ran == 0 {
        String::new()
    } else {
        format!(
            " in {wall:.1} s ({:.2} runs/s on {threads} thread{})",
            summary.ran as f64 / wall.max(1e-9),
            if threads == 1 { "" } else { "s" }
        )
    };
    let csv = out.join("results.csv");
    let parquet = if a.format == touchdown_droplog::WriteFormat::Parquet {
        Some(touchdown_study::write_results_parquet(&out)?)
    } else {
        None
    };
    if a.json {
        let failures: Vec<serde_json::Value> = summary
            .failures
            .iter()
            .map(|(index, error)| serde_json::json!({"run": index, "error": error}))
            .collect();
        let (shard_text, shard_from) = match &source {
            ShardSource::Whole => (None, None),
            ShardSource::Given => (Some(shard.to_string()), None),
            ShardSource::Env { variable, value } => {
                (Some(shard.to_string()), Some(format!("{variable}={value}")))
            }
        };
        let report = serde_json::json!({
            "study": spec.name,
            "file": a.study.display().to_string(),
            "rig": spec.rig_path.display().to_string(),
            "study_rig": spec.replaced_rig_path.as_ref().map(|p| p.display().to_string()),
            "shard": shard_text,
            "shard_from": shard_from,
            "runs_total": plan.runs.len(),
            "runs_in_shard": summary.in_shard,
            "already_done": summary.skipped,
            "run_now": summary.ran,
            "failed": summary.failed,
            "failures": failures,
            "out": out.display().to_string(),
            "results": csv.display().to_string(),
            "parquet": parquet.as_ref().map(|p| p.display().to_string()),
            "elapsed_s": wall,
            "threads": threads,
        });
        outln!("{}", serde_json::to_string_pretty(&report)?)?;
        return Ok(());
    }
    outln!(
        "study \"{}\"{}: {} runs{from}: {} in this shard, {} already done, {} run now ({} failed){rate}",
        spec.name,
        if spec.replaced_rig_path.is_some() {
            format!(" on rig {}{}", spec.rig_path.display(), instead(&spec))
        } else {
            String::new()
        },
        plan.runs.len(),
        summary.in_shard,
        summary.skipped,
        summary.ran,
        summary.failed,
    )?;
    outln!("results: {}", csv.display())?;
    if let Some(p) = parquet {
        outln!("results: {}", p.display())?;
    }
    Ok(())
}

pub fn run(cmd: &StudyCommand) -> Result<(), Failure> {
    match cmd {
        StudyCommand::Check(a) => check_cmd(a)?,
        StudyCommand::Run(a) => run_cmd(a)?,
        StudyCommand::Merge(a) => {
            let s = touchdown_study::merge(&a.dirs, &a.out)?;
            let parquet = if a.format == touchdown_droplog::WriteFormat::Parquet {
                Some(touchdown_study::write_results_parquet(&a.out)?)
            } else {
                None
            };
            if a.json {
                let report = serde_json::json!({
                    "folders": a.dirs.len(),
                    "out": a.out.display().to_string(),
                    "runs": s.runs,
                    "failed": s.failed,
                    "parquet": parquet.as_ref().map(|p| p.display().to_string()),
                });
                outln!("{}", serde_json::to_string_pretty(&report)?)?;
                return Ok(());
            }
            outln!(
                "merged {} folders into {}: {} runs ({} failed), none missing or duplicated",
                a.dirs.len(),
                a.out.display(),
                s.runs,
                s.failed
            )?;
            if let Some(p) = parquet {
                outln!("results: {}", p.display())?;
            }
        }
        StudyCommand::Plot(a) => {
            let files = touchdown_study::plot_study(&a.dir, &a.out, &a.metrics)?;
            for f in &files {
                errln!("touchdown: wrote {}", f.display())?;
            }
            if a.json {
                let v = serde_json::json!({
                    "dir": a.dir.display().to_string(),
                    "files": files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>(),
                });
                outln!("{}", serde_json::to_string_pretty(&v)?)?;
            }
        }
    }
    Ok(())
}
