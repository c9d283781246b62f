//! Study files (`configs/studies/*.toml`).
//!
//! ```toml
//! name = "support stiffness x damping"
//! rig = "../rigs/default.toml"      # relative to the study file; another
//!                                   # rig can replace it (`from_file_on`)
//! combine = "grid"                  # or "zip"
//! replicates = 1                    # runs per grid point, seeded perturbations
//! seed = 1                          # the drops' seed (or `seed` in [scenario])
//!
//! [scenario]                        # the drop, as `touchdown simulate` takes it
//! speed_rpm = 5000.0                # (touchdown_sim::DropSpec: delevitation_s,
//!                                   # duration_s, seed, window, ...)
//!
//! [[axes]]
//! path = "backup_bearings[*].support_stiffness_n_m"
//! log = { from = 1e6, to = 1e8, count = 20 }
//!
//! [[axes]]
//! path = "scenario.speed_rpm"
//! values = [2000.0, 4000.0, 6000.0]
//! ```

use serde::Deserialize;
use std::path::{Path, PathBuf};
use toml::{Table, Value};
use touchdown_severity::{clip, quote};
use touchdown_sim::toml_error_text;
use touchdown_sim::{apply, rig_with_overrides};
use touchdown_sim::{count_text, human_bytes, MAX_STUDY_RUNS};

/// A study file that cannot run, with what is wrong.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// The study file cannot be read.
    #[error("cannot read {path}: {error}")]
    Io {
        /// The study file.
        path: PathBuf,
        /// What the system said.
        error: std::io::Error,
    },
    /// The study is malformed or one of its values is not valid for the rig
    /// or scenario (the message names the key).
    #[error("{path}: {message}")]
    Invalid {
        /// The study file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

/// How axes combine.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Combine {
    /// Every combination (the first axis varies slowest).
    #[default]
    Grid,
    /// The i-th values of all axes together (axes of equal length).
    Zip,
}

/// A linear range's value without the last bits of rounding error of
/// `from + u (to - from)`: the nearest double to `v` rounded to 12
/// significant digits (0.075, not 0.07500000000000001), and 0 where `v` is
/// zero but for rounding (below 1e-12 of the range's `scale`).
fn tidy(v: f64, scale: f64) -> f64 {
    if v.abs() < scale * 1e-12 {
        return 0.0;
    }
    format!("{v:.11e}").parse().unwrap_or(v)
}

/// A range of values: `count` values from `from` to `to` (both included),
/// evenly spaced, or for `log` evenly spaced in `ln`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Range {
    /// First value.
    pub from: f64,
    /// Last value.
    pub to: f64,
    /// Number of values (at least 1).
    pub count: usize,
}

/// The values of an axis, as written.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxisValues {
    /// Key path into the rig (as `simulate --set`) or the scenario
    /// (`scenario.KEY`).
    pub path: String,
    /// An explicit list of values.
    #[serde(default)]
    pub values: Option<Vec<Value>>,
    /// A linear range.
    #[serde(default)]
    pub linear: Option<Range>,
    /// A logarithmic range.
    #[serde(default)]
    pub log: Option<Range>,
}

/// An axis with its values expanded.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// Key path into the rig or the scenario (`scenario.KEY`).
    pub path: String,
    /// The values, in order.
    pub values: Vec<Value>,
    /// Whether the values were a logarithmic range (plots use a log axis).
    pub logarithmic: bool,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct StudyFile {
    #[serde(default)]
    name: Option<String>,
    rig: PathBuf,
    #[serde(default)]
    combine: Combine,
    #[serde(default = "one")]
    replicates: usize,
    #[serde(default)]
    seed: u64,
    #[serde(default)]
    scenario: Table,
    axes: Vec<AxisValues>,
}

fn one() -> usize {
    1
}

/// A checked study.
#[derive(Debug, Clone, PartialEq)]
pub struct StudySpec {
    /// The study's name (the file's `name =`, else `study`).
    pub name: String,
    /// The study file as read (kept in the manifest).
    pub text: String,
    /// The rig the study runs on: the study file's `rig =`, or the rig
    /// given instead ([`StudySpec::from_file_on`]).
    pub rig_path: PathBuf,
    /// The rig file's text.
    pub rig_text: String,
    /// The rig the study file names, when the study runs on another.
    pub replaced_rig_path: Option<PathBuf>,
    /// How the axes combine.
    pub combine: Combine,
    /// Runs per grid point, each with seeded perturbations.
    pub replicates: usize,
    /// The study seed: every run's seed derives from it.
    pub seed: u64,
    /// The base drop scenario (`[scenario]`), before the axes.
    pub scenario: Table,
    /// The axes, in order.
    pub axes: Vec<Axis>,
}

