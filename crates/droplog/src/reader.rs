//! Streaming, parallel reading of a drop log in bounded memory.
//!
//! One thread reads the file in blocks of whole lines; worker threads (one
//! per core) parse blocks into numbers; the caller's thread gets the rows
//! back in file order. A fixed set of block buffers circulates between them
//! (reader -> worker -> caller -> reader), so memory stays at a few MiB
//! however long the log, and nothing is allocated per row.

use crate::columns::Header;
use crate::error::{LogError, RowProblem};
use crossbeam_channel::{bounded, Receiver, Sender};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;

/// Bytes of log per block.
const BLOCK_BYTES: usize = 1 << 20;

/// An opened log: its header, and the rest of the stream after it.
pub struct LogSource {
    pub path: PathBuf,
    pub header: Header,
    pub delimiter: u8,
    rest: Box<dyn Read + Send>,
}

impl LogSource {
    /// Opens `path` (`-` for standard input) and reads its header: the first
    /// line that is neither blank nor a `#` comment.
    pub fn open(path: &Path, delimiter: u8) -> Result<LogSource, LogError> {
        let io = |source| LogError::Io {
            path: path.to_path_buf(),
            source,
        };
        let inner: Box<dyn Read + Send> = if path == Path::new("-") {
            Box::new(std::io::stdin())
        } else {
            Box::new(File::open(path).map_err(io)?)
        };
        let mut buffered = BufReader::with_capacity(1 << 16, inner);
        let mut line_no = 0u64;
        let mut line = String::new();
        loop {
            line.clear();
            let n = buffered.read_line(&mut line).map_err(|e| {
                if e.kind() == std::io::ErrorKind::InvalidData {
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
        if let Some(i) = header.names.iter().position(|n| n.is_empty()) {
            return Err(LogError::Header {
                path: path.to_path_buf(),
                line: line_no,
                message: format!("column {} has an empty name", i + 1),
            });
        }
        Ok(LogSource {
            path: path.to_path_buf(),
            header,
            delimiter,
            rest: Box::new(buffered),
        })
    }
}

/// Which columns to parse, and in what order to deliver their values.
#[derive(Debug, Clone)]
pub struct ReadPlan {
    delimiter: u8,
    fields: usize,
    /// For each field of a row, its position in the delivered values.
    slot_of: Vec<Option<usize>>,
    width: usize,
    names: Vec<String>,
}

impl ReadPlan {
    /// Parse `columns` (header indices) of every row of `header`.
    pub fn new(header: &Header, delimiter: u8, columns: &[usize]) -> ReadPlan {
        let mut slot_of = vec![None; header.len()];
        for (k, &c) in columns.iter().enumerate() {
            slot_of[c] = Some(k);
        }
        ReadPlan {
            delimiter,
            fields: header.len(),
            slot_of,
            width: columns.len(),
            names: header.names.clone(),
        }
    }

    /// Values delivered per row.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Parses one line (without its `\n`) into `out`.
    fn parse_line(&self, line: &[u8], out: &mut [f64]) -> Status {
        let line = line.strip_suffix(b"\r").unwrap_or(line);
        if line.iter().all(u8::is_ascii_whitespace) {
            return Status::Blank;
        }
        let found = memchr::memchr_iter(self.delimiter, line).count() + 1;
        if found != self.fields {
            return Status::Bad(RowProblem::FieldCount {
                expected: self.fields,
                found,
            });
        }
        let mut start = 0;
        for (i, slot) in self.slot_of.iter().enumerate() {
            let end = if i + 1 == self.fields {
                line.len()
            } else {
                start + memchr::memchr(self.delimiter, &line[start..]).unwrap_or(line.len() - start)
            };
            if let Some(k) = *slot {
                match parse_number(&line[start..end]) {
                    Ok(v) => out[k] = v,
                    Err(nan) => {
                        let text = String::from_utf8_lossy(&line[start..end])
                            .trim()
                            .to_string();
                        let (column, name) = (i + 1, self.names[i].clone());
                        return Status::Bad(if nan {
                            RowProblem::NonFinite { column, name, text }
                        } else {
                            RowProblem::NotANumber { column, name, text }
                        });
                    }
                }
            }
            start = end + 1;
        }
        Status::Ok
    }
}

/// Parses a decimal number, allowing surrounding blanks and quotes.
/// `Err(true)`: a non-finite number; `Err(false)`: not a number.
#[inline]
fn parse_number(field: &[u8]) -> Result<f64, bool> {
    let mut f = field.trim_ascii();
    if f.len() >= 2 && f[0] == b'"' && f[f.len() - 1] == b'"' {
        f = f[1..f.len() - 1].trim_ascii();
    }
    match fast_float2::parse::<f64, _>(f) {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(true),
        Err(_) => Err(false),
    }
}

#[derive(Debug, Clone, PartialEq)]
enum Status {
    Ok,
    Blank,
    Bad(RowProblem),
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
    Continue,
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
    let threads = if threads == 0 {
        std::thread::available_parallelism().map_or(2, |n| n.get())
    } else {
        threads
    };
    let LogSource {
        path,
        header,
        mut rest,
        ..
    } = source;
    let in_flight = 2 * threads + 2;
    let (free_tx, free_rx) = bounded::<Block>(in_flight);
    for _ in 0..in_flight {
        let _ = free_tx.send(Block {
            index: 0,
            raw: Vec::with_capacity(BLOCK_BYTES + (1 << 16)),
            values: Vec::new(),
            status: Vec::new(),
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
        return Err(LogError::Io { path, source: e });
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
        loop {
            let len = block.raw.len();
            if len >= BLOCK_BYTES && memchr::memrchr(b'\n', &block.raw).is_some() {
                break;
            }
            block
                .raw
                .resize(len + (1 << 16).max(BLOCK_BYTES.saturating_sub(len)), 0);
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
        block.values.clear();
        block.status.clear();
        let raw = std::mem::take(&mut block.raw);
        let body = raw.strip_suffix(b"\n").unwrap_or(&raw);
        for line in body.split(|&b| b == b'\n') {
            let at = block.values.len();
            block.values.resize(at + w, 0.0);
            let status = plan.parse_line(line, &mut block.values[at..]);
            block.status.push(status);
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
                    Status::Bad(p) => Err(p),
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
