//! # touchdown._native: the compiled part of the Python module `touchdown`
//!
//! Thin bindings (PyO3, rust-numpy) over the libraries: drop-log analysis
//! (`touchdown_droplog::analyze`, `analyze_memory`), the severity engine's
//! sliding Vval (`touchdown_severity::LiveSeverity`), whole-column log
//! reading (`touchdown_droplog::read_columns`) and drop simulation
//! (`touchdown_sim::run_drop`). The figures are the libraries' and the
//! JSON objects are theirs (`AnalysisReport::to_json`,
//! `DropSummary::to_json`), so Python and the command line give the same
//! numbers by construction. The pure-Python layer (`touchdown/__init__.py`)
//! turns DataFrames and dicts into columns and the JSON text into dicts.
//!
//! Every long call releases the GIL. Errors are Python exceptions carrying
//! the library's message: `OSError` for a file that cannot be read,
//! `ValueError` for bad input or settings, `RuntimeError` for a simulation
//! that fails; no panic crosses into Python (PyO3 turns one into
//! `pyo3_runtime.PanicException`, and the libraries return errors instead).

use numpy::{PyArray1, PyReadonlyArray1, PyUntypedArrayMethods};
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use touchdown_droplog::{
    analyze_memory, read_columns, AnalyzeOptions, BearingSpec, Clearances, LengthUnit, LogError,
    MemoryColumn, MemoryLog, NoObserver,
};
use touchdown_severity::LiveSeverity;
use touchdown_sim::{
    parse_set, rig_with_overrides, run_drop, DropError, DropSpec, DropStart, Rig, RigError,
    SimError,
};

/// A library error as the Python exception it stands for.
fn log_error(e: LogError) -> PyErr {
    match e {
        LogError::Io { .. } => PyOSError::new_err(e.to_string()),
        e => PyValueError::new_err(e.to_string()),
    }
}

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// A float64 column of a numpy array, read in place: the array's data,
/// borrowed (read-only) for the whole call by the caller, which drops every
/// `Borrowed` before it lets the borrow go.
struct Borrowed {
    ptr: *const f64,
    len: usize,
}

// SAFETY: a `Borrowed` only reads memory that a `PyReadonlyArray1` held by
// the calling function keeps alive and unaliased by Rust writers; reading
// it from other threads (with the GIL released) is what numpy's own
// nogil loops do.
unsafe impl Send for Borrowed {}
unsafe impl Sync for Borrowed {}

impl AsRef<[f64]> for Borrowed {
    fn as_ref(&self) -> &[f64] {
        // SAFETY: see the type: `ptr` is the start of `len` contiguous f64.
        unsafe { std::slice::from_raw_parts(self.ptr, self.len) }
    }
}

/// The contiguous data of a float64 array, or a ValueError naming it.
fn contiguous<'a>(a: &'a PyReadonlyArray1<'_, f64>, what: &str) -> PyResult<&'a [f64]> {
    a.as_slice().map_err(|_| {
        PyValueError::new_err(format!(
            "{what}: the array is not contiguous (np.ascontiguousarray gives one)"
        ))
    })
}

/// The field delimiter of a text log: one ASCII character, or `tab`.
fn parse_delimiter(text: &str) -> PyResult<u8> {
    match text {
        "tab" | "\t" => Ok(b'\t'),
        d if d.len() == 1 && d != "\"" && d != "\n" => Ok(d.as_bytes()[0]),
        d => Err(value_error(format!(
            "delimiter {d:?}: must be one ASCII character or \"tab\""
        ))),
    }
}

/// The keywords of `touchdown.analyze` as `_native.analyze` takes them
/// (python/touchdown/__init__.py passes every one): the flags of
/// `touchdown analyze`, clearances split into one for all bearings and
/// per-bearing ones, the start into a time and a start at delevitation.
#[derive(FromPyObject)]
#[pyo3(from_item_all)]
struct AnalyzeKeywords {
    bearings: Option<Vec<(String, String, String)>>,
    clearance_all: Option<f64>,
    clearance_per: Vec<(String, f64)>,
    rig: Option<PathBuf>,
    fs: Option<f64>,
    time_column: Option<String>,
    length_unit: String,
    start: Option<f64>,
    start_at_delevitation: bool,
    amb_column: Option<String>,
    duration: Option<f64>,
    window: u64,
    window_s: Option<f64>,
    noise_sigma_m: Option<f64>,
    spin: String,
    skip_bad_rows: bool,
    regime_window_s: f64,
    whirl_turns: f64,
    delimiter: String,
    threads: usize,
}

