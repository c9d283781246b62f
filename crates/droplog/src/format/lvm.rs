//! LabVIEW measurement files (`.lvm`, NI's "LabVIEW Measurement File
//! Format"): text with a file header block (`LabVIEW Measurement`, keys such
//! as `Separator`, `Decimal_Separator`, `X_Columns`, up to
//! `***End_of_Header***`), then segments, each with its own header block
//! (`Channels`, `Samples`, `X0`, `Delta_X`, ...), a line of column names
//! (`X_Value`, the channels, `Comment`) and data rows.
//!
//! The columns are those of the first segment's name line; every later
//! segment must have the same. The time is the `X_Value` column (with
//! `X_Columns` `Multi`, the first; the others are `X_Value (2)`, ...), or
//! with `X_Columns` `No` a column `t` made from each segment's `X0` and
//! `Delta_X`. Rows keep their line numbers in messages.

use super::{Opened, RowBlock, RowSource, BLOCK_ROWS};
use crate::error::{LogError, RowProblem, RowUnit};
use crate::reader::parse_number;
use std::fs::File;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use touchdown_severity::quote;

const END_OF_HEADER: &str = "***End_of_Header***";

/// The file header's settings.
#[derive(Debug, Clone, Copy)]
struct Settings {
    separator: char,
    decimal_comma: bool,
    x_columns: XColumns,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum XColumns {
    No,
    One,
    Multi,
}

/// Lines of the file with their numbers.
struct Lines {
    path: PathBuf,
    r: BufReader<File>,
    line: u64,
    text: String,
}

impl Lines {
    fn open(path: &Path) -> Result<Lines, LogError> {
        let f = File::open(path).map_err(|error| LogError::Io {
            path: path.to_path_buf(),
            error,
        })?;
        Ok(Lines {
            path: path.to_path_buf(),
            r: BufReader::with_capacity(1 << 16, f),
            line: 0,
            text: String::new(),
        })
    }

    /// The next line (without its end), `false` at the end of the file.
    fn next(&mut self) -> Result<bool, LogError> {
        self.text.clear();
        let n = self.r.read_line(&mut self.text).map_err(|e| {
            if e.kind() == std::io::ErrorKind::InvalidData {
                LogError::Format {
                    path: self.path.clone(),
                    message: format!("line {}: not UTF-8 text", self.line + 1),
                }
            } else {
                LogError::Io {
                    path: self.path.clone(),
                    error: e,
                }
            }
        })?;
        if n == 0 {
            return Ok(false);
        }
        self.line += 1;
        let t = self.text.trim_end_matches(['\r', '\n']).len();
        self.text.truncate(t);
        Ok(true)
    }

