//! Streaming, parallel reading of a drop log in bounded memory.
//!
//! One thread reads the file in blocks of whole lines; worker threads (one
//! per core) parse blocks into numbers; the caller's thread gets the rows
//! back in file order. A fixed set of block buffers circulates between them
//! (reader -> worker -> caller -> reader), so memory stays at a few MiB
//! however long the log, and nothing is allocated per row.

use crate::columns::Header;
use crate::error::{LogError, RowProblem, RowUnit, SettingError};
use crate::format::{LogFormat, RowSource};
use crossbeam_channel::{bounded, Receiver, Sender};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;

/// Bytes of log per block.
const BLOCK_BYTES: usize = 1 << 20;

/// An opened log: its header, and the rest of it.
pub struct LogSource {
    /// The log.
    pub path: PathBuf,
    /// Its column names.
    pub header: Header,
    /// The field delimiter of a text log.
    pub delimiter: u8,
    /// Its file format.
    pub format: LogFormat,
    /// What the row numbers count (lines of a text log, or rows).
    pub row_unit: RowUnit,
    /// The column the format itself names as the time (LabVIEW's
    /// `X_Value`), the time column when none is called `t`.
    pub time_hint: Option<usize>,
    pub(crate) body: Body,
}

/// The rest of a log after its header.
pub(crate) enum Body {
    /// Lines of text, parsed in parallel.
    Text(Box<dyn Read + Send>),
    /// Blocks of rows from a format reader.
    Rows(Box<dyn RowSource>),
}

impl LogSource {
    /// The text after the header (buffered), for a reader of its own (a
    /// live pipe read line by line); `None` for a binary format, whose rows
    /// come through the format's own reader.
    pub fn into_rest(self) -> Option<Box<dyn Read + Send>> {
        match self.body {
            Body::Text(rest) => Some(rest),
            Body::Rows(_) => None,
        }
    }

    /// Opens `path` (`-` for standard input, CSV) as the format its name
    /// says ([`LogFormat::of_path`]) and reads its header. A text log's
    /// header is the first line that is neither blank nor a `#` comment.
    pub fn open(path: &Path, delimiter: u8) -> Result<LogSource, LogError> {
        let io = |error| LogError::Io {
            path: path.to_path_buf(),
            error,
        };
        let format = LogFormat::of_path(path);
        let inner: Box<dyn Read + Send> = if path == Path::new("-") {
            Box::new(std::io::stdin())
        } else {
            match format {
                LogFormat::Csv => Box::new(File::open(path).map_err(io)?),
                LogFormat::CsvGzip => Box::new(Decoding::new(
                    "gzip",
                    flate2::read::MultiGzDecoder::new(File::open(path).map_err(io)?),
                )),
                LogFormat::CsvZstd => Box::new(Decoding::new(
                    "zstd",
                    zstd::stream::read::Decoder::new(File::open(path).map_err(io)?).map_err(io)?,
                )),
                _ => return crate::format::open_rows(path, format, delimiter),
            }
        };
        let mut buffered = BufReader::with_capacity(1 << 16, inner);
        let mut line_no = 0u64;
        let mut line = String::new();
        loop {
            line.clear();
            let n = buffered.read_line(&mut line).map_err(|e| {
                if let Some(message) = Decoding::<()>::message(&e) {
                    LogError::Format {
                        path: path.to_path_buf(),
                        message,
                    }
                } else if e.kind() == std::io::ErrorKind::InvalidData {
                    LogError::Header {
                        path: path.to_path_buf(),
                        line: line_no + 1,
                        message: "the header is not UTF-8 text".into(),
                    }
                } else {
                    io(e)
                }
            })?;
            if n == 0 {
                return Err(LogError::Empty {
                    path: path.to_path_buf(),
                });
            }
            line_no += 1;
            let t = line.trim_start_matches('\u{feff}').trim();
            if !t.is_empty() && !t.starts_with('#') {
                break;
            }
        }
        let header = Header::parse(&line, delimiter, line_no);
        // A column with an empty name (e.g. from a delimiter at the end of
        // every line) is allowed: it cannot be named, so it is never used.
        if header.names.iter().all(|n| n.is_empty()) {
            return Err(LogError::Header {
                path: path.to_path_buf(),
                line: line_no,
                message: "the header has no column names".into(),
            });
        }
        Ok(LogSource {
            path: path.to_path_buf(),
            header,
            delimiter,
            format,
            row_unit: RowUnit::Line,
            time_hint: None,
            body: Body::Text(Box::new(buffered)),
        })
    }
}

