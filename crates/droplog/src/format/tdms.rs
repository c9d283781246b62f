//! NI TDMS logs (the format of NI's "TDMS File Format Internal Structure"):
//! a sequence of segments, each a 28-byte lead-in (`TDSm`, table-of-contents
//! flags, version, the segment's length and where its raw data starts),
//! optional metadata (objects `/'group'/'channel'` with their raw-data index
//! and properties), and raw data in chunks, contiguous (each channel's
//! values in turn) or interleaved (one value of every channel in turn).
//!
//! Opening scans the lead-ins and metadata only, seeking over the raw data,
//! and records where each channel's values lie; reading then fetches the
//! requested channels block by block with positional reads. Channels are
//! named `group/channel`. A channel with `wf_increment` (and
//! `wf_start_offset`) properties is a waveform: unless a channel is called
//! `t`, the log gets a column `t` with its times.
//!
//! Read: the integer and floating-point types (I8..U64, SGL, DBL, and their
//! "with unit" variants), little- and big-endian. Not read: DAQmx raw data
//! (scaled by the DAQmx driver; save the scaled data instead), strings,
//! timestamps and complex channels (they are left out of the columns).

use super::{Endian, Numeric, Opened, RowBlock, RowSource, BLOCK_ROWS};
use crate::error::{LogError, RowUnit};
use std::collections::HashMap;
use std::fs::File;
use std::os::unix::fs::FileExt;
use std::path::{Path, PathBuf};
use touchdown_severity::quote;

const LEAD_IN: u64 = 28;
const TOC_META_DATA: u32 = 1 << 1;
const TOC_NEW_OBJ_LIST: u32 = 1 << 2;
const TOC_RAW_DATA: u32 = 1 << 3;
const TOC_INTERLEAVED: u32 = 1 << 5;
const TOC_BIG_ENDIAN: u32 = 1 << 6;
const TOC_DAQMX_RAW_DATA: u32 = 1 << 7;

/// A channel's raw-data type as TDMS numbers it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum DataType {
    Numeric(Numeric),
    /// Any other type: its code and fixed size (0: variable, e.g. strings).
    Other(u32, u64),
}

impl DataType {
    fn of(code: u32) -> DataType {
        let n = match code {
            1 => Numeric::I8,
            2 => Numeric::I16,
            3 => Numeric::I32,
            4 => Numeric::I64,
            5 => Numeric::U8,
            6 => Numeric::U16,
            7 => Numeric::U32,
            8 => Numeric::U64,
            9 | 0x19 => Numeric::F32,
            10 | 0x1A => Numeric::F64,
            0x21 => return DataType::Other(code, 1),
            0x44 => return DataType::Other(code, 16),
            11 => return DataType::Other(code, 16),
            0x08000c => return DataType::Other(code, 8),
            0x10000d => return DataType::Other(code, 16),
            _ => return DataType::Other(code, 0),
        };
        DataType::Numeric(n)
    }

    fn size(self) -> u64 {
        match self {
            DataType::Numeric(n) => n.size() as u64,
            DataType::Other(_, s) => s,
        }
    }
}

/// A raw-data index: what a channel contributes to each chunk of a segment.
#[derive(Debug, Clone, Copy, PartialEq)]
struct RawIndex {
    data_type: DataType,
    values: u64,
    /// Bytes per chunk (strings: given in the index).
    bytes: u64,
}

/// Where a run of a channel's values lies in the file.
#[derive(Debug, Clone, Copy)]
struct Extent {
    offset: u64,
    count: u64,
    /// Bytes from one value to the next.
    stride: u64,
    endian: Endian,
}

#[derive(Debug, Default)]
struct Channel {
    name: String,
    data_type: Option<DataType>,
    extents: Vec<Extent>,
    values: u64,
    /// The last raw-data index (a segment may say "as before").
    last_index: Option<RawIndex>,
    wf_increment: Option<f64>,
    wf_start_offset: Option<f64>,
}

/// Reads the file at positions, naming the file in errors.
struct At<'a> {
    path: &'a Path,
    file: &'a File,
    len: u64,
}

