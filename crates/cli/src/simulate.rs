//! `touchdown simulate`: a drop on a rig, its drop log, its figures per
//! backup bearing (Vval, Vvala, first contact, peaks, whirl regimes), its
//! orbit plot, and `--ensemble N` for drops that are multistable.
//!
//! Exit status: 0 on success; 2 on a bad rig, override or option (the
//! message names the key); 1 when a file cannot be read or written; 3 when
//! the simulation itself fails (the integrator gives up, a non-finite
//! state).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::plot::{drop_traces, DropPoints};
use crate::Failure;
use anyhow::{anyhow, Context};
use clap::Args;
use serde_json::{json, Value};
use touchdown_droplog::{LogWriter, WriteFormat};
use touchdown_plot::StrideDecimator;
use touchdown_plot::{DropEvent, DropEventKind, OrbitOptions, OrbitTrace, OrbitUnits};
use touchdown_severity::Regime;
use touchdown_sim::{parse_set, rig_with_overrides};
use touchdown_sim::{run_drop, DropError, DropSpec, DropSummary, Rig, RigError, Sample};
use touchdown_sim::{DropStart, DEFAULT_DELEVITATION_S, DEFAULT_DROP_DURATION_S, DEFAULT_WINDOW};
use touchdown_study::{check_ensemble_size, run_ensemble_with, EnsembleSpread, Stats};

/// The drop scenario as flags: `simulate`'s whole set.
#[derive(Args, Debug, Clone)]
pub struct DropOptions {
    /// Rotor speed at delevitation, rpm.
    #[arg(long, value_name = "RPM")]
    pub speed_rpm: f64,
    #[command(flatten)]
    pub scenario: ScenarioOptions,
    /// Drop duration after delevitation, s.
    #[arg(long, visible_alias = "duration-s", value_name = "S", default_value_t = DEFAULT_DROP_DURATION_S)]
    pub duration: f64,
    /// Start levitated at the static equilibrium (`equilibrium`: the shaft
    /// sags between the AMBs), or straight, centred and at rest
    /// (`centred`; with `--delevitation-s 0`, the textbook free fall).
    #[arg(long, value_enum, default_value_t = StartArg::Equilibrium)]
    pub start: StartArg,
}

/// The drop scenario's flags that `simulate` and `replay --sim` share
/// (replay's `--duration` and `--start` are its log options', and its
/// `--speed-rpm` is needed only with `--sim`, so those three stay apart).
#[derive(Args, Debug, Clone)]
pub struct ScenarioOptions {
    /// Delevitation angle, deg: the AMBs and the drive switch off at the
    /// first instant from --delevitation-s on at which the levitated rotor's
    /// centre of mass, on its orbit, is at this angle seen from the
    /// backup-bearing clearance centre (0 deg on +x, counter-clockwise, y
    /// up; the rotor spins counter-clockwise). An angle the orbit never
    /// passes is refused, naming the angles it does. Without it: at
    /// --delevitation-s, wherever the rotor is.
    #[arg(long, value_name = "DEG", allow_hyphen_values = true)]
    pub angle_deg: Option<f64>,
    /// Delevitation offset: the AMB set-points hold the rotor centre this
    /// far from the bearing centre at the backup-bearing planes, a fraction
    /// of the clearance in [0, 1), in the direction --offset-angle-deg (0:
    /// the rig's own set-points, the rotor held at the centre).
    #[arg(long, value_name = "FRACTION", default_value_t = 0.0)]
    pub offset: f64,
    /// Direction of the delevitation offset, deg (as --angle-deg; default:
    /// --angle-deg, or 0 without it).
    #[arg(long, value_name = "DEG", allow_hyphen_values = true)]
    pub offset_angle_deg: Option<f64>,
    /// Gaussian sensor noise per axis (standard deviation), m: the AMB loop
    /// and the logged (or published) positions see it.
    #[arg(
        long = "sensor-noise-m",
        visible_alias = "noise-m",
        value_name = "M",
        default_value_t = 0.0
    )]
    pub noise_m: f64,
    /// ADC resolution (LSB size) of the sensor signals, m.
    #[arg(long, value_name = "M")]
    pub adc_resolution_m: Option<f64>,
    /// Delevitation time (AMBs and drive off), s; the levitated run before
    /// it lets the AMB transients settle.
    #[arg(long, value_name = "S", default_value_t = DEFAULT_DELEVITATION_S)]
    pub delevitation_s: f64,
    /// Override a rig value by its key path, e.g.
    /// `backup_bearings[*].friction_coefficient=0.1` (repeatable; same
    /// validation as the rig file).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Seed of the run's random inputs (sensor noise, delevitation jitter).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Standard deviation of a seeded shift of the delevitation instant, s
    /// (with --angle-deg: of the switch-off angle, by the angle the rotor
    /// turns in that time).
    #[arg(long, value_name = "S", default_value_t = 0.0)]
    pub delevitation_jitter_s: f64,
    /// Relative tolerance of the drop's integration, from delevitation on
    /// (default: the simulator's drop tolerance, 3e-4).
    #[arg(long)]
    pub rtol: Option<f64>,
    /// Absolute tolerance of a displacement in the drop's integration, m
    /// (default: the simulator's drop tolerance, 3e-8 m; the other states'
    /// follow from it).
    #[arg(long, value_name = "M")]
    pub displacement_atol_m: Option<f64>,
}

