//! `touchdown rig check|modes|unbalance|sensitivity|bench|calibrate`: a rig
//! file's summary, its closed-loop modes (Campbell table and diagram), its
//! steady-state unbalance response, its AMB loops' output sensitivity with
//! the ISO 14839-3 zone, the time-simulation benchmark, and the calibration
//! of rig parameters to drops.
//!
//! Exit status: 0 on success; 2 on a bad rig, calibration file or option
//! (the message names the file and the key); 1 when a file cannot be read
//! or written; 3 from `rig modes` and `rig sensitivity` when the closed
//! loop is unstable at any speed asked for (the output is still printed, and stderr says which
//! roots grow), and from `rig calibrate` when the starting point cannot be
//! simulated.

use std::f64::consts::PI;
use std::path::PathBuf;
use std::time::Instant;

use crate::simulate::load_rig;
use crate::Failure;
use anyhow::anyhow;
use clap::{Args, Subcommand};
use serde_json::{json, Value};
use touchdown_sim::Method;
use touchdown_sim::MAX_SPEED_RPM;
use touchdown_sim::OVERDAMPED_ZETA;
use touchdown_sim::{backup_planes_held, BackupSupportError, ContactHold};
use touchdown_sim::{
    ClosedLoop, DampedOptions, Machine, MachineOptions, Rig, RigSummary, RotorModel, Scenario,
    Simulation, UnbalanceLoad, Whirl,
};

#[derive(Subcommand, Debug)]
pub enum RigCommand {
    /// Validate a rig file and print its mass properties and mesh.
    Check(CheckArgs),
    /// Closed-loop damped natural frequencies, damping and whirl per speed
    /// (Campbell table and diagram). Exit status 3 if the loop is unstable.
    ///
    /// The full FE rotor with every AMB axis linearised (actuator gains,
    /// PID with filtered derivative, amplifier lag, non-collocated sensor).
    /// Left out of the list (stability is judged on every root): zero roots
    /// (rigid-body modes of an unsupported rotor), overdamped roots (real,
    /// or oscillatory with damping ratio >= 0.999: high FE modes under
    /// stiffness-proportional damping, controller poles), and modes above
    /// --max-freq-hz.
    Modes(ModesArgs),
    /// Steady-state unbalance response (amplitude, phase) at every named plane.
    Unbalance(UnbalanceArgs),
    /// Output sensitivity function of every AMB axis (the disturbance at
    /// the controller input to the signal after it, all loops closed), its
    /// peak and the ISO 14839-3 zone (A below 3 = 9.5 dB, B to 4 = 12 dB,
    /// C to 5 = 14 dB, D above). Exit status 3 if the loop is unstable
    /// (a sensitivity is then meaningless).
    Sensitivity(SensitivityArgs),
    /// Benchmark the time simulation: a levitated run (or a drop with
    /// --delevitation-s), wall time and real-time factor.
    Bench(BenchArgs),
    /// Fit rig parameters (key paths as --set takes them, with bounds) to
    /// measured drop logs and to the regime sequences seen in drops; write
    /// the calibrated rig and a report (JSON, plots, each parameter's
    /// profile). Interrupted, it resumes from its cache of evaluations.
    Calibrate(CalibrateArgs),
}

#[derive(Args, Debug)]
pub struct CalibrateArgs {
    /// Calibration file (TOML): rig, parameters, observations, optimiser.
    pub calibration: PathBuf,
    /// Write the calibrated rig here (default: the file's `output_rig`, else
    /// calibrated.toml in the report folder).
    #[arg(long, value_name = "RIG.toml")]
    pub out_rig: Option<PathBuf>,
    /// Report folder: report.json, the plots and the cache of evaluations
    /// (default: the file's `report`, else `calibration-<name>`).
    #[arg(long, value_name = "DIR")]
    pub report: Option<PathBuf>,
    /// Evaluations of the fit (replaces the file's
    /// `optimiser.max_evaluations`; the profiles come on top).
    #[arg(long, value_name = "N")]
    pub max_evaluations: Option<usize>,
    /// Threads (0: all cores).
    #[arg(long, value_name = "N", default_value_t = 0, value_parser = crate::threads_arg)]
    pub threads: usize,
    /// Plot format of the report.
    #[arg(long, value_name = "png|svg", default_value = "png", value_parser = ["png", "svg"])]
    pub plot_format: String,
    /// No progress on stderr (a bar when stderr is a terminal, else a
    /// line every --progress-interval-s and one at the end).
    #[arg(long)]
    pub no_progress: bool,
    /// Seconds between progress lines when stderr is not a terminal
    /// (default 5; for tests and scripts).
    #[arg(long, value_name = "S", value_parser = crate::progress_interval_arg)]
    pub progress_interval_s: Option<f64>,
    /// Print the report (report.json) instead of the summary.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug)]
pub struct CheckArgs {
    /// Rig file (TOML).
    pub rig: PathBuf,
    /// Override a rig value by its key path, as `simulate --set` does
    /// (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Print one JSON object instead of the summary.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug)]
pub struct ModesArgs {
    /// Rig file (TOML).
    pub rig: PathBuf,
    /// Override a rig value by its key path, as `simulate --set` does
    /// (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Spin speeds, rpm: a list `0,1000,3000` or a range `A:B:N` (N speeds
    /// from A to B).
    #[arg(
        long,
        value_name = "RPM",
        default_value = "0,1000,3000,6000",
        allow_hyphen_values = true
    )]
    pub speeds_rpm: String,
    /// Modes above this damped frequency are left out, Hz.
    #[arg(long, value_name = "HZ", default_value_t = 2000.0)]
    pub max_freq_hz: f64,
    /// Print `{"forward_critical_speeds_rpm": [...], "speeds_rpm": [...],
    /// "modes": [[{"freq_hz", "damping_ratio", "growing", "log_dec",
    /// "whirl"}, ...], ...]}` instead of the tables (the critical speeds
    /// levitated, up to the top speed asked for; on the backup bearings they
    /// are in `on_backup_bearings`).
    #[arg(long)]
    pub json: bool,
    /// Draw the Campbell diagram to this file (.png or .svg).
    #[arg(long, value_name = "FILE")]
    pub plot: Option<PathBuf>,
    /// The dropped rotor instead: the AMBs off, the rotor carried by its
    /// backup bearings, each the contact (linearised at its load) in series
    /// with the housing's support; with the forward critical speeds. An
    /// unbalance holds a synchronous forward whirl in contact only below
    /// the first.
    #[arg(long)]
    pub on_backup_bearings: bool,
    /// With --on-backup-bearings: the contact load of every backup bearing,
    /// N (default: each one's share of the rotor's weight; a whirl loads
    /// the contact more, and a Hertz contact stiffens as its cube root).
    #[arg(long, value_name = "N", requires = "on_backup_bearings")]
    pub contact_load_n: Option<f64>,
    /// With --on-backup-bearings: the rotor resting at the bottom of its
    /// clearance instead of held all round: the contact acts along gravity
    /// only, and across it the rotor swings on the pendulum spring N / c
    /// (its load over the radial clearance), in series with the support.
    #[arg(long, requires = "on_backup_bearings")]
    pub resting: bool,
}

