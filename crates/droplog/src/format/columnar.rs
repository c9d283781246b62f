//! Parquet and Arrow IPC (Feather v2) logs: a column per channel, read
//! record batch by record batch with only the requested columns decoded.
//!
//! Numeric columns of any width, booleans (1/0) and timestamps or durations
//! (seconds) are read; a null is NaN (a bad row where the column must be
//! readable, as in CSV).

use super::{Opened, RowBlock, RowSource, BLOCK_ROWS};
use crate::error::{LogError, RowUnit};
use arrow_array::cast::AsArray;
use arrow_array::types::*;
use arrow_array::{Array, RecordBatch};
use arrow_schema::{ArrowError, DataType, SchemaRef, TimeUnit};
use std::fs::File;
use std::path::{Path, PathBuf};

type Batches = Box<dyn Iterator<Item = Result<RecordBatch, ArrowError>> + Send>;

/// Which of the two columnar formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Parquet,
    Arrow,
}

impl Kind {
    fn name(self) -> &'static str {
        match self {
            Kind::Parquet => "Parquet",
            Kind::Arrow => "Arrow IPC",
        }
    }
}

struct Columnar {
    path: PathBuf,
    kind: Kind,
    schema: SchemaRef,
    batches: Option<Batches>,
    /// Per requested column, its position in a record batch.
    position: Vec<usize>,
    /// The current batch and the next row in it.
    current: Option<(RecordBatch, usize)>,
    /// Rows delivered so far.
    rows: u64,
}

fn format_err(path: &Path, message: String) -> LogError {
    LogError::Format {
        path: path.to_path_buf(),
        message,
    }
}

fn open_file(path: &Path) -> Result<File, LogError> {
    File::open(path).map_err(|error| LogError::Io {
        path: path.to_path_buf(),
        error,
    })
}

fn parquet_builder(
    path: &Path,
) -> Result<parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder<File>, LogError> {
    parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(open_file(path)?)
        .map_err(|e| format_err(path, format!("not a readable Parquet file: {e}")))
}

fn arrow_reader(
    path: &Path,
    projection: Option<Vec<usize>>,
) -> Result<arrow_ipc::reader::FileReader<std::io::BufReader<File>>, LogError> {
    arrow_ipc::reader::FileReader::try_new_buffered(open_file(path)?, projection).map_err(|e| {
        format_err(
            path,
            format!("not a readable Arrow IPC file (Feather v2, magic ARROW1): {e}"),
        )
    })
}

/// Opens a Parquet log: its top-level columns.
pub(crate) fn open_parquet(path: &Path) -> Result<Opened, LogError> {
    let schema = parquet_builder(path)?.schema().clone();
    Ok(opened(path, Kind::Parquet, schema))
}

/// Opens an Arrow IPC file: its top-level columns.
pub(crate) fn open_arrow(path: &Path) -> Result<Opened, LogError> {
    let schema = arrow_reader(path, None)?.schema();
    Ok(opened(path, Kind::Arrow, schema))
}

fn opened(path: &Path, kind: Kind, schema: SchemaRef) -> Opened {
    Opened {
        names: schema.fields().iter().map(|f| f.name().clone()).collect(),
        time_hint: None,
        row_unit: RowUnit::Row,
        rows: Box::new(Columnar {
            path: path.to_path_buf(),
            kind,
            schema,
            batches: None,
            position: vec![],
            current: None,
            rows: 0,
        }),
    }
}

/// Whether a column of this type is read (as f64).
fn readable(t: &DataType) -> bool {
    matches!(
        t,
        DataType::Float64
            | DataType::Float32
            | DataType::Int8
            | DataType::Int16
            | DataType::Int32
            | DataType::Int64
            | DataType::UInt8
            | DataType::UInt16
            | DataType::UInt32
            | DataType::UInt64
            | DataType::Boolean
            | DataType::Timestamp(..)
            | DataType::Duration(..)
    )
}

fn seconds_per(unit: &TimeUnit) -> f64 {
    match unit {
        TimeUnit::Second => 1.0,
        TimeUnit::Millisecond => 1e-3,
        TimeUnit::Microsecond => 1e-6,
        TimeUnit::Nanosecond => 1e-9,
    }
}