impl AnalyzeKeywords {
    /// The analysis options they give, checked.
    fn options(self) -> PyResult<AnalyzeOptions> {
        let mut clearances = Clearances::default();
        if let Some(c) = self.clearance_all {
            clearances.add_arg(&format!("{c}")).map_err(value_error)?;
        }
        for (name, c) in &self.clearance_per {
            clearances
                .add_arg(&format!("{name}={c}"))
                .map_err(value_error)?;
        }
        if let Some(rig) = &self.rig {
            let r = Rig::from_file(rig).map_err(|e| {
                let msg = format!("rig {}: {e}", rig.display());
                if matches!(e, RigError::Io { .. }) {
                    PyOSError::new_err(msg)
                } else {
                    PyValueError::new_err(msg)
                }
            })?;
            clearances.defaults_m = r
                .backup_bearings
                .iter()
                .map(|b| (b.name.clone(), b.radial_clearance_m))
                .collect();
        }
        if self.window == 0 {
            return Err(value_error("window 0: a window needs at least one segment"));
        }
        let spin_sign = match self.spin.to_ascii_lowercase().as_str() {
            "ccw" => 1.0,
            "cw" => -1.0,
            s => {
                return Err(value_error(format!(
                    "spin {s:?}: must be \"ccw\" (counter-clockwise, the convention) or \"cw\""
                )))
            }
        };
        let length_unit: LengthUnit = self
            .length_unit
            .parse()
            .map_err(|e: String| value_error(format!("length_unit: {e}")))?;
        let delimiter = parse_delimiter(&self.delimiter)?;
        Ok(AnalyzeOptions {
            bearings: self
                .bearings
                .unwrap_or_default()
                .into_iter()
                .map(|(name, x_column, y_column)| BearingSpec {
                    name,
                    x_column,
                    y_column,
                })
                .collect(),
            clearances,
            length_unit,
            fs_hz: self.fs,
            time_column: self.time_column,
            start_s: self.start,
            start_at_delevitation: self.start_at_delevitation,
            amb_column: self.amb_column,
            duration_s: self.duration,
            window: self.window,
            window_s: self.window_s,
            skip_bad_rows: self.skip_bad_rows,
            noise_sigma_m: self.noise_sigma_m,
            delimiter,
            threads: self.threads,
            spin_sign,
            regime_window_s: self.regime_window_s,
            whirl_turns: self.whirl_turns,
        })
    }
}

/// Analyses named float64 columns (`names[k]` is `arrays[k]`), or the log
/// file at `path` when `arrays` is None, with the options of the keywords
/// ([`AnalyzeKeywords`]); returns the report as JSON text (`touchdown
/// analyze --json`'s object).
#[pyfunction]
#[pyo3(signature = (name, names, arrays, **keywords))]
fn analyze(
    py: Python<'_>,
    name: PathBuf,
    names: Vec<String>,
    arrays: Option<Vec<PyReadonlyArray1<'_, f64>>>,
    keywords: Option<&Bound<'_, PyDict>>,
) -> PyResult<String> {
    let opts = keywords
        .ok_or_else(|| value_error("analyze: the analysis keywords are missing"))?
        .extract::<AnalyzeKeywords>()?
        .options()?;
    let report = match &arrays {
        None => py.detach(|| touchdown_droplog::analyze(&name, &opts, &mut NoObserver)),
        Some(arrays) => {
            if arrays.len() != names.len() {
                return Err(value_error(format!(
                    "{} column names for {} arrays",
                    names.len(),
                    arrays.len()
                )));
            }
            let mut columns: Vec<(String, MemoryColumn)> = Vec::with_capacity(arrays.len());
            for (n, a) in names.iter().zip(arrays) {
                let s = contiguous(a, &format!("column {n:?}"))?;
                let column: MemoryColumn = Arc::new(Borrowed {
                    ptr: s.as_ptr(),
                    len: s.len(),
                });
                columns.push((n.clone(), column));
            }
            let log = MemoryLog::new(&name, columns).map_err(log_error)?;
            // `log` (and the `Borrowed` columns in it) is dropped inside,
            // while `arrays` still holds the borrows.
            py.detach(move || analyze_memory(&log, &opts, &mut NoObserver))
        }
    }
    .map_err(log_error)?;
    serde_json::to_string(&report.to_json()).map_err(value_error)
}

