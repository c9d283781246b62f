//! Drop logs held in memory: named columns of samples that another program
//! (a Python session's arrays) already has, analysed exactly as a log file
//! with the same columns would be.

use crate::columns::Header;
use crate::error::{LogError, RowUnit};
use crate::format::{LogFormat, RowBlock, RowSource, BLOCK_ROWS};
use crate::reader::{for_each_row, Body, Flow, LogSource, ReadPlan};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// One column of a [`MemoryLog`]: its values, one per row, shared (not
/// copied) with whoever holds them.
pub type MemoryColumn = Arc<dyn AsRef<[f64]> + Send + Sync>;

/// A drop log in memory: named columns of one length, row `k` of every
/// column being one row of the log (row numbers count from 1, as in a
/// Parquet log).
#[derive(Clone)]
pub struct MemoryLog {
    name: PathBuf,
    names: Vec<String>,
    columns: Vec<MemoryColumn>,
    rows: usize,
}

impl std::fmt::Debug for MemoryLog {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MemoryLog")
            .field("name", &self.name)
            .field("names", &self.names)
            .field("rows", &self.rows)
            .finish()
    }
}

impl MemoryLog {
    /// A log called `name` in reports and messages (where a file's path
    /// would be), of `columns` (name, values). Fails unless there is at
    /// least one column, the names are distinct and every column has the
    /// same number of rows.
    pub fn new(
        name: impl Into<PathBuf>,
        columns: Vec<(String, MemoryColumn)>,
    ) -> Result<MemoryLog, LogError> {
        let name = name.into();
        let err = |message: String| LogError::Format {
            path: name.clone(),
            message,
        };
        let Some((first, values)) = columns.first() else {
            return Err(err("no columns".into()));
        };
        let rows = values.as_ref().as_ref().len();
        for (i, (n, v)) in columns.iter().enumerate() {
            let len = v.as_ref().as_ref().len();
            if len != rows {
                return Err(err(format!(
                    "column `{n}` has {len} rows, column `{first}` {rows}: the columns must be of one length"
                )));
            }
            if columns[..i].iter().any(|(m, _)| m == n) {
                return Err(err(format!("column `{n}` is given twice")));
            }
        }
        let (names, columns) = columns.into_iter().unzip();
        Ok(MemoryLog {
            name,
            names,
            columns,
            rows,
        })
    }

    /// The name the log goes by in reports and messages.
    pub fn name(&self) -> &Path {
        &self.name
    }

    /// The column names, in order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Rows in every column.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// The values of column `c` (an index into [`MemoryLog::names`]).
    pub(crate) fn column(&self, c: usize) -> &[f64] {
        self.columns[c].as_ref().as_ref()
    }

    /// The log as a source of rows (its header the column names).
    pub(crate) fn source(&self, delimiter: u8) -> LogSource {
        LogSource {
            path: self.name.clone(),
            header: Header {
                names: self.names.clone(),
                line: 0,
            },
            delimiter,
            format: LogFormat::Memory,
            row_unit: RowUnit::Row,
            time_hint: None,
            body: Body::Rows(Box::new(MemoryRows {
                columns: self.columns.clone(),
                requested: vec![],
                next: 0,
                rows: self.rows,
            })),
        }
    }
}

/// Reads whole columns of the log at `path` (any format [`LogSource::open`]
/// reads) into memory: `columns` by name, or every named column (but an
/// LVM log's `Comment`). A value
/// that is not a finite number is an error naming its row and column
/// ([`LogError::BadRow`]), as in an analysis; with `skip_bad_rows` it, and
/// every value of a row that cannot be read, is NaN instead.
pub fn read_columns(
    path: &Path,
    columns: Option<&[String]>,
    delimiter: u8,
    skip_bad_rows: bool,
    threads: usize,
) -> Result<Vec<(String, Vec<f64>)>, LogError> {
    let src = LogSource::open(path, delimiter)?;
    let names = &src.header.names;
    let wanted: Vec<usize> = match columns {
        // Every named column; of an LVM log not its `Comment` column, the
        // free text LabVIEW puts after the channels (often absent from rows).
        None => (0..names.len())
            .filter(|&i| !names[i].is_empty())
            .filter(|&i| !(src.format == LogFormat::Lvm && names[i] == "Comment"))
            .collect(),
        Some(list) => list
            .iter()
            .map(|c| {
                names
                    .iter()
                    .position(|n| n == c)
                    .ok_or_else(|| LogError::Format {
                        path: path.to_path_buf(),
                        message: format!(
                            "no column `{c}` (columns: {})",
                            names
                                .iter()
                                .filter(|n| !n.is_empty())
                                .map(String::as_str)
                                .collect::<Vec<_>>()
                                .join(", ")
                        ),
                    })
            })
            .collect::<Result<_, _>>()?,
    };
    let lenient: &[usize] = if skip_bad_rows { &wanted } else { &[] };
    let plan = ReadPlan::with_lenient(&src.header, delimiter, &wanted, lenient);
    let out_names: Vec<String> = wanted.iter().map(|&i| names[i].clone()).collect();
    let unit = src.row_unit;
    let mut values: Vec<Vec<f64>> = vec![Vec::new(); wanted.len()];
    for_each_row(src, &plan, threads, |row| {
        match row.values {
            Ok(v) => values.iter_mut().zip(v).for_each(|(c, &x)| c.push(x)),
            Err(_) if skip_bad_rows => values.iter_mut().for_each(|c| c.push(f64::NAN)),
            Err(problem) => {
                return Err(LogError::BadRow {
                    path: path.to_path_buf(),
                    line: row.line,
                    unit,
                    problem: problem.clone(),
                })
            }
        }
        Ok(Flow::Continue)
    })?;
    Ok(out_names.into_iter().zip(values).collect())
}