#[derive(Args, Debug)]
pub struct UnbalanceArgs {
    /// Rig file (TOML).
    pub rig: PathBuf,
    /// Override a rig value by its key path, as `simulate --set` does
    /// (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Spin speeds, rpm: a range `A:B:N` (N speeds from A to B) or a list.
    #[arg(long, value_name = "RPM", allow_hyphen_values = true)]
    pub speeds_rpm: String,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Draw amplitude and phase over speed to this file (.png or .svg).
    #[arg(long, value_name = "FILE")]
    pub plot: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct SensitivityArgs {
    /// Rig file (TOML).
    pub rig: PathBuf,
    /// Override a rig value by its key path, as `simulate --set` does
    /// (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Spin speed, rpm (gyroscopic coupling between the axes).
    #[arg(long, value_name = "RPM", default_value_t = 0.0)]
    pub speed_rpm: f64,
    /// Frequencies, Hz: `A:B:N`, N points spaced logarithmically from A
    /// to B (each axis's peak is then refined between grid points).
    #[arg(long, value_name = "A:B:N", default_value = "1:5000:600")]
    pub frequencies_hz: String,
    /// Print one JSON object (per axis: the peak, its zone, and the curve)
    /// instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Draw |S| in dB over frequency with the zone limits to this file
    /// (.png or .svg).
    #[arg(long, value_name = "FILE")]
    pub plot: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Rig file (TOML).
    pub rig: PathBuf,
    /// Override a rig value by its key path, as `simulate --set` does
    /// (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Spin speed, rpm.
    #[arg(long, default_value_t = 6000.0)]
    pub speed_rpm: f64,
    /// Simulated time per run, s.
    #[arg(long, default_value_t = 1.0)]
    pub duration_s: f64,
    /// Runs; the fastest is reported (and the median).
    #[arg(long, default_value_t = 5)]
    pub repeat: usize,
    /// Modal cut-off of the reduced rotor, Hz.
    #[arg(long, default_value_t = MachineOptions::default().modal_cutoff_hz)]
    pub modal_cutoff_hz: f64,
    /// Benchmark a drop instead: the AMBs and the drive switch off at this
    /// time, s, as `simulate --delevitation-s` (the reference drop:
    /// `--speed-rpm 5000 --duration-s 7 --delevitation-s 1`).
    #[arg(long = "delevitation-s", visible_alias = "drop-at-s", value_name = "S")]
    pub drop_at_s: Option<f64>,
    /// Integration method: `auto` (Dormand-Prince while levitated, the
    /// Rosenbrock-W method ROS34PW2 once the AMBs are off), `dopri5` or
    /// `rosenbrock`.
    #[arg(long, default_value = "auto", value_parser = ["auto", "dopri5", "rosenbrock"])]
    pub method: String,
    /// Relative tolerance of the drop's integration, from delevitation on,
    /// as `simulate --rtol` (default: the simulator's drop tolerance, 3e-4).
    #[arg(long)]
    pub rtol: Option<f64>,
    /// Absolute tolerance of a displacement in the drop's integration, m,
    /// as `simulate --displacement-atol-m` (default 3e-8 m).
    #[arg(long, value_name = "M")]
    pub displacement_atol_m: Option<f64>,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

fn bad(msg: impl std::fmt::Display) -> Failure {
    Failure {
        status: 2,
        error: anyhow!("{msg}"),
    }
}

/// Parses `a,b,c` or `A:B:N` into speeds, rpm.
pub fn parse_speeds(text: &str) -> Result<Vec<f64>, Failure> {
    let num = |s: &str| -> Result<f64, Failure> {
        let v: f64 = s
            .trim()
            .parse()
            .map_err(|_| bad(format!("--speeds-rpm: {s:?} is not a number")))?;
        if !v.is_finite() {
            Err(bad(format!("--speeds-rpm: {s:?} is not finite")))
        } else if v.abs() > MAX_SPEED_RPM {
            Err(bad(format!(
                "--speeds-rpm: {v:e} rpm is faster than the {MAX_SPEED_RPM:e} rpm of any rotor"
            )))
        } else {
            Ok(v)
        }
    };
    let speeds = if text.contains(':') {
        let parts: Vec<&str> = text.split(':').collect();
        if parts.len() != 3 {
            return Err(bad(format!("--speeds-rpm: {text:?}: a range is A:B:N")));
        }
        let (a, b) = (num(parts[0])?, num(parts[1])?);
        let n: usize = parts[2].trim().parse().map_err(|_| {
            bad(format!(
                "--speeds-rpm: N = {:?} is not a whole number",
                parts[2]
            ))
        })?;
        if n == 0 || (n == 1 && a != b) {
            return Err(bad(format!(
                "--speeds-rpm: N = {n}: need at least 2 speeds from {a} to {b}"
            )));
        }
        if n > 100_000 {
            return Err(bad(format!("--speeds-rpm: N = {n} is more than 100000")));
        }
        if n == 1 {
            vec![a]
        } else {
            (0..n)
                .map(|k| a + (b - a) * k as f64 / (n - 1) as f64)
                .collect()
        }
    } else {
        text.split(',').map(num).collect::<Result<Vec<_>, _>>()?
    };
    if speeds.is_empty() {
        return Err(bad("--speeds-rpm: no speeds"));
    }
    Ok(speeds)
}

fn rad_s(rpm: f64) -> f64 {
    rpm * PI / 30.0
}

pub fn run(cmd: &RigCommand) -> Result<(), Failure> {
    match cmd {
        RigCommand::Check(a) => check(a),
        RigCommand::Modes(a) => modes(a),
        RigCommand::Unbalance(a) => unbalance(a),
        RigCommand::Sensitivity(a) => sensitivity(a),
        RigCommand::Bench(a) => bench(a),
        RigCommand::Calibrate(a) => calibrate(a),
    }
}

fn calibration_failure(e: touchdown_calibrate::CalibrationError) -> Failure {
    use touchdown_calibrate::CalibrationError as E;
    let status = match &e {
        E::Invalid { .. } => 2,
        E::Simulation(_) => 3,
        _ => 1,
    };
    Failure {
        status,
        error: anyhow!("{e}"),
    }
}

fn calibrate(args: &CalibrateArgs) -> Result<(), Failure> {
    use touchdown_calibrate::{
        parameter_text, report_json, write_report, write_rig, Calibration, RunOptions,
    };
    let cal = Calibration::from_file(&args.calibration).map_err(calibration_failure)?;
    let report_dir = args
        .report
        .clone()
        .or_else(|| cal.report.clone())
        .unwrap_or_else(|| PathBuf::from(format!("calibration-{}", cal.name)));
    let out_rig = args
        .out_rig
        .clone()
        .or_else(|| cal.output_rig.clone())
        .unwrap_or_else(|| report_dir.join("calibrated.toml"));
    if args.max_evaluations == Some(0) {
        return Err(bad("--max-evaluations: must be >= 1"));
    }
    let threads = touchdown_severity::resolve_threads(args.threads).map_err(bad)?;
    let opts = RunOptions {
        report_dir: report_dir.clone(),
        threads,
        progress: touchdown_study::ProgressMode::new(args.no_progress, args.progress_interval_s),
        max_evaluations: args.max_evaluations,
    };
    let out = touchdown_calibrate::calibrate(&cal, &opts).map_err(calibration_failure)?;
    write_rig(&cal, &out, &out_rig).map_err(calibration_failure)?;
    let files =
        write_report(&cal, &out, &report_dir, &args.plot_format).map_err(calibration_failure)?;
    if args.json {
        outln!(
            "{}",
            serde_json::to_string_pretty(&report_json(&cal, &out))?
        )?;
        return Ok(());
    }
    outln!(
        "calibration {}: {} parameters, {} observations, {}-member ensembles; {} evaluations run, {} from the cache, in {:.1} s on {threads} threads",
        cal.name,
        cal.parameters.len(),
        cal.observations.len(),
        cal.ensemble,
        out.evaluated,
        out.cached,
        out.wall_s
    )?;
    outln!(
        "objective (sum of weight x residual^2): {:.4} at the start, {:.4} fitted{}",
        out.start.objective,
        out.best.objective,
        if out.improved_by_profile {
            " (a profile point, better than the optimiser's best)"
        } else {
            ""
        }
    )?;
    outln!("parameters:")?;
    for i in 0..cal.parameters.len() {
        outln!("  {}", parameter_text(&cal, &out, i))?;
    }
    outln!("observations (residual at the start -> fitted; what the fitted ensemble did):")?;
    for (o, (s, b)) in cal
        .observations
        .iter()
        .zip(out.start.observations.iter().zip(&out.best.observations))
    {
        outln!(
            "  {}: {:.3} -> {:.3}; {}",
            o.label,
            s.residual,
            b.residual,
            b.simulated
        )?;
    }
    errln!("touchdown: wrote {}", out_rig.display())?;
    for f in [
        &files.json,
        &files.history_plot,
        &files.fit_plot,
        &files.profile_plot,
    ] {
        errln!("touchdown: wrote {}", f.display())?;
    }
    Ok(())
}

fn check(args: &CheckArgs) -> Result<(), Failure> {
    let rig = load_rig(&args.rig, &args.set)?;
    let s = RigSummary::of(&rig).map_err(bad)?;
    let name = rig
        .name
        .clone()
        .unwrap_or_else(|| args.rig.display().to_string());
    if args.json {
        let v = json!({
            "name": name,
            "length_m": s.length_m,
            "shaft_mass_kg": s.shaft_mass_kg,
            "disk_mass_kg": s.disk_mass_kg,
            "total_mass_kg": s.total_mass_kg,
            "centre_of_gravity_z_m": s.centre_of_gravity_z_m,
            "polar_inertia_kg_m2": s.polar_inertia_kg_m2,
            "diametral_inertia_cg_kg_m2": s.diametral_inertia_cg_kg_m2,
            "nodes": s.node_count,
            "elements": s.element_count,
            "dof": 4 * s.node_count,
            "ambs": rig.ambs.len(),
            "sensors": rig.sensors.len(),
            "backup_bearings": rig.backup_bearings.len(),
            "bearings": rig.bearings.len(),
            "disks": rig.disks.len(),
            "unbalance_planes": rig.unbalance.len(),
            "fs_hz": rig.fs_hz,
        });
        outln!("{}", serde_json::to_string_pretty(&v)?)?;
        return Ok(());
    }
    outln!("rig {name}: OK")?;
    outln!("  shaft length           {:.4} m", s.length_m)?;
    outln!(
        "  mass                   {:.4} kg (shaft {:.4} kg, disks {:.4} kg)",
        s.total_mass_kg,
        s.shaft_mass_kg,
        s.disk_mass_kg
    )?;
    outln!(
        "  centre of gravity      z = {:.4} m",
        s.centre_of_gravity_z_m
    )?;
    outln!(
        "  polar inertia          {:.4e} kg*m^2",
        s.polar_inertia_kg_m2
    )?;
    outln!(
        "  diametral inertia      {:.4e} kg*m^2 (about the centre of gravity)",
        s.diametral_inertia_cg_kg_m2
    )?;
    outln!(
        "  mesh                   {} nodes, {} elements, {} DOF",
        s.node_count,
        s.element_count,
        4 * s.node_count
    )?;
    outln!(
        "  planes                 {} disks, {} AMBs, {} sensors, {} backup bearings, {} linear bearings, {} unbalance",
        rig.disks.len(),
        rig.ambs.len(),
        rig.sensors.len(),
        rig.backup_bearings.len(),
        rig.bearings.len(),
        rig.unbalance.len()
    )?;
    outln!("  output sampling rate   {} Hz", rig.fs_hz)?;
    Ok(())
}

fn whirl_of(w: Whirl) -> touchdown_plot::WhirlDirection {
    match w {
        Whirl::Forward => touchdown_plot::WhirlDirection::Forward,
        Whirl::Backward => touchdown_plot::WhirlDirection::Backward,
        Whirl::None => touchdown_plot::WhirlDirection::None,
    }
}

fn modes(args: &ModesArgs) -> Result<(), Failure> {
    let speeds = parse_speeds(&args.speeds_rpm)?;
    if !(args.max_freq_hz > 0.0 && args.max_freq_hz.is_finite()) {
        return Err(bad(format!(
            "--max-freq-hz: must be > 0, got {}",
            args.max_freq_hz
        )));
    }
    if let Some(p) = &args.plot {
        touchdown_plot::OutputFormat::from_path(p)?;
    }
    let rig = load_rig(&args.rig, &args.set)?;
    let model = RotorModel::from_rig(&rig).map_err(bad)?;
    let backup = if args.on_backup_bearings {
        let hold = if args.resting {
            ContactHold::Resting
        } else {
            ContactHold::AllRound
        };
        let planes = backup_planes_held(&rig, args.contact_load_n, hold).map_err(|e| {
            bad(format!(
                "{}: --on-backup-bearings: {e}{}",
                args.rig.display(),
                if matches!(e, BackupSupportError::NoStaticLoad(_)) {
                    " (--contact-load-n)"
                } else {
                    ""
                }
            ))
        })?;
        Some(planes)
    } else {
        None
    };
    let cl = match &backup {
        Some(planes) => ClosedLoop::on_backup_bearings(&rig, &model, planes),
        None => ClosedLoop::of_rig(&rig, &model),
    }
    .map_err(bad)?;
    // Levitated, the critical speeds within the speeds asked for: a forward
    // mode's frequency rises with spin, so only modes below the top speed's
    // frequency can meet the 1x line below it.
    let top_rpm = speeds.iter().fold(0.0f64, |a, &s| a.max(s.abs()));
    let critical_rad_s = match backup {
        Some(_) => cl.forward_critical_speeds(args.max_freq_hz).map_err(bad)?,
        None if top_rpm > 0.0 => cl
            .forward_critical_speeds(args.max_freq_hz.min(top_rpm / 60.0))
            .map_err(bad)?
            .into_iter()
            .filter(|&w| w <= rad_s(top_rpm))
            .collect(),
        None => Vec::new(),
    };
    let options = DampedOptions {
        max_frequency_hz: Some(args.max_freq_hz),
        ..Default::default()
    };
    let mut results = Vec::with_capacity(speeds.len());
    for &rpm in &speeds {
        let m = cl.modes(rad_s(rpm), &options).map_err(bad)?;
        results.push(m);
    }
    let mut unstable = false;
    for (rpm, m) in speeds.iter().zip(&results) {
        if !m.is_stable() {
            unstable = true;
            let roots: Vec<String> = m
                .unstable
                .iter()
                .take(6)
                .map(|r| {
                    format!(
                        "{:+.4} {:+.4}i 1/s ({:.2} Hz)",
                        r.re,
                        r.im,
                        r.im.abs() / (2.0 * PI)
                    )
                })
                .collect();
            errln!(
                "touchdown: WARNING: CLOSED LOOP UNSTABLE at {rpm} rpm: {} growing root(s): {}",
                m.unstable_roots,
                roots.join(", ")
            )?;
        }
    }
    let critical_rpm: Vec<f64> = critical_rad_s.iter().map(|w| w * 30.0 / PI).collect();
    if args.json {
        let out = ModesJson {
            forward_critical_speeds_rpm: if backup.is_none() {
                Some(critical_rpm.clone())
            } else {
                None
            },
            on_backup_bearings: backup.as_ref().map(|planes| BackupJson {
                hold: if args.resting { "resting" } else { "all_round" },
                bearings: planes
                    .iter()
                    .map(|p| BackupPlaneJson {
                        name: p.name.clone(),
                        z_m: p.z_m,
                        load_n: p.load_n,
                        contact_stiffness_n_m: p.contact_stiffness_n_m,
                        support_stiffness_n_m: p.support_stiffness_n_m,
                        stiffness_n_m: p.stiffness_n_m,
                        damping_n_s_m: p.damping_n_s_m,
                    })
                    .collect(),
                forward_critical_speeds_rpm: critical_rpm.clone(),
            }),
            speeds_rpm: speeds.clone(),
            modes: results
                .iter()
                .map(|m| {
                    m.modes
                        .iter()
                        .map(|md| ModeJson {
                            freq_hz: md.frequency_hz,
                            damping_ratio: md.damping_ratio,
                            growing: md.growing,
                            log_dec: md.log_decrement,
                            whirl: md.whirl.as_str(),
                        })
                        .collect()
                })
                .collect(),
        };
        outln!("{}", serde_json::to_string_pretty(&out)?)?;
    } else {
        let name = rig
            .name
            .clone()
            .unwrap_or_else(|| args.rig.display().to_string());
        match &backup {
            None => {
                outln!(
                    "rig {name}: closed-loop modes up to {} Hz ({} AMB axes linearised; zero roots and overdamped roots with zeta >= {OVERDAMPED_ZETA} left out)",
                    args.max_freq_hz,
                    cl.loops.len()
                )?;
                if top_rpm > 0.0 {
                    outln!(
                        "forward critical speeds up to {top_rpm} rpm: {}",
                        critical_speed_list(&critical_rpm).unwrap_or_else(|| "none".into())
                    )?;
                }
            }
            Some(planes) if args.resting => {
                outln!(
                    "rig {name}: modes on the backup bearings, resting, up to {} Hz (AMBs off; each bearing the contact at its load along gravity and the pendulum spring load / clearance across it, each in series with its support, housing massless; overdamped roots with zeta >= {OVERDAMPED_ZETA} left out)",
                    args.max_freq_hz
                )?;
                for p in planes {
                    outln!(
                        "  {} (z = {} m): load {:.1} N, contact {:.4e} N/m; x: support {:.4e} N/m -> {:.4e} N/m, damping {:.4e} N*s/m; y: support {:.4e} N/m -> {:.4e} N/m, damping {:.4e} N*s/m",
                        p.name,
                        p.z_m,
                        p.load_n,
                        p.contact_stiffness_n_m,
                        p.support_stiffness_n_m[0],
                        p.stiffness_n_m[0],
                        p.damping_n_s_m[0],
                        p.support_stiffness_n_m[1],
                        p.stiffness_n_m[1],
                        p.damping_n_s_m[1]
                    )?;
                }
                print_backup_criticals(&critical_rpm, args.max_freq_hz)?;
            }
            Some(planes) => {
                outln!(
                    "rig {name}: modes on the backup bearings up to {} Hz (AMBs off; each bearing the contact at its load in series with its support, housing massless; overdamped roots with zeta >= {OVERDAMPED_ZETA} left out)",
                    args.max_freq_hz
                )?;
                for p in planes {
                    outln!(
                        "  {} (z = {} m): load {:.1} N, contact {:.4e} N/m, support {:.4e} N/m -> {:.4e} N/m, damping {:.4e} N*s/m",
                        p.name,
                        p.z_m,
                        p.load_n,
                        p.contact_stiffness_n_m,
                        p.support_stiffness_n_m[0],
                        p.stiffness_n_m[0],
                        p.damping_n_s_m[0]
                    )?;
                }
                print_backup_criticals(&critical_rpm, args.max_freq_hz)?;
            }
        }
        for (rpm, m) in speeds.iter().zip(&results) {
            outln!()?;
            outln!(
                "{rpm} rpm: {}{}",
                if m.is_stable() { "stable" } else { "UNSTABLE" },
                if m.real_roots.is_empty() {
                    String::new()
                } else {
                    format!(", {} real roots", m.real_roots.len())
                }
            )?;
            outln!(
                "  {:>4}  {:>10}  {:>9}  {:>9}  whirl",
                "mode",
                "freq Hz",
                "zeta",
                "log dec"
            )?;
            for (k, md) in m.modes.iter().enumerate() {
                outln!(
                    "  {:>4}  {:>10.3}  {:>9.5}  {:>9.5}  {}{}",
                    k + 1,
                    md.frequency_hz,
                    md.damping_ratio,
                    md.log_decrement,
                    md.whirl.as_str(),
                    if md.growing { "  UNSTABLE" } else { "" }
                )?;
            }
        }
        // Campbell table: mode rank against speed.
        outln!()?;
        outln!("Campbell table (Hz; F forward, B backward, - none):")?;
        out!("  {:>4}", "mode")?;
        for rpm in &speeds {
            out!("  {:>12}", format!("{rpm} rpm"))?;
        }
        outln!()?;
        let rows = results.iter().map(|m| m.modes.len()).max().unwrap_or(0);
        for k in 0..rows {
            out!("  {:>4}", k + 1)?;
            for m in &results {
                match m.modes.get(k) {
                    Some(md) => {
                        let tag = match md.whirl {
                            Whirl::Forward => "F",
                            Whirl::Backward => "B",
                            Whirl::None => "-",
                        };
                        out!("  {:>10.2} {tag}", md.frequency_hz)?;
                    }
                    None => out!("  {:>12}", "")?,
                }
            }
            outln!()?;
        }
    }
    if let Some(p) = &args.plot {
        let points: Vec<touchdown_plot::CampbellPoint> = speeds
            .iter()
            .zip(&results)
            .flat_map(|(&rpm, m)| {
                m.modes.iter().map(move |md| touchdown_plot::CampbellPoint {
                    speed_rpm: rpm,
                    freq_hz: md.frequency_hz,
                    whirl: whirl_of(md.whirl),
                    damping_ratio: md.damping_ratio,
                    growing: md.growing,
                })
            })
            .collect();
        let name = rig
            .name
            .clone()
            .unwrap_or_else(|| args.rig.display().to_string());
        let title = if backup.is_some() {
            format!("{name}: Campbell diagram on the backup bearings")
        } else {
            format!("{name}: Campbell diagram")
        };
        touchdown_plot::campbell_plot(p, &title, &points, &critical_rpm)?;
        errln!("touchdown: wrote {}", p.display())?;
    }
    if unstable {
        return Err(Failure {
            status: 3,
            error: anyhow!("the closed loop is unstable (see the warnings above)"),
        });
    }
    Ok(())
}

/// `rig modes --json`, keys in the documented order.
#[derive(serde::Serialize)]
struct ModesJson {
    /// Levitated: the forward critical speeds up to the top speed asked for.
    #[serde(skip_serializing_if = "Option::is_none")]
    forward_critical_speeds_rpm: Option<Vec<f64>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    on_backup_bearings: Option<BackupJson>,
    speeds_rpm: Vec<f64>,
    modes: Vec<Vec<ModeJson>>,
}

/// Critical speeds as `4933 rpm (82.22 Hz), ...`; `None` when there are none.
fn critical_speed_list(critical_rpm: &[f64]) -> Option<String> {
    let list: Vec<String> = critical_rpm
        .iter()
        .map(|rpm| format!("{rpm:.0} rpm ({:.2} Hz)", rpm / 60.0))
        .collect();
    (!list.is_empty()).then(|| list.join(", "))
}

/// The forward critical speeds on the backup bearings, one line.
fn print_backup_criticals(critical_rpm: &[f64], max_freq_hz: f64) -> Result<(), Failure> {
    outln!(
        "forward critical speeds: {}",
        critical_speed_list(critical_rpm).unwrap_or_else(|| format!("none up to {max_freq_hz} Hz"))
    )?;
    Ok(())
}

/// `rig modes --on-backup-bearings --json`: the supports and the forward
/// critical speeds.
#[derive(serde::Serialize)]
struct BackupJson {
    /// "all_round" or "resting".
    hold: &'static str,
    bearings: Vec<BackupPlaneJson>,
    forward_critical_speeds_rpm: Vec<f64>,
}

#[derive(serde::Serialize)]
struct BackupPlaneJson {
    name: String,
    z_m: f64,
    load_n: f64,
    contact_stiffness_n_m: f64,
    support_stiffness_n_m: [f64; 2],
    stiffness_n_m: [f64; 2],
    damping_n_s_m: [f64; 2],
}

#[derive(serde::Serialize)]
struct ModeJson {
    freq_hz: f64,
    damping_ratio: f64,
    growing: bool,
    log_dec: f64,
    whirl: &'static str,
}

/// A named plane of the rig and its node.
struct Plane {
    name: String,
    kind: &'static str,
    z_m: f64,
    node: usize,
}

fn planes(rig: &Rig, model: &RotorModel) -> Result<Vec<Plane>, Failure> {
    let mut out = Vec::new();
    let mut add = |name: String, kind, z_m: f64| -> Result<(), Failure> {
        let node = model.node_at(z_m).map_err(bad)?;
        out.push(Plane {
            name,
            kind,
            z_m,
            node,
        });
        Ok(())
    };
    for b in &rig.backup_bearings {
        add(b.name.clone(), "backup_bearing", b.z_m)?;
    }
    for s in &rig.sensors {
        add(s.name.clone(), "sensor", s.z_m)?;
    }
    for a in &rig.ambs {
        add(a.name.clone(), "amb", a.z_m)?;
    }
    for b in &rig.bearings {
        add(b.name.clone(), "bearing", b.z_m)?;
    }
    for d in &rig.disks {
        add(d.name.clone(), "disk", d.z_m)?;
    }
    for (i, u) in rig.unbalance.iter().enumerate() {
        let name = u.name.clone().unwrap_or_else(|| format!("unbalance[{i}]"));
        add(name, "unbalance", u.z_m)?;
    }
    Ok(out)
}

fn unbalance(args: &UnbalanceArgs) -> Result<(), Failure> {
    let speeds = parse_speeds(&args.speeds_rpm)?;
    if let Some(p) = &args.plot {
        touchdown_plot::OutputFormat::from_path(p)?;
    }
    let rig = load_rig(&args.rig, &args.set)?;
    if rig.unbalance.is_empty() {
        return Err(bad(format!(
            "{}: unbalance: the rig has no unbalance planes",
            args.rig.display()
        )));
    }
    let model = RotorModel::from_rig(&rig).map_err(bad)?;
    let cl = ClosedLoop::of_rig(&rig, &model).map_err(bad)?;
    let loads = UnbalanceLoad::of_rig_planes(&model, &rig.unbalance).map_err(bad)?;
    let planes = planes(&rig, &model)?;
    // [plane][speed] orbit
    let mut orbits = vec![Vec::with_capacity(speeds.len()); planes.len()];
    for &rpm in &speeds {
        let ss = cl.unbalance_response(&loads, rad_s(rpm)).map_err(bad)?;
        for (p, plane) in planes.iter().enumerate() {
            orbits[p].push(ss.orbit_at(plane.node));
        }
    }
    if args.json {
        let planes_json: Vec<Value> = planes
            .iter()
            .zip(&orbits)
            .map(|(p, o)| {
                json!({
                    "name": p.name,
                    "kind": p.kind,
                    "z_m": p.z_m,
                    "amplitude_m": o.iter().map(|o| o.semi_major_m()).collect::<Vec<_>>(),
                    "x_amplitude_m": o.iter().map(|o| o.amplitude_x_m()).collect::<Vec<_>>(),
                    "x_phase_deg": o.iter().map(|o| o.phase_x_deg()).collect::<Vec<_>>(),
                    "y_amplitude_m": o.iter().map(|o| o.amplitude_y_m()).collect::<Vec<_>>(),
                    "y_phase_deg": o.iter().map(|o| o.phase_y_deg()).collect::<Vec<_>>(),
                    "forward_radius_m": o.iter().map(|o| o.forward_radius_m()).collect::<Vec<_>>(),
                    "backward_radius_m": o.iter().map(|o| o.backward_radius_m()).collect::<Vec<_>>(),
                })
            })
            .collect();
        outln!(
            "{}",
            serde_json::to_string_pretty(&json!({"speeds_rpm": speeds, "planes": planes_json}))?
        )?;
    } else {
        let name = rig
            .name
            .clone()
            .unwrap_or_else(|| args.rig.display().to_string());
        outln!(
            "rig {name}: steady-state unbalance response, AMB loops linearised (amplitude: semi-major axis of the orbit; phase of x and y relative to the rotor angle)"
        )?;
        for (p, o) in planes.iter().zip(&orbits) {
            outln!()?;
            outln!("{} ({}, z = {} m):", p.name, p.kind, p.z_m)?;
            outln!(
                "  {:>10}  {:>12}  {:>10}  {:>12}  {:>10}  {:>12}",
                "rpm",
                "ampl um",
                "|x| um",
                "x phase deg",
                "|y| um",
                "y phase deg"
            )?;
            for (rpm, o) in speeds.iter().zip(o) {
                outln!(
                    "  {:>10.1}  {:>12.4}  {:>10.4}  {:>12.2}  {:>10.4}  {:>12.2}",
                    rpm,
                    1e6 * o.semi_major_m(),
                    1e6 * o.amplitude_x_m(),
                    o.phase_x_deg(),
                    1e6 * o.amplitude_y_m(),
                    o.phase_y_deg()
                )?;
            }
        }
    }
    if let Some(path) = &args.plot {
        let traces: Vec<touchdown_plot::ResponseTrace> = planes
            .iter()
            .zip(&orbits)
            .filter(|(p, _)| p.kind != "unbalance" && p.kind != "disk")
            .map(|(p, o)| touchdown_plot::ResponseTrace {
                plane: p.name.clone(),
                speed_rpm: speeds.clone(),
                amplitude_m: o.iter().map(|o| o.semi_major_m()).collect(),
                phase_deg: o.iter().map(|o| o.phase_x_deg()).collect(),
                limit: match p.kind {
                    "backup_bearing" => rig
                        .backup_bearings
                        .iter()
                        .find(|b| b.name == p.name)
                        .map(|b| ("clearance".to_string(), b.radial_clearance_m)),
                    "amb" => rig
                        .ambs
                        .iter()
                        .find(|a| a.name == p.name)
                        .map(|a| ("air gap".to_string(), a.air_gap_m)),
                    _ => None,
                },
            })
            .collect();
        let name = rig
            .name
            .clone()
            .unwrap_or_else(|| args.rig.display().to_string());
        touchdown_plot::unbalance_plot(path, &format!("{name}: unbalance response"), &traces)?;
        errln!("touchdown: wrote {}", path.display())?;
    }
    Ok(())
}

/// `--frequencies-hz A:B:N`: N log-spaced frequencies from A to B.
fn parse_frequencies(text: &str) -> Result<Vec<f64>, Failure> {
    let parts: Vec<&str> = text.split(':').collect();
    let [a, b, n] = parts.as_slice() else {
        return Err(bad(format!(
            "--frequencies-hz: {text:?}: expected A:B:N (N frequencies from A to B Hz)"
        )));
    };
    let hz = |s: &str| -> Result<f64, Failure> {
        match s.trim().parse::<f64>() {
            Ok(v) if v > 0.0 && v.is_finite() => Ok(v),
            _ => Err(bad(format!(
                "--frequencies-hz: {s:?} is not a frequency > 0 Hz"
            ))),
        }
    };
    let (a, b) = (hz(a)?, hz(b)?);
    let n: usize = n
        .trim()
        .parse()
        .map_err(|_| bad(format!("--frequencies-hz: N = {n:?} is not a whole number")))?;
    if a >= b || !(2..=100_000).contains(&n) {
        return Err(bad(format!(
            "--frequencies-hz: {text:?}: need A < B and 2 <= N <= 100000"
        )));
    }
    Ok(touchdown_sim::log_frequencies(a, b, n))
}

fn sensitivity(args: &SensitivityArgs) -> Result<(), Failure> {
    let freqs = parse_frequencies(&args.frequencies_hz)?;
    if !(args.speed_rpm.is_finite() && args.speed_rpm.abs() <= MAX_SPEED_RPM) {
        return Err(bad(format!(
            "--speed-rpm: {} is not a speed (at most {MAX_SPEED_RPM:e} rpm)",
            args.speed_rpm
        )));
    }
    if let Some(p) = &args.plot {
        touchdown_plot::OutputFormat::from_path(p)?;
    }
    let rig = load_rig(&args.rig, &args.set)?;
    let name = rig
        .name
        .clone()
        .unwrap_or_else(|| args.rig.display().to_string());
    let model = RotorModel::from_rig(&rig).map_err(bad)?;
    let cl = ClosedLoop::of_rig(&rig, &model).map_err(bad)?;
    if cl.loops.is_empty() {
        return Err(bad(format!(
            "{}: ambs: the rig has no AMBs",
            args.rig.display()
        )));
    }
    let w = rad_s(args.speed_rpm);
    // The sensitivity of an unstable loop is not a margin: say so first.
    let roots = cl.modes(w, &DampedOptions::default()).map_err(bad)?;
    let response = cl.output_sensitivity(w, &freqs).map_err(bad)?;
    let peaks = response.peaks(&cl).map_err(bad)?;
    // ClosedLoop::of_rig closes x then y of every AMB, in the rig's order.
    let axes: Vec<String> = rig
        .ambs
        .iter()
        .flat_map(|a| [format!("{} x", a.name), format!("{} y", a.name)])
        .collect();
    let worst = peaks.iter().enumerate().fold(0, |best, (k, p)| {
        if p.magnitude > peaks[best].magnitude {
            k
        } else {
            best
        }
    });
    let limits = touchdown_sim::ISO_14839_ZONE_LIMITS;
    if args.json {
        let axes_json: Vec<Value> = axes
            .iter()
            .zip(&peaks)
            .zip(&response.diagonal)
            .map(|((axis, p), d)| {
                json!({
                    "axis": axis,
                    "peak": p.magnitude,
                    "peak_db": p.magnitude_db(),
                    "peak_frequency_hz": p.frequency_hz,
                    "zone": p.zone.letter(),
                    "magnitude": d.iter().map(|c| c.norm()).collect::<Vec<_>>(),
                    "phase_deg": d.iter().map(|c| c.arg().to_degrees()).collect::<Vec<_>>(),
                })
            })
            .collect();
        outln!(
            "{}",
            serde_json::to_string_pretty(&json!({
                "rig": name,
                "speed_rpm": args.speed_rpm,
                "stable": roots.is_stable(),
                "zone_limits": limits,
                "zone": peaks[worst].zone.letter(),
                "worst_axis": axes[worst],
                "frequencies_hz": response.frequencies_hz,
                "axes": axes_json,
            }))?
        )?;
    } else {
        outln!(
            "rig {name}: output sensitivity of the AMB loops at {} rpm, {} to {} Hz (ISO 14839-3 zones by peak |S|: A below {} ({:.1} dB), B below {} ({:.1} dB), C below {} ({:.1} dB), D above)",
            args.speed_rpm,
            freqs[0],
            freqs[freqs.len() - 1],
            limits[0],
            20.0 * limits[0].log10(),
            limits[1],
            20.0 * limits[1].log10(),
            limits[2],
            20.0 * limits[2].log10(),
        )?;
        outln!()?;
        outln!(
            "  {:<16}  {:>8}  {:>8}  {:>10}  {:>4}",
            "axis",
            "peak |S|",
            "peak dB",
            "at Hz",
            "zone"
        )?;
        for (axis, p) in axes.iter().zip(&peaks) {
            outln!(
                "  {:<16}  {:>8.3}  {:>8.2}  {:>10.1}  {:>4}",
                axis,
                p.magnitude,
                p.magnitude_db(),
                p.frequency_hz,
                p.zone.letter()
            )?;
        }
        outln!()?;
        outln!(
            "zone {} (worst axis {}: peak {:.3} = {:.2} dB at {:.1} Hz)",
            peaks[worst].zone.letter(),
            axes[worst],
            peaks[worst].magnitude,
            peaks[worst].magnitude_db(),
            peaks[worst].frequency_hz
        )?;
    }
    if let Some(path) = &args.plot {
        let traces: Vec<touchdown_plot::SensitivityTrace> = axes
            .iter()
            .zip(&peaks)
            .zip(&response.diagonal)
            .map(|((axis, p), d)| touchdown_plot::SensitivityTrace {
                axis: axis.clone(),
                frequency_hz: response.frequencies_hz.clone(),
                magnitude: d.iter().map(|c| c.norm()).collect(),
                peak: (p.frequency_hz, p.magnitude),
            })
            .collect();
        touchdown_plot::sensitivity_plot(
            path,
            &format!("{name}: AMB output sensitivity at {} rpm", args.speed_rpm),
            &traces,
            limits,
        )?;
        errln!("touchdown: wrote {}", path.display())?;
    }
    if !roots.is_stable() {
        return Err(Failure {
            status: 3,
            error: anyhow!(
                "the closed loop is unstable at {} rpm ({} growing root(s)): its sensitivity is no stability margin",
                args.speed_rpm,
                roots.unstable_roots
            ),
        });
    }
    Ok(())
}

fn bench(args: &BenchArgs) -> Result<(), Failure> {
    if !(args.duration_s > 0.0 && args.duration_s.is_finite()) {
        return Err(bad(format!(
            "--duration-s: must be > 0, got {}",
            args.duration_s
        )));
    }
    if args.repeat == 0 {
        return Err(bad("--repeat: must be >= 1"));
    }
    let rig = load_rig(&args.rig, &args.set)?;
    let options = MachineOptions {
        modal_cutoff_hz: args.modal_cutoff_hz,
    };
    let t_build = Instant::now();
    let machine = Machine::from_rig(&rig, &options).map_err(bad)?;
    let build_s = t_build.elapsed().as_secs_f64();
    let layout = machine.layout();
    if let Some(t) = args.drop_at_s {
        if !(t >= 0.0 && t < args.duration_s) {
            return Err(bad(format!(
                "--delevitation-s: must be in [0, --duration-s), got {t}"
            )));
        }
    }
    let method = match args.method.as_str() {
        "dopri5" => Method::Dopri5,
        "rosenbrock" => Method::RosenbrockW,
        _ => Method::Auto,
    };
    let mut scenario = Scenario {
        amb_off_s: args.drop_at_s,
        drive_off_s: args.drop_at_s,
        method,
        ..Scenario::levitated(args.speed_rpm, args.duration_s)
    };
    if let Some(r) = args.rtol {
        if !(r > 0.0 && r < 1.0) {
            return Err(bad(format!("--rtol: must be in (0, 1), got {r}")));
        }
        scenario.drop_tolerances.rtol = r;
    }
    if let Some(a) = args.displacement_atol_m {
        if !(a > 0.0 && a.is_finite()) {
            return Err(bad(format!("--displacement-atol-m: must be > 0, got {a}")));
        }
        scenario.drop_tolerances.displacement_atol_m = a;
    }
    let mut walls = Vec::with_capacity(args.repeat);
    let mut samples = 0u64;
    let mut stats = None;
    let mut checksum = 0.0;
    for _ in 0..args.repeat {
        let sim = Simulation::new(machine.clone(), &scenario).map_err(bad)?;
        let t0 = Instant::now();
        let mut n = 0u64;
        let mut sum = 0.0;
        let sim = sim
            .run(|s| {
                n += 1;
                sum += s.backup_bearings.iter().flatten().sum::<f64>();
            })
            .map_err(bad)?;
        walls.push(t0.elapsed().as_secs_f64());
        samples = n;
        checksum = sum;
        stats = Some(sim.stats());
    }
    let mut sorted = walls.clone();
    sorted.sort_by(f64::total_cmp);
    let best = sorted[0];
    let median = sorted[sorted.len() / 2];
    let stats = stats.unwrap_or_default();
    if args.json {
        outln!(
            "{}",
            serde_json::to_string_pretty(&json!({
                "speed_rpm": args.speed_rpm,
                "duration_s": args.duration_s,
                "delevitation_s": args.drop_at_s,
                "method": args.method,
                "drop_rtol": scenario.drop_tolerances.rtol,
                "drop_displacement_atol_m": scenario.drop_tolerances.displacement_atol_m,
                "samples": samples,
                "modes": layout.modes,
                "states": layout.dim(),
                "build_s": build_s,
                "wall_s_best": best,
                "wall_s_median": median,
                "real_time_factor_best": args.duration_s / best,
                "real_time_factor_median": args.duration_s / median,
                "steps_accepted": stats.accepted,
                "steps_rejected": stats.rejected,
                "evaluations": stats.evaluations,
                "checksum": checksum,
            }))?
        )?;
    } else {
        let what = match args.drop_at_s {
            Some(t) => format!(
                "drop (AMBs and drive off at {t} s, method {}{})",
                args.method,
                match (args.rtol, args.displacement_atol_m) {
                    (None, None) => String::new(),
                    _ => format!(
                        ", drop rtol {:e}, displacement atol {:e} m",
                        scenario.drop_tolerances.rtol, scenario.drop_tolerances.displacement_atol_m
                    ),
                }
            ),
            None => format!("levitated (method {})", args.method),
        };
        outln!(
            "{} s {what} at {} rpm, {} samples at {} Hz; reduced rotor: {} modes, {} states (model built in {:.3} s)",
            args.duration_s,
            args.speed_rpm,
            samples,
            rig.fs_hz,
            layout.modes,
            layout.dim(),
            build_s
        )?;
        outln!(
            "  wall time {:.4} s best, {:.4} s median of {}: real-time factor {:.1}x best, {:.1}x median",
            best,
            median,
            args.repeat,
            args.duration_s / best,
            args.duration_s / median
        )?;
        outln!(
            "  {} steps ({} rejected), {} evaluations, {:.2} us per evaluation",
            stats.accepted,
            stats.rejected,
            stats.evaluations,
            1e6 * best / stats.evaluations.max(1) as f64
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn speeds_parse_as_list_or_range() {
        let ok = |s| parse_speeds(s).ok().unwrap();
        assert_eq!(ok("0,1000,3000"), vec![0.0, 1000.0, 3000.0]);
        assert_eq!(ok("1000:3000:3"), vec![1000.0, 2000.0, 3000.0]);
        assert_eq!(ok("500:500:1"), vec![500.0]);
        for bad in ["", "1,x", "1:2", "1:2:0", "1:2:1", "nan", "1:2:x"] {
            assert!(parse_speeds(bad).is_err(), "{bad:?}");
        }
    }
}
