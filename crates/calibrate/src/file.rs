//! Calibration files: the rig to start from, the parameters to fit, the
//! observations, and the optimiser's budget; checked whole before anything
//! runs, every refusal naming the file, the key and what is wrong.

use crate::error::CalibrationError;
use crate::figures::{regime_times, BearingDrop, DropFigures, Impacts};
use crate::observation::{Figure, FigureMatch, Observation, Observed, Tolerance};
use crate::parameter::{Parameter, Scale};
use crate::sequence::{step_regime, Step, ANY};
use serde::de::DeserializeOwned;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use toml::{Table, Value};
use touchdown_droplog::{analyze, AnalyzeOptions, BearingSpec, Clearances, LengthUnit};
use touchdown_droplog::{LogError, SampleObserver};
use touchdown_sim::rig_with_overrides;
use touchdown_sim::{DropSpec, Rig};
use touchdown_study::lexical_normal;

/// The optimiser's settings (`[optimiser]`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Optimiser {
    /// Evaluations of the fit (the profiles come on top), default 150.
    #[serde(default = "default_evaluations")]
    pub max_evaluations: usize,
    /// Candidates per generation (default CMA-ES's `4 + 3 ln n`).
    #[serde(default)]
    pub population: Option<usize>,
    /// Initial step in normalised coordinates (the bounds span 1), default
    /// 0.3.
    #[serde(default = "default_step")]
    pub initial_step: f64,
    /// Seed of the optimiser's sampling, default 1.
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Points of each parameter's profile across its bounds, default 9.
    #[serde(default = "default_profile_points")]
    pub profile_points: usize,
    /// The rise of the objective above its best that counts as a worse
    /// fit, for the profiles: a parameter whose profile stays within it
    /// over its whole bounds is not constrained. Default 0.1.
    #[serde(default = "default_profile_rise")]
    pub profile_rise: f64,
}

fn default_evaluations() -> usize {
    150
}
fn default_step() -> f64 {
    0.3
}
fn default_seed() -> u64 {
    1
}
fn default_profile_points() -> usize {
    9
}
fn default_profile_rise() -> f64 {
    0.1
}

