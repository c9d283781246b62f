//! Writing drop logs: `t` (s), `speed_rpm`, then `<bearing>_x`,
//! `<bearing>_y` (m) per bearing, then any extra columns; as CSV or Parquet.

use std::io::{self, Write};

/// The file format of a written drop log.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum WriteFormat {
    /// Comma-separated text with a header row of the column names.
    #[default]
    Csv,
    /// Parquet, a column per channel with its unit in the field metadata
    /// (key `unit`), zstd-compressed.
    Parquet,
}

impl WriteFormat {
    /// Parquet for a `.parquet` (or `.pq`) file name, else CSV.
    pub fn of_path(path: &std::path::Path) -> WriteFormat {
        match crate::format::LogFormat::of_path(path) {
            crate::format::LogFormat::Parquet => WriteFormat::Parquet,
            _ => WriteFormat::Csv,
        }
    }

    /// The file name extension (`csv`, `parquet`).
    pub fn extension(self) -> &'static str {
        match self {
            WriteFormat::Csv => "csv",
            WriteFormat::Parquet => "parquet",
        }
    }
}

impl std::str::FromStr for WriteFormat {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "csv" => Ok(WriteFormat::Csv),
            "parquet" => Ok(WriteFormat::Parquet),
            _ => Err(format!("unknown log format {s:?}: use csv or parquet")),
        }
    }
}

/// The unit of a column by the end of its name (after any `bearing.`
/// prefix): `t` s; the severity figures `vval`, `vvala`, `vval_sliding_max`
/// 1/s; bearing positions `<b>_x`/`<b>_y` m; else the unit suffix, longest
/// first: `_per_s` 1/s, `_n_s_m` N s/m, `_n_m` N/m, `_kg_m2` kg m^2, `_rpm`,
/// `_deg`, `_hz` Hz, `_ms`, `_us`, `_um`, `_mm`, `_kg`, `_s`, `_m`, `_n` N.
/// `None` (no unit written) for a count, a state or a name without a unit
/// suffix (`seq`, `amb_on`).
pub fn column_unit(name: &str) -> Option<&'static str> {
    const SUFFIXES: [(&str, &str); 17] = [
        ("_per_s", "1/s"),
        ("_n_s_m", "N s/m"),
        ("_n_m", "N/m"),
        ("_kg_m2", "kg m^2"),
        ("_rpm", "rpm"),
        ("_deg", "deg"),
        ("_hz", "Hz"),
        ("_ms", "ms"),
        ("_us", "us"),
        ("_um", "um"),
        ("_mm", "mm"),
        ("_kg", "kg"),
        ("_s", "s"),
        ("_m", "m"),
        ("_n", "N"),
        ("_x", "m"),
        ("_y", "m"),
    ];
    let last = name.rsplit('.').next().unwrap_or(name);
    if last == "t" {
        return Some("s");
    }
    if matches!(last, "vval" | "vvala" | "vval_sliding_max") {
        return Some("1/s");
    }
    let lower = last.to_ascii_lowercase();
    SUFFIXES
        .iter()
        .find(|(s, _)| lower.ends_with(s) && lower.len() > s.len())
        .map(|(_, u)| *u)
}

/// Rows per Parquet row group (and record batch).
const PARQUET_ROWS: usize = 1 << 16;

enum Sink<W: Write + Send> {
    Csv { out: W, line: String },
    Parquet(Box<ParquetSink<W>>),
}

struct ParquetSink<W: Write + Send> {
    writer: parquet::arrow::ArrowWriter<W>,
    schema: arrow_schema::SchemaRef,
    columns: Vec<Vec<f64>>,
}

impl<W: Write + Send> ParquetSink<W> {
    fn new(out: W, names: &[String]) -> io::Result<Self> {
        use arrow_schema::{DataType, Field, Schema};
        let fields: Vec<Field> = names
            .iter()
            .map(|n| {
                let f = Field::new(n, DataType::Float64, false);
                match column_unit(n) {
                    Some(u) => f.with_metadata([("unit".to_string(), u.to_string())].into()),
                    None => f,
                }
            })
            .collect();
        let schema = std::sync::Arc::new(Schema::new(fields));
        let props = parquet::file::properties::WriterProperties::builder()
            .set_compression(parquet::basic::Compression::ZSTD(Default::default()))
            .set_max_row_group_size(PARQUET_ROWS)
            .build();
        let writer = parquet::arrow::ArrowWriter::try_new(out, schema.clone(), Some(props))
            .map_err(io::Error::other)?;
        Ok(ParquetSink {
            writer,
            schema,
            columns: vec![Vec::with_capacity(PARQUET_ROWS); names.len()],
        })
    }

