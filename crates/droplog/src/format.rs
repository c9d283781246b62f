//! Drop-log file formats other than plain CSV, chosen by the file's name.
//!
//! Compressed CSV (`.csv.gz`, `.csv.zst`) is decompressed as it streams and
//! then read as CSV. The other formats have column names but no lines:
//! NI TDMS ([`tdms`], channels named `group/channel`), LabVIEW LVM ([`lvm`],
//! text with header blocks), MATLAB MAT v5 ([`mat`]), Parquet and Arrow IPC
//! ([`columnar`]). Each is read by a [`RowSource`] that delivers only the
//! requested columns in blocks, so memory stays bounded by the block (or,
//! where the format stores a column in one compressed piece, by the columns
//! used), never by the file.

mod columnar;
mod lvm;
mod mat;
pub(crate) mod tdms;

use crate::columns::Header;
use crate::error::{LogError, RowProblem, RowUnit};
use crate::reader::{Body, Flow, LogSource, ReadPlan, ReadStats, Row};
use std::path::Path;

/// A drop log's file format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LogFormat {
    /// Delimited text with a header row.
    Csv,
    /// CSV in a gzip stream.
    CsvGzip,
    /// CSV in a zstd stream.
    CsvZstd,
    /// NI TDMS (NI's "TDMS File Format Internal Structure").
    Tdms,
    /// LabVIEW measurement file (NI's "LabVIEW Measurement File Format").
    Lvm,
    /// MATLAB MAT-file, Level 5 (`save -v6` and `-v7`).
    Mat,
    /// Apache Parquet, a column per channel.
    Parquet,
    /// Apache Arrow IPC file (Feather v2), a column per channel.
    ArrowIpc,
    /// Named columns held in memory ([`crate::MemoryLog`]), not a file.
    Memory,
}

impl LogFormat {
    /// The format a file name says: `.csv.gz`/`.gz`, `.csv.zst`/`.zst`,
    /// `.tdms`, `.lvm`, `.mat`, `.parquet`/`.pq`, `.arrow`/`.feather`/`.ipc`;
    /// anything else (and `-`) is CSV.
    pub fn of_path(path: &Path) -> LogFormat {
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        let ext = name.rsplit_once('.').map_or("", |(_, e)| e);
        match ext {
            "gz" | "gzip" => LogFormat::CsvGzip,
            "zst" | "zstd" => LogFormat::CsvZstd,
            "tdms" => LogFormat::Tdms,
            "lvm" => LogFormat::Lvm,
            "mat" => LogFormat::Mat,
            "parquet" | "pq" => LogFormat::Parquet,
            "arrow" | "feather" | "ipc" => LogFormat::ArrowIpc,
            _ => LogFormat::Csv,
        }
    }

    /// Whether the log is delimited text (CSV, compressed or not).
    pub fn is_text(self) -> bool {
        matches!(
            self,
            LogFormat::Csv | LogFormat::CsvGzip | LogFormat::CsvZstd
        )
    }

    /// The format's name, for messages.
    pub fn name(self) -> &'static str {
        match self {
            LogFormat::Csv => "CSV",
            LogFormat::CsvGzip => "gzip-compressed CSV",
            LogFormat::CsvZstd => "zstd-compressed CSV",
            LogFormat::Tdms => "TDMS",
            LogFormat::Lvm => "LabVIEW measurement (LVM)",
            LogFormat::Mat => "MATLAB MAT",
            LogFormat::Parquet => "Parquet",
            LogFormat::ArrowIpc => "Arrow IPC",
            LogFormat::Memory => "in-memory columns",
        }
    }
}

/// Rows of requested columns, column by column.
#[derive(Debug, Default)]
pub struct RowBlock {
    /// Number (line, or row from 1) of the block's first row; the others
    /// follow one by one.
    pub first: u64,
    /// One vector per requested column, all of the same length.
    pub columns: Vec<Vec<f64>>,
    /// Rows that cannot be read (index in the block, ascending), and why.
    pub problems: Vec<(usize, RowProblem)>,
    /// Bytes of the file the block took (for throughput figures).
    pub bytes: u64,
}

impl RowBlock {
    /// Rows in the block.
    pub fn len(&self) -> usize {
        self.columns.first().map_or(0, Vec::len)
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn clear(&mut self, width: usize) {
        self.columns.resize_with(width, Vec::new);
        self.columns.iter_mut().for_each(Vec::clear);
        self.problems.clear();
        self.bytes = 0;
    }
}

/// Rows to deliver per block.
pub const BLOCK_ROWS: usize = 1 << 16;

/// A reader of one format after its header: requested columns, block by
/// block.
pub trait RowSource: Send {
    /// Prepares to read `columns` (header indices, in delivery order) from
    /// the first row; checks that they can be read (numeric, of one length).
    fn start(&mut self, columns: &[usize]) -> Result<(), LogError>;

