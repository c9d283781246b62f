//! The output folder of a study: `manifest.toml` (the study, the rig, the
//! code version, the shard) and `results.csv` (one row per finished run,
//! appended as soon as the run finishes, put in run order when the study's
//! runs are all done).
//!
//! A second invocation on the same folder skips the runs already in the
//! table, so an interrupted study resumes; a row torn by a kill mid-write is
//! dropped and its run done again. Shards' folders are joined by [`merge`],
//! which checks that every run is there exactly once.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use toml::Value;
use touchdown_severity::{clip, quote};

/// Why a results folder cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ResultsError {
    /// A file of the folder cannot be read or written.
    #[error("{path}: {error}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the system said.
        error: std::io::Error,
    },
    /// The folder holds the results of another study, rig or shard.
    #[error("{path}: this folder holds results of {what} {found}, not {wanted}")]
    OtherResults {
        /// The folder's manifest.
        path: PathBuf,
        /// What differs (`another study or rig`, `shard`).
        what: &'static str,
        /// The folder's (fingerprint, shard).
        found: String,
        /// This run's.
        wanted: String,
    },
    /// The folder holds something else (another study, a malformed row).
    #[error("{path}: {message}")]
    Invalid {
        /// The file or folder.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

/// A path written in a manifest, normalised as written
/// ([`crate::spec::lexical_normal`]).
fn normal_path_text(p: &str) -> String {
    crate::spec::lexical_normal(Path::new(p))
        .display()
        .to_string()
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> ResultsError + '_ {
    move |error| ResultsError::Io {
        path: path.to_path_buf(),
        error,
    }
}

/// What produced a results folder.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// The study's name.
    pub study: String,
    /// The study's fingerprint ([`crate::StudySpec::fingerprint`]): a folder
    /// only takes runs of the same study.
    pub fingerprint: String,
    /// The code that ran the runs ([`Manifest::code_version`]).
    pub code_version: String,
    /// `I/N`, or `merged`.
    pub shard: String,
    /// Runs in the whole study.
    pub runs_total: usize,
    /// Axis paths, in order.
    pub axes: Vec<String>,
    /// Whether each axis was a logarithmic range (plots use log axes).
    #[serde(default)]
    pub log_axes: Vec<bool>,
    /// `grid` or `zip`.
    #[serde(default)]
    pub combine: String,
    /// Metric names, in column order.
    pub metrics: Vec<String>,
    /// The rig the runs ran on (its text is `rig_text`).
    pub rig_path: String,
    /// The rig the study file names, when the runs ran on another
    /// (`study run --rig`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub study_rig_path: Option<String>,
    /// The study file's text.
    pub study_text: String,
    /// The rig file's text.
    pub rig_text: String,
}

impl Manifest {
    /// The version of this code: crate version and git commit.
    pub fn code_version() -> String {
        format!(
            "touchdown {} ({})",
            env!("CARGO_PKG_VERSION"),
            env!("TOUCHDOWN_GIT_COMMIT")
        )
    }

    fn read(path: &Path) -> Result<Manifest, ResultsError> {
        let text = std::fs::read_to_string(path).map_err(io(path))?;
        toml::from_str(&text).map_err(|e| ResultsError::Invalid {
            path: path.to_path_buf(),
            message: format!("not a study manifest: {e}"),
        })
    }