/// A decompressing reader whose failures (a truncated or damaged stream) are
/// told apart from failures to read the file: they are bad input.
struct Decoding<R> {
    what: &'static str,
    inner: R,
}

/// The message of a decompression failure.
#[derive(Debug)]
struct DecodeError(String);

impl std::fmt::Display for DecodeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for DecodeError {}

impl<R> Decoding<R> {
    fn new(what: &'static str, inner: R) -> Self {
        Decoding { what, inner }
    }

    /// The message, when `e` is a decompression failure.
    fn message(e: &std::io::Error) -> Option<String> {
        e.get_ref()
            .and_then(|i| i.downcast_ref::<DecodeError>())
            .map(|d| d.0.clone())
    }
}

impl<R: Read> Read for Decoding<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        self.inner.read(buf).map_err(|e| {
            if e.kind() == std::io::ErrorKind::Interrupted {
                return e;
            }
            let why = if e.kind() == std::io::ErrorKind::UnexpectedEof {
                "the file ends inside the stream (truncated)".to_string()
            } else {
                e.to_string()
            };
            std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                DecodeError(format!("not a readable {} stream: {why}", self.what)),
            )
        })
    }
}

/// Which columns to parse, and in what order to deliver their values.
#[derive(Debug, Clone)]
pub struct ReadPlan {
    delimiter: u8,
    fields: usize,
    /// The requested columns (header indices), in delivery order.
    pub(crate) columns: Vec<usize>,
    /// For each field of a row, its position in the delivered values.
    slot_of: Vec<Option<usize>>,
    /// Per delivered value: a field that does not parse is NaN, not a bad
    /// row (context columns such as the speed).
    lenient: Vec<bool>,
    width: usize,
    names: Vec<String>,
}

impl ReadPlan {
    /// Whether delivered value `k` is lenient (NaN where unreadable).
    pub(crate) fn is_lenient(&self, k: usize) -> bool {
        self.lenient[k]
    }

    /// The name of header column `c`.
    pub(crate) fn name(&self, c: usize) -> &str {
        &self.names[c]
    }
}

impl ReadPlan {
    /// Parse `columns` (header indices) of every row of `header`.
    pub fn new(header: &Header, delimiter: u8, columns: &[usize]) -> ReadPlan {
        Self::with_lenient(header, delimiter, columns, &[])
    }

    /// As [`ReadPlan::new`], but the columns in `lenient` (header indices,
    /// also in `columns`) give NaN where they do not parse instead of making
    /// the row bad.
    pub fn with_lenient(
        header: &Header,
        delimiter: u8,
        columns: &[usize],
        lenient: &[usize],
    ) -> ReadPlan {
        let mut slot_of = vec![None; header.len()];
        for (k, &c) in columns.iter().enumerate() {
            slot_of[c] = Some(k);
        }
        ReadPlan {
            delimiter,
            fields: header.len(),
            columns: columns.to_vec(),
            slot_of,
            lenient: columns.iter().map(|c| lenient.contains(c)).collect(),
            width: columns.len(),
            names: header.names.clone(),
        }
    }