/// The rows of a [`MemoryLog`], block by block.
struct MemoryRows {
    columns: Vec<MemoryColumn>,
    requested: Vec<usize>,
    next: usize,
    rows: usize,
}

impl RowSource for MemoryRows {
    fn start(&mut self, columns: &[usize]) -> Result<(), LogError> {
        self.requested = columns.to_vec();
        self.next = 0;
        Ok(())
    }

    fn next_block(&mut self, block: &mut RowBlock) -> Result<bool, LogError> {
        if self.next >= self.rows {
            return Ok(false);
        }
        let end = self.rows.min(self.next + BLOCK_ROWS);
        block.first = self.next as u64 + 1;
        for (k, &c) in self.requested.iter().enumerate() {
            let values: &[f64] = self.columns[c].as_ref().as_ref();
            block.columns[k].extend_from_slice(&values[self.next..end]);
        }
        block.bytes = ((end - self.next) * 8 * self.requested.len()) as u64;
        self.next = end;
        Ok(true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn col(v: Vec<f64>) -> MemoryColumn {
        Arc::new(v)
    }

    #[test]
    fn read_columns_reads_the_shipped_log_and_names_a_missing_column() {
        let log = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../configs/logs/synthetic-drop.csv"
        );
        let cols = read_columns(log.as_ref(), None, b',', false, 1).unwrap();
        assert_eq!(cols[0].0, "t");
        assert_eq!(cols[0].1.len(), 30001);
        let e = read_columns(log.as_ref(), Some(&["nope".into()]), b',', false, 1).unwrap_err();
        assert!(
            e.to_string().contains("no column `nope` (columns: t, "),
            "{e}"
        );
    }

    #[test]
    fn the_shipped_log_in_memory_scores_as_the_file() {
        use crate::{analyze, analyze_memory, AnalyzeOptions, Clearances, NoObserver};
        let log = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../configs/logs/synthetic-drop.csv"
        );
        let mut clearances = Clearances::default();
        clearances.add_arg("250e-6").unwrap();
        let opts = AnalyzeOptions {
            clearances,
            start_s: Some(1.0),
            ..AnalyzeOptions::default()
        };
        let file = analyze(log.as_ref(), &opts, &mut NoObserver).unwrap();
        let cols = read_columns(log.as_ref(), None, b',', false, 1).unwrap();
        let cols = cols.into_iter().map(|(n, v)| (n, col(v))).collect();
        let mem = MemoryLog::new("data", cols).unwrap();
        let m = analyze_memory(&mem, &opts, &mut NoObserver).unwrap();
        assert_eq!(m.bearings, file.bearings);
        assert_eq!(m.fs_hz, file.fs_hz);
        assert_eq!(m.warnings, file.warnings);
        // Rows count from 1; the file's lines from its header (line 1).
        assert_eq!(m.event.first_line + 1, file.event.first_line);
        assert_eq!(m.path, Path::new("data"));
    }

    #[test]
    fn a_nan_in_memory_names_its_row_and_column() {
        use crate::{analyze_memory, AnalyzeOptions, Clearances, NoObserver};
        let t: Vec<f64> = (0..100).map(|i| i as f64 * 1e-3).collect();
        let mut x = vec![0.0; 100];
        x[41] = f64::NAN;
        let mem = MemoryLog::new(
            "data",
            vec![
                ("t".into(), col(t)),
                ("a_x".into(), col(x)),
                ("a_y".into(), col(vec![0.0; 100])),
            ],
        )
        .unwrap();
        let mut clearances = Clearances::default();
        clearances.add_arg("1e-3").unwrap();
        let opts = AnalyzeOptions {
            clearances,
            window: 10,
            ..AnalyzeOptions::default()
        };
        let e = analyze_memory(&mem, &opts, &mut NoObserver).unwrap_err();
        assert_eq!(
            e.to_string(),
            "data, row 42: column 2 (a_x): \"NaN\" is not a finite number"
        );
    }

    #[test]
    fn columns_of_different_lengths_are_refused() {
        let e = MemoryLog::new(
            "data",
            vec![
                ("t".into(), col(vec![0.0, 1.0])),
                ("a_x".into(), col(vec![0.0])),
            ],
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "data: column `a_x` has 1 rows, column `t` 2: the columns must be of one length"
        );
    }

    #[test]
    fn no_columns_and_twice_named_are_refused() {
        let e = MemoryLog::new("data", vec![]).unwrap_err();
        assert_eq!(e.to_string(), "data: no columns");
        let e = MemoryLog::new(
            "data",
            vec![("t".into(), col(vec![0.0])), ("t".into(), col(vec![1.0]))],
        )
        .unwrap_err();
        assert_eq!(e.to_string(), "data: column `t` is given twice");
    }
}