    fn flush_batch(&mut self) -> io::Result<()> {
        if self.columns.first().is_none_or(Vec::is_empty) {
            return Ok(());
        }
        let arrays: Vec<arrow_array::ArrayRef> = self
            .columns
            .iter_mut()
            .map(|c| {
                let a = arrow_array::Float64Array::from(std::mem::take(c));
                std::sync::Arc::new(a) as arrow_array::ArrayRef
            })
            .collect();
        let batch = arrow_array::RecordBatch::try_new(self.schema.clone(), arrays)
            .map_err(io::Error::other)?;
        self.writer.write(&batch).map_err(io::Error::other)?;
        for c in &mut self.columns {
            c.reserve(PARQUET_ROWS);
        }
        Ok(())
    }
}

/// Writes a drop log row by row, as CSV or Parquet. CSV numbers are written
/// in their shortest form that reads back to the same `f64`, Parquet's as
/// the `f64` itself, so a written log analyses to the same figures as the
/// samples it came from.
pub struct LogWriter<W: Write + Send> {
    sink: Sink<W>,
    columns: usize,
}

impl<W: Write + Send> LogWriter<W> {
    /// A CSV log; writes the header `t,speed_rpm,<b>_x,<b>_y,...,<extra>...`.
    pub fn new(out: W, bearings: &[&str], extra: &[&str]) -> io::Result<Self> {
        Self::with_format(out, WriteFormat::Csv, bearings, extra)
    }

    /// A log in `format`, with the columns of [`LogWriter::new`].
    pub fn with_format(
        mut out: W,
        format: WriteFormat,
        bearings: &[&str],
        extra: &[&str],
    ) -> io::Result<Self> {
        let mut names = vec!["t".to_string(), "speed_rpm".to_string()];
        for b in bearings {
            names.push(format!("{b}_x"));
            names.push(format!("{b}_y"));
        }
        names.extend(extra.iter().map(|s| s.to_string()));
        let sink = match format {
            WriteFormat::Csv => {
                writeln!(out, "{}", names.join(","))?;
                Sink::Csv {
                    out,
                    line: String::with_capacity(256),
                }
            }
            WriteFormat::Parquet => Sink::Parquet(Box::new(ParquetSink::new(out, &names)?)),
        };
        Ok(LogWriter {
            sink,
            columns: names.len(),
        })
    }

    /// Writes one row; `values` are all columns after `t` and `speed_rpm`, in
    /// header order.
    pub fn row(&mut self, t_s: f64, speed_rpm: f64, values: &[f64]) -> io::Result<()> {
        use std::fmt::Write as _;
        if values.len() + 2 != self.columns {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!(
                    "drop log row has {} values, the header {} columns",
                    values.len() + 2,
                    self.columns
                ),
            ));
        }
        match &mut self.sink {
            Sink::Csv { out, line } => {
                line.clear();
                let _ = write!(line, "{t_s},{speed_rpm}");
                for &v in values {
                    // Whole numbers (sequence numbers, flags, counts) as
                    // integers; the rest in exponent form. Both read back
                    // to the same f64 (-0 keeps its sign).
                    if v.fract() == 0.0 && v.abs() < 1e15 && !(v == 0.0 && v.is_sign_negative()) {
                        let _ = write!(line, ",{}", v as i64);
                    } else {
                        let _ = write!(line, ",{v:e}");
                    }
                }
                line.push('\n');
                out.write_all(line.as_bytes())
            }
            Sink::Parquet(p) => {
                let all = [t_s, speed_rpm];
                for (c, v) in p.columns.iter_mut().zip(all.iter().chain(values)) {
                    c.push(*v);
                }
                if p.columns[0].len() >= PARQUET_ROWS {
                    p.flush_batch()?;
                }
                Ok(())
            }
        }
    }

    /// Flushes (a Parquet log: writes its footer) and returns the inner
    /// writer.
    pub fn finish(self) -> io::Result<W> {
        match self.sink {
            Sink::Csv { mut out, .. } => {
                out.flush()?;
                Ok(out)
            }
            Sink::Parquet(mut p) => {
                p.flush_batch()?;
                let mut out = p.writer.into_inner().map_err(io::Error::other)?;
                out.flush()?;
                Ok(out)
            }
        }
    }
}

/// A column of a table written by [`write_parquet_table`].
#[derive(Debug, Clone, PartialEq)]
pub enum TableColumn {
    /// Numbers; the unit (field metadata `unit`) from the column's name
    /// ([`column_unit`]). NaN is written as null.
    F64(Vec<f64>),
    /// Counts and indices.
    U64(Vec<u64>),
    /// Text (names, labels).
    Text(Vec<String>),
}