/// The sliding Vval after every sample, 1/s (NaN until the window spans
/// `window` segments): `fs / (n r) * sum of the last n segment lengths`.
#[pyfunction]
#[pyo3(signature = (x, y, *, clearance, fs, window))]
fn sliding_vval<'py>(
    py: Python<'py>,
    x: PyReadonlyArray1<'py, f64>,
    y: PyReadonlyArray1<'py, f64>,
    clearance: f64,
    fs: f64,
    window: u64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let (xs, ys) = (contiguous(&x, "x")?, contiguous(&y, "y")?);
    if xs.len() != ys.len() {
        return Err(value_error(format!(
            "x has {} samples, y {}: they must be of one length",
            x.len(),
            y.len()
        )));
    }
    let mut live = LiveSeverity::new(clearance, window, fs).map_err(value_error)?;
    let out = py.detach(|| -> Result<Vec<f64>, String> {
        let mut out = Vec::with_capacity(xs.len());
        for (i, (&xi, &yi)) in xs.iter().zip(ys).enumerate() {
            let u = live.push(i as u64, xi, yi).map_err(|e| e.to_string())?;
            out.push(if u.window_full {
                live.vval_of(u.dval)
            } else {
                f64::NAN
            });
        }
        Ok(out)
    });
    Ok(PyArray1::from_vec(py, out.map_err(value_error)?))
}

/// Reads whole columns of a log file: (name, values) pairs.
#[pyfunction]
#[pyo3(signature = (path, *, columns, delimiter, skip_bad_rows, threads))]
fn read_log<'py>(
    py: Python<'py>,
    path: PathBuf,
    columns: Option<Vec<String>>,
    delimiter: &str,
    skip_bad_rows: bool,
    threads: usize,
) -> PyResult<Vec<(String, Bound<'py, PyArray1<f64>>)>> {
    let delimiter = parse_delimiter(delimiter)?;
    let cols = py
        .detach(|| read_columns(&path, columns.as_deref(), delimiter, skip_bad_rows, threads))
        .map_err(log_error)?;
    Ok(cols
        .into_iter()
        .map(|(n, v)| (n, PyArray1::from_vec(py, v)))
        .collect())
}

/// Reads a rig file with `KEY=VALUE` overrides.
fn load_rig(path: &Path, sets: &[String]) -> PyResult<Rig> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| PyOSError::new_err(format!("cannot read rig file {}: {e}", path.display())))?;
    let overrides = sets
        .iter()
        .map(|s| parse_set(s).map_err(|e| value_error(format!("set {s}: {e}"))))
        .collect::<PyResult<Vec<_>>>()?;
    rig_with_overrides(&text, &overrides).map_err(|e| {
        let with = if sets.is_empty() {
            ""
        } else {
            " (with set overrides)"
        };
        let msg = format!("{}{with}: {e}", path.display());
        if matches!(e, RigError::Io { .. }) {
            PyOSError::new_err(msg)
        } else {
            PyValueError::new_err(msg)
        }
    })
}

/// The drop log's columns as `simulate --out` writes them.
struct Recorder {
    names: Vec<String>,
    columns: Vec<Vec<f64>>,
}

impl Recorder {
    fn new(rig: &Rig) -> Recorder {
        let mut names = vec!["t".to_string(), "speed_rpm".to_string()];
        for b in &rig.backup_bearings {
            names.push(format!("{}_x", b.name));
            names.push(format!("{}_y", b.name));
        }
        for b in &rig.backup_bearings {
            names.push(format!("{}_race_speed_rpm", b.name));
            names.push(format!("{}_normal_force_n", b.name));
            names.push(format!("{}_penetration_m", b.name));
        }
        names.push("amb_on".into());
        let columns = vec![Vec::new(); names.len()];
        Recorder { names, columns }
    }