    fn err(&self, message: String) -> LogError {
        LogError::Format {
            path: self.path.clone(),
            message: format!("line {}: {message}", self.line),
        }
    }
}

/// The first field of a line (its key).
fn key(line: &str, sep: char) -> &str {
    line.split(sep).next().unwrap_or("").trim()
}

/// Reads the file header block.
fn file_header(lines: &mut Lines) -> Result<Settings, LogError> {
    if !lines.next()? {
        return Err(LogError::Empty {
            path: lines.path.clone(),
        });
    }
    let first = lines.text.trim_start_matches('\u{feff}');
    if !first.starts_with("LabVIEW Measurement") {
        return Err(lines.err(
            "not a LabVIEW measurement file: it does not start with `LabVIEW Measurement` (an LVM saved without its header is plain text: read it as CSV delimited by tabs)".into(),
        ));
    }
    let mut s = Settings {
        separator: '\t',
        decimal_comma: false,
        x_columns: XColumns::One,
    };
    // The separator is only known from its own key: split on either.
    loop {
        if !lines.next()? {
            return Err(
                lines.err("the file ends inside the file header (no ***End_of_Header***)".into())
            );
        }
        let l = lines.text.trim();
        if l.starts_with(END_OF_HEADER) {
            return Ok(s);
        }
        let mut parts = l.split(['\t', ',']).map(str::trim);
        let k = parts.next().unwrap_or("");
        let v = parts.next().unwrap_or("");
        match k {
            "Separator" => {
                s.separator = match v {
                    "Tab" => '\t',
                    "Comma" => ',',
                    other => return Err(lines.err(format!("unknown Separator {}", quote(other)))),
                }
            }
            // A comma decimal separator comes out as an empty value here.
            "Decimal_Separator" => s.decimal_comma = v.is_empty() || v == ",",
            "X_Columns" => {
                s.x_columns = match v {
                    "No" => XColumns::No,
                    "One" => XColumns::One,
                    "Multi" => XColumns::Multi,
                    other => return Err(lines.err(format!("unknown X_Columns {}", quote(other)))),
                }
            }
            _ => {}
        }
    }
}

/// A segment's time base (`X0`, `Delta_X` of its first channel).
#[derive(Debug, Clone, Copy, Default)]
struct Segment {
    x0: Option<f64>,
    dx: Option<f64>,
}

/// Reads a segment header (its first line is in `lines.text`).
fn segment_header(lines: &mut Lines, s: &Settings) -> Result<Segment, LogError> {
    let mut seg = Segment::default();
    loop {
        let l = lines.text.as_str();
        if key(l, s.separator).starts_with(END_OF_HEADER) {
            return Ok(seg);
        }
        let k = key(l, s.separator);
        if k == "X0" || k == "Delta_X" {
            let v = l.split(s.separator).nth(1).unwrap_or("").trim();
            let v = if s.decimal_comma {
                v.replace(',', ".")
            } else {
                v.to_string()
            };
            let x = parse_number(v.as_bytes()).ok();
            if k == "X0" {
                seg.x0 = x;
            } else {
                seg.dx = x;
            }
        }
        if !lines.next()? {
            return Err(
                lines.err("the file ends inside a segment header (no ***End_of_Header***)".into())
            );
        }
    }
}

fn is_number(field: &str, s: &Settings) -> bool {
    let f = if s.decimal_comma {
        field.replace(',', ".")
    } else {
        field.to_string()
    };
    parse_number(f.as_bytes()).is_ok()
}

/// The column names of a name line, duplicates of `X_Value` numbered.
fn column_names(line: &str, s: &Settings) -> Vec<String> {
    let mut names: Vec<String> = vec![];
    for f in line.split(s.separator) {
        let f = f.trim().to_string();
        let mut name = f.clone();
        let mut k = 2;
        while !name.is_empty() && names.contains(&name) {
            name = format!("{f} ({k})");
            k += 1;
        }
        names.push(name);
    }
    names
}

struct Lvm {
    path: PathBuf,
    settings: Settings,
    names: Vec<String>,
    /// Fields per row (the names, less the virtual time).
    fields: usize,
    virtual_t: bool,
    lines: Option<Lines>,
    segment: Segment,
    /// Data rows so far in the current segment.
    in_segment: u64,
    requested: Vec<usize>,
    /// A data line read but not yet delivered (it starts the next block).
    pending: bool,
    /// Just after a segment header, where the line of column names is.
    expect_names: bool,
    field_buf: Vec<u8>,
}

pub(crate) fn open(path: &Path) -> Result<Opened, LogError> {
    let mut lines = Lines::open(path)?;
    let settings = file_header(&mut lines)?;
    // The first segment header and the name line.
    let mut names = None;
    let mut segment = Segment::default();
    while lines.next()? {
        let l = lines.text.trim();
        if l.is_empty() {
            continue;
        }
        let k = key(&lines.text, settings.separator).to_string();
        if k == "Channels" {
            segment = segment_header(&mut lines, &settings)?;
            continue;
        }
        if !is_number(&k, &settings) {
            names = Some(column_names(&lines.text, &settings));
        }
        break;
    }
    let Some(mut names) = names else {
        return Err(
            lines.err("no line of column names (X_Value, channel names) after the headers".into())
        );
    };
    let fields = names.len();
    let time_hint = names.iter().position(|n| n == "X_Value");
    let virtual_t = settings.x_columns == XColumns::No
        && time_hint.is_none()
        && !names.iter().any(|n| n == "t")
        && segment.dx.is_some();
    if virtual_t {
        names.push("t".into());
    }
    Ok(Opened {
        names: names.clone(),
        time_hint,
        row_unit: RowUnit::Line,
        rows: Box::new(Lvm {
            path: path.to_path_buf(),
            settings,
            names,
            fields,
            virtual_t,
            lines: None,
            segment: Segment::default(),
            in_segment: 0,
            requested: vec![],
            pending: false,
            expect_names: false,
            field_buf: Vec::new(),
        }),
    })
}

impl Lvm {
    /// Parses the data line in `lines.text` into the block.
    fn row(&mut self, block: &mut RowBlock) {
        let Some(lines) = &self.lines else { return };
        let s = self.settings;
        let r = block.len();
        let text = lines.text.as_str();
        let split: Vec<&str> = text.split(s.separator).collect();
        let mut problem = None;
        for (k, &c) in self.requested.iter().enumerate() {
            let v = if self.virtual_t && c == self.fields {
                match (self.segment.x0, self.segment.dx) {
                    (x0, Some(dx)) => x0.unwrap_or(0.0) + self.in_segment as f64 * dx,
                    _ => f64::NAN,
                }
            } else if let Some(f) = split.get(c) {
                let bytes = if s.decimal_comma {
                    self.field_buf.clear();
                    self.field_buf
                        .extend(f.bytes().map(|b| if b == b',' { b'.' } else { b }));
                    &self.field_buf[..]
                } else {
                    f.as_bytes()
                };
                match parse_number(bytes) {
                    Ok(v) => v,
                    Err(nan) => {
                        let (column, name, text) =
                            (c + 1, self.names[c].clone(), f.trim().to_string());
                        problem.get_or_insert(if nan {
                            RowProblem::NonFinite { column, name, text }
                        } else {
                            RowProblem::NotANumber { column, name, text }
                        });
                        f64::NAN
                    }
                }
            } else {
                problem.get_or_insert(RowProblem::FieldCount {
                    expected: self.fields,
                    found: split.len(),
                });
                f64::NAN
            };
            block.columns[k].push(v);
        }
        if let Some(p) = problem {
            block.problems.push((r, p));
        }
        block.bytes += text.len() as u64 + 1;
        self.in_segment += 1;
    }
}

impl RowSource for Lvm {
    fn start(&mut self, columns: &[usize]) -> Result<(), LogError> {
        let mut lines = Lines::open(&self.path)?;
        file_header(&mut lines)?;
        self.lines = Some(lines);
        self.requested = columns.to_vec();
        self.segment = Segment::default();
        self.in_segment = 0;
        self.pending = false;
        Ok(())
    }