/// `--start`.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum StartArg {
    Equilibrium,
    Centred,
}

fn bad(msg: impl std::fmt::Display) -> Failure {
    Failure {
        status: 2,
        error: anyhow!("{msg}"),
    }
}

impl DropOptions {
    /// The drop spec of these flags, checked.
    pub fn spec(&self) -> Result<DropSpec, Failure> {
        let o = &self.scenario;
        let spec = DropSpec {
            speed_rpm: self.speed_rpm,
            delevitation_s: o.delevitation_s,
            duration_s: self.duration,
            seed: o.seed,
            window: DEFAULT_WINDOW,
            rtol: o.rtol,
            displacement_atol_m: o.displacement_atol_m,
            delevitation_jitter_s: o.delevitation_jitter_s,
            start: match self.start {
                StartArg::Equilibrium => DropStart::Equilibrium,
                StartArg::Centred => DropStart::Centred,
            },
            angle_deg: o.angle_deg,
            offset: o.offset,
            offset_angle_deg: o.offset_angle_deg,
            sensor_noise_m: o.noise_m,
            adc_resolution_m: o.adc_resolution_m,
        };
        spec.check().map_err(bad)?;
        Ok(spec)
    }

    /// Reads the rig at `path`, applies the `--set` overrides, validates it,
    /// and returns it with the drop spec.
    pub fn rig_and_spec(&self, path: &Path) -> Result<(Rig, DropSpec), Failure> {
        let rig = load_rig(path, &self.scenario.set)?;
        Ok((rig, self.spec()?))
    }
}

/// Reads a rig file with `--set` overrides: I/O errors exit 1, the rest 2.
pub fn load_rig(path: &Path, sets: &[String]) -> Result<Rig, Failure> {
    let text = std::fs::read_to_string(path).map_err(|e| Failure {
        status: 1,
        error: anyhow!("cannot read rig file {}: {e}", path.display()),
    })?;
    let overrides = sets
        .iter()
        .map(|s| parse_set(s).map_err(|e| bad(format!("--set {s}: {e}"))))
        .collect::<Result<Vec<_>, _>>()?;
    rig_with_overrides(&text, &overrides).map_err(|e| {
        let status = if matches!(e, RigError::Io { .. }) {
            1
        } else {
            2
        };
        let with = if sets.is_empty() {
            String::new()
        } else {
            " (with --set overrides)".into()
        };
        Failure {
            status,
            error: anyhow!("{}{with}: {e}", path.display()),
        }
    })
}

