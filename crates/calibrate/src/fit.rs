//! The fit: CMA-ES in normalised coordinates within the bounds, candidates
//! evaluated in parallel through the cache, then each parameter's profile.

use crate::cache::Cache;
use crate::error::CalibrationError;
use crate::evaluate::{evaluate, Evaluation};
use crate::file::Calibration;
use crate::parameter::reflect;
use cmaes::{CMAESOptions, DVector};
use rayon::prelude::*;
use serde::Serialize;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;
use touchdown_study::{Progress, ProgressMode};

/// How to run a calibration.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// The report folder (cache, report, plots).
    pub report_dir: PathBuf,
    /// Threads (0: all cores).
    pub threads: usize,
    /// Progress on stderr: a bar when stderr is a terminal, else a line
    /// every interval and one at the end (`calibration: 12/52 evaluations
    /// done (23 %), 0 failed, 8.1 s elapsed, about 27 s left, best objective
    /// 0.0123`), or nothing.
    pub progress: ProgressMode,
    /// Replaces the file's `optimiser.max_evaluations`.
    pub max_evaluations: Option<usize>,
}

/// The optimiser's state after a generation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HistoryPoint {
    /// The generation's number, as the optimiser counts them.
    pub generation: usize,
    /// Evaluations of the fit so far.
    pub evaluations: usize,
    /// The generation's best objective.
    pub generation_best: f64,
    /// The best objective so far.
    pub best: f64,
}

/// One parameter's profile: the objective along it, the others at the
/// best values.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Profile {
    /// The parameter's key path into the rig.
    pub key: String,
    /// `(value, normalised coordinate, objective)`, by coordinate.
    pub points: Vec<(f64, f64, f64)>,
    /// Largest objective on the profile minus the best.
    pub rise: f64,
    /// True when the rise stays below `optimiser.profile_rise` across the
    /// bounds: the observations do not constrain the parameter.
    pub flat: bool,
    /// The values round the best whose objective is within
    /// `profile_rise` of it (linear between profile points; a bound where
    /// the profile does not rise that far before it).
    pub within: (f64, f64),
}

/// A finished calibration.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// The starting point's evaluation.
    pub start: Evaluation,
    /// The best evaluation found (the optimiser's, or a profile point's).
    pub best: Evaluation,
    /// The optimiser's state after each generation.
    pub history: Vec<HistoryPoint>,
    /// One profile per parameter, in the calibration's order.
    pub profiles: Vec<Profile>,
    /// Evaluations simulated in this run.
    pub evaluated: usize,
    /// Evaluations found in the cache instead.
    pub cached: usize,
    /// Why the optimiser stopped.
    pub stopped: String,
    /// Wall-clock time of the calibration, s.
    pub wall_s: f64,
    /// True when a profile point was better than the optimiser's best (the
    /// best is then that point).
    pub improved_by_profile: bool,
    /// The cache file.
    pub cache_path: PathBuf,
}

/// Evaluations through the cache, counted, with their progress.
struct Evaluator<'a> {
    cal: &'a Calibration,
    cache: Cache,
    evaluated: AtomicUsize,
    cached: AtomicUsize,
    progress: Progress,
    best: Mutex<f64>,
    write_error: Mutex<Option<CalibrationError>>,
}

impl Evaluator<'_> {
    fn eval(&self, values: &[f64]) -> Evaluation {
        let e = match self.cache.get(values) {
            Some(e) => {
                self.cached.fetch_add(1, Ordering::Relaxed);
                e
            }
            None => {
                let e = evaluate(self.cal, values);
                if let Err(err) = self.cache.put(&e) {
                    if let Ok(mut w) = self.write_error.lock() {
                        w.get_or_insert(err);
                    }
                }
                self.evaluated.fetch_add(1, Ordering::Relaxed);
                e
            }
        };
        if let Ok(mut b) = self.best.lock() {
            if e.objective < *b {
                *b = e.objective;
                self.progress
                    .set_note(format!("best objective {:.4}", e.objective));
            }
        }
        // An evaluation fails when a drop of it cannot be simulated at all.
        let failed = e
            .observations
            .iter()
            .any(|f| f.failed_members == self.cal.ensemble);
        self.progress.inc(failed);
        e
    }

    fn values(&self, u: &[f64]) -> Vec<f64> {
        self.cal
            .parameters
            .iter()
            .zip(u)
            .map(|(p, &u)| p.value(reflect(u)))
            .collect()
    }
}

