//! MATLAB MAT-file logs, Level 5 (MATLAB's "MAT-File Format": `save -v6`
//! and `-v7`, which compresses each variable with zlib).
//!
//! The channels are the numeric vectors (1-by-N or N-by-1, real) in the
//! file: top-level variables by their name, and fields of a 1-by-1 struct as
//! `struct.field`; when the file holds one struct and nothing else, its
//! fields are named by the field name alone. Opening parses the file's
//! element headers (decompressing each compressed variable once, keeping
//! nothing of its data); reading materialises only the requested channels.
//!
//! Version 7.3 files are HDF5 containers, not Level 5: they are refused with
//! a message saying to save with `save(file, ..., '-v7')`.

use super::{Endian, Numeric, Opened, RowBlock, RowSource, BLOCK_ROWS};
use crate::error::{LogError, RowUnit};
use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};
use touchdown_severity::quote;

const MI_INT8: u32 = 1;
const MI_INT32: u32 = 5;
const MI_UINT32: u32 = 6;
const MI_MATRIX: u32 = 14;
const MI_COMPRESSED: u32 = 15;
const MX_STRUCT: u8 = 2;
/// Numeric classes: mxDOUBLE_CLASS (6) to mxUINT64_CLASS (15).
const MX_NUMERIC: std::ops::RangeInclusive<u8> = 6..=15;
const LOGICAL_FLAG: u8 = 0x02;
const COMPLEX_FLAG: u8 = 0x08;

fn numeric(mi: u32) -> Option<Numeric> {
    Some(match mi {
        1 => Numeric::I8,
        2 => Numeric::U8,
        3 => Numeric::I16,
        4 => Numeric::U16,
        5 => Numeric::I32,
        6 => Numeric::U32,
        7 => Numeric::F32,
        9 => Numeric::F64,
        12 => Numeric::I64,
        13 => Numeric::U64,
        _ => return None,
    })
}

/// A channel found in the file: where its top-level element is, and the
/// path to it inside.
#[derive(Debug, Clone)]
struct Found {
    name: String,
    /// File offset of the top-level element holding it.
    element: u64,
    /// Field within a struct (`None`: the variable itself).
    field: Option<String>,
    len: u64,
}

/// A stream of MAT data elements, counting bytes for messages.
struct Elements<R> {
    r: R,
    endian: Endian,
    /// Offset of the stream's start in the file (0 inside a decompressed
    /// variable, whose offsets are of the decompressed bytes).
    at: u64,
    compressed: bool,
}

/// Where parsing stopped, to be turned into a message naming the file.
#[derive(Debug)]
enum Stop {
    Io(std::io::Error),
    Truncated(u64),
    Bad(u64, String),
}

impl<R: Read> Elements<R> {
    fn read(&mut self, buf: &mut [u8]) -> Result<(), Stop> {
        self.r.read_exact(buf).map_err(|e| match e.kind() {
            std::io::ErrorKind::UnexpectedEof => Stop::Truncated(self.at),
            _ if self.compressed => {
                Stop::Bad(self.at, format!("compressed data cannot be inflated: {e}"))
            }
            _ => Stop::Io(e),
        })?;
        self.at += buf.len() as u64;
        Ok(())
    }

    fn u32(&mut self) -> Result<u32, Stop> {
        let mut b = [0u8; 4];
        self.read(&mut b)?;
        Ok(Numeric::U32.get(&b, self.endian) as u32)
    }

    /// An element's tag: `(type, bytes, small)`, `None` at a clean end.
    fn tag(&mut self) -> Result<Option<(u32, u64, bool)>, Stop> {
        let mut b = [0u8; 4];
        match self.r.read(&mut b[..1]) {
            Ok(0) => return Ok(None),
            Ok(_) => {}
            Err(e) => return Err(Stop::Io(e)),
        }
        self.at += 1;
        let mut rest = [0u8; 3];
        self.read(&mut rest)?;
        b[1..].copy_from_slice(&rest);
        let first = Numeric::U32.get(&b, self.endian) as u32;
        if first >> 16 != 0 {
            // Small element: type and size in one word, data in the next.
            return Ok(Some((first & 0xFFFF, u64::from(first >> 16), true)));
        }
        let n = self.u32()?;
        Ok(Some((first, u64::from(n), false)))
    }