#[derive(Args, Debug)]
pub struct SimulateArgs {
    /// Rig file (TOML).
    #[arg(long)]
    pub rig: PathBuf,
    #[command(flatten)]
    pub drop: DropOptions,
    /// Write the drop log here: t, speed_rpm, <bearing>_x, <bearing>_y
    /// (measured: with sensor noise and ADC), then per bearing the
    /// inner-race speed, normal force, penetration and the housing's
    /// displacement (<bearing>_housing_x_m, _y_m), and amb_on. CSV, or
    /// Parquet (units in the column metadata) by --format or a .parquet name.
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Format of the --out log: csv or parquet (default: by its extension).
    #[arg(long, value_name = "csv|parquet", requires = "out")]
    pub format: Option<WriteFormat>,
    /// Draw the orbit at every backup bearing from delevitation (.png/.svg),
    /// the delevitation marked.
    #[arg(long, value_name = "FIG")]
    pub plot: Option<PathBuf>,
    /// Draw the --plot orbits relative to each bearing's housing (the
    /// housing's own motion on its support taken out), so that an orbit
    /// outside the clearance circle is penetration.
    #[arg(long, requires = "plot")]
    pub relative_to_housing: bool,
    /// Draw each backup bearing's contact force, inner-race speed and the
    /// rotor speed against time (.png/.svg), the delevitation marked.
    #[arg(long, value_name = "FIG")]
    pub plot_drop: Option<PathBuf>,
    /// Print the summary as one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Run N drops with tiny seeded perturbations (the delevitation instant,
    /// or with --angle-deg the switch-off angle by as much as the rotor
    /// turns in that time; seeds) on all cores and report each figure's
    /// mean and spread and the regimes reached.
    #[arg(long, value_name = "N")]
    pub ensemble: Option<u64>,
    /// Threads for --ensemble (0: all cores).
    #[arg(long, value_name = "N", default_value_t = 0, value_parser = crate::threads_arg)]
    pub threads: usize,
    /// No progress on stderr (with --ensemble, a bar when stderr is a
    /// terminal; when it is not, a line every --progress-interval-s: the
    /// members done, or the simulated time of a long single drop).
    #[arg(long)]
    pub no_progress: bool,
    /// Seconds between progress lines when stderr is not a terminal
    /// (default 5; for tests and scripts).
    #[arg(long, value_name = "S", value_parser = crate::progress_interval_arg)]
    pub progress_interval_s: Option<f64>,
}

/// The simulated time of a single drop on a standard error that is not a
/// terminal, a line every `interval`:
/// `simulate: t = 0.35 s of 0.70 s simulated (50 %), 5.0 s elapsed`.
struct SimClock {
    end_s: f64,
    interval: std::time::Duration,
    start: Instant,
    last: Instant,
}

impl SimClock {
    fn new(a: &SimulateArgs, spec: &DropSpec) -> Option<SimClock> {
        use std::io::IsTerminal;
        match touchdown_study::ProgressMode::new(a.no_progress, a.progress_interval_s) {
            touchdown_study::ProgressMode::Auto { interval }
                if !std::io::stderr().is_terminal() =>
            {
                let now = Instant::now();
                Some(SimClock {
                    end_s: spec.delevitation_s + spec.duration_s,
                    interval,
                    start: now,
                    last: now,
                })
            }
            _ => None,
        }
    }

    fn tick(&mut self, t_s: f64) {
        let now = Instant::now();
        if now.duration_since(self.last) < self.interval {
            return;
        }
        self.last = now;
        let percent = if self.end_s > 0.0 {
            100.0 * t_s / self.end_s
        } else {
            100.0
        };
        noteln!(
            "simulate: t = {t_s:.2} s of {:.2} s simulated ({percent:.0} %), {:.1} s elapsed",
            self.end_s,
            now.duration_since(self.start).as_secs_f64()
        );
    }
}

fn sim_failure(e: DropError) -> Failure {
    let status = match &e {
        DropError::Spec(_) | DropError::NoBackupBearings => 2,
        DropError::Sim(touchdown_sim::SimError::Scenario { .. }) => 2,
        DropError::Sim(touchdown_sim::SimError::Model(_)) => 2,
        _ => 3,
    };
    Failure {
        status,
        error: anyhow!("simulation failed: {e}"),
    }
}

