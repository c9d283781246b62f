//! Calibration end to end: identifiability on logs simulated with hidden
//! parameters, the cache's resume, and the refusals of bad files.

use std::io::BufWriter;
use std::path::{Path, PathBuf};
use touchdown_calibrate::{calibrate, Calibration, CalibrationError, RunOptions};
use touchdown_droplog::LogWriter;
use touchdown_sim::{parse_value, rig_with_overrides};
use touchdown_sim::{run_drop, DropSpec, Rig};

const RIG: &str = include_str!("../../../configs/rigs/default.toml");

/// Simulates `spec` on `rig` and writes its drop log (measured positions,
/// speed, AMB state) to `path`.
fn write_log(rig: &Rig, spec: &DropSpec, path: &Path) {
    let names: Vec<&str> = rig
        .backup_bearings
        .iter()
        .map(|b| b.name.as_str())
        .collect();
    let file = std::fs::File::create(path).unwrap();
    let mut w = LogWriter::new(BufWriter::new(file), &names, &["amb_on"]).unwrap();
    let mut row = Vec::new();
    run_drop(rig, spec, |s| {
        row.clear();
        for p in &s.measured_backup_bearings {
            row.extend_from_slice(p);
        }
        row.push(if s.amb_on { 1.0 } else { 0.0 });
        w.row(s.t_s, s.speed_rad_s * 30.0 / std::f64::consts::PI, &row)
            .unwrap();
    })
    .unwrap();
    w.finish().unwrap();
}

fn options(dir: &Path) -> RunOptions {
    RunOptions {
        report_dir: dir.join("report"),
        threads: 0,
        progress: touchdown_study::ProgressMode::Off,
        max_evaluations: None,
    }
}

fn setup(files: &[(&str, &str)]) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("rig.toml"), RIG).unwrap();
    for (name, text) in files {
        std::fs::write(dir.path().join(name), text).unwrap();
    }
    let path = dir.path().join("calibration.toml");
    (dir, path)
}

const HIDDEN: [(&str, f64); 3] = [
    ("backup_bearings[*].support_stiffness_n_m", 2.5e7),
    ("backup_bearings[*].support_damping_n_s_m", 1800.0),
    ("unbalance[0].magnitude_kg_m", 1.6e-4),
];

/// Logs simulated on the default rig with hidden support stiffness,
/// support damping and unbalance (at 3000 and 6000 rpm, 70 ms of drop
/// each); a calibration from wrong starting values (a factor 2.7 to 4 off)
/// recovers each within 10 %, and the profiles call all three constrained.
/// About 320 evaluations of 2 drops x 2 members: some 80 s of CPU.
#[test]
fn identifiability_recovers_hidden_support_and_unbalance() {
    let t0 = std::time::Instant::now();
    let (dir, path) = setup(&[]);
    let overrides: Vec<_> = HIDDEN
        .iter()
        .map(|(k, v)| (k.to_string(), parse_value(&format!("{v:e}"))))
        .collect();
    let hidden = rig_with_overrides(RIG, &overrides).unwrap();
    for speed in [3000.0, 6000.0] {
        let mut spec = DropSpec::at_speed(speed);
        spec.delevitation_s = 0.1;
        spec.duration_s = 0.07;
        spec.window = 200;
        // The measured drop: one realisation, not a member of the
        // calibration's ensembles.
        write_log(
            &hidden,
            &spec.replicate(1000),
            &dir.path().join(format!("drop-{speed}.csv")),
        );
    }
    let log = |speed: &str| {
        format!(
            r#"
[[observations]]
log = "drop-{speed}.csv"
figures.impact_depth_m = {{ relative = 0.01 }}
figures.bounce_height_m = {{ relative = 0.02 }}
figures.first_impact_s = {{ tolerance = 2e-4 }}
figures.vval_per_s = {{ relative = 0.1, weight = 0.2 }}
"#
        )
    };
    let text = format!(
        r#"
rig = "rig.toml"
ensemble = 2
scenario = {{ delevitation_s = 0.1, window = 200 }}
[optimiser]
max_evaluations = 320
population = 8
initial_step = 0.2
profile_points = 5
[[parameters]]
key = "backup_bearings[*].support_stiffness_n_m"
min = 3e6
max = 1e8
scale = "log"
start = 6e6
[[parameters]]
key = "backup_bearings[*].support_damping_n_s_m"
min = 200.0
max = 5000.0
scale = "log"
start = 500.0
[[parameters]]
key = "unbalance[0].magnitude_kg_m"
min = 3e-5
max = 5e-4
scale = "log"
start = 6e-5
{}{}"#,
        log("3000"),
        log("6000")
    );
    std::fs::write(&path, text).unwrap();
    let cal = Calibration::from_file(&path).unwrap();
    let out = calibrate(&cal, &options(dir.path())).unwrap();
    eprintln!(
        "identifiability: objective {} -> {}, {} evaluations, {:.1} s",
        out.start.objective,
        out.best.objective,
        out.evaluated,
        t0.elapsed().as_secs_f64()
    );
    for ((key, truth), got) in HIDDEN.iter().zip(&out.best.values) {
        let err = (got / truth - 1.0).abs();
        eprintln!(
            "  {key}: hidden {truth:e}, fitted {got:e} ({:.1} %)",
            100.0 * err
        );
        assert!(
            err < 0.10,
            "{key}: fitted {got:e}, hidden {truth:e}: {:.1} % off",
            100.0 * err
        );
    }
    for p in &out.profiles {
        assert!(!p.flat, "{} reported unconstrained: {p:?}", p.key);
        assert!(p.within.0 < p.within.1);
    }
    // The report and the calibrated rig are written and read back.
    let files =
        touchdown_calibrate::write_report(&cal, &out, &dir.path().join("report"), "png").unwrap();
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&files.json).unwrap()).unwrap();
    assert_eq!(report["parameters"].as_array().unwrap().len(), 3);
    assert!(std::fs::metadata(&files.profile_plot).unwrap().len() > 1000);
    let rig_path = dir.path().join("calibrated.toml");
    touchdown_calibrate::write_rig(&cal, &out, &rig_path).unwrap();
    let rig = Rig::from_file(&rig_path).unwrap();
    assert_eq!(
        rig.backup_bearings[1].support_stiffness_n_m,
        out.best.values[0]
    );
    // Named after the calibration, its description saying from which rig.
    assert_eq!(rig.name.as_deref(), Some(cal.name.as_str()));
    let description = rig.description.as_deref().unwrap_or_default();
    assert!(description.contains("calibrated by"), "{description}");
    let text = std::fs::read_to_string(&rig_path).unwrap();
    assert!(text.contains("# Objective") && text.contains("drop-3000.csv"));
}