/// Runs the calibration `cal`.
pub fn calibrate(cal: &Calibration, opts: &RunOptions) -> Result<Outcome, CalibrationError> {
    let t0 = Instant::now();
    let threads =
        touchdown_severity::resolve_threads(opts.threads).map_err(CalibrationError::Threads)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| CalibrationError::Threads(format!("cannot start {threads}: {e}")))?;
    let o = &cal.optimiser;
    let max_evals = opts.max_evaluations.unwrap_or(o.max_evaluations).max(1);
    let n = cal.parameters.len();
    let profile_len = n * (o.profile_points + 6);
    // At most: the start, the optimiser's budget, the fitted point and
    // the profiles; corrected once the optimiser has stopped.
    let progress = Progress::new(
        "calibration",
        "evaluations",
        (max_evals + 2 + profile_len) as u64,
        opts.progress,
    );
    let ev = Evaluator {
        cal,
        cache: Cache::open(&opts.report_dir, cal)?,
        evaluated: AtomicUsize::new(0),
        cached: AtomicUsize::new(0),
        progress,
        best: Mutex::new(f64::INFINITY),
        write_error: Mutex::new(None),
    };
    let start_values: Vec<f64> = cal.parameters.iter().map(|p| p.start).collect();
    let start = pool.install(|| ev.eval(&start_values));
    if start
        .observations
        .iter()
        .all(|f| f.failed_members == cal.ensemble)
    {
        let why = start
            .observations
            .first()
            .map(|f| f.simulated.clone())
            .unwrap_or_default();
        return Err(CalibrationError::Simulation(why));
    }
    let u0: Vec<f64> = cal
        .parameters
        .iter()
        .map(|p| p.coordinate(p.start))
        .collect();
    let mut options = CMAESOptions::new(u0, o.initial_step)
        .max_function_evals(max_evals)
        .seed(o.seed)
        .fun_target(0.0);
    if let Some(p) = o.population {
        options = options.population_size(p);
    }
    let objective = |u: &DVector<f64>| ev.eval(&ev.values(u.as_slice())).objective;
    let mut es = options
        .build(objective)
        .map_err(|e| CalibrationError::Invalid {
            file: cal.path.clone(),
            key: "optimiser".into(),
            reason: format!("{e:?}"),
        })?;
    let mut history = Vec::new();
    let mut best_so_far = start.objective;
    let stopped = pool.install(|| loop {
        let done = es.next_parallel();
        let gen_best = es.current_best_individual().map_or(f64::NAN, |b| b.value);
        if gen_best < best_so_far {
            best_so_far = gen_best;
        }
        history.push(HistoryPoint {
            generation: es.generation(),
            evaluations: es.function_evals(),
            generation_best: gen_best,
            best: best_so_far,
        });
        if let Some(d) = done {
            break format!("{:?}", d.reasons);
        }
    });
    let best_u: Vec<f64> = es
        .overall_best_individual()
        .map(|b| b.point.iter().copied().collect())
        .unwrap_or_else(|| {
            cal.parameters
                .iter()
                .map(|p| p.coordinate(p.start))
                .collect()
        });
    let optimiser_evals = ev.evaluated.load(Ordering::Relaxed) + ev.cached.load(Ordering::Relaxed);
    drop(es);
    ev.progress
        .set_total((optimiser_evals + 1 + profile_len) as u64);
    let fitted = pool.install(|| ev.eval(&ev.values(&best_u)));
    let mut best = if fitted.objective <= start.objective {
        fitted
    } else {
        start.clone()
    };
    // Profiles: along each parameter, the others at the best.
    let k = o.profile_points;
    let best_coords: Vec<f64> = cal
        .parameters
        .iter()
        .zip(&best.values)
        .map(|(p, &v)| p.coordinate(v))
        .collect();
    let mut jobs: Vec<(usize, f64)> = Vec::new();
    for (i, &ub) in best_coords.iter().enumerate() {
        let mut us: Vec<f64> = (0..k).map(|j| j as f64 / (k - 1) as f64).collect();
        for d in [0.01, 0.03, 0.1] {
            us.push((ub - d).clamp(0.0, 1.0));
            us.push((ub + d).clamp(0.0, 1.0));
        }
        us.sort_by(f64::total_cmp);
        us.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
        jobs.extend(us.into_iter().map(|u| (i, u)));
    }
    ev.progress
        .set_total((optimiser_evals + 1 + jobs.len()) as u64);
    let results: Vec<(usize, f64, Evaluation)> = pool.install(|| {
        jobs.par_iter()
            .map(|&(i, u)| {
                let mut v = best.values.clone();
                v[i] = cal.parameters[i].value(u);
                (i, u, ev.eval(&v))
            })
            .collect()
    });
    let mut improved_by_profile = false;
    if let Some((_, _, e)) = results
        .iter()
        .min_by(|a, b| a.2.objective.total_cmp(&b.2.objective))
    {
        if e.objective < best.objective - 1e-12 {
            best = e.clone();
            improved_by_profile = true;
        }
    }
    let profiles = cal
        .parameters
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let mut points: Vec<(f64, f64, f64)> = results
                .iter()
                .filter(|r| r.0 == i)
                .map(|r| (p.value(r.1), r.1, r.2.objective))
                .collect();
            points.push((best.values[i], p.coordinate(best.values[i]), best.objective));
            points.sort_by(|a, b| a.1.total_cmp(&b.1));
            points.dedup_by(|a, b| (a.1 - b.1).abs() < 1e-12);
            profile(p, points, best.objective, o.profile_rise)
        })
        .collect();
    ev.progress.finish();
    if let Some(e) = ev.write_error.lock().ok().and_then(|mut w| w.take()) {
        return Err(e);
    }
    Ok(Outcome {
        start,
        best,
        history,
        profiles,
        evaluated: ev.evaluated.load(Ordering::Relaxed),
        cached: ev.cached.load(Ordering::Relaxed),
        stopped,
        wall_s: t0.elapsed().as_secs_f64(),
        improved_by_profile,
        cache_path: ev.cache.path().to_path_buf(),
    })
}