/// The regime with the most time in a bearing's drop (free for a drop
/// without time).
fn dominant(r: &touchdown_sim::Regimes) -> Regime {
    r.dominant().unwrap_or(Regime::Free)
}

fn fmt_opt(v: Option<f64>, prec: usize) -> String {
    v.map_or("-".into(), |v| format!("{v:.prec$}"))
}

fn print_summary(
    rig_name: &str,
    spec: &DropSpec,
    s: &DropSummary,
    wall_s: f64,
) -> Result<(), crate::output::WriteError> {
    outln!(
        "drop on {rig_name}: {:.0} rpm at delevitation (t = {:.4} s), {} s of drop, {} Hz, simulated in {wall_s:.2} s",
        s.delevitation_speed_rpm, s.delevitation_s, spec.duration_s, s.fs_hz
    )?;
    if let Some(o) = &s.switch_off {
        let target = o
            .target_angle_deg
            .map_or(String::new(), |a| format!(", waited for {a:.3} deg"));
        outln!(
            "AMBs off at t = {:.7} s: centre of mass at {} deg, {:.2} um from the clearance centre{target}",
            o.t_s,
            fmt_opt(o.centre_of_mass_angle_deg, 4),
            o.centre_of_mass_radius_m * 1e6
        )?;
    }
    outln!(
        "{:<12} {:>12} {:>10} {:>12} {:>13} {:>11} {:>11} {:>14}  regimes (s)",
        "bearing",
        "Vval(1000)",
        "Vvala",
        "sliding max",
        "1st contact",
        "max pen",
        "max force",
        "race matched"
    )?;
    outln!(
        "{:<12} {:>12} {:>10} {:>12} {:>13} {:>11} {:>11} {:>14}",
        "",
        "1/s",
        "1/s",
        "1/s",
        "s",
        "um",
        "N",
        "s"
    )?;
    for b in &s.bearings {
        let r = &b.regimes.times;
        outln!(
            "{:<12} {:>12} {:>10} {:>12.1} {:>13} {:>11.2} {:>11.1} {:>14}  rocking {:.2}, bouncing {:.2}, forward whirl {:.2}, backward whirl {:.2}, free {:.2} (mostly {})",
            b.name,
            fmt_opt(b.vval, 1),
            fmt_opt(b.vvala, 1),
            b.vval_sliding_max,
            fmt_opt(b.first_contact_s, 4),
            b.max_penetration_m * 1e6,
            b.max_normal_force_n,
            fmt_opt(b.speed_match_s, 3),
            r.rocking_s,
            r.bouncing_s,
            r.forward_whirl_s,
            r.backward_whirl_s,
            r.free_s,
            dominant(&b.regimes).name().replace('_', " "),
        )?;
    }
    outln!("final speed {:.1} rpm", s.final_speed_rpm)
}

/// Points kept per bearing of the drop plot, however long the drop.
const DROP_PLOT_POINTS: usize = 200_000;

/// Collects what the drop log and the plots need.
struct Recorder {
    log: Option<(PathBuf, LogWriter<BufWriter<File>>)>,
    orbits: Option<Vec<OrbitTrace>>,
    /// The orbits relative to the housings.
    relative: bool,
    /// Per bearing, for the drop plot.
    drop: Option<Vec<DropPoints>>,
    values: Vec<f64>,
    error: Option<anyhow::Error>,
}