impl At<'_> {
    fn bytes(&self, offset: u64, buf: &mut [u8], what: &str) -> Result<(), LogError> {
        if offset
            .checked_add(buf.len() as u64)
            .is_none_or(|end| end > self.len)
        {
            return Err(truncated(self.path, offset, what));
        }
        self.file
            .read_exact_at(buf, offset)
            .map_err(|error| LogError::Io {
                path: self.path.to_path_buf(),
                error,
            })
    }
}

fn truncated(path: &Path, offset: u64, what: &str) -> LogError {
    LogError::Format {
        path: path.to_path_buf(),
        message: format!("the file ends inside {what} (byte {offset}): truncated"),
    }
}

fn bad(path: &Path, offset: u64, message: String) -> LogError {
    LogError::Format {
        path: path.to_path_buf(),
        message: format!("byte {offset}: {message}"),
    }
}

/// A cursor over a segment's metadata (held in memory: metadata is small).
struct Meta<'a> {
    path: &'a Path,
    bytes: &'a [u8],
    at: usize,
    /// File offset of `bytes[0]`.
    base: u64,
    endian: Endian,
}

impl Meta<'_> {
    fn offset(&self) -> u64 {
        self.base + self.at as u64
    }

    fn take(&mut self, n: usize) -> Result<&[u8], LogError> {
        let end = self
            .at
            .checked_add(n)
            .filter(|&e| e <= self.bytes.len())
            .ok_or_else(|| truncated(self.path, self.offset(), "the segment's metadata"))?;
        let s = &self.bytes[self.at..end];
        self.at = end;
        Ok(s)
    }

    fn u32(&mut self) -> Result<u32, LogError> {
        let e = self.endian;
        Ok(Numeric::U32.get(self.take(4)?, e) as u32)
    }

    fn u64(&mut self) -> Result<u64, LogError> {
        let b = self.take(8)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(match self.endian {
            Endian::Little => u64::from_le_bytes(a),
            Endian::Big => u64::from_be_bytes(a),
        })
    }

    fn string(&mut self) -> Result<String, LogError> {
        let at = self.offset();
        let n = self.u32()? as usize;
        let b = self.take(n)?;
        String::from_utf8(b.to_vec())
            .map_err(|_| bad(self.path, at, "a name that is not UTF-8".into()))
    }

    /// A property value: numbers as f64, anything else skipped (`None`).
    fn value(&mut self, code: u32) -> Result<Option<f64>, LogError> {
        if code == 0x20 {
            self.string()?;
            return Ok(None);
        }
        let t = DataType::of(code);
        match t {
            DataType::Numeric(n) => {
                let e = self.endian;
                Ok(Some(n.get(self.take(n.size())?, e)))
            }
            DataType::Other(_, size) if size > 0 => {
                self.take(size as usize)?;
                Ok(None)
            }
            DataType::Other(..) => Err(bad(
                self.path,
                self.offset(),
                format!("a property of unknown type {code:#x}"),
            )),
        }
    }
}

/// `/'group'/'channel'` as `group/channel` (`''` is a quote); `None` for
/// the root and groups.
fn channel_name(object: &str) -> Option<String> {
    let mut parts = vec![];
    let mut rest = object;
    while let Some(r) = rest.strip_prefix("/'") {
        let mut name = String::new();
        let mut chars = r.char_indices().peekable();
        let mut end = None;
        while let Some((i, c)) = chars.next() {
            if c == '\'' {
                if chars.peek().is_some_and(|&(_, d)| d == '\'') {
                    chars.next();
                    name.push('\'');
                } else {
                    end = Some(i + 1);
                    break;
                }
            } else {
                name.push(c);
            }
        }
        parts.push(name);
        rest = &r[end?..];
    }
    (parts.len() == 2 && rest.is_empty()).then(|| parts.join("/"))
}

/// Everything opening found.
struct Layout {
    channels: Vec<Channel>,
}