    fn write(&self, path: &Path) -> Result<(), ResultsError> {
        let text = toml::to_string(self).map_err(|e| ResultsError::Invalid {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        std::fs::write(path, text).map_err(io(path))
    }
}

/// Whether a run produced its metrics.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunStatus {
    /// The run produced its metrics.
    Ok,
    /// The run failed (its reason is recorded).
    Failed,
}

/// One row of the results table.
#[derive(Debug, Clone, PartialEq)]
pub struct RunRecord {
    /// Position in the whole study.
    pub index: usize,
    /// Grid point (or zip position).
    pub point: usize,
    /// Replicate of the point, from 0.
    pub replicate: usize,
    /// Seed the run used.
    pub seed: u64,
    /// Axis values as text, in axis order.
    pub values: Vec<String>,
    /// Whether the run produced its metrics.
    pub status: RunStatus,
    /// Why a failed run failed (empty when ok).
    pub reason: String,
    /// Metric values in manifest order (NaN where not computed).
    pub metrics: Vec<f64>,
}

/// An axis value as it is written in the table.
pub fn value_text(v: &Value) -> String {
    match v {
        Value::Float(f) => format!("{f}"),
        Value::Integer(i) => format!("{i}"),
        Value::String(s) => s.clone(),
        Value::Boolean(b) => format!("{b}"),
        other => other.to_string(),
    }
}

const FIXED: [&str; 4] = ["run", "point", "replicate", "seed"];

fn header(axes: &[String], metrics: &[String]) -> Vec<String> {
    FIXED
        .iter()
        .map(|s| s.to_string())
        .chain(axes.iter().cloned())
        .chain(["status".to_string(), "reason".to_string()])
        .chain(metrics.iter().cloned())
        .collect()
}

fn record_fields(r: &RunRecord) -> Vec<String> {
    let mut f = vec![
        r.index.to_string(),
        r.point.to_string(),
        r.replicate.to_string(),
        r.seed.to_string(),
    ];
    f.extend(r.values.iter().cloned());
    f.push(match r.status {
        RunStatus::Ok => "ok".into(),
        RunStatus::Failed => "failed".into(),
    });
    f.push(r.reason.clone());
    f.extend(r.metrics.iter().map(|m| {
        if m.is_nan() {
            String::new()
        } else {
            format!("{m}")
        }
    }));
    f
}

fn csv_line(fields: &[String]) -> Vec<u8> {
    let mut w = csv::WriterBuilder::new().from_writer(Vec::new());
    // Writing to a Vec cannot fail.
    let _ = w.write_record(fields);
    w.into_inner().unwrap_or_default()
}

/// Reads a results table; drops a torn last line (no newline) when `repair`.
fn read_table(path: &Path, repair: bool) -> Result<(Vec<String>, Vec<RunRecord>), ResultsError> {
    let mut bytes = Vec::new();
    File::open(path)
        .and_then(|mut f| f.read_to_end(&mut bytes))
        .map_err(io(path))?;
    if !bytes.is_empty() && bytes.last() != Some(&b'\n') {
        let keep = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |p| p + 1);
        bytes.truncate(keep);
        if repair {
            let f = OpenOptions::new()
                .write(true)
                .open(path)
                .map_err(io(path))?;
            f.set_len(keep as u64).map_err(io(path))?;
        }
    }
    let bad = |line: u64, message: String| ResultsError::Invalid {
        path: path.to_path_buf(),
        message: format!("line {line}: {message}"),
    };
    let mut rd = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_reader(bytes.as_slice());
    let head: Vec<String> = rd
        .headers()
        .map_err(|e| bad(1, e.to_string()))?
        .iter()
        .map(String::from)
        .collect();
    let status_col = head
        .iter()
        .position(|h| h == "status")
        .ok_or_else(|| bad(1, "no status column".into()))?;
    let n_axes = status_col - FIXED.len();
    let mut out = vec![];
    for (k, rec) in rd.records().enumerate() {
        let line = k as u64 + 2;
        let rec = rec.map_err(|e| bad(line, e.to_string()))?;
        let num = |i: usize| -> Result<u64, ResultsError> {
            rec.get(i)
                .and_then(|s| s.parse().ok())
                .ok_or_else(|| bad(line, format!("column {} is not a whole number", head[i])))
        };
        let metrics = (status_col + 2..rec.len())
            .map(|i| {
                let s = rec.get(i).unwrap_or("");
                if s.is_empty() {
                    Ok(f64::NAN)
                } else {
                    s.parse::<f64>().map_err(|_| {
                        bad(
                            line,
                            format!("column {}: {} is not a number", clip(&head[i]), quote(s)),
                        )
                    })
                }
            })
            .collect::<Result<Vec<_>, _>>()?;
        out.push(RunRecord {
            index: num(0)? as usize,
            point: num(1)? as usize,
            replicate: num(2)? as usize,
            seed: num(3)?,
            values: (0..n_axes)
                .map(|i| rec.get(FIXED.len() + i).unwrap_or("").to_string())
                .collect(),
            status: match rec.get(status_col) {
                Some("ok") => RunStatus::Ok,
                Some("failed") => RunStatus::Failed,
                other => {
                    return Err(bad(
                        line,
                        format!(
                            "status {} is neither ok nor failed",
                            quote(other.unwrap_or(""))
                        ),
                    ))
                }
            },
            reason: rec.get(status_col + 1).unwrap_or("").to_string(),
            metrics,
        });
    }
    Ok((head, out))
}

/// The results table of a study output folder, open for appending.
pub struct ResultsTable {
    path: PathBuf,
    file: File,
    done: BTreeMap<usize, RunStatus>,
}

