//! Running a study on all cores.

use crate::plan::{Plan, Run, Shard};
use crate::progress::{Progress, ProgressMode};
use crate::results::{value_text, Manifest, ResultsError, ResultsTable, RunRecord, RunStatus};
use crate::spec::StudySpec;
use rayon::prelude::*;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

/// What one run gives: its metrics (in the order of the metric names), or
/// why it failed (the integrator gave up, a non-finite state, ...).
pub type RunOutcome = Result<Vec<f64>, String>;

/// Counts of a finished invocation.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct StudySummary {
    /// Runs of this shard in the study.
    pub in_shard: usize,
    /// Already in the table when this invocation started.
    pub skipped: usize,
    /// Run now.
    pub ran: usize,
    /// Of those, failed.
    pub failed: usize,
    /// The runs that failed now: run index and reason, in the order they
    /// finished.
    pub failures: Vec<(usize, String)>,
}

/// Runs the runs of `shard` that `dir` does not hold yet, on `threads`
/// threads (0: all cores), writing each result as it finishes. A run that
/// fails or panics is recorded as failed with its reason; the study goes
/// on. `progress` ([`ProgressMode`], or `true`/`false`) shows the runs
/// done on standard error.
#[allow(clippy::too_many_arguments)]
pub fn run_study<F>(
    spec: &StudySpec,
    plan: &Plan,
    dir: &Path,
    shard: Shard,
    threads: usize,
    metric_names: &[String],
    progress: impl Into<ProgressMode>,
    run: F,
) -> Result<StudySummary, ResultsError>
where
    F: Fn(&Run) -> RunOutcome + Sync,
{
    let manifest = Manifest {
        study: spec.name.clone(),
        fingerprint: spec.fingerprint(),
        code_version: Manifest::code_version(),
        shard: shard.to_string(),
        runs_total: plan.runs.len(),
        axes: plan.axes.clone(),
        log_axes: spec.axes.iter().map(|a| a.logarithmic).collect(),
        combine: match spec.combine {
            crate::spec::Combine::Grid => "grid".into(),
            crate::spec::Combine::Zip => "zip".into(),
        },
        metrics: metric_names.to_vec(),
        rig_path: spec.rig_path.display().to_string(),
        study_rig_path: spec
            .replaced_rig_path
            .as_ref()
            .map(|p| p.display().to_string()),
        study_text: spec.text.clone(),
        rig_text: spec.rig_text.clone(),
    };
    let mut table = ResultsTable::open(dir, &manifest)?;
    let in_shard: Vec<&Run> = plan.shard(shard).collect();
    let pending: Vec<&Run> = in_shard
        .iter()
        .copied()
        .filter(|r| !table.done().contains_key(&r.index))
        .collect();
    let mut summary = StudySummary {
        in_shard: in_shard.len(),
        skipped: in_shard.len() - pending.len(),
        ..StudySummary::default()
    };
    let bar = Progress::new("study", "runs", pending.len() as u64, progress.into());
    let threads =
        touchdown_severity::resolve_threads(threads).map_err(|message| ResultsError::Invalid {
            path: dir.to_path_buf(),
            message,
        })?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| ResultsError::Invalid {
            path: dir.to_path_buf(),
            message: format!("cannot start {threads} threads: {e}"),
        })?;
    let n_metrics = metric_names.len();
    let (tx, rx) = crossbeam_channel::bounded::<RunRecord>(64);
    let mut write_error = None;
    // Set when the table cannot be written: the runs still queued are not
    // started (their results could not be kept).
    let stop = AtomicBool::new(false);
    std::thread::scope(|scope| {
        scope.spawn(|| {
            pool.install(|| {
                pending.par_iter().for_each_with(tx, |tx, r| {
                    if stop.load(Ordering::Relaxed) {
                        return;
                    }
                    let outcome = catch_unwind(AssertUnwindSafe(|| run(r))).unwrap_or_else(|p| {
                        let what = p
                            .downcast_ref::<&str>()
                            .map(|s| s.to_string())
                            .or_else(|| p.downcast_ref::<String>().cloned())
                            .unwrap_or_else(|| "unknown".into());
                        Err(format!("panic: {what}"))
                    });
                    let (status, reason, metrics) = match outcome {
                        Ok(m) if m.len() == n_metrics => (RunStatus::Ok, String::new(), m),
                        Ok(m) => (
                            RunStatus::Failed,
                            format!("gave {} metrics, expected {n_metrics}", m.len()),
                            vec![f64::NAN; n_metrics],
                        ),
                        Err(e) => (RunStatus::Failed, e, vec![f64::NAN; n_metrics]),
                    };
                    let _ = tx.send(RunRecord {
                        index: r.index,
                        point: r.point,
                        replicate: r.replicate,
                        seed: r.seed,
                        values: r.values.iter().map(value_text).collect(),
                        status,
                        reason,
                        metrics,
                    });
                });
            });
        });
        for rec in rx.iter() {
            if write_error.is_some() {
                continue;
            }
            summary.ran += 1;
            let failed = rec.status == RunStatus::Failed;
            summary.failed += usize::from(failed);
            if failed {
                summary.failures.push((rec.index, rec.reason.clone()));
            }
            if let Err(e) = table.append(&rec) {
                write_error = Some(e);
                stop.store(true, Ordering::Relaxed);
            }
            bar.inc(failed);
        }
    });
    bar.finish();
    match write_error {
        Some(e) => Err(e),
        None => {
            table.into_run_order()?;
            Ok(summary)
        }
    }
}