/// The profile's rise, flatness and the interval within `rise_limit` of
/// `best` round the best point.
fn profile(
    p: &crate::parameter::Parameter,
    points: Vec<(f64, f64, f64)>,
    best: f64,
    rise_limit: f64,
) -> Profile {
    let rise = points.iter().map(|q| q.2 - best).fold(0.0_f64, f64::max);
    let level = best + rise_limit;
    // The best point's index (the lowest objective).
    let ib = points
        .iter()
        .enumerate()
        .min_by(|a, b| a.1 .2.total_cmp(&b.1 .2))
        .map_or(0, |(i, _)| i);
    let cross = |a: &(f64, f64, f64), b: &(f64, f64, f64)| -> f64 {
        // Coordinate where the objective crosses `level` between a and b.
        let t = if (b.2 - a.2).abs() > 0.0 {
            ((level - a.2) / (b.2 - a.2)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        p.value(a.1 + t * (b.1 - a.1))
    };
    let mut lo = p.min;
    for j in (0..ib).rev() {
        if points[j].2 > level {
            lo = cross(&points[j + 1], &points[j]);
            break;
        }
    }
    let mut hi = p.max;
    for j in ib + 1..points.len() {
        if points[j].2 > level {
            hi = cross(&points[j - 1], &points[j]);
            break;
        }
    }
    Profile {
        key: p.key.clone(),
        points,
        rise,
        flat: rise < rise_limit,
        within: (lo, hi),
    }
}