/// The prefix of axis paths into the scenario.
pub const SCENARIO_PREFIX: &str = "scenario.";

impl Axis {
    fn expand(a: &AxisValues) -> Result<Axis, String> {
        let given = [a.values.is_some(), a.linear.is_some(), a.log.is_some()]
            .iter()
            .filter(|&&b| b)
            .count();
        if given != 1 {
            return Err(format!(
                "axis {}: give exactly one of values = [...], linear = {{...}}, log = {{...}}",
                clip(&a.path)
            ));
        }
        let range = |r: &Range, log: bool| -> Result<Vec<Value>, String> {
            if r.count == 0 {
                return Err(format!("axis {}: count must be >= 1", clip(&a.path)));
            }
            if !(r.from.is_finite() && r.to.is_finite()) {
                return Err(format!(
                    "axis {}: range bounds must be finite",
                    clip(&a.path)
                ));
            }
            if log && !(r.from > 0.0 && r.to > 0.0) {
                return Err(format!(
                    "axis {}: a log range needs bounds > 0",
                    clip(&a.path)
                ));
            }
            let n = r.count;
            Ok((0..n)
                .map(|i| {
                    let u = if n == 1 {
                        0.0
                    } else {
                        i as f64 / (n - 1) as f64
                    };
                    let v = if log {
                        (r.from.ln() + u * (r.to.ln() - r.from.ln())).exp()
                    } else {
                        tidy(r.from + u * (r.to - r.from), r.from.abs().max(r.to.abs()))
                    };
                    // Exact end points.
                    let v = if i == 0 {
                        r.from
                    } else if i == n - 1 {
                        r.to
                    } else {
                        v
                    };
                    Value::Float(v)
                })
                .collect())
        };
        let (values, logarithmic) = match (&a.values, &a.linear, &a.log) {
            (Some(v), _, _) => (v.clone(), false),
            (_, Some(r), _) => (range(r, false)?, false),
            (_, _, Some(r)) => (range(r, true)?, true),
            _ => unreachable!("checked above"),
        };
        if values.is_empty() {
            return Err(format!("axis {}: no values", clip(&a.path)));
        }
        Ok(Axis {
            path: a.path.clone(),
            values,
            logarithmic,
        })
    }

    /// Whether the axis addresses the scenario (else the rig).
    pub fn is_scenario(&self) -> bool {
        self.path.starts_with(SCENARIO_PREFIX)
    }
}

impl AxisValues {
    /// How many values the axis has, before they are listed.
    fn len(&self) -> usize {
        match (&self.values, &self.linear, &self.log) {
            (Some(v), _, _) => v.len(),
            (_, Some(r), _) | (_, _, Some(r)) => r.count,
            _ => 0,
        }
    }
}

/// Refuses a study of more than [`MAX_STUDY_RUNS`] runs (or an axis of more
/// values) from the counts alone, before a value is listed or a run
/// planned: `count = 1000000000` must be a message, not an allocation.
fn check_size(file: &StudyFile) -> Result<(), String> {
    let per_run =
        std::mem::size_of::<crate::plan::Run>() + file.axes.len() * std::mem::size_of::<Value>();
    for a in &file.axes {
        let n = a.len();
        if n > MAX_STUDY_RUNS {
            return Err(format!(
                "axis {}: {n} values ({} to list them), more than the {MAX_STUDY_RUNS} runs a study may have",
                quote(&a.path),
                human_bytes(n as f64 * std::mem::size_of::<Value>() as f64),
            ));
        }
    }
    let lens: Vec<f64> = file.axes.iter().map(|a| a.len() as f64).collect();
    let points = match file.combine {
        Combine::Grid => lens.iter().product::<f64>(),
        Combine::Zip => lens.iter().copied().fold(0.0, f64::max),
    };
    let runs = points * file.replicates as f64;
    if runs > MAX_STUDY_RUNS as f64 {
        let shape: Vec<String> = lens.iter().map(|n| n.to_string()).collect();
        let how = match file.combine {
            Combine::Grid => format!("a {} grid", shape.join(" x ")),
            Combine::Zip => format!("{points} zipped points"),
        };
        return Err(format!(
            "{how} times replicates = {} is {} runs ({} to plan them, before any rig or scenario is prepared), more than the {MAX_STUDY_RUNS} a study may have: split it into several study files",
            file.replicates,
            count_text(runs),
            human_bytes(runs * per_run as f64),
        ));
    }
    Ok(())
}