impl Recorder {
    fn new(
        rig: &Rig,
        out: Option<&Path>,
        format: Option<WriteFormat>,
        (plot, relative, plot_drop): (bool, bool, bool),
    ) -> Result<Recorder, Failure> {
        let names: Vec<&str> = rig
            .backup_bearings
            .iter()
            .map(|b| b.name.as_str())
            .collect();
        let log = match out {
            None => None,
            Some(path) => {
                let file = File::create(path).map_err(|e| Failure {
                    status: 1,
                    error: anyhow!("cannot create {}: {e}", path.display()),
                })?;
                let mut extra = Vec::new();
                for n in &names {
                    extra.push(format!("{n}_race_speed_rpm"));
                    extra.push(format!("{n}_normal_force_n"));
                    extra.push(format!("{n}_penetration_m"));
                    extra.push(format!("{n}_housing_x_m"));
                    extra.push(format!("{n}_housing_y_m"));
                }
                extra.push("amb_on".into());
                let extra: Vec<&str> = extra.iter().map(String::as_str).collect();
                let format = format.unwrap_or_else(|| WriteFormat::of_path(path));
                let w = LogWriter::with_format(BufWriter::new(file), format, &names, &extra)
                    .with_context(|| format!("writing {}", path.display()))?;
                Some((path.to_path_buf(), w))
            }
        };
        let orbits = plot.then(|| {
            rig.backup_bearings
                .iter()
                .map(|b| OrbitTrace {
                    bearing: b.name.clone(),
                    clearance_m: b.radial_clearance_m,
                    ..OrbitTrace::default()
                })
                .collect()
        });
        let drop = plot_drop.then(|| {
            rig.backup_bearings
                .iter()
                .map(|_| StrideDecimator::new(DROP_PLOT_POINTS))
                .collect()
        });
        Ok(Recorder {
            log,
            orbits,
            relative,
            drop,
            values: Vec::new(),
            error: None,
        })
    }

    fn sample(&mut self, s: &Sample) {
        let to_rpm = 30.0 / std::f64::consts::PI;
        if let (Some((path, w)), None) = (&mut self.log, &self.error) {
            self.values.clear();
            for p in &s.measured_backup_bearings {
                self.values.extend_from_slice(p);
            }
            for b in 0..s.backup_bearings.len() {
                self.values.push(s.race_speed_rad_s[b] * to_rpm);
                self.values.push(s.normal_force_n[b]);
                self.values.push(s.penetration_m[b]);
                let h = s.housings.get(b).copied().unwrap_or([0.0, 0.0]);
                self.values.extend_from_slice(&h);
            }
            self.values.push(if s.amb_on { 1.0 } else { 0.0 });
            if let Err(e) = w.row(s.t_s, s.speed_rad_s * to_rpm, &self.values) {
                self.error = Some(anyhow!("writing {}: {e}", path.display()));
            }
        }
        if let Some(orbits) = &mut self.orbits {
            if !s.amb_on {
                for (b, (o, p)) in orbits
                    .iter_mut()
                    .zip(&s.measured_backup_bearings)
                    .enumerate()
                {
                    let h = match (self.relative, s.housings.get(b)) {
                        (true, Some(h)) => *h,
                        _ => [0.0, 0.0],
                    };
                    o.t_s.push(s.t_s);
                    o.x_m.push(p[0] - h[0]);
                    o.y_m.push(p[1] - h[1]);
                }
            }
        }
        if let Some(drop) = &mut self.drop {
            for (b, d) in drop.iter_mut().enumerate() {
                d.push((
                    s.t_s,
                    s.speed_rad_s * to_rpm,
                    s.normal_force_n[b],
                    s.race_speed_rad_s[b] * to_rpm,
                ));
            }
        }
    }
}