/// Writes a table (e.g. a study's results) as Parquet, zstd-compressed,
/// with each numeric column's unit in its field metadata (key `unit`).
pub fn write_parquet_table<W: Write + Send>(
    out: W,
    columns: &[(String, TableColumn)],
) -> io::Result<W> {
    use arrow_array::{ArrayRef, Float64Array, RecordBatch, StringArray, UInt64Array};
    use arrow_schema::{DataType, Field, Schema};
    use std::sync::Arc;
    let fields: Vec<Field> = columns
        .iter()
        .map(|(n, c)| match c {
            TableColumn::F64(_) => {
                let f = Field::new(n, DataType::Float64, true);
                match column_unit(n) {
                    Some(u) => f.with_metadata([("unit".to_string(), u.to_string())].into()),
                    None => f,
                }
            }
            TableColumn::U64(_) => Field::new(n, DataType::UInt64, false),
            TableColumn::Text(_) => Field::new(n, DataType::Utf8, false),
        })
        .collect();
    let arrays: Vec<ArrayRef> = columns
        .iter()
        .map(|(_, c)| -> ArrayRef {
            match c {
                TableColumn::F64(v) => Arc::new(Float64Array::from_iter(
                    v.iter().map(|x| (!x.is_nan()).then_some(*x)),
                )),
                TableColumn::U64(v) => Arc::new(UInt64Array::from(v.clone())),
                TableColumn::Text(v) => Arc::new(StringArray::from(v.clone())),
            }
        })
        .collect();
    let schema = Arc::new(Schema::new(fields));
    let batch = RecordBatch::try_new(schema.clone(), arrays).map_err(io::Error::other)?;
    let props = parquet::file::properties::WriterProperties::builder()
        .set_compression(parquet::basic::Compression::ZSTD(Default::default()))
        .build();
    let mut w =
        parquet::arrow::ArrowWriter::try_new(out, schema, Some(props)).map_err(io::Error::other)?;
    w.write(&batch).map_err(io::Error::other)?;
    w.into_inner().map_err(io::Error::other)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_by_name() {
        for (name, unit) in [
            ("t", Some("s")),
            ("speed_rpm", Some("rpm")),
            ("de_x", Some("m")),
            ("de_normal_force_n", Some("N")),
            ("de_penetration_m", Some("m")),
            ("de_housing_x_m", Some("m")),
            ("backup_bearings[*].support_damping_n_s_m", Some("N s/m")),
            ("backup_bearings[*].support_stiffness_n_m", Some("N/m")),
            ("bb_left.vval", Some("1/s")),
            ("amb_on", None),
            ("seq", None),
        ] {
            assert_eq!(column_unit(name), unit, "{name}");
        }
    }

    #[test]
    fn header_and_round_trip_numbers() {
        let mut w = LogWriter::new(Vec::new(), &["de", "nde"], &["amb_on"]).unwrap();
        let v = [1.234_567_890_123e-5, -2.5e-4, 0.1 + 0.2, 0.0, 1.0];
        w.row(0.0001, 5000.0, &v).unwrap();
        assert!(w.row(0.0, 0.0, &v[..2]).is_err());
        let text = String::from_utf8(w.finish().unwrap()).unwrap();
        let mut lines = text.lines();
        assert_eq!(
            lines.next(),
            Some("t,speed_rpm,de_x,de_y,nde_x,nde_y,amb_on")
        );
        let fields: Vec<f64> = lines
            .next()
            .unwrap()
            .split(',')
            .map(|f| f.parse().unwrap())
            .collect();
        assert_eq!(fields[0], 0.0001);
        assert_eq!(&fields[2..], &v);
    }

    #[test]
    fn whole_numbers_are_written_as_integers_and_read_back_bit_for_bit() {
        let mut w = LogWriter::new(Vec::new(), &["de"], &["seq", "amb_on"]).unwrap();
        w.row(1.5, 5000.0, &[-0.0, 2.5e-4, 11102.0, 0.0]).unwrap();
        let text = String::from_utf8(w.finish().unwrap()).unwrap();
        let row = text.lines().nth(1).unwrap();
        assert_eq!(row, "1.5,5000,-0e0,2.5e-4,11102,0");
        let back: Vec<f64> = row.split(',').map(|f| f.parse().unwrap()).collect();
        assert_eq!(back[2].to_bits(), (-0.0f64).to_bits());
        assert_eq!(back[4], 11102.0);
    }
}