    fn next_block(&mut self, block: &mut RowBlock) -> Result<bool, LogError> {
        let sep = self.settings.separator;
        loop {
            if self.pending {
                self.pending = false;
            } else {
                let Some(lines) = &mut self.lines else {
                    return Ok(false);
                };
                if !lines.next()? {
                    return Ok(!block.is_empty());
                }
            }
            let Some(lines) = &mut self.lines else {
                return Ok(false);
            };
            let text = lines.text.trim();
            let at = lines.line;
            if text.is_empty() {
                if !block.is_empty() {
                    return Ok(true);
                }
                continue;
            }
            let k = key(&lines.text, sep).to_string();
            if k == "Channels" || k.starts_with(END_OF_HEADER) {
                if !block.is_empty() {
                    self.pending = true;
                    return Ok(true);
                }
                let seg = segment_header(lines, &self.settings)?;
                self.segment = seg;
                self.in_segment = 0;
                self.expect_names = true;
                continue;
            }
            let names_line = std::mem::take(&mut self.expect_names);
            if names_line && !is_number(&k, &self.settings) {
                // A segment's line of column names: the same as the first.
                let names = column_names(&lines.text, &self.settings);
                if names[..] != self.names[..self.fields] {
                    return Err(lines.err(format!(
                        "the segment's columns differ from the first segment's ({})",
                        touchdown_severity::list(
                            self.names[..self.fields].iter().map(String::as_str)
                        )
                    )));
                }
                if !block.is_empty() {
                    return Ok(true);
                }
                continue;
            }
            if block.is_empty() {
                block.first = at;
            } else if block.first + block.len() as u64 != at {
                self.pending = true;
                return Ok(true);
            }
            self.row(block);
            if block.len() >= BLOCK_ROWS {
                return Ok(true);
            }
        }
    }
}