fn scan(path: &Path, file: &File) -> Result<Layout, LogError> {
    let len = file
        .metadata()
        .map_err(|error| LogError::Io {
            path: path.to_path_buf(),
            error,
        })?
        .len();
    let at = At { path, file, len };
    let mut channels: Vec<Channel> = vec![];
    let mut by_object: HashMap<String, usize> = HashMap::new();
    // Objects with raw data in the current segment, in order.
    let mut active: Vec<usize> = vec![];
    let mut offset = 0u64;
    let mut segment = 0u64;
    while offset < len {
        let mut lead = [0u8; LEAD_IN as usize];
        at.bytes(
            offset,
            &mut lead,
            &format!("the lead-in of segment {segment}"),
        )?;
        if &lead[..4] != b"TDSm" {
            return Err(bad(
                path,
                offset,
                if segment == 0 {
                    "not a TDMS file (no `TDSm` lead-in)".into()
                } else {
                    format!("segment {segment} does not start with `TDSm`: damaged file")
                },
            ));
        }
        let le = |i: usize| Numeric::U32.get(&lead[i..], Endian::Little) as u32;
        let le64 = |i: usize| {
            let mut a = [0u8; 8];
            a.copy_from_slice(&lead[i..i + 8]);
            u64::from_le_bytes(a)
        };
        let toc = le(4);
        let next = le64(12);
        let raw_offset = le64(20);
        let endian = if toc & TOC_BIG_ENDIAN != 0 {
            Endian::Big
        } else {
            Endian::Little
        };
        let data_start = offset + LEAD_IN;
        // A segment whose length was never written (the writer stopped)
        // runs to the end of the file.
        let seg_end = if next == u64::MAX {
            len
        } else {
            data_start
                .checked_add(next)
                .filter(|&e| e <= len)
                .ok_or_else(|| LogError::Format {
                    path: path.to_path_buf(),
                    message: format!(
                        "segment {segment} (at byte {offset}) is {} bytes long by its lead-in, but the file ends {} bytes short of its end: truncated",
                        LEAD_IN.saturating_add(next),
                        data_start.saturating_add(next).saturating_sub(len)
                    ),
                })?
        };
        if raw_offset > seg_end - data_start {
            return Err(bad(
                path,
                offset,
                format!("segment {segment}: raw data offset {raw_offset} is beyond the segment"),
            ));
        }
        if toc & TOC_DAQMX_RAW_DATA != 0 {
            return Err(bad(
                path,
                offset,
                format!("segment {segment} holds DAQmx raw data, which needs the DAQmx scaling to read; save the scaled data (or convert the file in NI software)"),
            ));
        }
        if toc & TOC_NEW_OBJ_LIST != 0 {
            active.clear();
        }
        if toc & TOC_META_DATA != 0 {
            let mut buf = vec![0u8; raw_offset as usize];
            at.bytes(
                data_start,
                &mut buf,
                &format!("the metadata of segment {segment}"),
            )?;
            let mut m = Meta {
                path,
                bytes: &buf,
                at: 0,
                base: data_start,
                endian,
            };
            let objects = m.u32()?;
            for _ in 0..objects {
                let obj_at = m.offset();
                let object = m.string()?;
                let k = *by_object.entry(object.clone()).or_insert_with(|| {
                    channels.push(Channel {
                        name: channel_name(&object).unwrap_or_default(),
                        ..Channel::default()
                    });
                    channels.len() - 1
                });
                let index = m.u32()?;
                match index {
                    0xFFFF_FFFF => {
                        active.retain(|&a| a != k);
                    }
                    0x0000_0000 => {
                        if channels[k].last_index.is_none() {
                            return Err(bad(path, obj_at, format!("object {} says its raw data is laid out as before, but has none before", quote(&object))));
                        }
                        if !active.contains(&k) {
                            active.push(k);
                        }
                    }
                    0x0000_1269 | 0x0000_1369 => {
                        return Err(bad(path, obj_at, format!("channel {} holds DAQmx raw data, which needs the DAQmx scaling to read; save the scaled data", quote(&object))));
                    }
                    _ => {
                        let code = m.u32()?;
                        let dims = m.u32()?;
                        let values = m.u64()?;
                        let t = DataType::of(code);
                        let bytes = if code == 0x20 {
                            m.u64()?
                        } else {
                            values.saturating_mul(t.size())
                        };
                        if dims != 1 {
                            return Err(bad(
                                path,
                                obj_at,
                                format!(
                                    "object {}: array dimension {dims}, TDMS allows only 1",
                                    quote(&object)
                                ),
                            ));
                        }
                        if t.size() == 0 && code != 0x20 {
                            return Err(bad(
                                path,
                                obj_at,
                                format!("object {}: unknown data type {code:#x}", quote(&object)),
                            ));
                        }
                        let ch = &mut channels[k];
                        if ch.data_type.is_some_and(|d| d != t) {
                            return Err(bad(
                                path,
                                obj_at,
                                format!(
                                    "channel {} changes its data type between segments",
                                    quote(&object)
                                ),
                            ));
                        }
                        ch.data_type = Some(t);
                        ch.last_index = Some(RawIndex {
                            data_type: t,
                            values,
                            bytes,
                        });
                        if !active.contains(&k) {
                            active.push(k);
                        }
                    }
                }
                let props = m.u32()?;
                for _ in 0..props {
                    let name = m.string()?;
                    let code = m.u32()?;
                    let v = m.value(code)?;
                    match name.as_str() {
                        "wf_increment" => channels[k].wf_increment = v,
                        "wf_start_offset" => channels[k].wf_start_offset = v,
                        _ => {}
                    }
                }
            }
        }
        if toc & TOC_RAW_DATA != 0 && !active.is_empty() {
            let raw_start = data_start + raw_offset;
            let raw_len = seg_end - raw_start;
            let indices: Vec<RawIndex> = active
                .iter()
                .map(|&k| {
                    channels[k].last_index.unwrap_or(RawIndex {
                        data_type: DataType::Other(0, 0),
                        values: 0,
                        bytes: 0,
                    })
                })
                .collect();
            let chunk: u64 = indices.iter().map(|i| i.bytes).sum();
            // A last segment cut short holds fewer chunks (and a partial
            // one is dropped, as NI's readers do).
            if let Some(chunks) = raw_len.checked_div(chunk) {
                let interleaved = toc & TOC_INTERLEAVED != 0;
                if interleaved {
                    let n = indices[0].values;
                    if indices
                        .iter()
                        .any(|i| i.values != n || i.data_type.size() == 0)
                    {
                        return Err(bad(path, offset, format!("segment {segment}: interleaved channels of different lengths or variable size")));
                    }
                    let stride: u64 = indices.iter().map(|i| i.data_type.size()).sum();
                    let mut within = 0u64;
                    for (&k, i) in active.iter().zip(&indices) {
                        let ch = &mut channels[k];
                        for c in 0..chunks {
                            ch.extents.push(Extent {
                                offset: raw_start + c * chunk + within,
                                count: n,
                                stride,
                                endian,
                            });
                        }
                        ch.values += n * chunks;
                        within += i.data_type.size();
                    }
                } else {
                    let mut within = 0u64;
                    for (&k, i) in active.iter().zip(&indices) {
                        let ch = &mut channels[k];
                        for c in 0..chunks {
                            if i.values > 0 {
                                ch.extents.push(Extent {
                                    offset: raw_start + c * chunk + within,
                                    count: i.values,
                                    stride: i.data_type.size(),
                                    endian,
                                });
                            }
                        }
                        ch.values += i.values * chunks;
                        within += i.bytes;
                    }
                }
            }
        }
        offset = seg_end;
        segment += 1;
    }
    Ok(Layout { channels })
}