const SEQUENCE: &str = r#"
rig = "rig.toml"
ensemble = 2
scenario = { delevitation_s = 0.05, duration_s = 0.12, window = 500 }
[optimiser]
max_evaluations = 6
population = 3
profile_points = 3
[[parameters]]
key = "backup_bearings[*].support_damping_n_s_m"
min = 200.0
max = 5000.0
scale = "log"
[[observations]]
speed_rpm = 2000
bearing = "bb_left"
sequence = [{ regime = "bouncing", min_s = 0.05 }, { regime = "rocking" }]
"#;

/// A second run of the same calibration finds every evaluation in the
/// cache and runs none; a changed observation misses it.
#[test]
fn a_second_run_resumes_from_the_cache() {
    let (dir, path) = setup(&[]);
    std::fs::write(&path, SEQUENCE).unwrap();
    let cal = Calibration::from_file(&path).unwrap();
    let first = calibrate(&cal, &options(dir.path())).unwrap();
    assert!(first.evaluated > 0);
    let second = calibrate(&cal, &options(dir.path())).unwrap();
    assert_eq!(second.evaluated, 0, "{} evaluated again", second.evaluated);
    assert_eq!(second.cached, first.evaluated + first.cached);
    assert_eq!(second.best, first.best);
    // A cut-off last line (an interrupted write) is skipped, not fatal.
    let cache = dir.path().join("report/evaluations.jsonl");
    let mut text = std::fs::read_to_string(&cache).unwrap();
    text.push_str("{\"key\": \"abc");
    std::fs::write(&cache, text).unwrap();
    let third = calibrate(&cal, &options(dir.path())).unwrap();
    assert_eq!(third.evaluated, 0);
    // Another observation: other keys.
    std::fs::write(&path, SEQUENCE.replace("min_s = 0.05", "min_s = 0.06")).unwrap();
    let cal = Calibration::from_file(&path).unwrap();
    let fourth = calibrate(&cal, &options(dir.path())).unwrap();
    assert!(fourth.evaluated > 0);
}

fn refusal(text: &str) -> (String, String) {
    let (dir, path) = setup(&[("log.csv", "t,speed_rpm,bb_left_x,bb_left_y\n")]);
    std::fs::write(&path, text).unwrap();
    let e = Calibration::from_file(&path).expect_err("must be refused");
    assert!(e.is_bad_input(), "{e}");
    let msg = e.to_string();
    assert!(msg.contains("calibration.toml"), "{msg}");
    drop(dir);
    match e {
        CalibrationError::Invalid { key, .. } => (key, msg),
        _ => unreachable!(),
    }
}