pub fn run(a: &SimulateArgs) -> Result<(), Failure> {
    let (rig, spec) = a.drop.rig_and_spec(&a.rig)?;
    let rig_name = rig
        .name
        .clone()
        .unwrap_or_else(|| a.rig.display().to_string());
    if let Some(n) = a.ensemble {
        if a.out.is_some() || a.plot.is_some() || a.plot_drop.is_some() {
            return Err(bad(
                "--ensemble reports figures only; --out, --plot and --plot-drop are for one drop (run it with its --seed and --delevitation-jitter-s)",
            ));
        }
        return ensemble(a, &rig, &rig_name, &spec, n);
    }
    // Refuse a bad figure name before simulating.
    for p in a.plot.iter().chain(&a.plot_drop) {
        touchdown_plot::OutputFormat::from_path(p)?;
    }
    let mut rec = Recorder::new(
        &rig,
        a.out.as_deref(),
        a.format,
        (
            a.plot.is_some(),
            a.relative_to_housing,
            a.plot_drop.is_some(),
        ),
    )?;
    let mut clock = SimClock::new(a, &spec);
    let start = Instant::now();
    let summary = run_drop(&rig, &spec, |s| {
        rec.sample(s);
        if let Some(c) = &mut clock {
            c.tick(s.t_s);
        }
    })
    .map_err(sim_failure)?;
    let wall_s = start.elapsed().as_secs_f64();
    if let Some(e) = rec.error {
        return Err(Failure {
            status: 1,
            error: e,
        });
    }
    if let Some((path, w)) = rec.log {
        w.finish()
            .and_then(|mut f| f.flush())
            .with_context(|| format!("writing {}", path.display()))?;
        if !a.json {
            errln!("touchdown: wrote {}", path.display())?;
        }
    }
    // The delevitation: the AMBs' switch-off instant.
    let events = [DropEvent {
        kind: DropEventKind::Delevitation,
        t_s: summary
            .switch_off
            .as_ref()
            .map_or(summary.delevitation_s, |o| o.t_s),
        detail: String::new(),
    }];
    if let (Some(path), Some(orbits)) = (&a.plot, &rec.orbits) {
        let title = format!(
            "{rig_name}: drop at {:.0} rpm, orbit from delevitation{}",
            spec.speed_rpm,
            if a.relative_to_housing {
                ", relative to the housings"
            } else {
                ""
            }
        );
        let options = OrbitOptions {
            units: OrbitUnits::Micrometres,
            events: events.to_vec(),
            relative_to_housing: a.relative_to_housing,
        };
        touchdown_plot::orbit_plot_with(path, &title, orbits, &options)?;
        errln!("touchdown: wrote {}", path.display())?;
    }
    if let (Some(path), Some(drop)) = (&a.plot_drop, rec.drop) {
        let traces = drop_traces(rig.backup_bearings.iter().map(|b| b.name.as_str()), drop);
        let title = format!(
            "{rig_name}: drop at {:.0} rpm, contact force and speeds",
            spec.speed_rpm
        );
        touchdown_plot::drop_plot(path, &title, &traces, &events)?;
        errln!("touchdown: wrote {}", path.display())?;
    }
    if a.json {
        let mut v = summary.to_json();
        v["wall_s"] = json!(wall_s);
        outln!("{}", serde_json::to_string_pretty(&v)?)?;
    } else {
        print_summary(&rig_name, &spec, &summary, wall_s)?;
    }
    Ok(())
}

/// A figure's spread as JSON (`null`: no member had a finite value).
fn stats_json(s: &Option<Stats>) -> Value {
    s.map_or(
        Value::Null,
        |s| json!({"mean": s.mean, "std": s.std, "min": s.min, "max": s.max, "n": s.n}),
    )
}