impl StudySpec {
    /// Reads and checks a study file. `check_scenario` validates a scenario
    /// table (the simulator's rules); every axis value is tried against the
    /// base rig or scenario, so a study that would fail on one of its runs
    /// fails here, before anything runs.
    pub fn from_file(
        path: &Path,
        check_scenario: &dyn Fn(&Table) -> Result<(), String>,
    ) -> Result<StudySpec, StudyError> {
        StudySpec::from_file_on(path, None, check_scenario)
    }

    /// As [`StudySpec::from_file`], on the rig file `rig` (as given, not
    /// relative to the study file) instead of the one the study's `rig =`
    /// names, when `rig` is given. The axes must address keys of that rig.
    pub fn from_file_on(
        path: &Path,
        rig: Option<&Path>,
        check_scenario: &dyn Fn(&Table) -> Result<(), String>,
    ) -> Result<StudySpec, StudyError> {
        let text = std::fs::read_to_string(path).map_err(|error| StudyError::Io {
            path: path.to_path_buf(),
            error,
        })?;
        let base = path.parent().unwrap_or(Path::new("."));
        StudySpec::from_str_on(&text, base, rig, check_scenario).map_err(|message| {
            StudyError::Invalid {
                path: path.to_path_buf(),
                message,
            }
        })
    }

    /// Parses and checks study text; relative rig paths are relative to
    /// `base_dir`.
    pub fn from_str(
        text: &str,
        base_dir: &Path,
        check_scenario: &dyn Fn(&Table) -> Result<(), String>,
    ) -> Result<StudySpec, String> {
        StudySpec::from_str_on(text, base_dir, None, check_scenario)
    }

    /// As [`StudySpec::from_str`], on the rig file `rig` instead of the
    /// study's own when given.
    pub fn from_str_on(
        text: &str,
        base_dir: &Path,
        rig: Option<&Path>,
        check_scenario: &dyn Fn(&Table) -> Result<(), String>,
    ) -> Result<StudySpec, String> {
        let de = toml::Deserializer::parse(text).map_err(|e| toml_error_text(text, &e))?;
        let file: StudyFile = serde_path_to_error::deserialize(de).map_err(|e| {
            let path = e.path().to_string();
            format!("{}: {}", clip(&path), clip(e.inner().message()))
        })?;
        let named = lexical_normal(&base_dir.join(&file.rig));
        let (rig_path, replaced_rig_path) = match rig {
            Some(r) => (lexical_normal(r), Some(named)),
            None => (named, None),
        };
        let rig_text = std::fs::read_to_string(&rig_path).map_err(|e| match rig {
            Some(_) => format!(
                "rig {} (instead of the study's rig = {}): cannot read it: {e}",
                clip(&rig_path.display().to_string()),
                quote(&file.rig.to_string_lossy()),
            ),
            None => format!(
                "rig = {}: cannot read {}: {e}",
                quote(&file.rig.to_string_lossy()),
                clip(&rig_path.display().to_string())
            ),
        })?;
        rig_with_overrides(&rig_text, &[])
            .map_err(|e| format!("rig {}: {e}", clip(&rig_path.display().to_string())))?;
        check_scenario(&file.scenario).map_err(|e| format!("[scenario]: {e}"))?;
        if file.axes.is_empty() {
            return Err("a study needs at least one [[axes]]".into());
        }
        if file.replicates == 0 {
            return Err("replicates must be >= 1".into());
        }
        check_size(&file)?;
        let axes = file
            .axes
            .iter()
            .map(Axis::expand)
            .collect::<Result<Vec<_>, _>>()?;
        for (i, a) in axes.iter().enumerate() {
            if axes[..i].iter().any(|b| b.path == a.path) {
                return Err(format!("axis {} is given twice", clip(&a.path)));
            }
        }
        if file.combine == Combine::Zip {
            let n = axes[0].values.len();
            if let Some(b) = axes.iter().find(|a| a.values.len() != n) {
                return Err(format!(
                    "zipped axes must be of equal length: {} has {n} values, {} has {}",
                    clip(&axes[0].path),
                    clip(&b.path),
                    b.values.len()
                ));
            }
        }
        // Try every value of every axis on its own against the base.
        for a in &axes {
            for v in &a.values {
                if let Some(key) = a.path.strip_prefix(SCENARIO_PREFIX) {
                    let mut sc = file.scenario.clone();
                    apply(&mut sc, key, v).map_err(|e| format!("axis {}: {e}", clip(&a.path)))?;
                    check_scenario(&sc).map_err(|e| {
                        format!("axis {} = {}: {e}", clip(&a.path), clip(&v.to_string()))
                    })?;
                } else {
                    rig_with_overrides(&rig_text, &[(a.path.clone(), v.clone())]).map_err(|e| {
                        format!("axis {} = {}: {e}", clip(&a.path), clip(&v.to_string()))
                    })?;
                }
            }
        }
        Ok(StudySpec {
            name: file.name.clone().unwrap_or_else(|| "study".into()),
            text: text.to_string(),
            rig_path,
            rig_text,
            replaced_rig_path,
            combine: file.combine,
            replicates: file.replicates,
            seed: file.seed,
            scenario: file.scenario,
            axes,
        })
    }