#[test]
fn bad_files_are_refused_naming_the_key() {
    let base = SEQUENCE;
    let (k, m) = refusal(&base.replace("support_damping_n_s_m", "support_dampnig_n_s_m"));
    assert!(
        k.starts_with("parameters[0]") && m.contains("support_dampnig_n_s_m"),
        "{m}"
    );
    let (k, m) = refusal(&base.replace("min = 200.0", "min = 9000.0"));
    assert_eq!(k, "parameters[0].max", "{m}");
    assert!(m.contains("reversed"), "{m}");
    let (k, m) = refusal(&base.replace("min = 200.0", "min = 0.0"));
    assert_eq!(k, "parameters[0].min", "{m}");
    let (k, m) = refusal(&base.replace("\"rocking\"", "\"rolling\""));
    assert_eq!(k, "observations[0].sequence[1].regime", "{m}");
    assert!(m.contains("rolling") && m.contains("forward_whirl"), "{m}");
    let (k, m) = refusal(&base.replace("\"bb_left\"", "\"bb_middle\""));
    assert_eq!(k, "observations[0].bearing", "{m}");
    assert!(m.contains("bb_right"), "{m}");
    let (k, m) = refusal(&base.replace("scale = \"log\"", "scale = \"logarithmic\""));
    assert_eq!(k, "parameters[0].scale", "{m}");
    let (k, m) = refusal(&format!(
        "{base}\n[[observations]]\nlog = \"missing.csv\"\n"
    ));
    assert_eq!(k, "observations[1].log", "{m}");
    assert!(m.contains("missing.csv"), "{m}");
    let (k, m) = refusal(&format!(
        "{base}\n[[observations]]\nlog = \"log.csv\"\nfigures.vval = {{ relative = 0.1 }}\n"
    ));
    assert!(k.starts_with("observations[1]"), "{k}: {m}");
    let (k, _) = refusal(&format!("{base}\n[[observations]]\nspeed_rpm = 1000\n"));
    assert_eq!(k, "observations[1]");
    let (k, _) = refusal(&base.replace("ensemble = 2", "ensemble = 0"));
    assert_eq!(k, "ensemble");
    let (k, m) = refusal(&base.replace("rig = \"rig.toml\"", "rig = \"nope.toml\""));
    assert_eq!(k, "rig", "{m}");
    let (k, m) = refusal(&base.replace("duration_s = 0.12", "duration_s = -1"));
    assert!(k.starts_with("observations[0].scenario"), "{k}: {m}");
    let (k, m) = refusal(&format!("{base}\ncolour = 3\n"));
    assert!(m.contains("colour"), "{k}: {m}");
}

/// A log simulated on the rig itself, as member 0 of a 1-member ensemble:
/// every figure (all seven by default) comes out the same from the log as
/// from the simulation, within 5 % of its tolerance (the event's length is
/// the log's, to a sample: Vvala moves by 0.2 %).
#[test]
fn a_log_of_the_rig_itself_matches_every_figure() {
    let (dir, path) = setup(&[]);
    let rig = Rig::from_toml_str(RIG).unwrap();
    let mut spec = DropSpec::at_speed(4000.0);
    spec.delevitation_s = 0.1;
    spec.duration_s = 0.07;
    spec.window = 200;
    write_log(&rig, &spec.replicate(0), &dir.path().join("own.csv"));
    std::fs::write(
        &path,
        r#"
rig = "rig.toml"
scenario = { delevitation_s = 0.1, window = 200 }
[[parameters]]
key = "backup_bearings[*].support_damping_n_s_m"
min = 500.0
max = 2000.0
scale = "log"
start = 1000.0
[[observations]]
log = "own.csv"
"#,
    )
    .unwrap();
    // Without speed_rpm: the log's speed at delevitation.
    let cal = Calibration::from_file(&path).unwrap();
    assert!((cal.observations[0].drop.speed_rpm - 4000.0).abs() < 0.01);
    let text = std::fs::read_to_string(&path).unwrap();
    std::fs::write(
        &path,
        text.replace("log = \"own.csv\"", "log = \"own.csv\"\nspeed_rpm = 4000"),
    )
    .unwrap();
    let cal = Calibration::from_file(&path).unwrap();
    assert_eq!(cal.observations[0].drop.speed_rpm, 4000.0);
    let e = touchdown_calibrate::evaluate(&cal, &[1000.0]);
    let fit = &e.observations[0];
    let names: Vec<&str> = fit.figures.iter().map(|f| f.name.as_str()).collect();
    for figure in [
        "bb_left.vval_per_s",
        "bb_right.vvala_per_s",
        "bb_left.regime_times_s.bouncing",
        "bb_left.first_impact_s",
        "bb_right.bounce_height_m",
        "bb_right.impact_depth_m",
        "speed_decay_rpm",
    ] {
        assert!(names.contains(&figure), "{figure} not in {names:?}");
    }
    for f in &fit.figures {
        assert!(f.z.abs() < 0.05, "{}: {f:?}", f.name);
    }
    assert!(fit.residual < 0.05, "{fit:?}");
    // Another damping: the same log no longer fits.
    let e = touchdown_calibrate::evaluate(&cal, &[2000.0]);
    assert!(e.observations[0].residual > 0.1, "{:?}", e.observations[0]);
}