fn ensemble(
    a: &SimulateArgs,
    rig: &Rig,
    rig_name: &str,
    spec: &DropSpec,
    n: u64,
) -> Result<(), Failure> {
    if n < 2 {
        return Err(bad(format!("--ensemble needs at least 2 members, got {n}")));
    }
    check_ensemble_size(spec, n).map_err(|e| bad(format!("--ensemble {e}")))?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads)
        .build()
        .map_err(|e| anyhow!("cannot start {} threads: {e}", a.threads))?;
    let start = Instant::now();
    let members: Vec<Result<DropSummary, String>> = pool
        .install(|| {
            // As run_ensemble, counting the members as they finish.
            let progress = touchdown_study::Progress::new(
                "ensemble",
                "members",
                n,
                touchdown_study::ProgressMode::new(a.no_progress, a.progress_interval_s),
            );
            let members = run_ensemble_with(spec, n, |_, member| {
                let r = run_drop(rig, member, |_| {});
                progress.inc(r.is_err());
                r
            });
            progress.finish();
            members
        })
        .into_iter()
        .map(|m| m.map_err(|e| e.to_string()))
        .collect();
    let wall_s = start.elapsed().as_secs_f64();
    let ok: Vec<&DropSummary> = members.iter().filter_map(|m| m.as_ref().ok()).collect();
    let failed: Vec<Value> = members
        .iter()
        .enumerate()
        .filter_map(|(k, m)| m.as_ref().err().map(|e| json!({"member": k, "error": e})))
        .collect();
    if ok.is_empty() {
        return Err(Failure {
            status: 3,
            error: anyhow!(
                "every ensemble member failed; member 0: {}",
                failed[0]["error"]
            ),
        });
    }
    let spread = EnsembleSpread::of(spec, &ok);
    let bearings: Vec<Value> = spread
        .bearings
        .iter()
        .map(|b| {
            let reached: serde_json::Map<String, Value> = b
                .dominant_regimes
                .iter()
                .map(|(r, count)| (r.name().to_string(), json!(count)))
                .collect();
            json!({
                "name": b.name,
                "vval": stats_json(&b.vval),
                "vvala": stats_json(&b.vvala),
                "vval_sliding_max": stats_json(&b.vval_sliding_max),
                "max_penetration_m": stats_json(&b.max_penetration_m),
                "max_normal_force_n": stats_json(&b.max_normal_force_n),
                "first_contact_s": stats_json(&b.first_contact_s),
                "dominant_regimes": Value::Object(reached),
            })
        })
        .collect();
    let report = json!({
        "ensemble": n,
        "succeeded": ok.len(),
        "failed": failed,
        "bearings": bearings,
        "final_speed_rpm": stats_json(&spread.final_speed_rpm),
        "switch_off_centre_of_mass_angle_deg": stats_json(&spread.switch_off_centre_of_mass_angle_deg),
        "members": ok.iter().map(|s| s.to_json()).collect::<Vec<_>>(),
        "wall_s": wall_s,
    });
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&report)?)?;
        return Ok(());
    }
    outln!(
        "ensemble of {n} drops on {rig_name} at {:.0} rpm (delevitation jitter {} s, seeds from {}): {} ran, {} failed, {wall_s:.2} s on {} threads",
        spec.speed_rpm,
        if spec.delevitation_jitter_s > 0.0 { spec.delevitation_jitter_s } else { touchdown_sim::ENSEMBLE_JITTER_S },
        spec.seed,
        ok.len(),
        failed.len(),
        pool.current_num_threads(),
    )?;
    outln!(
        "{:<12} {:>22} {:>22}  regimes reached (members, by most time)",
        "bearing",
        "Vval(1000) 1/s",
        "Vvala 1/s"
    )?;
    outln!(
        "{:<12} {:>22} {:>22}",
        "",
        "mean +- std [min, max]",
        "mean +- std [min, max]"
    )?;
    let ms = |v: &Value| {
        if v.is_null() {
            "-".to_string()
        } else {
            format!(
                "{:.1} +- {:.1} [{:.1}, {:.1}]",
                v["mean"].as_f64().unwrap_or(f64::NAN),
                v["std"].as_f64().unwrap_or(f64::NAN),
                v["min"].as_f64().unwrap_or(f64::NAN),
                v["max"].as_f64().unwrap_or(f64::NAN)
            )
        }
    };
    for b in &bearings {
        let reached: Vec<String> = b["dominant_regimes"]
            .as_object()
            .map(|m| {
                m.iter()
                    .map(|(k, v)| format!("{} {}", k.replace('_', " "), v))
                    .collect()
            })
            .unwrap_or_default();
        outln!(
            "{:<12} {:>22} {:>22}  {}",
            b["name"].as_str().unwrap_or(""),
            ms(&b["vval"]),
            ms(&b["vvala"]),
            reached.join(", ")
        )?;
    }
    outln!("final speed {} rpm", ms(&report["final_speed_rpm"]))?;
    if spec.angle_deg.is_some() {
        outln!(
            "centre of mass at the switch-off {} deg",
            ms(&report["switch_off_centre_of_mass_angle_deg"])
        )?;
    }
    for f in &failed {
        errln!("touchdown: member {} failed: {}", f["member"], f["error"])?;
    }
    Ok(())
}