    /// Values delivered per row.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Parses one line (without its `\n`) into `out`: one pass over the
    /// bytes, numbers parsed only for the requested fields.
    #[inline]
    fn parse_line(&self, line: &[u8], out: &mut [f64]) -> Parsed {
        let line = line.strip_suffix(b"\r").unwrap_or(line);
        if line.first().is_none_or(u8::is_ascii_whitespace)
            && line.iter().all(u8::is_ascii_whitespace)
        {
            return Parsed::Blank;
        }
        let n = line.len();
        let mut field = 0usize;
        let mut start = 0usize;
        let mut problem: Option<(usize, usize, usize, bool)> = None;
        loop {
            let wanted = self.slot_of.get(field).copied().flatten();
            // A plain decimal is parsed in the same pass that finds the end
            // of its field; anything else takes the general path.
            let quick = wanted
                .and_then(|_| parse_simple_decimal_prefix(line, start))
                .filter(|&(_, e)| e == n || line[e] == self.delimiter);
            let end = match quick {
                Some((_, e)) => e,
                None => {
                    let mut end = start;
                    while end < n && line[end] != self.delimiter {
                        end += 1;
                    }
                    end
                }
            };
            if let Some(k) = wanted {
                match quick
                    .map(|(v, _)| v)
                    .ok_or(())
                    .or_else(|_| parse_number(&line[start..end]))
                {
                    Ok(v) => out[k] = v,
                    Err(_) if self.lenient[k] => out[k] = f64::NAN,
                    Err(nan) => {
                        problem.get_or_insert((field, start, end, nan));
                    }
                }
            }
            field += 1;
            if end >= n {
                break;
            }
            start = end + 1;
        }
        if field != self.fields {
            return Parsed::Bad(RowProblem::FieldCount {
                expected: self.fields,
                found: field,
            });
        }
        match problem {
            None => Parsed::Ok,
            Some((i, start, end, nan)) => {
                let text = String::from_utf8_lossy(&line[start..end])
                    .trim()
                    .to_string();
                let (column, name) = (i + 1, self.names[i].clone());
                Parsed::Bad(if nan {
                    RowProblem::NonFinite { column, name, text }
                } else {
                    RowProblem::NotANumber { column, name, text }
                })
            }
        }
    }
}

/// Parses a decimal number, allowing surrounding blanks and quotes.
/// `Err(true)`: a non-finite number; `Err(false)`: not a number.
///
/// Plain decimals of up to 19 significant digits (what acquisition systems
/// write) take Clinger's exact fast path: the digits as an integer `m`, then
/// one correctly rounded operation `m * 10^e` or `m / 10^-e`, exact when
/// `m < 2^53` and `|e| <= 22`. Everything else goes to `fast_float2`
/// (Eisel-Lemire, correctly rounded).
#[inline(always)]
pub fn parse_number(field: &[u8]) -> Result<f64, bool> {
    let mut f = field.trim_ascii();
    if f.len() >= 2 && f[0] == b'"' && f[f.len() - 1] == b'"' {
        f = f[1..f.len() - 1].trim_ascii();
    }
    if let Some(v) = parse_simple_decimal(f) {
        return Ok(v);
    }
    match fast_float2::parse::<f64, _>(f) {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(true),
        Err(_) => Err(false),
    }
}

/// Powers of ten exactly representable in `f64`.
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// `[-+]digits[.digits][(e|E)[-+]digits]`, when Clinger's fast path is
/// exact; `None` sends the text to the general parser.
#[inline(always)]
fn parse_simple_decimal(f: &[u8]) -> Option<f64> {
    parse_simple_decimal_prefix(f, 0).and_then(|(v, end)| (end == f.len()).then_some(v))
}

/// Parses a plain decimal starting at `f[i]`; returns its value and the
/// index just past it, or `None` when the text there is not a plain decimal
/// that Clinger's fast path gives exactly.
#[inline(always)]
fn parse_simple_decimal_prefix(f: &[u8], mut i: usize) -> Option<(f64, usize)> {
    let neg = match *f.get(i)? {
        b'-' => {
            i += 1;
            true
        }
        b'+' => {
            i += 1;
            false
        }
        _ => false,
    };
    let mut mantissa = 0u64;
    let int_start = i;
    while i < f.len() && f[i].is_ascii_digit() {
        mantissa = mantissa
            .wrapping_mul(10)
            .wrapping_add(u64::from(f[i] - b'0'));
        i += 1;
    }
    let int_digits = i - int_start;
    let mut frac_digits = 0usize;
    if i < f.len() && f[i] == b'.' {
        i += 1;
        let frac_start = i;
        while i < f.len() && f[i].is_ascii_digit() {
            mantissa = mantissa
                .wrapping_mul(10)
                .wrapping_add(u64::from(f[i] - b'0'));
            i += 1;
        }
        frac_digits = i - frac_start;
    }
    // At most 19 digits cannot overflow u64; longer ones (rare) go the
    // general way.
    if int_digits + frac_digits == 0 || int_digits + frac_digits > 19 {
        return None;
    }
    let mut exp10 = -(frac_digits as i32);
    if i < f.len() && (f[i] == b'e' || f[i] == b'E') {
        i += 1;
        let eneg = match *f.get(i)? {
            b'-' => {
                i += 1;
                true
            }
            b'+' => {
                i += 1;
                false
            }
            _ => false,
        };
        let start = i;
        let mut e = 0i32;
        while i < f.len() && f[i].is_ascii_digit() && i - start < 4 {
            e = e * 10 + i32::from(f[i] - b'0');
            i += 1;
        }
        if i == start || f.get(i).is_some_and(u8::is_ascii_digit) {
            return None;
        }
        exp10 += if eneg { -e } else { e };
    }
    if mantissa >= 1 << 53 {
        return None;
    }
    let m = mantissa as f64;
    let v = if exp10 >= 0 {
        *POW10.get(exp10 as usize)? * m
    } else {
        m / *POW10.get((-exp10) as usize)?
    };
    Some((if neg { -v } else { v }, i))
}