    fn skip(&mut self, n: u64) -> Result<(), Stop> {
        let copied =
            std::io::copy(&mut (&mut self.r).take(n), &mut std::io::sink()).map_err(|e| {
                if self.compressed {
                    Stop::Bad(self.at, format!("compressed data cannot be inflated: {e}"))
                } else {
                    Stop::Io(e)
                }
            })?;
        self.at += copied;
        if copied < n {
            return Err(Stop::Truncated(self.at));
        }
        Ok(())
    }

    /// The data of an element with tag `(bytes, small)`, with its padding
    /// to 8 bytes consumed.
    fn data(&mut self, bytes: u64, small: bool, limit: u64) -> Result<Vec<u8>, Stop> {
        if bytes > limit {
            return Err(Stop::Bad(
                self.at,
                format!("an element of {bytes} bytes where at most {limit} are expected"),
            ));
        }
        let mut v = vec![0u8; bytes as usize];
        self.read(&mut v)?;
        self.pad(bytes, small)?;
        Ok(v)
    }

    fn pad(&mut self, bytes: u64, small: bool) -> Result<(), Stop> {
        let block = if small { 4 } else { 8 };
        let pad = (block - bytes % block) % block;
        self.skip(pad)
    }
}

/// A matrix's header: class, flags, dimensions and name.
struct MatrixHead {
    class: u8,
    flags: u8,
    dims: Vec<i64>,
    name: String,
}

fn head<R: Read>(e: &mut Elements<R>) -> Result<MatrixHead, Stop> {
    let at = e.at;
    let Some((t, n, small)) = e.tag()? else {
        return Err(Stop::Truncated(e.at));
    };
    if t != MI_UINT32 || n != 8 {
        return Err(Stop::Bad(at, "a matrix without its array flags".into()));
    }
    let flags = e.data(n, small, 8)?;
    let word = Numeric::U32.get(&flags, e.endian) as u32;
    let (class, fl) = ((word & 0xFF) as u8, ((word >> 8) & 0xFF) as u8);
    let at = e.at;
    let Some((t, n, small)) = e.tag()? else {
        return Err(Stop::Truncated(e.at));
    };
    if t != MI_INT32 {
        return Err(Stop::Bad(at, "a matrix without its dimensions".into()));
    }
    let d = e.data(n, small, 4 * 64)?;
    let dims = d
        .chunks_exact(4)
        .map(|c| Numeric::I32.get(c, e.endian) as i64)
        .collect();
    let at = e.at;
    let Some((t, n, small)) = e.tag()? else {
        return Err(Stop::Truncated(e.at));
    };
    if t != MI_INT8 {
        return Err(Stop::Bad(at, "a matrix without its name".into()));
    }
    let name = String::from_utf8_lossy(&e.data(n, small, 1 << 16)?).into_owned();
    Ok(MatrixHead {
        class,
        flags: fl,
        dims,
        name,
    })
}

/// A real numeric vector's length, when the matrix is one.
fn vector_len(h: &MatrixHead) -> Option<u64> {
    let numeric = MX_NUMERIC.contains(&h.class) && h.flags & COMPLEX_FLAG == 0;
    let long = h.dims.iter().filter(|&&d| d != 1).count();
    (numeric && h.dims.len() == 2 && long <= 1 && h.dims.iter().all(|&d| d >= 0))
        .then(|| h.dims.iter().product::<i64>() as u64)
}

/// What to do with the numeric data of a vector met while walking.
trait Visit {
    /// A top-level element starts at byte `at` of the file.
    fn element(&mut self, _at: u64) {}
    /// Whether the vector `name` (struct field: `Some(field)`) is wanted.
    fn want(&mut self, name: &str, field: Option<&str>, len: u64) -> bool;
    /// Its values, when wanted.
    fn values(&mut self, name: &str, field: Option<&str>, v: Vec<f64>);
}