impl Default for Optimiser {
    fn default() -> Self {
        Optimiser {
            max_evaluations: default_evaluations(),
            population: None,
            initial_step: default_step(),
            seed: default_seed(),
            profile_points: default_profile_points(),
            profile_rise: default_profile_rise(),
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFile {
    #[serde(default)]
    name: Option<String>,
    rig: String,
    #[serde(default)]
    output_rig: Option<String>,
    #[serde(default)]
    report: Option<String>,
    #[serde(default = "one")]
    ensemble: u64,
    #[serde(default)]
    scenario: Table,
    #[serde(default)]
    optimiser: Optimiser,
    #[serde(default)]
    parameters: Vec<RawParameter>,
    #[serde(default)]
    observations: Vec<Table>,
}

fn one() -> u64 {
    1
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawParameter {
    key: String,
    min: f64,
    max: f64,
    scale: Scale,
    #[serde(default)]
    start: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawStep {
    regime: String,
    #[serde(default)]
    min_s: Option<f64>,
    #[serde(default)]
    max_s: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSequence {
    speed_rpm: f64,
    bearing: String,
    sequence: Vec<RawStep>,
    #[serde(default)]
    label: Option<String>,
    #[serde(default)]
    weight: Option<f64>,
    #[serde(default)]
    scenario: Table,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFigure {
    #[serde(default)]
    tolerance: Option<f64>,
    #[serde(default)]
    relative: Option<f64>,
    #[serde(default)]
    weight: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLog {
    log: String,
    #[serde(default)]
    speed_rpm: Option<f64>,
    #[serde(default)]
    label: Option<String>,
    #[serde(default)]
    weight: Option<f64>,
    #[serde(default)]
    scenario: Table,
    /// `NAME=XCOL,YCOL`, as `analyze --bearing`.
    #[serde(default)]
    bearings: Vec<String>,
    /// Radial clearance, m: one for all, or a table by bearing; default the
    /// rig's.
    #[serde(default)]
    clearance_m: Option<Value>,
    #[serde(default)]
    length_unit: Option<String>,
    #[serde(default)]
    time_column: Option<String>,
    #[serde(default)]
    amb_column: Option<String>,
    #[serde(default)]
    fs_hz: Option<f64>,
    /// `"delevitation"` (default) or a time, s.
    #[serde(default)]
    start: Option<Value>,
    /// `"ccw"` (default) or `"cw"`.
    #[serde(default)]
    spin: Option<String>,
    #[serde(default)]
    figures: Option<BTreeMap<String, RawFigure>>,
}

/// A calibration, read and checked: everything but the running.
#[derive(Debug, Clone)]
pub struct Calibration {
    /// The calibration file.
    pub path: PathBuf,
    /// The calibration's name (the file's `name`, else its file stem).
    pub name: String,
    /// The rig file it starts from.
    pub rig_path: PathBuf,
    /// The rig file's text, as read.
    pub rig_text: String,
    /// Where the calibrated rig goes (from the file, relative to it).
    pub output_rig: Option<PathBuf>,
    /// The report folder (from the file, relative to it).
    pub report: Option<PathBuf>,
    /// Members of each drop's ensemble.
    pub ensemble: u64,
    /// The optimiser's settings (`[optimiser]`).
    pub optimiser: Optimiser,
    /// The fitted parameters (`[[parameters]]`), in the file's order.
    pub parameters: Vec<Parameter>,
    /// What was seen in the drops (`[[observations]]`), in the file's order.
    pub observations: Vec<Observation>,
}

impl Calibration {
    /// Reads and checks the calibration file at `path`: the rig it names,
    /// every key path (applied at both bounds and the start), every
    /// observation (regime names, bearings, logs read and analysed).
    pub fn from_file(path: &Path) -> Result<Calibration, CalibrationError> {
        let text = std::fs::read_to_string(path).map_err(|source| CalibrationError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Calibration::from_str_at(&text, path)
    }

    /// As [`Calibration::from_file`], from `text` said to be at `path`
    /// (relative paths in it are relative to `path`'s folder).
    pub fn from_str_at(text: &str, path: &Path) -> Result<Calibration, CalibrationError> {
        let invalid = |key: &str, reason: String| CalibrationError::Invalid {
            file: path.to_path_buf(),
            key: key.to_string(),
            reason,
        };
        let doc: Table = text
            .parse()
            .map_err(|e: toml::de::Error| invalid("", format!("not TOML: {}", e.message())))?;
        let raw: RawFile = typed(Value::Table(doc), "").map_err(|(k, r)| invalid(&k, r))?;
        let dir = path.parent().unwrap_or(Path::new("."));
        let rig_path = lexical_normal(&dir.join(&raw.rig));
        let rig_text = std::fs::read_to_string(&rig_path)
            .map_err(|e| invalid("rig", format!("cannot read {}: {e}", rig_path.display())))?;
        let rig = Rig::from_toml_str(&rig_text)
            .map_err(|e| invalid("rig", format!("{}: {e}", rig_path.display())))?;
        if raw.ensemble == 0 || raw.ensemble > 1000 {
            return Err(invalid(
                "ensemble",
                format!("members per drop must be 1 to 1000, got {}", raw.ensemble),
            ));
        }
        let o = &raw.optimiser;
        if o.max_evaluations == 0 {
            return Err(invalid("optimiser.max_evaluations", "must be >= 1".into()));
        }
        if o.population.is_some_and(|p| p < 2) {
            return Err(invalid("optimiser.population", "must be >= 2".into()));
        }
        if !(o.initial_step > 0.0 && o.initial_step <= 1.0) {
            return Err(invalid(
                "optimiser.initial_step",
                format!(
                    "a step in normalised coordinates in (0, 1], got {}",
                    o.initial_step
                ),
            ));
        }
        if o.profile_points < 3 {
            return Err(invalid("optimiser.profile_points", "must be >= 3".into()));
        }
        if !(o.profile_rise > 0.0 && o.profile_rise.is_finite()) {
            return Err(invalid("optimiser.profile_rise", "must be > 0".into()));
        }
        if raw.scenario.contains_key("speed_rpm") {
            return Err(invalid(
                "scenario.speed_rpm",
                "each observation gives its drop speed".into(),
            ));
        }
        if raw.parameters.is_empty() {
            return Err(invalid("parameters", "no parameters to fit".into()));
        }
        let mut parameters = Vec::new();
        for (i, p) in raw.parameters.iter().enumerate() {
            let key = |k: &str| format!("parameters[{i}].{k}");
            if parameters.iter().any(|q: &Parameter| q.key == p.key) {
                return Err(invalid(&key("key"), format!("{} is fitted twice", p.key)));
            }
            let par = Parameter {
                key: p.key.clone(),
                min: p.min,
                max: p.max,
                scale: p.scale,
                start: p
                    .start
                    .unwrap_or_else(|| Parameter::middle(p.min, p.max, p.scale)),
            };
            par.check().map_err(|(k, r)| invalid(&key(k), r))?;
            for (what, v) in [("min", par.min), ("max", par.max), ("start", par.start)] {
                rig_with_overrides(&rig_text, &[par.set(v)]).map_err(|e| {
                    invalid(
                        &key(if what == "start" || p.start.is_none() && what == "min" {
                            "key"
                        } else {
                            what
                        }),
                        format!("{} = {v} ({what}) on {}: {e}", p.key, rig_path.display()),
                    )
                })?;
            }
            parameters.push(par);
        }
        if raw.observations.is_empty() {
            return Err(invalid("observations", "nothing to fit to".into()));
        }
        let mut observations = Vec::new();
        for (i, t) in raw.observations.into_iter().enumerate() {
            let at = format!("observations[{i}]");
            let obs = if t.contains_key("log") {
                let r: RawLog = typed(Value::Table(t), &at).map_err(|(k, r)| invalid(&k, r))?;
                log_observation(r, &at, dir, &rig, &raw.scenario, &invalid)?
            } else if t.contains_key("sequence") {
                let r: RawSequence =
                    typed(Value::Table(t), &at).map_err(|(k, r)| invalid(&k, r))?;
                sequence_observation(r, &at, &rig, &raw.scenario, &invalid)?
            } else {
                return Err(invalid(
                    &at,
                    "neither `sequence` (the regimes seen at a bearing) nor `log` (a measured drop log)".into(),
                ));
            };
            obs.drop
                .check_on(&rig)
                .map_err(|r| invalid(&format!("{at}.scenario"), r))?;
            observations.push(obs);
        }
        Ok(Calibration {
            path: path.to_path_buf(),
            name: raw.name.unwrap_or_else(|| {
                path.file_stem()
                    .map_or("calibration".into(), |s| s.to_string_lossy().into_owned())
            }),
            rig_path,
            rig_text,
            output_rig: raw.output_rig.map(|p| lexical_normal(&dir.join(p))),
            report: raw.report.map(|p| lexical_normal(&dir.join(p))),
            ensemble: raw.ensemble,
            optimiser: raw.optimiser,
            parameters,
            observations,
        })
    }
}

/// Deserialises `v`, the error as `(key path under `at`, reason)`.
fn typed<T: DeserializeOwned>(v: Value, at: &str) -> Result<T, (String, String)> {
    serde_path_to_error::deserialize::<_, T>(v).map_err(|e| {
        let inner = e.path().to_string();
        let key = match (at.is_empty(), inner == ".") {
            (_, true) => at.to_string(),
            (true, false) => inner,
            (false, false) => format!("{at}.{inner}"),
        };
        (key, e.into_inner().message().to_string())
    })
}

fn weight_of(w: Option<f64>, key: &str) -> Result<f64, (String, String)> {
    let w = w.unwrap_or(1.0);
    if w >= 0.0 && w.is_finite() {
        Ok(w)
    } else {
        Err((key.to_string(), format!("must be >= 0, got {w}")))
    }
}

/// The drop of an observation: `[scenario]`, the observation's own
/// `scenario` over it, and its speed.
fn drop_of(
    base: &Table,
    own: &Table,
    speed_rpm: f64,
    defaults: &[(&str, Value)],
    at: &str,
) -> Result<DropSpec, (String, String)> {
    let mut t = base.clone();
    for (k, v) in own {
        t.insert(k.clone(), v.clone());
    }
    if own.contains_key("speed_rpm") {
        return Err((
            format!("{at}.scenario.speed_rpm"),
            "the observation's speed_rpm gives it".into(),
        ));
    }
    for (k, v) in defaults {
        t.entry(k.to_string()).or_insert_with(|| v.clone());
    }
    t.insert("speed_rpm".into(), Value::Float(speed_rpm));
    DropSpec::from_table(&t).map_err(|r| (format!("{at}.scenario"), r))
}

fn bearing_names(rig: &Rig) -> String {
    rig.backup_bearings
        .iter()
        .map(|b| b.name.as_str())
        .collect::<Vec<_>>()
        .join(", ")
}

fn sequence_observation(
    r: RawSequence,
    at: &str,
    rig: &Rig,
    base: &Table,
    invalid: &dyn Fn(&str, String) -> CalibrationError,
) -> Result<Observation, CalibrationError> {
    let e = |(k, r): (String, String)| invalid(&k, r);
    if !rig.backup_bearings.iter().any(|b| b.name == r.bearing) {
        return Err(invalid(
            &format!("{at}.bearing"),
            format!(
                "the rig has no backup bearing {:?} (it has {})",
                r.bearing,
                bearing_names(rig)
            ),
        ));
    }
    if r.sequence.is_empty() {
        return Err(invalid(&format!("{at}.sequence"), "no regimes".into()));
    }
    let mut steps = Vec::new();
    for (j, s) in r.sequence.iter().enumerate() {
        let key = |k: &str| format!("{at}.sequence[{j}].{k}");
        let regime = step_regime(&s.regime).map_err(|m| invalid(&key("regime"), m))?;
        for (k, v) in [("min_s", s.min_s), ("max_s", s.max_s)] {
            if let Some(v) = v {
                if !(v > 0.0 && v.is_finite()) {
                    return Err(invalid(&key(k), format!("must be > 0 s, got {v}")));
                }
            }
        }
        if let (Some(a), Some(b)) = (s.min_s, s.max_s) {
            if a > b {
                return Err(invalid(
                    &key("max_s"),
                    format!("max_s = {b} s is below min_s = {a} s"),
                ));
            }
        }
        steps.push(Step {
            regime,
            min_s: s.min_s,
            max_s: s.max_s,
        });
    }
    let drop = drop_of(base, &r.scenario, r.speed_rpm, &[], at).map_err(e)?;
    let label = r.label.unwrap_or_else(|| {
        let steps: Vec<String> = steps
            .iter()
            .map(|s| {
                let mut t = s.regime.map_or(ANY, |r| r.name()).to_string();
                if let Some(m) = s.min_s {
                    t += &format!(" >= {m} s");
                }
                if let Some(m) = s.max_s {
                    t += &format!(" <= {m} s");
                }
                t
            })
            .collect();
        format!(
            "{} rpm {}: {}",
            r.speed_rpm,
            r.bearing,
            steps.join(", then ")
        )
    });
    Ok(Observation {
        label,
        drop,
        weight: weight_of(r.weight, &format!("{at}.weight")).map_err(e)?,
        observed: Observed::Sequence {
            bearing: r.bearing,
            steps,
        },
    })
}

/// Collects what the impact figures need from a log's event.
struct LogImpacts {
    impacts: Vec<Impacts>,
    clearances: Vec<f64>,
    start_s: Option<f64>,
    fs_hz: f64,
}

impl SampleObserver for LogImpacts {
    fn begin(&mut self, fs_hz: f64, bearings: &[&str]) {
        self.fs_hz = fs_hz;
        self.impacts = self
            .clearances
            .iter()
            .take(bearings.len())
            .map(|&c| Impacts::new(c, fs_hz))
            .collect();
    }
    fn sample(&mut self, t_s: f64, bearing: usize, x_m: f64, y_m: f64, _: Option<f64>) {
        let t0 = *self.start_s.get_or_insert(t_s);
        if let Some(im) = self.impacts.get_mut(bearing) {
            im.push(t_s - t0, x_m, y_m);
        }
    }
}

fn log_observation(
    r: RawLog,
    at: &str,
    dir: &Path,
    rig: &Rig,
    base: &Table,
    invalid: &dyn Fn(&str, String) -> CalibrationError,
) -> Result<Observation, CalibrationError> {
    let e = |(k, r): (String, String)| invalid(&k, r);
    let key = |k: &str| format!("{at}.{k}");
    let path = lexical_normal(&dir.join(&r.log));
    if !path.is_file() {
        return Err(invalid(
            &key("log"),
            format!("no drop log at {}", path.display()),
        ));
    }
    let mut opts = AnalyzeOptions {
        start_at_delevitation: true,
        ..AnalyzeOptions::default()
    };
    for b in &r.bearings {
        opts.bearings.push(
            b.parse::<BearingSpec>()
                .map_err(|m| invalid(&key("bearings"), m))?,
        );
    }
    let mut clearances = Clearances {
        defaults_m: rig
            .backup_bearings
            .iter()
            .map(|b| (b.name.clone(), b.radial_clearance_m))
            .collect(),
        ..Clearances::default()
    };
    match &r.clearance_m {
        None => {}
        Some(Value::Table(t)) => {
            for (name, v) in t {
                let c = v.as_float().or_else(|| v.as_integer().map(|i| i as f64));
                let c = c.filter(|c| *c > 0.0 && c.is_finite()).ok_or_else(|| {
                    invalid(
                        &key(&format!("clearance_m.{name}")),
                        "must be a number of metres > 0".into(),
                    )
                })?;
                clearances.per_bearing_m.push((name.clone(), c));
            }
        }
        Some(v) => {
            let c = v
                .as_float()
                .filter(|c| *c > 0.0 && c.is_finite())
                .ok_or_else(|| {
                    invalid(
                        &key("clearance_m"),
                        "a number of metres > 0, or a table of them by bearing".into(),
                    )
                })?;
            clearances.all_m = Some(c);
        }
    }
    opts.clearances = clearances;
    if let Some(u) = &r.length_unit {
        opts.length_unit = u
            .parse::<LengthUnit>()
            .map_err(|m| invalid(&key("length_unit"), m))?;
    }
    opts.time_column = r.time_column.clone();
    opts.amb_column = r.amb_column.clone();
    opts.fs_hz = r.fs_hz;
    match &r.start {
        None => {}
        Some(Value::String(s)) if s == "delevitation" => {}
        Some(v) => match v.as_float().or_else(|| v.as_integer().map(|i| i as f64)) {
            Some(t) => {
                opts.start_at_delevitation = false;
                opts.start_s = Some(t);
            }
            None => {
                return Err(invalid(
                    &key("start"),
                    "\"delevitation\" or a time in s".into(),
                ))
            }
        },
    }
    opts.spin_sign = match r.spin.as_deref() {
        None | Some("ccw") => 1.0,
        Some("cw") => -1.0,
        Some(s) => return Err(invalid(&key("spin"), format!("{s:?}: \"ccw\" or \"cw\""))),
    };
    opts.threads = 1;
    // The log's Vval window is the drop's (`window` of the scenario).
    let window = r
        .scenario
        .get("window")
        .or_else(|| base.get("window"))
        .map_or(Some(touchdown_sim::DEFAULT_WINDOW as i64), |v| {
            v.as_integer()
        })
        .filter(|w| *w >= 1)
        .ok_or_else(|| {
            invalid(
                &key("scenario.window"),
                "a Vval window is a whole number of samples >= 1".into(),
            )
        })?;
    opts.window = window as u64;
    // Clearances by position in the log's bearing order, for the impacts.
    let mut obs = LogImpacts {
        impacts: Vec::new(),
        clearances: Vec::new(),
        start_s: None,
        fs_hz: 0.0,
    };
    // A first pass finds the bearings and their clearances.
    let report = analyze(&path, &opts, &mut touchdown_droplog::NoObserver)
        .map_err(|err| log_error(&key("log"), &path, err, invalid))?;
    obs.clearances = report
        .bearings
        .iter()
        .map(|b| b.severity.clearance_m)
        .collect();
    let report = analyze(&path, &opts, &mut obs)
        .map_err(|err| log_error(&key("log"), &path, err, invalid))?;
    if (report.fs_hz - rig.fs_hz).abs() > 1e-6 * rig.fs_hz {
        return Err(invalid(
            &key("log"),
            format!(
                "{} is sampled at {} Hz, the rig at {} Hz: Vval(n) would not compare (set the rig's fs_hz)",
                path.display(),
                report.fs_hz,
                rig.fs_hz
            ),
        ));
    }
    let mut bearings = Vec::new();
    for (b, im) in report.bearings.iter().zip(&obs.impacts) {
        if !rig.backup_bearings.iter().any(|rb| rb.name == b.name) {
            continue;
        }
        let (first, bounce) = im.finish();
        bearings.push(BearingDrop {
            name: b.name.clone(),
            vval_per_s: b.severity.vval_per_s,
            vvala_per_s: b.severity.vvala_per_s,
            regime_times_s: regime_times(&b.regimes.times),
            regime_changes: b
                .regimes
                .changes
                .iter()
                .map(|(t, g)| (*t, g.name().to_string()))
                .collect(),
            first_impact_s: first,
            bounce_height_m: bounce,
            impact_depth_m: im.impact_depth_m(),
        });
    }
    if bearings.is_empty() {
        return Err(invalid(
            &key("bearings"),
            format!(
                "none of the log's bearings ({}) is a backup bearing of the rig ({})",
                report
                    .bearings
                    .iter()
                    .map(|b| b.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
                bearing_names(rig)
            ),
        ));
    }
    let ev = &report.event;
    let speed_decay = match (ev.speed_rpm_start, ev.speed_rpm_end) {
        (Some(a), Some(b)) => Some(a - b),
        _ => None,
    };
    let window_s = report.bearings.first().map_or(0.05, |b| b.regimes.window_s);
    let measured = DropFigures {
        bearings,
        speed_decay_rpm: speed_decay,
        duration_s: ev.end_s - ev.start_s,
        window_s,
    };
    let speed = match (r.speed_rpm, ev.speed_rpm_start) {
        (Some(s), _) => s,
        (None, Some(s)) => s,
        (None, None) => {
            return Err(invalid(
                &key("speed_rpm"),
                format!(
                    "{} has no speed column: give the drop speed",
                    path.display()
                ),
            ))
        }
    };
    let mut figures = Vec::new();
    match &r.figures {
        None => {
            for f in Figure::ALL {
                if f == Figure::SpeedDecay && speed_decay.is_none() {
                    continue;
                }
                figures.push(FigureMatch {
                    figure: f,
                    tolerance: f.default_tolerance(),
                    weight: 1.0,
                });
            }
        }
        Some(map) => {
            for (name, rf) in map {
                let fkey = key(&format!("figures.{name}"));
                let figure = Figure::ALL
                    .into_iter()
                    .find(|f| f.key() == name)
                    .ok_or_else(|| {
                        invalid(
                            &fkey,
                            format!(
                                "unknown figure (figures: {})",
                                Figure::ALL.map(Figure::key).join(", ")
                            ),
                        )
                    })?;
                let tolerance = match (rf.tolerance, rf.relative) {
                    (Some(_), Some(_)) => {
                        return Err(invalid(
                            &fkey,
                            "give tolerance (in the figure's unit) or relative, not both".into(),
                        ))
                    }
                    (Some(t), None) => Tolerance::Absolute(t),
                    (None, Some(r)) => Tolerance::Relative(r),
                    (None, None) => figure.default_tolerance(),
                };
                let (v, k) = match tolerance {
                    Tolerance::Absolute(t) => (t, "tolerance"),
                    Tolerance::Relative(r) => (r, "relative"),
                };
                if !(v > 0.0 && v.is_finite()) {
                    return Err(invalid(
                        &format!("{fkey}.{k}"),
                        format!("must be > 0, got {v}"),
                    ));
                }
                if figure == Figure::RegimeTimes && matches!(tolerance, Tolerance::Relative(_)) {
                    return Err(invalid(
                        &format!("{fkey}.relative"),
                        "regime times take an absolute tolerance, s (a regime not seen has 0 s)"
                            .into(),
                    ));
                }
                if figure == Figure::SpeedDecay && speed_decay.is_none() {
                    return Err(invalid(
                        &fkey,
                        format!(
                            "{} has no speed column to measure the decay",
                            path.display()
                        ),
                    ));
                }
                figures.push(FigureMatch {
                    figure,
                    tolerance,
                    weight: weight_of(rf.weight, &format!("{fkey}.weight")).map_err(e)?,
                });
            }
        }
    }
    // The simulated drop lasts as long as the measured event.
    let duration = (measured.duration_s * 1e9).round() / 1e9;
    let drop = drop_of(
        base,
        &r.scenario,
        speed,
        &[("duration_s", Value::Float(duration))],
        at,
    )
    .map_err(e)?;
    Ok(Observation {
        label: r.label.unwrap_or_else(|| r.log.clone()),
        drop,
        weight: weight_of(r.weight, &key("weight")).map_err(e)?,
        observed: Observed::Log {
            path,
            measured,
            figures,
        },
    })
}

fn log_error(
    key: &str,
    path: &Path,
    err: LogError,
    invalid: &dyn Fn(&str, String) -> CalibrationError,
) -> CalibrationError {
    invalid(key, format!("{}: {err}", path.display()))
}
