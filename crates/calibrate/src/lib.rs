//! # touchdown-calibrate: fitting a rig to drops
//!
//! A calibration names a rig, the parameters to fit (key paths as
//! `touchdown simulate --set` takes them, with bounds and a linear or log
//! scale) and observations: measured drop logs, matched on their figures
//! (per bearing Vval(n), Vvala, regime times, first impact, bounce height,
//! and the speed decay), and qualitative ones, the regime sequence seen at
//! a bearing in a drop at some speed, scored by a graded distance.
//!
//! Drops can be multistable, so every candidate runs each drop as a small
//! seeded ensemble ([`touchdown_study::run_ensemble_with`]). CMA-ES searches the
//! parameters in normalised coordinates (0 to 1 across the bounds, in each
//! parameter's scale), candidates in parallel; every evaluation is kept on
//! disk (`evaluations.jsonl` in the output folder) so that an interrupted calibration resumes. After the
//! fit each parameter's profile (the objective along it with the others
//! fixed) says whether the observations constrain it at all.
//!
//! * [`Calibration`]: a calibration file, checked before anything runs
//!   ([`Optimiser`], its [`Observation`]s);
//! * [`Parameter`]: a parameter and its normalised coordinate ([`Scale`]);
//! * [`distance`]: the graded distance of a drop from a regime sequence
//!   ([`Step`]s, a drop's [`timeline`]);
//! * [`DropFigures`]: a drop's figures, from a log or a simulation alike;
//! * [`Observation::fit`]: an observation's residuals ([`ObservationFit`]);
//! * [`evaluate`]: one candidate, all its drops ([`Evaluation`]);
//! * [`calibrate`]: the optimiser, the evaluations kept on disk and the
//!   profiles ([`Outcome`]);
//! * [`write_rig`], [`write_report`], [`report_json`]: the calibrated rig,
//!   `report.json` and the plots.
//!
//! ## Example
//!
//! Read the shipped seed calibration and see where its log-scaled support
//! stiffness sits in the optimiser's coordinates:
//!
//! ```
//! use std::path::Path;
//! use touchdown_calibrate::{Calibration, Scale};
//!
//! let path = Path::new(env!("CARGO_MANIFEST_DIR"))
//!     .join("../../configs/calibrations/seed.toml");
//! let calibration = Calibration::from_file(&path)?;
//! assert_eq!(calibration.ensemble, 5);
//! assert_eq!(calibration.observations.len(), 6);
//!
//! let stiffness = &calibration.parameters[0];
//! assert_eq!(stiffness.key, "backup_bearings[*].support_stiffness_n_m");
//! assert_eq!(stiffness.scale, Scale::Log);
//! // x = min (max / min)^u: the middle of 1e6..1e8 N/m is 1e7 N/m.
//! assert!((stiffness.value(0.5) / 1.0e7 - 1.0).abs() < 1e-12);
//! assert!((stiffness.coordinate(1.0e7) - 0.5).abs() < 1e-12);
//! # Ok::<(), touchdown_calibrate::CalibrationError>(())
//! ```

#![warn(missing_docs)]

mod cache;
mod error;
mod evaluate;
mod figures;
mod file;
mod fit;
mod observation;
mod parameter;
mod report;
mod sequence;

pub use error::CalibrationError;
pub use evaluate::{evaluate, Evaluation};
pub use figures::{BearingDrop, DropFigures, Impacts};
pub use file::{Calibration, Optimiser};
pub use fit::{calibrate, HistoryPoint, Outcome, Profile, RunOptions};
pub use observation::{
    Figure, FigureFit, FigureMatch, Observation, ObservationFit, Observed, Tolerance,
    FAILED_RESIDUAL, MISSING_Z,
};
pub use parameter::{Parameter, Scale};
pub use report::{
    calibrated_rig_text, parameter_text, report_json, write_report, write_rig, ReportFiles,
};
pub use sequence::{distance, timeline, timeline_text, Step, ANY};
