//! Evaluations kept on disk, so that an interrupted calibration resumes
//! without running again what it had run: one JSON line per evaluation in
//! `evaluations.jsonl` of the report folder, appended as each finishes.
//!
//! An evaluation's key hashes everything its result depends on: the code
//! version, the rig's text, the parameters' key paths, the ensemble size,
//! the observations (their drops, what they say, measured figures,
//! tolerances and weights) and the candidate's values (bit for bit). A
//! change to any of them misses the cache; the optimiser's settings (budget,
//! population, seed) are not in the key, so a longer run reuses a shorter
//! one's evaluations. A line that does not parse (a write cut short) is
//! skipped.

use crate::error::CalibrationError;
use crate::evaluate::Evaluation;
use crate::file::Calibration;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The cache file's name in the report folder.
pub(crate) const CACHE_FILE: &str = "evaluations.jsonl";

#[derive(Serialize, Deserialize)]
struct Line {
    key: String,
    evaluation: Evaluation,
}

/// FNV-1a, 64 bits, from `basis`.
fn fnv(basis: u64, bytes: &[u8]) -> u64 {
    let mut h = basis;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// 128 bits of hash as hex: two FNV-1a streams of different bases.
fn hash_hex(bytes: &[u8]) -> String {
    format!(
        "{:016x}{:016x}",
        fnv(0xcbf2_9ce4_8422_2325, bytes),
        fnv(0x6c62_272e_07bb_0142, bytes)
    )
}

/// The part of every key that the candidate's values do not change.
pub(crate) fn context(cal: &Calibration) -> String {
    let keys: Vec<&str> = cal.parameters.iter().map(|p| p.key.as_str()).collect();
    let drops: Vec<String> = cal
        .observations
        .iter()
        .map(|o| format!("{:?}", o.drop))
        .collect();
    // Debug text: every field, floats exactly (shortest round-trip form).
    let observations = format!("{:?}", cal.observations);
    let text = format!(
        "calibration cache 1\n{}\n{}\n{keys:?}\n{}\n{drops:?}\n{observations}",
        touchdown_study::Manifest::code_version(),
        cal.rig_text,
        cal.ensemble
    );
    hash_hex(text.as_bytes())
}

/// The key of `values` in `context`.
pub(crate) fn key(context: &str, values: &[f64]) -> String {
    let mut text = context.to_string();
    for v in values {
        text.push_str(&format!(" {:016x}", v.to_bits()));
    }
    hash_hex(text.as_bytes())
}

/// The evaluations on disk and the file they are appended to.
pub(crate) struct Cache {
    path: PathBuf,
    context: String,
    known: Mutex<HashMap<String, Evaluation>>,
    file: Mutex<File>,
}

impl Cache {
    /// Opens (creating) the cache in folder `dir` for calibration `cal`.
    pub fn open(dir: &Path, cal: &Calibration) -> Result<Cache, CalibrationError> {
        let path = dir.join(CACHE_FILE);
        let write_err = |source| CalibrationError::Write {
            path: path.clone(),
            source,
        };
        std::fs::create_dir_all(dir).map_err(|source| CalibrationError::Write {
            path: dir.to_path_buf(),
            source,
        })?;
        let mut known = HashMap::new();
        let mut skipped_lines = 0;
        if path.exists() {
            let f = File::open(&path).map_err(|source| CalibrationError::Read {
                path: path.clone(),
                source,
            })?;
            for line in BufReader::new(f).lines() {
                let line = line.map_err(|source| CalibrationError::Read {
                    path: path.clone(),
                    source,
                })?;
                match serde_json::from_str::<Line>(&line) {
                    Ok(l) => {
                        known.insert(l.key, l.evaluation);
                    }
                    Err(_) if line.trim().is_empty() => {}
                    Err(_) => skipped_lines += 1,
                }
            }
        }
        let mut file = OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
            .map_err(write_err)?;
        // A line cut short by an interruption must not swallow the next.
        if skipped_lines > 0 {
            file.write_all(b"\n").map_err(write_err)?;
        }
        Ok(Cache {
            context: context(cal),
            path,
            known: Mutex::new(known),
            file: Mutex::new(file),
        })
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The evaluation of `values`, if the cache has it.
    pub fn get(&self, values: &[f64]) -> Option<Evaluation> {
        let k = key(&self.context, values);
        self.known.lock().ok()?.get(&k).cloned()
    }

    /// Keeps `e` and appends it to the file (flushed: an interruption
    /// after this keeps it).
    pub fn put(&self, e: &Evaluation) -> Result<(), CalibrationError> {
        let k = key(&self.context, &e.values);
        let line = serde_json::to_string(&Line {
            key: k.clone(),
            evaluation: e.clone(),
        })
        .map_err(|err| CalibrationError::Write {
            path: self.path.clone(),
            source: std::io::Error::other(err),
        })?;
        {
            let mut f = self.file.lock().map_err(|_| CalibrationError::Write {
                path: self.path.clone(),
                source: std::io::Error::other("cache lock poisoned"),
            })?;
            f.write_all(line.as_bytes())
                .and_then(|_| f.write_all(b"\n"))
                .and_then(|_| f.flush())
                .map_err(|source| CalibrationError::Write {
                    path: self.path.clone(),
                    source,
                })?;
        }
        if let Ok(mut m) = self.known.lock() {
            m.insert(k, e.clone());
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    /// A cached objective must read back bit for bit: the optimiser ranks
    /// candidates by it, and ties among equal regime scores are common, so
    /// one ulp of difference sends a resumed calibration down another path
    /// (and re-runs what it had). serde_json's default float parser may be
    /// one ulp off; the workspace enables its `float_roundtrip` feature.
    #[test]
    fn objectives_read_back_bit_for_bit() {
        let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
        let mut off = 0;
        for _ in 0..100_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            // Objectives are sums of squares of residuals: finite, positive,
            // of any magnitude.
            let v = f64::from_bits(x >> 2);
            if !v.is_finite() {
                continue;
            }
            let text = serde_json::to_string(&v).unwrap();
            let back: f64 = serde_json::from_str(&text).unwrap();
            if back.to_bits() != v.to_bits() {
                off += 1;
            }
        }
        assert_eq!(off, 0, "{off} floats did not read back exactly");
    }
}
