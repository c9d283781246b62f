//! Observations a calibration fits to, and each one's residual for the
//! figures of a candidate's ensemble of drops.

use crate::figures::DropFigures;
use crate::sequence::{distance, timeline, timeline_text, Step};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use touchdown_severity::Regime;
use touchdown_sim::DropSpec;

/// A figure of a measured drop that a simulated one is matched on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Figure {
    /// Vval(n) per bearing, 1/s.
    Vval,
    /// Vvala per bearing, 1/s.
    Vvala,
    /// Time in each regime per bearing, s.
    RegimeTimes,
    /// First impact per bearing, s after delevitation.
    FirstImpact,
    /// First bounce height per bearing, m.
    BounceHeight,
    /// Depth of the first impact beyond the clearance per bearing, m.
    ImpactDepth,
    /// Speed lost over the drop, rpm.
    SpeedDecay,
}

impl Figure {
    /// Every figure, in the order reports list them.
    pub const ALL: [Figure; 7] = [
        Figure::Vval,
        Figure::Vvala,
        Figure::RegimeTimes,
        Figure::FirstImpact,
        Figure::BounceHeight,
        Figure::ImpactDepth,
        Figure::SpeedDecay,
    ];

    /// The key of the figure in a calibration file (its unit in the name).
    pub fn key(self) -> &'static str {
        match self {
            Figure::Vval => "vval_per_s",
            Figure::Vvala => "vvala_per_s",
            Figure::RegimeTimes => "regime_times_s",
            Figure::FirstImpact => "first_impact_s",
            Figure::BounceHeight => "bounce_height_m",
            Figure::ImpactDepth => "impact_depth_m",
            Figure::SpeedDecay => "speed_decay_rpm",
        }
    }

    /// The default tolerance: relative for Vval, Vvala, bounce height,
    /// impact depth and speed decay (10 %, 10 %, 20 %, 5 %, 10 % of the
    /// measured value), absolute
    /// for times (50 ms for regime times, one classifier window; 2 ms for
    /// the first impact).
    pub fn default_tolerance(self) -> Tolerance {
        match self {
            Figure::Vval | Figure::Vvala | Figure::SpeedDecay => Tolerance::Relative(0.1),
            Figure::BounceHeight => Tolerance::Relative(0.2),
            Figure::ImpactDepth => Tolerance::Relative(0.05),
            Figure::RegimeTimes => Tolerance::Absolute(0.05),
            Figure::FirstImpact => Tolerance::Absolute(0.002),
        }
    }
}

/// How far a simulated figure may be from the measured one for a residual
/// of 1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum Tolerance {
    /// In the figure's unit.
    Absolute(f64),
    /// A fraction of the measured value.
    Relative(f64),
}

/// One figure to match, its tolerance and weight.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FigureMatch {
    /// The figure compared.
    pub figure: Figure,
    /// How far the simulated figure may be from the measured one for a
    /// residual of 1.
    pub tolerance: Tolerance,
    /// The weight of its squared residual in the observation's.
    pub weight: f64,
}

/// What an observation says.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum Observed {
    /// At `bearing`, the regimes follow `steps`.
    Sequence {
        /// The backup bearing's name in the rig.
        bearing: String,
        /// The regimes in the order they were seen, each with its duration
        /// bounds.
        steps: Vec<Step>,
    },
    /// A measured drop: its figures, matched on `figures`.
    Log {
        /// The measured drop log.
        path: PathBuf,
        /// Its figures, computed as for a simulated drop.
        measured: DropFigures,
        /// The figures compared, with their tolerances and weights.
        figures: Vec<FigureMatch>,
    },
}

/// One observation: the drop it was made on, what was seen, its weight.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Observation {
    /// Short text for reports: `5547 rpm bb_left: forward_whirl >= 0.1 s,
    /// bouncing, rocking` or the log's file name.
    pub label: String,
    /// The drop scenario the simulation runs.
    #[serde(skip)]
    pub drop: DropSpec,
    /// The weight of the observation's residual in the objective.
    pub weight: f64,
    /// What was seen.
    pub observed: Observed,
}

/// A figure's fit in an evaluation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FigureFit {
    /// `bb_left.vval_per_s`, `bb_left.regime_times_s.rocking`,
    /// `speed_decay_rpm`.
    pub name: String,
    /// The measured figure, in its unit.
    pub measured: f64,
    /// The ensemble's mean (`None`: no member has the figure).
    pub simulated: Option<f64>,
    /// The absolute tolerance it was scored with.
    pub tolerance: f64,
    /// `(simulated - measured) / tolerance` (a figure one side lacks:
    /// [`MISSING_Z`]).
    pub z: f64,
}

/// One observation's fit in an evaluation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObservationFit {
    /// Sequence: the ensemble's mean distance; log: the weighted RMS of the
    /// figures' `z`.
    pub residual: f64,
    /// `weight * residual^2`: its share of the objective.
    pub contribution: f64,
    /// Members whose simulation failed.
    pub failed_members: u64,
    /// What the members did (sequence: their regime timelines).
    pub simulated: String,
    /// Log: per figure.
    pub figures: Vec<FigureFit>,
}

/// The residual of a member whose simulation failed, and of a sequence
/// member: the largest distance.
pub const FAILED_RESIDUAL: f64 = 3.0;
/// The `z` of a figure that the measured drop has and the simulated one
/// lacks, or the other way round (no complete Vval window, no contact).
pub const MISSING_Z: f64 = 3.0;