impl ResultsTable {
    /// Opens (or creates) the folder `dir` for the study of `manifest`. A
    /// folder holding another study's results, or another shard's, is
    /// refused.
    pub fn open(dir: &Path, manifest: &Manifest) -> Result<ResultsTable, ResultsError> {
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        let mpath = dir.join("manifest.toml");
        if mpath.exists() {
            let old = Manifest::read(&mpath)?;
            let clash =
                |what: &'static str, found: &str, wanted: &str| ResultsError::OtherResults {
                    path: mpath.clone(),
                    what,
                    found: found.to_string(),
                    wanted: wanted.to_string(),
                };
            if old.fingerprint != manifest.fingerprint {
                return Err(clash(
                    "another study or rig",
                    &old.fingerprint,
                    &manifest.fingerprint,
                ));
            }
            if old.shard != manifest.shard {
                return Err(clash("shard", &old.shard, &manifest.shard));
            }
            // Runs of another build may differ: one table, one code version.
            if old.code_version != manifest.code_version {
                return Err(clash(
                    "another code version,",
                    &old.code_version,
                    &manifest.code_version,
                ));
            }
            if old.metrics != manifest.metrics {
                return Err(clash(
                    "other metrics",
                    &old.metrics.join(","),
                    &manifest.metrics.join(","),
                ));
            }
        } else {
            manifest.write(&mpath)?;
        }
        let path = dir.join("results.csv");
        let mut done = BTreeMap::new();
        if path.exists() && std::fs::metadata(&path).map_err(io(&path))?.len() > 0 {
            let (head, records) = read_table(&path, true)?;
            if head != header(&manifest.axes, &manifest.metrics) {
                return Err(ResultsError::Invalid {
                    path,
                    message: "the table's columns are not this study's".into(),
                });
            }
            for r in records {
                done.insert(r.index, r.status);
            }
        } else {
            std::fs::write(&path, csv_line(&header(&manifest.axes, &manifest.metrics)))
                .map_err(io(&path))?;
        }
        let mut file = OpenOptions::new()
            .append(true)
            .open(&path)
            .map_err(io(&path))?;
        file.seek(SeekFrom::End(0)).map_err(io(&path))?;
        Ok(ResultsTable { path, file, done })
    }

    /// Runs already in the table.
    pub fn done(&self) -> &BTreeMap<usize, RunStatus> {
        &self.done
    }

    /// Appends one run (one write, then flushed).
    pub fn append(&mut self, r: &RunRecord) -> Result<(), ResultsError> {
        let line = csv_line(&record_fields(r));
        self.file.write_all(&line).map_err(io(&self.path))?;
        self.file.flush().map_err(io(&self.path))?;
        self.done.insert(r.index, r.status);
        Ok(())
    }

    /// The results table's file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Rewrites the table with its rows in run order, once the runs are
    /// finished (they are appended in the order they finish, which depends
    /// on the threads). Written to a temporary file beside it, then renamed
    /// over it: a kill during the rewrite leaves the old table whole.
    pub fn into_run_order(self) -> Result<(), ResultsError> {
        let ResultsTable { path, file, .. } = self;
        drop(file);
        let (head, mut records) = read_table(&path, false)?;
        if records.windows(2).all(|w| w[0].index < w[1].index) {
            return Ok(());
        }
        records.sort_by_key(|r| r.index);
        let mut bytes = csv_line(&head);
        for r in &records {
            bytes.extend(csv_line(&record_fields(r)));
        }
        let tmp = path.with_extension("csv.sorting");
        std::fs::write(&tmp, bytes).map_err(io(&tmp))?;
        std::fs::rename(&tmp, &path).map_err(io(&path))
    }
}

/// Reads a finished (or partial) results folder.
pub fn read_results(dir: &Path) -> Result<(Manifest, Vec<RunRecord>), ResultsError> {
    let manifest = Manifest::read(&dir.join("manifest.toml"))?;
    let (_, records) = read_table(&dir.join("results.csv"), false)?;
    Ok((manifest, records))
}