/// What `parse_line` found.
enum Parsed {
    Ok,
    Blank,
    Bad(RowProblem),
}

/// A row's status in a block: small, so a block of rows stays compact; the
/// rare problems are kept aside.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Status {
    Ok,
    Blank,
    /// Index into the block's `problems`.
    Bad(u32),
}

/// One data row as delivered to the caller.
#[derive(Debug)]
pub struct Row<'a> {
    /// 1-based line number in the file.
    pub line: u64,
    /// 0-based index among the data rows (bad rows included).
    pub index: u64,
    /// The requested values, or what is wrong with the row.
    pub values: Result<&'a [f64], &'a RowProblem>,
}

/// Whether to go on reading.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    /// Read the next row.
    Continue,
    /// Stop reading; the rows after this one are not read.
    Stop,
}

/// Counts of a finished read.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ReadStats {
    /// Data rows delivered.
    pub rows: u64,
    /// Bytes read after the header.
    pub bytes: u64,
    /// Whether the reading stopped at the end of the file (not by `Flow::Stop`).
    pub reached_end: bool,
}

struct Block {
    index: u64,
    raw: Vec<u8>,
    values: Vec<f64>,
    status: Vec<Status>,
    problems: Vec<RowProblem>,
}

/// Reads every data row of `source` in order and hands it to `row`, using
/// `threads` parsing threads (0: one per core). Stops early when `row`
/// returns [`Flow::Stop`] or an error (which is returned).
pub fn for_each_row<F>(
    source: LogSource,
    plan: &ReadPlan,
    threads: usize,
    mut row: F,
) -> Result<ReadStats, LogError>
where
    F: FnMut(Row<'_>) -> Result<Flow, LogError>,
{
    let threads = touchdown_severity::resolve_threads(threads).map_err(SettingError::Threads)?;
    let LogSource {
        path, header, body, ..
    } = source;
    let mut rest = match body {
        Body::Text(rest) => rest,
        Body::Rows(rows) => return crate::format::for_each_row_of(&path, rows, plan, row),
    };
    let in_flight = 2 * threads + 2;
    let (free_tx, free_rx) = bounded::<Block>(in_flight);
    for _ in 0..in_flight {
        let _ = free_tx.send(Block {
            index: 0,
            raw: Vec::with_capacity(BLOCK_BYTES + (1 << 16)),
            values: Vec::new(),
            status: Vec::new(),
            problems: Vec::new(),
        });
    }
    let (work_tx, work_rx) = bounded::<Block>(in_flight);
    let (done_tx, done_rx) = bounded::<Block>(in_flight);
    let stop = AtomicBool::new(false);
    let read_error: Mutex<Option<std::io::Error>> = Mutex::new(None);
    let mut stats = ReadStats::default();

    let result = std::thread::scope(|scope| {
        let (stop, read_error) = (&stop, &read_error);
        scope.spawn(move || {
            if let Err(e) = read_blocks(&mut rest, free_rx, work_tx, stop) {
                if let Ok(mut slot) = read_error.lock() {
                    *slot = Some(e);
                }
            }
        });
        for _ in 0..threads {
            let (work_rx, done_tx) = (work_rx.clone(), done_tx.clone());
            scope.spawn(move || parse_blocks(plan, work_rx, done_tx));
        }
        drop(work_rx);
        drop(done_tx);
        deliver(
            &done_rx,
            free_tx,
            plan.width(),
            header.line,
            &mut stats,
            &mut row,
            stop,
        )
    });
    stats.reached_end = matches!(result, Ok(true));
    result?;
    if let Some(e) = read_error.lock().ok().and_then(|mut s| s.take()) {
        return Err(match Decoding::<()>::message(&e) {
            Some(message) => LogError::Format { path, message },
            None => LogError::Io { path, error: e },
        });
    }
    Ok(stats)
}

/// The reader thread: fills free blocks with whole lines.
fn read_blocks(
    input: &mut dyn Read,
    free: Receiver<Block>,
    work: Sender<Block>,
    stop: &AtomicBool,
) -> std::io::Result<()> {
    let mut carry: Vec<u8> = Vec::new();
    let mut index = 0u64;
    let mut eof = false;
    while !eof && !stop.load(Ordering::Relaxed) {
        let Ok(mut block) = free.recv() else {
            return Ok(());
        };
        block.raw.clear();
        block.raw.append(&mut carry);
        // Read until the block holds BLOCK_BYTES and at least one newline.
        // Only the bytes just read are searched (a line of 50 MB must not be
        // searched again after every read: that was quadratic), and a long
        // line grows the block geometrically.
        let mut has_newline = memchr::memchr(b'\n', &block.raw).is_some();
        loop {
            let len = block.raw.len();
            if len >= BLOCK_BYTES && has_newline {
                break;
            }
            let grow = (1 << 16).max(BLOCK_BYTES.saturating_sub(len)).max(len / 2);
            block.raw.resize(len + grow, 0);
            let n = loop {
                match input.read(&mut block.raw[len..]) {
                    Ok(n) => break n,
                    Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                    Err(e) => return Err(e),
                }
            };
            block.raw.truncate(len + n);
            if n == 0 {
                eof = true;
                break;
            }
            has_newline |= memchr::memchr(b'\n', &block.raw[len..]).is_some();
        }
        if !eof {
            if let Some(pos) = memchr::memrchr(b'\n', &block.raw) {
                carry.extend_from_slice(&block.raw[pos + 1..]);
                block.raw.truncate(pos + 1);
            }
        }
        if block.raw.is_empty() {
            break;
        }
        block.index = index;
        index += 1;
        if work.send(block).is_err() {
            return Ok(());
        }
    }
    Ok(())
}

/// A worker thread: parses blocks.
fn parse_blocks(plan: &ReadPlan, work: Receiver<Block>, done: Sender<Block>) {
    let w = plan.width();
    for mut block in work {
        block.status.clear();
        block.problems.clear();
        let raw = std::mem::take(&mut block.raw);
        let body = raw.strip_suffix(b"\n").unwrap_or(&raw);
        let mut start = 0;
        let ends = memchr::memchr_iter(b'\n', body).chain(std::iter::once(body.len()));
        for (row, end) in ends.enumerate() {
            if block.values.len() < (row + 1) * w {
                // Grows to the largest block seen, then is reused.
                block.values.resize(2 * (row + 1) * w, 0.0);
            }
            let out = &mut block.values[row * w..(row + 1) * w];
            let status = match plan.parse_line(&body[start..end], out) {
                Parsed::Ok => Status::Ok,
                Parsed::Blank => Status::Blank,
                Parsed::Bad(p) => {
                    block.problems.push(p);
                    Status::Bad(block.problems.len() as u32 - 1)
                }
            };
            block.status.push(status);
            start = end + 1;
        }
        block.raw = raw;
        if done.send(block).is_err() {
            return;
        }
    }
}

/// The caller's side: blocks back in order, rows to the callback, blocks back
/// to the reader. `Ok(true)` when the end of the file was reached.
fn deliver<F>(
    done: &Receiver<Block>,
    free: Sender<Block>,
    width: usize,
    header_line: u64,
    stats: &mut ReadStats,
    row: &mut F,
    stop: &AtomicBool,
) -> Result<bool, LogError>
where
    F: FnMut(Row<'_>) -> Result<Flow, LogError>,
{
    let mut pending: BTreeMap<u64, Block> = BTreeMap::new();
    let mut next = 0u64;
    let mut line = header_line;
    let mut index = 0u64;
    // Blank lines are held back: between data rows they are bad rows, at
    // the end of the file they are nothing.
    let mut blanks: Vec<u64> = Vec::new();
    let blank = RowProblem::Blank;
    let halt = |stop: &AtomicBool| stop.store(true, Ordering::Relaxed);
    for block in done.iter() {
        pending.insert(block.index, block);
        while let Some(block) = pending.remove(&next) {
            next += 1;
            stats.bytes += block.raw.len() as u64;
            for (k, status) in block.status.iter().enumerate() {
                line += 1;
                if *status == Status::Blank {
                    blanks.push(line);
                    continue;
                }
                for &bl in &blanks {
                    let flow = row(Row {
                        line: bl,
                        index,
                        values: Err(&blank),
                    });
                    index += 1;
                    match flow {
                        Ok(Flow::Continue) => {}
                        other => {
                            halt(stop);
                            return other.map(|_| false);
                        }
                    }
                }
                blanks.clear();
                let values = match status {
                    Status::Ok => Ok(&block.values[k * width..(k + 1) * width]),
                    Status::Bad(p) => Err(&block.problems[*p as usize]),
                    Status::Blank => unreachable!("handled above"),
                };
                let flow = row(Row {
                    line,
                    index,
                    values,
                });
                index += 1;
                stats.rows = index;
                match flow {
                    Ok(Flow::Continue) => {}
                    other => {
                        halt(stop);
                        return other.map(|_| false);
                    }
                }
            }
            // The reader may have finished already; then the block is dropped.
            let _ = free.send(block);
        }
    }
    Ok(true)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    fn source(text: &str) -> (tempfile::TempDir, LogSource) {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("log.csv");
        std::fs::File::create(&p)
            .unwrap()
            .write_all(text.as_bytes())
            .unwrap();
        let s = LogSource::open(&p, b',').unwrap();
        (dir, s)
    }

    fn collect(text: &str, cols: &[usize]) -> Vec<(u64, u64, Result<Vec<f64>, RowProblem>)> {
        let (_d, src) = source(text);
        let plan = ReadPlan::new(&src.header, b',', cols);
        let mut out = vec![];
        for_each_row(src, &plan, 2, |r| {
            out.push((
                r.line,
                r.index,
                r.values.map(|v| v.to_vec()).map_err(|p| p.clone()),
            ));
            Ok(Flow::Continue)
        })
        .unwrap();
        out
    }

    #[test]
    fn rows_values_and_problems() {
        let text = "# rig 7\n\nt,a,b\r\n0,1.5,\"2\"\n1, 2e-3 ,x\n\n2,nan,3\n3,1\n4,5,6\n\n\n";
        let rows = collect(text, &[2, 1]);
        assert_eq!(rows.len(), 6);
        assert_eq!(rows[0], (4, 0, Ok(vec![2.0, 1.5])));
        assert!(
            matches!(&rows[1].2, Err(RowProblem::NotANumber { column: 3, name, text }) if name == "b" && text == "x")
        );
        assert_eq!(rows[2], (6, 2, Err(RowProblem::Blank)));
        assert!(matches!(
            &rows[3].2,
            Err(RowProblem::NonFinite { column: 2, .. })
        ));
        assert_eq!(
            rows[4].2,
            Err(RowProblem::FieldCount {
                expected: 3,
                found: 2
            })
        );
        assert_eq!(rows[5], (9, 5, Ok(vec![6.0, 5.0])));
    }

    #[test]
    fn long_logs_cross_blocks_in_order() {
        let mut text = String::from("t,x\n");
        let n = 300_000u64; // about 5 MB: several blocks
        for i in 0..n {
            text.push_str(&format!("{i},{}.25\n", i * 3));
        }
        text.push_str(&format!("{n},0")); // no final newline
        let (_d, src) = source(&text);
        let plan = ReadPlan::new(&src.header, b',', &[0, 1]);
        let mut expect = 0u64;
        let stats = for_each_row(src, &plan, 2, |r| {
            let v = r.values.unwrap();
            assert_eq!(r.index, expect);
            assert_eq!(r.line, expect + 2);
            assert_eq!(v[0], expect as f64);
            if expect < n {
                assert_eq!(v[1], (expect * 3) as f64 + 0.25);
            }
            expect += 1;
            Ok(Flow::Continue)
        })
        .unwrap();
        assert_eq!(expect, n + 1);
        assert!(stats.reached_end);
    }

    #[test]
    fn stops_early() {
        let mut text = String::from("t\n");
        for i in 0..500_000 {
            text.push_str(&format!("{i}\n"));
        }
        let (_d, src) = source(&text);
        let plan = ReadPlan::new(&src.header, b',', &[0]);
        let mut seen = 0;
        let stats = for_each_row(src, &plan, 2, |_| {
            seen += 1;
            Ok(if seen == 10 {
                Flow::Stop
            } else {
                Flow::Continue
            })
        })
        .unwrap();
        assert_eq!(seen, 10);
        assert!(!stats.reached_end);
    }

    #[test]
    fn fields_with_trailing_junk_or_blanks() {
        let h = Header::parse("a,b,c", b',', 1);
        let plan = ReadPlan::new(&h, b',', &[0, 1, 2]);
        let mut out = [0.0; 3];
        assert!(matches!(
            plan.parse_line(b" 5 ,\"6.5\",-7e1", &mut out),
            Parsed::Ok
        ));
        assert_eq!(out, [5.0, 6.5, -70.0]);
        for (line, col) in [
            (&b"1.5abc,2,3"[..], 1),
            (b"1,2e,3", 2),
            (b"1,2,3.4.5", 3),
            (b"1,--2,3", 2),
        ] {
            match plan.parse_line(line, &mut out) {
                Parsed::Bad(RowProblem::NotANumber { column, .. }) => assert_eq!(column, col),
                _ => panic!("{}", String::from_utf8_lossy(line)),
            }
        }
        assert!(matches!(
            plan.parse_line(b"1,2,1e999", &mut out),
            Parsed::Bad(RowProblem::NonFinite { column: 3, .. })
        ));
        assert!(matches!(
            plan.parse_line(b"1,x,3,4", &mut out),
            Parsed::Bad(RowProblem::FieldCount { found: 4, .. })
        ));
    }

    #[test]
    fn numbers_parse_exactly() {
        let cases = [
            "0",
            "-0",
            "1",
            "+2.5",
            "-12.3456",
            "0.0001",
            "1.2345e-05",
            "7E3",
            "123456789012345678",
            "1234567890123456789",
            "0.1",
            "0.30000000000000004",
            "9007199254740993",
            "1e22",
            "1e23",
            "1e-300",
            "2.2250738585072014e-308",
            "123.456e-7",
            " 5 ",
            "\"3.25\"",
            ".5",
            "5.",
            "-.5e1",
            "0.000000000000000000000000000001234",
            "00012.5000",
        ];
        for c in cases {
            let want: f64 = c.trim().trim_matches('"').parse().unwrap();
            assert_eq!(parse_number(c.as_bytes()), Ok(want), "{c}");
        }
        for bad in [
            "", "-", ".", "e5", "1e", "1.2.3", "abc", "1,5", "0x10", "1e+", "+", "-.", "1 2",
        ] {
            assert_eq!(parse_number(bad.as_bytes()), Err(false), "{bad:?}");
        }
        for nf in ["nan", "NaN", "inf", "-Infinity", "1e400"] {
            assert_eq!(parse_number(nf.as_bytes()), Err(true), "{nf:?}");
        }
    }

    proptest::proptest! {
        #[test]
        fn any_float_round_trips(
            v in proptest::num::f64::NORMAL | proptest::num::f64::SUBNORMAL | proptest::num::f64::ZERO,
            digits in 0usize..12,
        ) {
            for text in [format!("{v}"), format!("{v:e}"), format!("{v:.digits$}"), format!("{v:.digits$e}")] {
                let want: f64 = text.parse().unwrap();
                proptest::prop_assert_eq!(parse_number(text.as_bytes()), Ok(want), "{}", text);
            }
        }
    }

    #[test]
    fn empty_and_header_only() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("e.csv");
        std::fs::write(&p, "").unwrap();
        assert!(matches!(
            LogSource::open(&p, b','),
            Err(LogError::Empty { .. })
        ));
        std::fs::write(&p, "\n# only a comment\n").unwrap();
        assert!(matches!(
            LogSource::open(&p, b','),
            Err(LogError::Empty { .. })
        ));
        assert!(matches!(
            LogSource::open(&dir.path().join("missing.csv"), b','),
            Err(LogError::Io { .. })
        ));
    }
}
