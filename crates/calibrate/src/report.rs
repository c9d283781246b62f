//! What a calibration writes: the calibrated rig (the input rig with the
//! fitted values, its comments saying what it was fitted to), the report
//! (`report.json`) and its plots (objective history, each observation's
//! fit, the parameters' profiles).

use crate::error::CalibrationError;
use crate::file::Calibration;
use crate::fit::Outcome;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use toml::Table;
use touchdown_plot::{line_plot, StudyLine};
use touchdown_sim::apply;
use touchdown_sim::Rig;

fn write_err(path: &Path) -> impl Fn(std::io::Error) -> CalibrationError + '_ {
    move |source| CalibrationError::Write {
        path: path.to_path_buf(),
        source,
    }
}

/// A parameter's line for the rig's comments and the summary: the value,
/// and what the profile says of it.
pub fn parameter_text(cal: &Calibration, out: &Outcome, i: usize) -> String {
    let p = &cal.parameters[i];
    let pr = &out.profiles[i];
    let v = out.best.values[i];
    let what = if pr.flat {
        format!(
            "NOT CONSTRAINED by the observations: the objective changes by {:.3} at most over the bounds (flat profile), the value is the optimiser's and means nothing",
            pr.rise
        )
    } else {
        format!(
            "objective within {} of its best for {:.4e} to {:.4e}",
            cal.optimiser.profile_rise, pr.within.0, pr.within.1
        )
    };
    format!(
        "{} = {v:.6e} (start {:.4e}, bounds [{:.4e}, {:.4e}], {} scale): {what}",
        p.key,
        p.start,
        p.min,
        p.max,
        match p.scale {
            crate::parameter::Scale::Log => "log",
            crate::parameter::Scale::Linear => "linear",
        }
    )
}

/// The calibrated rig as TOML: comments on the fit, then the input rig
/// with the fitted values (its values otherwise unchanged; the input's own
/// comments are not carried over).
pub fn calibrated_rig_text(cal: &Calibration, out: &Outcome) -> Result<String, CalibrationError> {
    let invalid = |reason: String| CalibrationError::Invalid {
        file: cal.path.clone(),
        key: "parameters".into(),
        reason,
    };
    let mut doc: Table = cal
        .rig_text
        .parse()
        .map_err(|e: toml::de::Error| invalid(e.message().to_string()))?;
    for (p, &v) in cal.parameters.iter().zip(&out.best.values) {
        apply(&mut doc, &p.key, &toml::Value::Float(v)).map_err(|e| invalid(e.to_string()))?;
    }
    // The calibrated rig is named after the calibration (its plots and
    // summaries say which rig they ran on); its description says from what.
    let from = doc.get("name").and_then(|n| n.as_str()).map_or_else(
        || format!("{:?}", cal.rig_path.display().to_string()),
        |n| format!("{n:?}"),
    );
    let description = doc
        .get("description")
        .and_then(|d| d.as_str())
        .map_or(String::new(), |d| format!(": {d}"));
    doc.insert("name".into(), toml::Value::String(cal.name.clone()));
    doc.insert(
        "description".into(),
        toml::Value::String(format!(
            "rig {from} calibrated by {:?}{description}",
            cal.name
        )),
    );
    let body = toml::to_string(&doc).map_err(|e| invalid(e.to_string()))?;
    // What we write must read back as a rig.
    Rig::from_toml_str(&body).map_err(|e| invalid(format!("the calibrated rig: {e}")))?;
    let mut h = String::new();
    let file_name = |p: &Path| p.display().to_string();
    h += &format!(
        "# Calibrated rig: `touchdown rig calibrate {}`\n",
        file_name(&cal.path)
    );
    h += &format!("# from {}, ", file_name(&cal.rig_path));
    h += &format!(
        "fitted to {} observations with {}-member ensembles per drop:\n",
        cal.observations.len(),
        cal.ensemble
    );
    for (o, f) in cal.observations.iter().zip(&out.best.observations) {
        h += &format!(
            "#   {} (weight {}): residual {:.4}\n",
            o.label, o.weight, f.residual
        );
    }
    h += &format!(
        "# Objective (sum of weight * residual^2): {:.6} at the start, {:.6} fitted ({} evaluations; optimiser stopped: {}).\n",
        out.start.objective,
        out.best.objective,
        out.evaluated + out.cached,
        out.stopped
    );
    h += "# Fitted parameters:\n";
    for i in 0..cal.parameters.len() {
        h += &format!("#   {}\n", parameter_text(cal, out, i));
    }
    h += "# Everything else is the input rig's.\n\n";
    Ok(h + &body)
}