/// Writes the results table of the folder `dir` also as
/// `results.parquet` (the CSV stays: it is what a resumed study appends
/// to): `run`, `point`, `replicate`, `seed`, the axes (numbers where every
/// value is one, else text), `status`, `reason`, then the metrics, each
/// numeric column with its unit in the field metadata (key `unit`, from the
/// column name). Returns the path written.
pub fn write_results_parquet(dir: &Path) -> Result<PathBuf, ResultsError> {
    use touchdown_droplog::TableColumn;
    let (m, records) = read_results(dir)?;
    let u64s = |f: &dyn Fn(&RunRecord) -> u64| TableColumn::U64(records.iter().map(f).collect());
    let mut columns: Vec<(String, TableColumn)> = vec![
        ("run".into(), u64s(&|r| r.index as u64)),
        ("point".into(), u64s(&|r| r.point as u64)),
        ("replicate".into(), u64s(&|r| r.replicate as u64)),
        ("seed".into(), u64s(&|r| r.seed)),
    ];
    for (i, axis) in m.axes.iter().enumerate() {
        let text: Vec<String> = records.iter().map(|r| r.values[i].clone()).collect();
        let numbers: Option<Vec<f64>> = text.iter().map(|t| t.parse::<f64>().ok()).collect();
        columns.push((
            axis.clone(),
            match numbers {
                Some(v) => TableColumn::F64(v),
                None => TableColumn::Text(text),
            },
        ));
    }
    columns.push((
        "status".into(),
        TableColumn::Text(
            records
                .iter()
                .map(|r| match r.status {
                    RunStatus::Ok => "ok".to_string(),
                    RunStatus::Failed => "failed".to_string(),
                })
                .collect(),
        ),
    ));
    columns.push((
        "reason".into(),
        TableColumn::Text(records.iter().map(|r| r.reason.clone()).collect()),
    ));
    for (k, metric) in m.metrics.iter().enumerate() {
        columns.push((
            metric.clone(),
            TableColumn::F64(records.iter().map(|r| r.metrics[k]).collect()),
        ));
    }
    let path = dir.join("results.parquet");
    let file = File::create(&path).map_err(io(&path))?;
    touchdown_droplog::write_parquet_table(std::io::BufWriter::new(file), &columns)
        .and_then(|mut w| w.flush())
        .map_err(io(&path))?;
    Ok(path)
}

/// What a merge found.
#[derive(Debug, Clone, PartialEq)]
pub struct MergeSummary {
    /// Runs in the merged table.
    pub runs: usize,
    /// Of those, failed.
    pub failed: usize,
}

/// Joins the folders of the shards of one study into `out`: the same study
/// (fingerprint), every run exactly once. Rows come out in run order.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<MergeSummary, ResultsError> {
    let first = dirs.first().ok_or_else(|| ResultsError::Invalid {
        path: out.to_path_buf(),
        message: "nothing to merge".into(),
    })?;
    let mut all: BTreeMap<usize, (RunRecord, PathBuf)> = BTreeMap::new();
    let mut manifest: Option<Manifest> = None;
    for d in dirs {
        let (m, records) = read_results(d)?;
        if let Some(m0) = &manifest {
            if m0.code_version != m.code_version {
                return Err(ResultsError::Invalid {
                    path: d.clone(),
                    message: format!(
                        "was made by {}, {} by {}: shards of one study must come from one build",
                        m.code_version,
                        first.display(),
                        m0.code_version
                    ),
                });
            }
            if m0.fingerprint != m.fingerprint || m0.metrics != m.metrics {
                return Err(ResultsError::Invalid {
                    path: d.clone(),
                    message: format!(
                        "holds another study than {} ({} vs {})",
                        first.display(),
                        m.fingerprint,
                        m0.fingerprint
                    ),
                });
            }
        }
        for r in records {
            if let Some((_, other)) = all.get(&r.index) {
                return Err(ResultsError::Invalid {
                    path: d.clone(),
                    message: format!("run {} is also in {}", r.index, other.display()),
                });
            }
            all.insert(r.index, (r, d.clone()));
        }
        manifest.get_or_insert(m);
    }
    let mut m = manifest.ok_or_else(|| ResultsError::Invalid {
        path: out.to_path_buf(),
        message: "nothing to merge".into(),
    })?;
    let missing: Vec<usize> = (0..m.runs_total).filter(|i| !all.contains_key(i)).collect();
    if !missing.is_empty() {
        let show: Vec<String> = missing.iter().take(10).map(usize::to_string).collect();
        return Err(ResultsError::Invalid {
            path: out.to_path_buf(),
            message: format!(
                "{} of {} runs are missing (runs {}{})",
                missing.len(),
                m.runs_total,
                show.join(", "),
                if missing.len() > 10 { ", ..." } else { "" }
            ),
        });
    }
    if let Some(&extra) = all.keys().find(|&&i| i >= m.runs_total) {
        return Err(ResultsError::Invalid {
            path: out.to_path_buf(),
            message: format!("run {extra} is beyond the study's {} runs", m.runs_total),
        });
    }
    std::fs::create_dir_all(out).map_err(io(out))?;
    m.shard = "merged".into();
    // As a study run of this code writes them.
    m.rig_path = normal_path_text(&m.rig_path);
    m.study_rig_path = m.study_rig_path.as_deref().map(normal_path_text);
    m.write(&out.join("manifest.toml"))?;
    let path = out.join("results.csv");
    let mut bytes = csv_line(&header(&m.axes, &m.metrics));
    let mut failed = 0;
    for (r, _) in all.values() {
        failed += usize::from(r.status == RunStatus::Failed);
        bytes.extend(csv_line(&record_fields(r)));
    }
    std::fs::write(&path, bytes).map_err(io(&path))?;
    Ok(MergeSummary {
        runs: all.len(),
        failed,
    })
}