    /// Fills `block` (cleared, one vector per requested column) with up to
    /// [`BLOCK_ROWS`] next rows; `false` at the end.
    fn next_block(&mut self, block: &mut RowBlock) -> Result<bool, LogError>;
}

/// An opened log of a format with a [`RowSource`].
pub(crate) struct Opened {
    pub names: Vec<String>,
    pub time_hint: Option<usize>,
    pub row_unit: RowUnit,
    pub rows: Box<dyn RowSource>,
}

/// Opens a log of a format read by a [`RowSource`].
pub(crate) fn open_rows(
    path: &Path,
    format: LogFormat,
    delimiter: u8,
) -> Result<LogSource, LogError> {
    let opened = match format {
        LogFormat::Tdms => tdms::open(path)?,
        LogFormat::Lvm => lvm::open(path)?,
        LogFormat::Mat => mat::open(path)?,
        LogFormat::Parquet => columnar::open_parquet(path)?,
        LogFormat::ArrowIpc => columnar::open_arrow(path)?,
        LogFormat::Csv | LogFormat::CsvGzip | LogFormat::CsvZstd => {
            return Err(LogError::Format {
                path: path.to_path_buf(),
                message: format!("{} is read as text", format.name()),
            })
        }
        LogFormat::Memory => {
            return Err(LogError::Format {
                path: path.to_path_buf(),
                message: "in-memory columns are not a file".into(),
            })
        }
    };
    if opened.names.is_empty() {
        return Err(LogError::Format {
            path: path.to_path_buf(),
            message: format!("the {} file has no numeric channels", format.name()),
        });
    }
    Ok(LogSource {
        path: path.to_path_buf(),
        header: Header {
            names: opened.names,
            line: 0,
        },
        delimiter,
        format,
        row_unit: opened.row_unit,
        time_hint: opened.time_hint,
        body: Body::Rows(opened.rows),
    })
}

/// [`crate::reader::for_each_row`] for a [`RowSource`]: rows in order, a
/// value that is NaN or infinite in a column that is not lenient makes its
/// row bad, as in a CSV log.
pub(crate) fn for_each_row_of<F>(
    path: &Path,
    mut rows: Box<dyn RowSource>,
    plan: &ReadPlan,
    mut row: F,
) -> Result<ReadStats, LogError>
where
    F: FnMut(Row<'_>) -> Result<Flow, LogError>,
{
    let _ = path;
    let width = plan.width();
    rows.start(&plan.columns)?;
    let mut block = RowBlock::default();
    let mut values = vec![0.0; width];
    let mut stats = ReadStats::default();
    let mut index = 0u64;
    loop {
        block.clear(width);
        if !rows.next_block(&mut block)? {
            stats.reached_end = true;
            return Ok(stats);
        }
        stats.bytes += block.bytes;
        let mut problems = block.problems.iter().peekable();
        for r in 0..block.len() {
            let mut problem = None;
            if let Some((_, p)) = problems.next_if(|(i, _)| *i == r) {
                problem = Some(p.clone());
            }
            for (k, v) in values.iter_mut().enumerate() {
                *v = block.columns[k][r];
                if problem.is_none() && !v.is_finite() && !plan.is_lenient(k) {
                    let c = plan.columns[k];
                    problem = Some(RowProblem::NonFinite {
                        column: c + 1,
                        name: plan.name(c).to_string(),
                        text: format!("{v}"),
                    });
                }
            }
            let flow = row(Row {
                line: block.first + r as u64,
                index,
                values: match &problem {
                    None => Ok(&values),
                    Some(p) => Err(p),
                },
            })?;
            index += 1;
            stats.rows = index;
            if flow == Flow::Stop {
                return Ok(stats);
            }
        }
    }
}

/// Little- or big-endian numbers from bytes, for the binary formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Endian {
    Little,
    Big,
}

/// A numeric type of a binary format's raw data.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Numeric {
    I8,
    I16,
    I32,
    I64,
    U8,
    U16,
    U32,
    U64,
    F32,
    F64,
}

impl Numeric {
    pub fn size(self) -> usize {
        match self {
            Numeric::I8 | Numeric::U8 => 1,
            Numeric::I16 | Numeric::U16 => 2,
            Numeric::I32 | Numeric::U32 | Numeric::F32 => 4,
            Numeric::I64 | Numeric::U64 | Numeric::F64 => 8,
        }
    }

    /// The value at the start of `b` (at least [`Numeric::size`] bytes).
    #[inline]
    pub fn get(self, b: &[u8], e: Endian) -> f64 {
        macro_rules! num {
            ($t:ty, $n:expr) => {{
                let mut a = [0u8; $n];
                a.copy_from_slice(&b[..$n]);
                (match e {
                    Endian::Little => <$t>::from_le_bytes(a),
                    Endian::Big => <$t>::from_be_bytes(a),
                }) as f64
            }};
        }
        match self {
            Numeric::I8 => b[0] as i8 as f64,
            Numeric::U8 => b[0] as f64,
            Numeric::I16 => num!(i16, 2),
            Numeric::U16 => num!(u16, 2),
            Numeric::I32 => num!(i32, 4),
            Numeric::U32 => num!(u32, 4),
            Numeric::I64 => num!(i64, 8),
            Numeric::U64 => num!(u64, 8),
            Numeric::F32 => num!(f32, 4),
            Numeric::F64 => num!(f64, 8),
        }
    }

    /// Appends the values in `bytes`, `stride` bytes apart, to `out`.
    pub fn extend(self, bytes: &[u8], stride: usize, e: Endian, out: &mut Vec<f64>) {
        let size = self.size();
        if stride == size && self == Numeric::F64 && e == Endian::Little {
            out.extend(bytes.chunks_exact(8).map(|c| {
                let mut a = [0u8; 8];
                a.copy_from_slice(c);
                f64::from_le_bytes(a)
            }));
            return;
        }
        let mut at = 0;
        while at + size <= bytes.len() {
            out.push(self.get(&bytes[at..], e));
            at += stride;
        }
    }
}
