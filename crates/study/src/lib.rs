//! # touchdown-study: parametric studies
//!
//! A study is a base rig, a drop scenario and axes: key paths into the rig
//! (the paths of `touchdown simulate --set`, see
//! [`touchdown_sim::rig_with_overrides`]) or into the scenario (`scenario.KEY`), each
//! with a list of values or a linear or logarithmic range. Axes combine as a
//! full grid or zipped. Every grid point may be run several times
//! (replicates) with seeded perturbations, so that where drops are
//! multistable a result shows a spread, not noise.
//!
//! * [`StudySpec`]: study files, checked before anything runs;
//! * [`Plan`]: the runs of a study in a fixed order, and [`Shard`]s of it;
//! * [`ResultsTable`]: the results table in an output folder, written a run
//!   at a time, resumable, and shard tables [`merge`]d;
//! * [`run_study`]: runs on all cores with its [`Progress`] on standard
//!   error (a bar on a terminal, else plain lines);
//! * [`plot_study`]: heat maps and line plots of the results;
//! * [`run_ensemble`]: one drop run several times with seeded perturbations
//!   (`touchdown simulate --ensemble N`), and the spread of its figures
//!   ([`EnsembleSpread`]).
//!
//! A run's result depends only on its parameters and seed, never on the
//! shard count or the number of threads.
//!
//! A study of two drop speeds on the repository's default rig, two
//! replicates each, planned (nothing is simulated):
//!
//! ```
//! use std::path::Path;
//! use touchdown_study::{Plan, Shard, StudySpec};
//!
//! let rigs = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/rigs");
//! let text = r#"
//!     name = "speed"
//!     rig = "default.toml"
//!     replicates = 2
//!     [scenario]
//!     speed_rpm = 6000.0
//!     [[axes]]
//!     path = "scenario.speed_rpm"
//!     values = [3000.0, 6000.0]
//! "#;
//! let spec = StudySpec::from_str(text, &rigs, &|_| Ok(())).expect("a valid study");
//! let plan = Plan::of(&spec);
//! assert_eq!(plan.runs.len(), 4);
//! assert_eq!(plan.runs[2].values[0].as_float(), Some(6000.0));
//! assert_eq!(plan.shard(Shard::parse("1/2").expect("a shard")).count(), 2);
//! ```

#![warn(missing_docs)]

mod ensemble;
mod figures;
mod plan;
mod progress;
mod results;
mod runner;
mod spec;

pub use ensemble::{
    check_ensemble_size, run_ensemble, run_ensemble_with, BearingSpread, EnsembleSpread, Stats,
};
pub use figures::{figure_scale, metric_label, plot_study, FigureError};
pub use plan::{Plan, Run, Shard, ShardError, ShardSource, K8S_INDEX, SLURM_INDEX};
pub use progress::{Progress, ProgressMode, PROGRESS_INTERVAL_S};
pub use results::{
    merge, read_results, value_text, write_results_parquet, Manifest, MergeSummary, ResultsError,
    ResultsTable, RunRecord, RunStatus,
};
pub use runner::{run_study, RunOutcome, StudySummary};
pub use spec::{
    lexical_normal, Axis, AxisValues, Combine, Range, StudyError, StudySpec, SCENARIO_PREFIX,
};
