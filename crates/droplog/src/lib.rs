//! # touchdown-droplog: drop logs at rest
//!
//! A drop log (docs/design.md, section 3) is a CSV file with a header
//! row: `t` (s), `speed_rpm`, and for each backup bearing `<name>_x`,
//! `<name>_y` (m). Other columns are allowed and kept. Real acquisition logs
//! never agree on names or units, so:
//!
//! * a position column may carry a unit suffix `_m`, `_mm` or `_um`
//!   (`de_x_um` is bearing `de`'s x in micrometres);
//! * bearings can be named explicitly (`NAME=XCOL,YCOL`) and unsuffixed
//!   columns given a unit;
//! * the time column can be renamed, its unit taken from its suffix.
//!
//! [`LogSource`] and [`for_each_row`] stream a log of any length in bounded
//! memory, parsing blocks on all cores; [`analyze`] selects an event in it
//! and scores every bearing with the severity engine.
//!
//! # Example
//!
//! The shipped synthetic drop (configs/logs/synthetic-drop.csv: two backup
//! bearings of 250 um radial clearance, positions in micrometres by their
//! column suffix, 10 kHz), scored from t = 1 s with windows of n = 1000
//! segments:
//!
//! ```
//! use touchdown_droplog::{analyze, AnalyzeOptions, Clearances, FsSource, NoObserver};
//!
//! let log = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs/logs/synthetic-drop.csv");
//! let mut clearances = Clearances::default();
//! clearances.add_arg("250e-6")?;
//! let opts = AnalyzeOptions {
//!     clearances,
//!     start_s: Some(1.0),
//!     ..AnalyzeOptions::default()
//! };
//! let report = analyze(log.as_ref(), &opts, &mut NoObserver)?;
//! assert_eq!(report.fs_hz, 10_000.0);
//! assert!(matches!(report.fs_source, FsSource::TimeColumn { .. }));
//! assert_eq!(report.event.segments, 20_000);
//! let left = &report.bearings[0];
//! assert_eq!(left.name, "bb_left");
//! // Vval(n) = fs/n * max_j Dval(j*n, n), in 1/s.
//! let vval = left.severity.vval_per_s.expect("complete windows");
//! assert!((vval - 157.006).abs() < 1e-3, "{vval}");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![warn(missing_docs)]

mod analysis;
mod columns;
mod error;
mod format;
mod memory;
mod reader;
mod synthetic;
mod writer;

pub use analysis::{
    analyze, analyze_memory, layout, AnalysisReport, AnalyzeOptions, BearingReport, Clearances,
    EventInfo, FsSource, Layout, NoObserver, NoiseSource, SampleObserver,
};
pub use columns::{housing_columns, BearingColumns, BearingSpec, Header, LengthUnit};
pub use error::{delimiter_name, LogError, RowProblem, RowUnit, Setting, SettingError};
pub use format::tdms::write_waveforms as write_tdms_waveforms;
pub use format::LogFormat;
pub use memory::{read_columns, MemoryColumn, MemoryLog};
pub use reader::{for_each_row, parse_number, Flow, LogSource, ReadPlan, ReadStats, Row};
pub use synthetic::SyntheticDrop;
pub use writer::{column_unit, write_parquet_table, LogWriter, TableColumn, WriteFormat};