    /// A fingerprint of what the study computes (study and rig text), to
    /// tell results of another study apart (FNV-1a, 64 bit).
    pub fn fingerprint(&self) -> String {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for b in self.text.bytes().chain([0u8]).chain(self.rig_text.bytes()) {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
        format!("{h:016x}")
    }
}

/// `path` with its `.` components dropped and each `..` taking away the
/// name before it, as written (no file system access, so symbolic links
/// are not followed; a relative path stays relative): the rig
/// `configs/studies/../rigs/default.toml` is `configs/rigs/default.toml`.
/// A `..` with no name before it stays (`../rigs`); above the root is the
/// root; nothing left is `.`.
pub fn lexical_normal(path: &Path) -> PathBuf {
    use std::path::Component;
    let mut out: Vec<Component> = Vec::new();
    for c in path.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => match out.last() {
                Some(Component::Normal(_)) => {
                    out.pop();
                }
                Some(Component::RootDir | Component::Prefix(_)) => {}
                _ => out.push(c),
            },
            c => out.push(c),
        }
    }
    if out.is_empty() {
        PathBuf::from(".")
    } else {
        out.iter().collect()
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn rig_paths_are_normalised_as_written() {
        let n = |p: &str| lexical_normal(Path::new(p)).display().to_string();
        assert_eq!(
            n("configs/studies/../rigs/default.toml"),
            "configs/rigs/default.toml"
        );
        assert_eq!(n("./a/./b/../c.toml"), "a/c.toml");
        assert_eq!(n("../rigs/x.toml"), "../rigs/x.toml");
        assert_eq!(n("a/../../x.toml"), "../x.toml");
        assert_eq!(n("/../x.toml"), "/x.toml");
        assert_eq!(n("/work/golden/../main/r.toml"), "/work/main/r.toml");
        assert_eq!(n("a/.."), ".");
    }

    use super::*;

    fn axis(range: &str) -> Vec<f64> {
        let a: AxisValues = toml::from_str(&format!("path = \"x\"\n{range}")).unwrap();
        Axis::expand(&a)
            .unwrap()
            .values
            .iter()
            .map(|v| v.as_float().unwrap())
            .collect()
    }

    #[test]
    fn ranges_are_evenly_spaced_with_exact_decimals() {
        // 0.05, 0.075, ..., 0.4: each the double nearest to the decimal
        // (50 + 25 k) / 1000 (one correctly rounded division).
        let v = axis("linear = { from = 0.05, to = 0.4, count = 15 }");
        let exact: Vec<f64> = (0..15).map(|k| (50 + 25 * k) as f64 / 1000.0).collect();
        assert_eq!(v, exact);
        assert_eq!(
            axis("linear = { from = -0.3, to = 0.3, count = 3 }"),
            [-0.3, 0.0, 0.3]
        );
        let v = axis("linear = { from = 0.0, to = 345.0, count = 24 }");
        assert_eq!(v, (0..24).map(|k| 15.0 * k as f64).collect::<Vec<_>>());
        // Thirds stay thirds (to 12 digits, the nearest double of that).
        let v = axis("linear = { from = 1.0, to = 2.0, count = 4 }");
        assert!((v[1] - 4.0 / 3.0).abs() < 1e-11 && v[3] == 2.0, "{v:?}");
        // A log range: a constant ratio, exact end points.
        let v = axis("log = { from = 1e6, to = 1e8, count = 20 }");
        assert_eq!((v[0], v[19]), (1e6, 1e8));
        let ratio = 100f64.powf(1.0 / 19.0);
        for w in v.windows(2) {
            assert!((w[1] / w[0] - ratio).abs() < 1e-12 * ratio);
        }
        assert_eq!(axis("linear = { from = 2.5, to = 7.0, count = 1 }"), [2.5]);
    }
}