impl Observation {
    /// Scores the members' figures (`Err`: the member failed, with why).
    pub fn fit(&self, members: &[Result<DropFigures, String>]) -> ObservationFit {
        let ok: Vec<&DropFigures> = members.iter().filter_map(|m| m.as_ref().ok()).collect();
        let failed = (members.len() - ok.len()) as u64;
        let n = members.len().max(1) as f64;
        let first_error = members.iter().find_map(|m| m.as_ref().err());
        let (residual, simulated, figures) = match &self.observed {
            Observed::Sequence { bearing, steps } => {
                let mut sum = failed as f64 * FAILED_RESIDUAL;
                let mut texts = Vec::new();
                for f in &ok {
                    let (d, text) = match f.bearing(bearing) {
                        Some(b) => {
                            let tl = timeline(&b.changes(), f.duration_s);
                            (distance(steps, &tl, f.window_s), timeline_text(&tl))
                        }
                        None => (FAILED_RESIDUAL, format!("no bearing {bearing}")),
                    };
                    sum += d;
                    texts.push(text);
                }
                if let Some(e) = first_error {
                    texts.push(format!("{failed} failed: {e}"));
                }
                (sum / n, texts.join(" | "), Vec::new())
            }
            Observed::Log {
                measured, figures, ..
            } => {
                let fits = figure_fits(measured, figures, &ok);
                let (mut num, mut den) = (0.0, 0.0);
                for (f, w) in &fits {
                    num += w * f.z * f.z;
                    den += w;
                }
                let ms = if den > 0.0 { num / den } else { 0.0 };
                let fail_share = failed as f64 / n;
                let r2 = (1.0 - fail_share) * ms + fail_share * FAILED_RESIDUAL.powi(2);
                let text = match first_error {
                    Some(e) => format!("{} members ran, {failed} failed: {e}", ok.len()),
                    None => format!("{} members", ok.len()),
                };
                (r2.sqrt(), text, fits.into_iter().map(|(f, _)| f).collect())
            }
        };
        ObservationFit {
            residual,
            contribution: self.weight * residual * residual,
            failed_members: failed,
            simulated,
            figures,
        }
    }
}

fn mean(v: impl Iterator<Item = Option<f64>>) -> Option<f64> {
    let (mut s, mut n) = (0.0, 0usize);
    for x in v.flatten() {
        if x.is_finite() {
            s += x;
            n += 1;
        }
    }
    (n > 0).then(|| s / n as f64)
}

/// Per figure component: its fit and weight.
fn figure_fits(
    measured: &DropFigures,
    figures: &[FigureMatch],
    ok: &[&DropFigures],
) -> Vec<(FigureFit, f64)> {
    let mut out = Vec::new();
    let mut push = |name: String, m: Option<f64>, s: Option<f64>, fm: &FigureMatch| {
        let Some(m) = m else {
            // Nothing measured: nothing to match (the file check refuses a
            // figure the log cannot give; a per-bearing gap is skipped).
            return;
        };
        let tol = match fm.tolerance {
            Tolerance::Absolute(t) => t,
            // A relative tolerance of a measured 0 is no tolerance: such a
            // component is left out (give an absolute one to match it).
            Tolerance::Relative(_) if m == 0.0 => return,
            Tolerance::Relative(r) => r * m.abs(),
        };
        let z = match s {
            Some(s) => (s - m) / tol,
            None => MISSING_Z,
        };
        out.push((
            FigureFit {
                name,
                measured: m,
                simulated: s,
                tolerance: tol,
                z,
            },
            fm.weight,
        ));
    };
    for fm in figures {
        if fm.figure == Figure::SpeedDecay {
            push(
                Figure::SpeedDecay.key().into(),
                measured.speed_decay_rpm,
                mean(ok.iter().map(|f| f.speed_decay_rpm)),
                fm,
            );
            continue;
        }
        for mb in &measured.bearings {
            let sims: Vec<_> = ok.iter().filter_map(|f| f.bearing(&mb.name)).collect();
            let key = |k: &str| format!("{}.{k}", mb.name);
            match fm.figure {
                Figure::Vval => push(
                    key(fm.figure.key()),
                    mb.vval_per_s,
                    mean(sims.iter().map(|b| b.vval_per_s)),
                    fm,
                ),
                Figure::Vvala => push(
                    key(fm.figure.key()),
                    mb.vvala_per_s,
                    mean(sims.iter().map(|b| b.vvala_per_s)),
                    fm,
                ),
                Figure::FirstImpact => push(
                    key(fm.figure.key()),
                    mb.first_impact_s,
                    mean(sims.iter().map(|b| b.first_impact_s)),
                    fm,
                ),
                Figure::BounceHeight => push(
                    key(fm.figure.key()),
                    mb.bounce_height_m,
                    mean(sims.iter().map(|b| b.bounce_height_m)),
                    fm,
                ),
                Figure::ImpactDepth => push(
                    key(fm.figure.key()),
                    mb.impact_depth_m,
                    mean(sims.iter().map(|b| b.impact_depth_m)),
                    fm,
                ),
                Figure::RegimeTimes => {
                    for (i, r) in Regime::ALL.iter().enumerate() {
                        push(
                            format!("{}.{}.{}", mb.name, fm.figure.key(), r.name()),
                            Some(mb.regime_times_s[i]),
                            mean(sims.iter().map(|b| Some(b.regime_times_s[i]))),
                            fm,
                        );
                    }
                }
                Figure::SpeedDecay => {}
            }
        }
    }
    out
}