/// A numeric channel, or a waveform's time.
#[derive(Debug, Clone, Copy)]
enum Column {
    Channel(usize),
    WaveformTime,
}

struct Tdms {
    path: PathBuf,
    file: File,
    channels: Vec<Channel>,
    columns: Vec<Column>,
    /// Requested: per column, (extent, value within it).
    cursor: Vec<(usize, u64)>,
    requested: Vec<Column>,
    rows: u64,
    total: u64,
    /// The waveform's start and increment, when `t` is requested.
    time: (f64, f64),
    buf: Vec<u8>,
}

pub(crate) fn open(path: &Path) -> Result<Opened, LogError> {
    let file = File::open(path).map_err(|error| LogError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    let layout = scan(path, &file)?;
    let mut names = vec![];
    let mut columns = vec![];
    for (k, ch) in layout.channels.iter().enumerate() {
        if !ch.name.is_empty() && matches!(ch.data_type, Some(DataType::Numeric(_))) {
            names.push(ch.name.clone());
            columns.push(Column::Channel(k));
        }
    }
    let waveform = layout.channels.iter().any(|c| c.wf_increment.is_some());
    if waveform && !names.iter().any(|n| n == "t") {
        names.push("t".into());
        columns.push(Column::WaveformTime);
    }
    Ok(Opened {
        names,
        time_hint: None,
        row_unit: RowUnit::Row,
        rows: Box::new(Tdms {
            path: path.to_path_buf(),
            file,
            channels: layout.channels,
            columns,
            cursor: vec![],
            requested: vec![],
            rows: 0,
            total: 0,
            time: (0.0, 0.0),
            buf: vec![],
        }),
    })
}

impl RowSource for Tdms {
    fn start(&mut self, columns: &[usize]) -> Result<(), LogError> {
        self.requested = columns.iter().map(|&c| self.columns[c]).collect();
        self.cursor = vec![(0, 0); columns.len()];
        self.rows = 0;
        let real: Vec<usize> = self
            .requested
            .iter()
            .filter_map(|c| match c {
                Column::Channel(k) => Some(*k),
                Column::WaveformTime => None,
            })
            .collect();
        let err = |message: String| LogError::Format {
            path: self.path.clone(),
            message,
        };
        // Every requested channel must be as long as the first.
        let first = real.first().map(|&k| &self.channels[k]);
        self.total = match first {
            Some(f) => f.values,
            None => self.channels.iter().map(|c| c.values).max().unwrap_or(0),
        };
        for &k in &real {
            let ch = &self.channels[k];
            if let Some(f) = first.filter(|f| f.values != ch.values) {
                return Err(err(format!(
                    "channel {} has {} values, channel {} {}: the channels of a log must be of one length",
                    quote(&ch.name),
                    ch.values,
                    quote(&f.name),
                    f.values
                )));
            }
        }
        if self
            .requested
            .iter()
            .any(|c| matches!(c, Column::WaveformTime))
        {
            // The time of the first requested waveform channel (or of any).
            let wave = real
                .iter()
                .map(|&k| &self.channels[k])
                .find(|c| c.wf_increment.is_some())
                .or_else(|| self.channels.iter().find(|c| c.wf_increment.is_some()));
            let Some(w) = wave else {
                return Err(err(
                    "no channel has a wf_increment: name a time channel, or give the sampling rate"
                        .into(),
                ));
            };
            let inc = w.wf_increment.unwrap_or(f64::NAN);
            if !(inc.is_finite() && inc > 0.0) {
                return Err(err(format!(
                    "channel {}: wf_increment {inc} is not a positive time step",
                    quote(&w.name)
                )));
            }
            for &k in &real {
                let c = &self.channels[k];
                if c.wf_increment.is_some_and(|i| i != inc) {
                    return Err(err(format!(
                        "channels {} and {} have different wf_increment ({} and {} s): one time base cannot serve both",
                        quote(&w.name),
                        quote(&c.name),
                        inc,
                        c.wf_increment.unwrap_or(f64::NAN)
                    )));
                }
            }
            self.time = (w.wf_start_offset.unwrap_or(0.0), inc);
        }
        Ok(())
    }

    fn next_block(&mut self, block: &mut RowBlock) -> Result<bool, LogError> {
        if self.rows >= self.total {
            return Ok(false);
        }
        let n = (self.total - self.rows).min(BLOCK_ROWS as u64);
        block.first = self.rows + 1;
        let at = At {
            path: &self.path,
            file: &self.file,
            len: u64::MAX,
        };
        for (k, col) in self.requested.iter().enumerate() {
            let out = &mut block.columns[k];
            match *col {
                Column::WaveformTime => {
                    let (t0, dt) = self.time;
                    out.extend((self.rows..self.rows + n).map(|i| t0 + i as f64 * dt));
                }
                Column::Channel(c) => {
                    let ch = &self.channels[c];
                    let Some(DataType::Numeric(ty)) = ch.data_type else {
                        continue;
                    };
                    let (mut e, mut within) = self.cursor[k];
                    let mut need = n;
                    while need > 0 {
                        let Some(ext) = ch.extents.get(e) else {
                            return Err(truncated(
                                &self.path,
                                0,
                                &format!("channel {}", quote(&ch.name)),
                            ));
                        };
                        let m = need.min(ext.count - within);
                        let size = ty.size() as u64;
                        let span = (m - 1) * ext.stride + size;
                        self.buf.resize(span as usize, 0);
                        at.bytes(
                            ext.offset + within * ext.stride,
                            &mut self.buf,
                            &format!("channel {}", quote(&ch.name)),
                        )?;
                        ty.extend(&self.buf, ext.stride as usize, ext.endian, out);
                        block.bytes += span;
                        need -= m;
                        within += m;
                        if within == ext.count {
                            e += 1;
                            within = 0;
                        }
                    }
                    self.cursor[k] = (e, within);
                }
            }
        }
        self.rows += n;
        Ok(true)
    }
}

/// Writes waveform channels (group `group`, DBL, little-endian) as a TDMS
/// file in segments of at most `segment_rows` rows, each channel with
/// `wf_increment` `dt_s` and `wf_start_offset` 0: what a DAQ writes, for
/// tests and benchmarks. The channels must be of one length.
pub fn write_waveforms(
    mut out: impl std::io::Write,
    group: &str,
    channels: &[(&str, &[f64])],
    dt_s: f64,
    segment_rows: usize,
) -> std::io::Result<()> {
    let n = channels.first().map_or(0, |c| c.1.len());
    if channels.iter().any(|c| c.1.len() != n) || segment_rows == 0 {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "TDMS waveforms: channels of different lengths, or no rows per segment",
        ));
    }
    let string = |m: &mut Vec<u8>, s: &str| {
        m.extend((s.len() as u32).to_le_bytes());
        m.extend(s.as_bytes());
    };
    let quoted = |s: &str| s.replace('\'', "''");
    let mut from = 0;
    while from < n || (n == 0 && from == 0) {
        let to = n.min(from + segment_rows);
        let mut meta = vec![];
        meta.extend((channels.len() as u32 + 1).to_le_bytes());
        string(&mut meta, &format!("/'{}'", quoted(group)));
        meta.extend(0xFFFF_FFFFu32.to_le_bytes());
        meta.extend(0u32.to_le_bytes());
        for (name, _) in channels {
            string(
                &mut meta,
                &format!("/'{}'/'{}'", quoted(group), quoted(name)),
            );
            meta.extend(20u32.to_le_bytes());
            meta.extend(10u32.to_le_bytes());
            meta.extend(1u32.to_le_bytes());
            meta.extend(((to - from) as u64).to_le_bytes());
            meta.extend(2u32.to_le_bytes());
            for (p, v) in [("wf_increment", dt_s), ("wf_start_offset", 0.0)] {
                string(&mut meta, p);
                meta.extend(10u32.to_le_bytes());
                meta.extend(v.to_le_bytes());
            }
        }
        let raw_len = (to - from) * 8 * channels.len();
        let toc = TOC_META_DATA | TOC_NEW_OBJ_LIST | TOC_RAW_DATA;
        out.write_all(b"TDSm")?;
        out.write_all(&toc.to_le_bytes())?;
        out.write_all(&4713u32.to_le_bytes())?;
        out.write_all(&((meta.len() + raw_len) as u64).to_le_bytes())?;
        out.write_all(&(meta.len() as u64).to_le_bytes())?;
        out.write_all(&meta)?;
        let mut raw = Vec::with_capacity(raw_len);
        for (_, v) in channels {
            for x in &v[from..to] {
                raw.extend(x.to_le_bytes());
            }
        }
        out.write_all(&raw)?;
        if n == 0 {
            break;
        }
        from = to;
    }
    out.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn object_paths() {
        assert_eq!(channel_name("/'g'/'de_x'").as_deref(), Some("g/de_x"));
        assert_eq!(channel_name("/'it''s'/'a b'").as_deref(), Some("it's/a b"));
        assert_eq!(channel_name("/'g'"), None);
        assert_eq!(channel_name("/"), None);
    }
}