/// Walks one miMATRIX element's content (after its tag), `bytes` long.
fn matrix<R: Read>(
    e: &mut Elements<R>,
    bytes: u64,
    parent: Option<&str>,
    visit: &mut dyn Visit,
) -> Result<(), Stop> {
    let end = e.at + bytes;
    if bytes == 0 {
        return Ok(());
    }
    let h = head(e)?;
    let (name, field) = match parent {
        Some(p) => (p, Some(h.name.as_str())),
        None => (h.name.as_str(), None),
    };
    // Logical vectors (e.g. an AMB state) are numbers 0 and 1.
    let _ = LOGICAL_FLAG;
    if let Some(len) = vector_len(&h) {
        let at = e.at;
        let Some((t, n, small)) = e.tag()? else {
            return Err(Stop::Truncated(e.at));
        };
        let Some(ty) = numeric(t) else {
            return Err(Stop::Bad(
                at,
                format!("variable {}: data of type {t}, not numeric", quote(name)),
            ));
        };
        if n != len * ty.size() as u64 {
            return Err(Stop::Bad(
                at,
                format!(
                    "variable {}: {n} bytes of data for {len} values",
                    quote(name)
                ),
            ));
        }
        if visit.want(name, field, len) {
            let mut out = Vec::with_capacity(len as usize);
            let mut left = n;
            let mut buf = vec![0u8; (1 << 16) * ty.size()];
            while left > 0 {
                let m = left.min(buf.len() as u64) as usize;
                e.read(&mut buf[..m])?;
                ty.extend(&buf[..m], ty.size(), e.endian, &mut out);
                left -= m as u64;
            }
            e.pad(n, small)?;
            visit.values(name, field, out);
        } else {
            e.skip(n)?;
            e.pad(n, small)?;
        }
    } else if h.class == MX_STRUCT && parent.is_none() && h.dims.iter().product::<i64>() == 1 {
        let at = e.at;
        let Some((t, n, small)) = e.tag()? else {
            return Err(Stop::Truncated(e.at));
        };
        if t != MI_INT32 {
            return Err(Stop::Bad(
                at,
                "a struct without its field name length".into(),
            ));
        }
        let l = e.data(n, small, 4)?;
        let flen = Numeric::I32.get(&l, e.endian) as usize;
        let Some((t, n, small)) = e.tag()? else {
            return Err(Stop::Truncated(e.at));
        };
        if t != MI_INT8 || flen == 0 {
            return Err(Stop::Bad(at, "a struct without its field names".into()));
        }
        let names = e.data(n, small, 1 << 20)?;
        let fields: Vec<String> = names
            .chunks(flen)
            .map(|c| {
                String::from_utf8_lossy(c.split(|&b| b == 0).next().unwrap_or(&[])).into_owned()
            })
            .collect();
        let struct_name = h.name.clone();
        for f in fields {
            let at = e.at;
            let Some((t, n, _)) = e.tag()? else {
                return Err(Stop::Truncated(e.at));
            };
            if t != MI_MATRIX {
                return Err(Stop::Bad(
                    at,
                    format!(
                        "struct {}: field {} is not a matrix",
                        quote(&struct_name),
                        quote(&f)
                    ),
                ));
            }
            // The field's matrix has an empty name: name it after the field.
            let mut named = Renamed {
                inner: visit,
                field: &f,
            };
            matrix(e, n, Some(&struct_name), &mut named)?;
        }
    }
    // Whatever is left of the element (other classes, imaginary parts).
    if e.at > end {
        return Err(Stop::Bad(end, "an element longer than its tag says".into()));
    }
    e.skip(end - e.at)
}

/// Gives struct fields (whose matrices have empty names) their field name.
struct Renamed<'a> {
    inner: &'a mut dyn Visit,
    field: &'a str,
}

impl Visit for Renamed<'_> {
    fn element(&mut self, at: u64) {
        self.inner.element(at)
    }
    fn want(&mut self, name: &str, _: Option<&str>, len: u64) -> bool {
        self.inner.want(name, Some(self.field), len)
    }
    fn values(&mut self, name: &str, _: Option<&str>, v: Vec<f64>) {
        self.inner.values(name, Some(self.field), v)
    }
}

