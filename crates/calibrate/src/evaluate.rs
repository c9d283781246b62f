//! Evaluating a candidate: the rig with the candidate's parameter values,
//! every observation's drop run as a seeded ensemble, each observation
//! scored, and the objective `sum weight * residual^2`.

use crate::figures::{regime_times, BearingDrop, DropFigures, Impacts};
use crate::file::Calibration;
use crate::observation::ObservationFit;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use touchdown_severity::RegimeParams;
use touchdown_sim::rig_with_overrides;
use touchdown_sim::{run_drop, DropSpec, Rig};
use touchdown_study::run_ensemble_with;

/// One evaluated candidate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// Parameter values, in the order of the calibration's parameters.
    pub values: Vec<f64>,
    /// `sum weight * residual^2` over the observations.
    pub objective: f64,
    /// Per observation, in the file's order.
    pub observations: Vec<ObservationFit>,
}

/// The distinct drops of a calibration (observations at one speed and
/// scenario share their drops) and which one each observation reads.
pub(crate) fn distinct_drops(cal: &Calibration) -> (Vec<DropSpec>, Vec<usize>) {
    let mut drops: Vec<DropSpec> = Vec::new();
    let mut of = Vec::new();
    for o in &cal.observations {
        let i = match drops.iter().position(|d| *d == o.drop) {
            Some(i) => i,
            None => {
                drops.push(o.drop.clone());
                drops.len() - 1
            }
        };
        of.push(i);
    }
    (drops, of)
}

/// Simulates one drop and takes its figures, the impacts from the measured
/// positions from delevitation on.
pub(crate) fn drop_figures(rig: &Rig, spec: &DropSpec) -> Result<DropFigures, String> {
    let fs = rig.fs_hz;
    let mut impacts: Vec<Impacts> = rig
        .backup_bearings
        .iter()
        .map(|b| Impacts::new(b.radial_clearance_m, fs))
        .collect();
    let mut first: Option<u64> = None;
    let summary = run_drop(rig, spec, |s| {
        if s.amb_on && first.is_none() {
            return;
        }
        let k0 = *first.get_or_insert(s.index);
        let t = (s.index - k0) as f64 / fs;
        for (im, p) in impacts.iter_mut().zip(&s.measured_backup_bearings) {
            im.push(t, p[0], p[1]);
        }
    })
    .map_err(|e| e.to_string())?;
    let window = RegimeParams::at_rate(summary.fs_hz).window;
    Ok(DropFigures {
        bearings: summary
            .bearings
            .iter()
            .zip(&impacts)
            .map(|(b, im)| {
                let (first_impact_s, bounce_height_m) = im.finish();
                BearingDrop {
                    name: b.name.clone(),
                    vval_per_s: b.vval,
                    vvala_per_s: b.vvala,
                    regime_times_s: regime_times(&b.regimes.times),
                    regime_changes: b
                        .regimes
                        .changes
                        .iter()
                        .map(|(t, r)| (*t, r.name().to_string()))
                        .collect(),
                    first_impact_s,
                    bounce_height_m,
                    impact_depth_m: im.impact_depth_m(),
                }
            })
            .collect(),
        speed_decay_rpm: Some(summary.delevitation_speed_rpm - summary.final_speed_rpm),
        duration_s: summary.event_samples.saturating_sub(1) as f64 / summary.fs_hz,
        window_s: window as f64 / summary.fs_hz,
    })
}

/// Evaluates the candidate `values` (one per parameter): every distinct
/// drop's ensemble in parallel on the current rayon pool.
pub fn evaluate(cal: &Calibration, values: &[f64]) -> Evaluation {
    let overrides: Vec<_> = cal
        .parameters
        .iter()
        .zip(values)
        .map(|(p, &v)| p.set(v))
        .collect();
    let (drops, of) = distinct_drops(cal);
    let members: Vec<Vec<Result<DropFigures, String>>> =
        match rig_with_overrides(&cal.rig_text, &overrides) {
            Ok(rig) => drops
                .par_iter()
                .map(|d| run_ensemble_with(d, cal.ensemble, |_, m| drop_figures(&rig, m)))
                .collect(),
            Err(e) => {
                let e = format!("the rig with these values: {e}");
                drops
                    .iter()
                    .map(|_| vec![Err(e.clone()); cal.ensemble as usize])
                    .collect()
            }
        };
    let observations: Vec<ObservationFit> = cal
        .observations
        .iter()
        .zip(&of)
        .map(|(o, &d)| o.fit(&members[d]))
        .collect();
    Evaluation {
        values: values.to_vec(),
        objective: observations.iter().map(|o| o.contribution).sum(),
        observations,
    }
}