    fn sample(&mut self, s: &touchdown_sim::Sample) {
        let to_rpm = 30.0 / std::f64::consts::PI;
        let mut c = self.columns.iter_mut();
        let mut put = |v: f64| {
            if let Some(col) = c.next() {
                col.push(v);
            }
        };
        put(s.t_s);
        put(s.speed_rad_s * to_rpm);
        for p in &s.measured_backup_bearings {
            put(p[0]);
            put(p[1]);
        }
        for b in 0..s.backup_bearings.len() {
            put(s.race_speed_rad_s[b] * to_rpm);
            put(s.normal_force_n[b]);
            put(s.penetration_m[b]);
        }
        put(if s.amb_on { 1.0 } else { 0.0 });
    }
}

/// Simulates one drop: (summary as JSON text, log columns).
#[pyfunction]
#[pyo3(signature = (
    rig, *, speed_rpm, set, duration, delevitation_s, start, angle_deg, offset,
    offset_angle_deg, sensor_noise_m, adc_resolution_m, seed, delevitation_jitter_s, rtol,
    displacement_atol_m
))]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
fn simulate<'py>(
    py: Python<'py>,
    rig: PathBuf,
    speed_rpm: f64,
    set: Vec<String>,
    duration: f64,
    delevitation_s: f64,
    start: &str,
    angle_deg: Option<f64>,
    offset: f64,
    offset_angle_deg: Option<f64>,
    sensor_noise_m: f64,
    adc_resolution_m: Option<f64>,
    seed: u64,
    delevitation_jitter_s: f64,
    rtol: Option<f64>,
    displacement_atol_m: Option<f64>,
) -> PyResult<(String, Vec<(String, Bound<'py, PyArray1<f64>>)>)> {
    let rig = load_rig(&rig, &set)?;
    let start = match start {
        "equilibrium" => DropStart::Equilibrium,
        "centred" | "centered" => DropStart::Centred,
        s => {
            return Err(value_error(format!(
                "start {s:?}: must be \"equilibrium\" or \"centred\""
            )))
        }
    };
    let spec = DropSpec {
        speed_rpm,
        delevitation_s,
        duration_s: duration,
        seed,
        window: touchdown_sim::DEFAULT_WINDOW,
        rtol,
        displacement_atol_m,
        delevitation_jitter_s,
        start,
        angle_deg,
        offset,
        offset_angle_deg,
        sensor_noise_m,
        adc_resolution_m,
    };
    spec.check().map_err(value_error)?;
    let mut rec = Recorder::new(&rig);
    let t0 = std::time::Instant::now();
    let summary = py
        .detach(|| run_drop(&rig, &spec, |s| rec.sample(s)))
        .map_err(|e| {
            let msg = format!("simulation failed: {e}");
            match e {
                DropError::Spec(_)
                | DropError::NoBackupBearings
                | DropError::Sim(SimError::Scenario { .. })
                | DropError::Sim(SimError::Model(_)) => PyValueError::new_err(msg),
                _ => PyRuntimeError::new_err(msg),
            }
        })?;
    let mut v = summary.to_json();
    v["wall_s"] = serde_json::json!(t0.elapsed().as_secs_f64());
    let json = serde_json::to_string(&v).map_err(value_error)?;
    let log = rec
        .names
        .into_iter()
        .zip(rec.columns)
        .map(|(n, c)| (n, PyArray1::from_vec(py, c)))
        .collect();
    Ok((json, log))
}

/// The compiled part of the Python module `touchdown`.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(analyze, m)?)?;
    m.add_function(wrap_pyfunction!(sliding_vval, m)?)?;
    m.add_function(wrap_pyfunction!(read_log, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add(
        "DEFAULT_REGIME_WINDOW_S",
        touchdown_severity::DEFAULT_WINDOW_S,
    )?;
    m.add(
        "DEFAULT_WHIRL_TURNS",
        touchdown_severity::DEFAULT_WHIRL_TURNS,
    )?;
    m.add(
        "DEFAULT_DROP_DURATION_S",
        touchdown_sim::DEFAULT_DROP_DURATION_S,
    )?;
    m.add(
        "DEFAULT_DELEVITATION_S",
        touchdown_sim::DEFAULT_DELEVITATION_S,
    )?;
    Ok(())
}