/// The file's endianness and first element's offset, after checking the
/// 128-byte header.
fn header(path: &Path, file: &mut File) -> Result<Endian, LogError> {
    let mut h = [0u8; 128];
    let n = file.read(&mut h).map_err(|error| LogError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    let fmt = |message: String| LogError::Format {
        path: path.to_path_buf(),
        message,
    };
    if n < 128 {
        return Err(fmt(
            "shorter than a MAT-file's 128-byte header: not a MAT-file, or truncated".into(),
        ));
    }
    let text = String::from_utf8_lossy(&h[..116]);
    if text.starts_with("MATLAB 7.3") {
        return Err(fmt("a MATLAB 7.3 MAT-file (HDF5) is not read: save it as version 7 in MATLAB, `save(file, ..., '-v7')`, or in Octave `save -v7 file ...`".into()));
    }
    if !text.starts_with("MATLAB 5.0") && !text.starts_with("MATLAB") {
        return Err(fmt(
            "not a MATLAB MAT-file (no `MATLAB 5.0 MAT-file` header)".into(),
        ));
    }
    match &h[126..128] {
        b"IM" => Ok(Endian::Little),
        b"MI" => Ok(Endian::Big),
        _ => Err(fmt("not a Level 5 MAT-file (no endian indicator `IM` at byte 126); MAT-files of MATLAB 4 are not read".into())),
    }
}

/// Walks every top-level element from byte 128.
fn walk(
    path: &Path,
    endian: Endian,
    visit: &mut dyn Visit,
    only: Option<u64>,
) -> Result<(), LogError> {
    let mut file = File::open(path).map_err(|error| LogError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    let start = only.unwrap_or(128);
    file.seek(SeekFrom::Start(start))
        .map_err(|error| LogError::Io {
            path: path.to_path_buf(),
            error,
        })?;
    let mut top = Elements {
        r: BufReader::with_capacity(1 << 16, file),
        endian,
        at: start,
        compressed: false,
    };
    let err = |s: Stop, element: u64, inside: bool| match s {
        Stop::Io(error) => LogError::Io {
            path: path.to_path_buf(),
            error,
        },
        Stop::Truncated(at) => LogError::Format {
            path: path.to_path_buf(),
            message: if inside {
                format!("the variable at byte {element} ends early ({at} bytes into its decompressed data): truncated or damaged")
            } else {
                format!("the file ends inside the element at byte {element} (byte {at}): truncated")
            },
        },
        Stop::Bad(at, m) => LogError::Format {
            path: path.to_path_buf(),
            message: if inside {
                format!("variable at byte {element}, {at} bytes into its decompressed data: {m}")
            } else {
                format!("byte {at}: {m}")
            },
        },
    };
    loop {
        let element = top.at;
        let Some((t, n, _)) = top.tag().map_err(|s| err(s, element, false))? else {
            return Ok(());
        };
        visit.element(element);
        match t {
            MI_MATRIX => matrix(&mut top, n, None, visit).map_err(|s| err(s, element, false))?,
            MI_COMPRESSED => {
                let raw = (&mut top.r).take(n);
                let mut inner = Elements {
                    r: flate2::read::ZlibDecoder::new(raw),
                    endian,
                    at: 0,
                    compressed: true,
                };
                let r = (|| -> Result<(), Stop> {
                    let Some((t, m, _)) = inner.tag()? else {
                        return Ok(());
                    };
                    if t == MI_MATRIX {
                        matrix(&mut inner, m, None, visit)?;
                    }
                    Ok(())
                })();
                r.map_err(|s| err(s, element, true))?;
                // Past the rest of the compressed bytes.
                let mut rest = inner.r.into_inner();
                std::io::copy(&mut rest, &mut std::io::sink()).map_err(|error| LogError::Io {
                    path: path.to_path_buf(),
                    error,
                })?;
                top.at = element + 8 + n;
            }
            _ => top.skip(n).map_err(|s| err(s, element, false))?,
        }
        if only.is_some() {
            return Ok(());
        }
    }
}

/// Lists the vectors (opening).
struct Catalogue {
    found: Vec<Found>,
    element: u64,
}

impl Visit for Catalogue {
    fn element(&mut self, at: u64) {
        self.element = at;
    }
    fn want(&mut self, name: &str, field: Option<&str>, len: u64) -> bool {
        self.found.push(Found {
            name: name.to_string(),
            element: self.element,
            field: field.map(str::to_string),
            len,
        });
        false
    }
    fn values(&mut self, _: &str, _: Option<&str>, _: Vec<f64>) {}
}

/// Collects the requested vectors (reading).
struct Collect<'a> {
    wanted: &'a [Found],
    got: Vec<Option<Vec<f64>>>,
}

impl Collect<'_> {
    fn index(&self, name: &str, field: Option<&str>) -> Vec<usize> {
        self.wanted
            .iter()
            .enumerate()
            .filter(|(_, f)| f.name == name && f.field.as_deref() == field)
            .map(|(i, _)| i)
            .collect()
    }
}