/// Appends rows `from..to` of `a` to `out` as f64 (nulls NaN).
fn extend(a: &dyn Array, from: usize, to: usize, out: &mut Vec<f64>) {
    macro_rules! prim {
        ($t:ty, $scale:expr) => {{
            let p = a.as_primitive::<$t>();
            let scale: f64 = $scale;
            let values = &p.values()[from..to];
            if p.null_count() == 0 {
                if scale == 1.0 {
                    out.extend(values.iter().map(|&v| v as f64));
                } else {
                    out.extend(values.iter().map(|&v| v as f64 * scale));
                }
            } else {
                out.extend(values.iter().enumerate().map(|(i, &v)| {
                    if p.is_null(from + i) {
                        f64::NAN
                    } else {
                        v as f64 * scale
                    }
                }));
            }
        }};
    }
    match a.data_type() {
        DataType::Float64 => prim!(Float64Type, 1.0),
        DataType::Float32 => prim!(Float32Type, 1.0),
        DataType::Int8 => prim!(Int8Type, 1.0),
        DataType::Int16 => prim!(Int16Type, 1.0),
        DataType::Int32 => prim!(Int32Type, 1.0),
        DataType::Int64 => prim!(Int64Type, 1.0),
        DataType::UInt8 => prim!(UInt8Type, 1.0),
        DataType::UInt16 => prim!(UInt16Type, 1.0),
        DataType::UInt32 => prim!(UInt32Type, 1.0),
        DataType::UInt64 => prim!(UInt64Type, 1.0),
        DataType::Timestamp(TimeUnit::Second, _) => prim!(TimestampSecondType, 1.0),
        DataType::Timestamp(TimeUnit::Millisecond, _) => prim!(TimestampMillisecondType, 1e-3),
        DataType::Timestamp(TimeUnit::Microsecond, _) => prim!(TimestampMicrosecondType, 1e-6),
        DataType::Timestamp(TimeUnit::Nanosecond, _) => prim!(TimestampNanosecondType, 1e-9),
        DataType::Duration(u) => {
            let s = seconds_per(u);
            match u {
                TimeUnit::Second => prim!(DurationSecondType, s),
                TimeUnit::Millisecond => prim!(DurationMillisecondType, s),
                TimeUnit::Microsecond => prim!(DurationMicrosecondType, s),
                TimeUnit::Nanosecond => prim!(DurationNanosecondType, s),
            }
        }
        DataType::Boolean => {
            let b = a.as_boolean();
            out.extend((from..to).map(|i| {
                if b.is_null(i) {
                    f64::NAN
                } else if b.value(i) {
                    1.0
                } else {
                    0.0
                }
            }));
        }
        // Refused in `start`.
        _ => out.extend((from..to).map(|_| f64::NAN)),
    }
}

impl RowSource for Columnar {
    fn start(&mut self, columns: &[usize]) -> Result<(), LogError> {
        for &c in columns {
            let f = self.schema.field(c);
            if !readable(f.data_type()) {
                return Err(format_err(
                    &self.path,
                    format!(
                        "column {} is of type {}, not a number",
                        touchdown_severity::quote(f.name()),
                        f.data_type()
                    ),
                ));
            }
        }
        // Batches hold the projected columns in the file's order.
        let mut roots: Vec<usize> = columns.to_vec();
        roots.sort_unstable();
        roots.dedup();
        self.position = columns
            .iter()
            .map(|c| roots.binary_search(c).unwrap_or(0))
            .collect();
        let batches: Batches = match self.kind {
            Kind::Parquet => {
                let b = parquet_builder(&self.path)?;
                let mask = parquet::arrow::ProjectionMask::roots(b.parquet_schema(), roots);
                Box::new(
                    b.with_projection(mask)
                        .with_batch_size(BLOCK_ROWS)
                        .build()
                        .map_err(|e| format_err(&self.path, format!("Parquet: {e}")))?,
                )
            }
            Kind::Arrow => Box::new(arrow_reader(&self.path, Some(roots))?),
        };
        self.batches = Some(batches);
        self.current = None;
        self.rows = 0;
        Ok(())
    }

    fn next_block(&mut self, block: &mut RowBlock) -> Result<bool, LogError> {
        loop {
            if let Some((batch, at)) = &mut self.current {
                if *at < batch.num_rows() {
                    let to = batch.num_rows().min(*at + BLOCK_ROWS);
                    for (k, &p) in self.position.iter().enumerate() {
                        extend(batch.column(p).as_ref(), *at, to, &mut block.columns[k]);
                    }
                    block.first = self.rows + 1;
                    self.rows += (to - *at) as u64;
                    *at = to;
                    return Ok(true);
                }
            }
            let Some(batches) = &mut self.batches else {
                return Ok(false);
            };
            match batches.next() {
                None => return Ok(false),
                Some(Ok(b)) => self.current = Some((b, 0)),
                Some(Err(e)) => {
                    return Err(format_err(
                        &self.path,
                        format!(
                            "{} data after row {} cannot be read: {e}",
                            self.kind.name(),
                            self.rows
                        ),
                    ))
                }
            }
        }
    }
}