/// The report as JSON.
pub fn report_json(cal: &Calibration, out: &Outcome) -> Value {
    let params: Vec<Value> = cal
        .parameters
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let pr = &out.profiles[i];
            json!({
                "key": p.key,
                "scale": p.scale,
                "min": p.min,
                "max": p.max,
                "start": p.start,
                "fitted": out.best.values[i],
                "constrained": !pr.flat,
                "profile_rise": pr.rise,
                "within": [pr.within.0, pr.within.1],
                "profile": pr.points.iter().map(|q| json!({"value": q.0, "coordinate": q.1, "objective": q.2})).collect::<Vec<_>>(),
            })
        })
        .collect();
    let obs: Vec<Value> = cal
        .observations
        .iter()
        .zip(out.start.observations.iter().zip(&out.best.observations))
        .map(|(o, (s, b))| {
            json!({
                "label": o.label,
                "weight": o.weight,
                "speed_rpm": o.drop.speed_rpm,
                "observed": o.observed,
                "start": s,
                "fitted": b,
            })
        })
        .collect();
    json!({
        "calibration": cal.path.display().to_string(),
        "name": cal.name,
        "rig": cal.rig_path.display().to_string(),
        "ensemble": cal.ensemble,
        "objective": {"start": out.start.objective, "fitted": out.best.objective},
        "parameters": params,
        "observations": obs,
        "history": out.history,
        "evaluations": {"run": out.evaluated, "cached": out.cached},
        "optimiser_stopped": out.stopped,
        "improved_by_profile": out.improved_by_profile,
        "profile_rise_limit": cal.optimiser.profile_rise,
        "wall_s": out.wall_s,
        "cache": out.cache_path.display().to_string(),
    })
}

/// The files a report consists of.
#[derive(Debug, Clone)]
pub struct ReportFiles {
    /// `report.json`: the figures of the calibration.
    pub json: PathBuf,
    /// The objective over the generations.
    pub history_plot: PathBuf,
    /// The residual of each observation.
    pub fit_plot: PathBuf,
    /// The objective along each parameter, the others at the best.
    pub profile_plot: PathBuf,
}

/// Writes `report.json`, `history.<ext>`, `fit.<ext>` and
/// `profiles.<ext>` (`ext`: `png` or `svg`) into `dir`.
pub fn write_report(
    cal: &Calibration,
    out: &Outcome,
    dir: &Path,
    ext: &str,
) -> Result<ReportFiles, CalibrationError> {
    std::fs::create_dir_all(dir).map_err(write_err(dir))?;
    let files = ReportFiles {
        json: dir.join("report.json"),
        history_plot: dir.join(format!("history.{ext}")),
        fit_plot: dir.join(format!("fit.{ext}")),
        profile_plot: dir.join(format!("profiles.{ext}")),
    };
    let text = serde_json::to_string_pretty(&report_json(cal, out))
        .map_err(|e| write_err(&files.json)(std::io::Error::other(e)))?;
    std::fs::write(&files.json, text + "\n").map_err(write_err(&files.json))?;
    // Objective history.
    let mut hist = out.history.clone();
    hist.dedup_by(|a, b| a.evaluations == b.evaluations);
    let (xs, best, gen): (Vec<f64>, Vec<f64>, Vec<f64>) = if hist.is_empty() {
        (
            vec![1.0],
            vec![out.best.objective],
            vec![out.best.objective],
        )
    } else {
        (
            hist.iter().map(|h| h.evaluations as f64).collect(),
            hist.iter().map(|h| h.best).collect(),
            hist.iter().map(|h| h.generation_best).collect(),
        )
    };
    line_plot(
        &files.history_plot,
        &format!("{}: objective history", cal.name),
        "evaluations",
        &xs,
        false,
        "objective (sum of weight x residual^2)",
        &[
            StudyLine {
                label: "best so far".into(),
                y: best,
                spread: None,
            },
            StudyLine {
                label: "best of the generation".into(),
                y: gen,
                spread: None,
            },
        ],
    )?;
    // Each observation's residual, start and fitted.
    let xs: Vec<f64> = (1..=cal.observations.len()).map(|k| k as f64).collect();
    line_plot(
        &files.fit_plot,
        &format!("{}: residual per observation", cal.name),
        "observation (in the file's order, from 1)",
        &xs,
        false,
        "residual (tolerances; sequence distance)",
        &[
            StudyLine {
                label: "start".into(),
                y: out.start.observations.iter().map(|o| o.residual).collect(),
                spread: None,
            },
            StudyLine {
                label: "fitted".into(),
                y: out.best.observations.iter().map(|o| o.residual).collect(),
                spread: None,
            },
        ],
    )?;
    // Profiles on the common grid of normalised coordinates.
    let k = cal.optimiser.profile_points;
    let grid: Vec<f64> = (0..k).map(|j| j as f64 / (k - 1) as f64).collect();
    let lines: Vec<StudyLine> = out
        .profiles
        .iter()
        .map(|pr| StudyLine {
            label: format!(
                "{}{}",
                pr.key,
                if pr.flat {
                    " (flat: not constrained)"
                } else {
                    ""
                }
            ),
            y: grid
                .iter()
                .map(|u| {
                    pr.points
                        .iter()
                        .find(|q| (q.1 - u).abs() < 1e-9)
                        .map_or(f64::NAN, |q| q.2)
                })
                .collect(),
            spread: None,
        })
        .collect();
    line_plot(
        &files.profile_plot,
        &format!("{}: profiles (others at the fitted values)", cal.name),
        "parameter across its bounds (normalised: 0 = min, 1 = max, in its scale)",
        &grid,
        false,
        "objective",
        &lines,
    )?;
    Ok(files)
}

/// Writes the calibrated rig to `path`.
pub fn write_rig(cal: &Calibration, out: &Outcome, path: &Path) -> Result<(), CalibrationError> {
    let text = calibrated_rig_text(cal, out)?;
    if let Some(d) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(d).map_err(write_err(d))?;
    }
    std::fs::write(path, text).map_err(write_err(path))
}