impl Visit for Collect<'_> {
    fn want(&mut self, name: &str, field: Option<&str>, _: u64) -> bool {
        !self.index(name, field).is_empty()
    }
    fn values(&mut self, name: &str, field: Option<&str>, v: Vec<f64>) {
        for i in self.index(name, field) {
            self.got[i] = Some(v.clone());
        }
    }
}

struct Mat {
    path: PathBuf,
    endian: Endian,
    found: Vec<Found>,
    names: Vec<String>,
    columns: Vec<Vec<f64>>,
    rows: usize,
}

pub(crate) fn open(path: &Path) -> Result<Opened, LogError> {
    let mut file = File::open(path).map_err(|error| LogError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    let endian = header(path, &mut file)?;
    let mut cat = Catalogue {
        found: vec![],
        element: 0,
    };
    walk(path, endian, &mut cat, None)?;
    let found = cat.found;
    // One struct and nothing else: its fields by their own names.
    let single_struct = !found.is_empty()
        && found
            .iter()
            .all(|f| f.field.is_some() && f.name == found[0].name);
    let names: Vec<String> = found
        .iter()
        .map(|f| match &f.field {
            Some(field) if single_struct => field.clone(),
            Some(field) => format!("{}.{field}", f.name),
            None => f.name.clone(),
        })
        .collect();
    Ok(Opened {
        names: names.clone(),
        time_hint: None,
        row_unit: RowUnit::Row,
        rows: Box::new(Mat {
            path: path.to_path_buf(),
            endian,
            found,
            names,
            columns: vec![],
            rows: 0,
        }),
    })
}

impl RowSource for Mat {
    fn start(&mut self, columns: &[usize]) -> Result<(), LogError> {
        let wanted: Vec<Found> = columns.iter().map(|&c| self.found[c].clone()).collect();
        if let Some(first) = wanted.first() {
            for (w, &c) in wanted.iter().zip(columns) {
                if w.len != first.len {
                    return Err(LogError::Format {
                        path: self.path.clone(),
                        message: format!(
                            "channel {} has {} values, channel {} {}: the channels of a log must be of one length",
                            quote(&self.names[c]),
                            w.len,
                            quote(&self.names[columns[0]]),
                            first.len
                        ),
                    });
                }
            }
        }
        let mut elements: Vec<u64> = wanted.iter().map(|w| w.element).collect();
        elements.sort_unstable();
        elements.dedup();
        let mut collect = Collect {
            wanted: &wanted,
            got: vec![None; wanted.len()],
        };
        for e in elements {
            walk(&self.path, self.endian, &mut collect, Some(e))?;
        }
        self.columns = collect
            .got
            .into_iter()
            .zip(columns)
            .map(|(g, &c)| {
                g.ok_or_else(|| LogError::Format {
                    path: self.path.clone(),
                    message: format!("channel {} was not found on reading", quote(&self.names[c])),
                })
            })
            .collect::<Result<_, _>>()?;
        self.rows = 0;
        Ok(())
    }

    fn next_block(&mut self, block: &mut RowBlock) -> Result<bool, LogError> {
        let total = self.columns.first().map_or(0, Vec::len);
        if self.rows >= total {
            return Ok(false);
        }
        let to = total.min(self.rows + BLOCK_ROWS);
        for (out, col) in block.columns.iter_mut().zip(&self.columns) {
            out.extend_from_slice(&col[self.rows..to]);
        }
        block.first = self.rows as u64 + 1;
        block.bytes = ((to - self.rows) * 8 * self.columns.len()) as u64;
        self.rows = to;
        Ok(true)
    }
}
