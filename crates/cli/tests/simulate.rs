//! `touchdown simulate` as a user runs it: the real binary on the shipped
//! rig; its drop log read back by `touchdown analyze`.

mod common;
use common::{fails, json_ok, touchdown, DEFAULT_RIG};

/// A short drop (0.2 s levitated, 0.3 s of drop): the figures simulate
/// prints are those `analyze --start delevitation` computes from the drop
/// log it wrote, bit for bit, and the log has the columns of docs/design.md
/// section 3 plus the per-bearing race speed, normal force, penetration,
/// housing displacement and the AMB flag.
#[test]
fn simulate_figures_equal_analyze_of_its_drop_log() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("drop.csv");
    let fig = dir.path().join("orbit.png");
    let log_s = log.to_str().unwrap();
    let sim = json_ok(&[
        "simulate",
        "--rig",
        DEFAULT_RIG,
        "--speed-rpm",
        "3000",
        "--delevitation-s",
        "0.2",
        "--duration",
        "0.3",
        "--out",
        log_s,
        "--plot",
        fig.to_str().unwrap(),
        "--json",
    ]);
    let png = std::fs::read(&fig).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let text = std::fs::read_to_string(&log).unwrap();
    let header = text.lines().next().unwrap();
    assert_eq!(
        header,
        "t,speed_rpm,bb_left_x,bb_left_y,bb_right_x,bb_right_y,\
         bb_left_race_speed_rpm,bb_left_normal_force_n,bb_left_penetration_m,\
         bb_left_housing_x_m,bb_left_housing_y_m,\
         bb_right_race_speed_rpm,bb_right_normal_force_n,bb_right_penetration_m,\
         bb_right_housing_x_m,bb_right_housing_y_m,amb_on"
    );
    assert_eq!(text.lines().count(), 1 + 5001);
    let ana = json_ok(&[
        "analyze",
        log_s,
        "--rig",
        DEFAULT_RIG,
        "--start",
        "delevitation",
        "--json",
    ]);
    assert_eq!(ana["event"]["start_s"].as_f64(), Some(0.2));
    for (s, a) in sim["bearings"]
        .as_array()
        .unwrap()
        .iter()
        .zip(ana["bearings"].as_array().unwrap())
    {
        assert_eq!(s["name"], a["name"]);
        for k in ["vval", "vvala", "vval_sliding_max"] {
            assert_eq!(s[k].as_f64(), a[k].as_f64(), "{k}: {s} vs {a}");
        }
        // The rotor fell and touched: first contact near sqrt(2c/g) =
        // 7.1 ms (the AMBs held it a little below centre), with real force.
        let first = s["first_contact_s"].as_f64().unwrap();
        assert!(first > 0.004 && first < 0.0075, "{first}");
        assert!(s["max_normal_force_n"].as_f64().unwrap() > 10.0);
        let pen = s["max_penetration_m"].as_f64().unwrap();
        assert!(pen > 0.0 && pen < 0.1 * 0.25e-3, "{pen}");
        let r = &s["regimes"];
        let total: f64 = [
            "rocking_s",
            "bouncing_s",
            "forward_whirl_s",
            "backward_whirl_s",
            "free_s",
        ]
        .iter()
        .map(|k| r[k].as_f64().unwrap())
        .sum();
        assert!((total - 0.3).abs() < 0.051, "{r}");
    }
    let end = sim["final_speed_rpm"].as_f64().unwrap();
    assert!(end < 3000.0 && end > 2500.0, "{end}");
    assert_eq!(
        ana["event"]["speed_rpm_end"].as_f64(),
        sim["final_speed_rpm"].as_f64()
    );
}

/// The drop log's `<bearing>_housing_x_m`, `<bearing>_housing_y_m` are
/// the simulated samples' housing displacements, bit for bit, and the
/// housings move once the rotor is down.
#[test]
fn the_drop_log_has_the_housings_displacement() {
    use touchdown_sim::{run_drop, DropSpec, Rig};
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("drop.csv");
    let o = touchdown(&[
        "simulate",
        "--rig",
        DEFAULT_RIG,
        "--speed-rpm",
        "3000",
        "--delevitation-s",
        "0.05",
        "--duration",
        "0.05",
        "--out",
        log.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let rig = Rig::from_toml_str(&std::fs::read_to_string(DEFAULT_RIG).unwrap()).unwrap();
    let spec = DropSpec {
        delevitation_s: 0.05,
        duration_s: 0.05,
        ..DropSpec::at_speed(3000.0)
    };
    let mut housings = Vec::new();
    run_drop(&rig, &spec, |s| housings.push(s.housings.clone())).unwrap();
    let text = std::fs::read_to_string(&log).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|c| *c == name).unwrap();
    let cols: Vec<[usize; 2]> = ["bb_left", "bb_right"]
        .iter()
        .map(|b| {
            [
                col(&format!("{b}_housing_x_m")),
                col(&format!("{b}_housing_y_m")),
            ]
        })
        .collect();
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|f| f.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), housings.len());
    let mut moved = 0.0f64;
    for (row, h) in rows.iter().zip(&housings) {
        for (b, [x, y]) in cols.iter().enumerate() {
            assert_eq!(row[*x].to_bits(), h[b][0].to_bits(), "t = {}", row[0]);
            assert_eq!(row[*y].to_bits(), h[b][1].to_bits(), "t = {}", row[0]);
            moved = moved.max(row[*x].hypot(row[*y]));
        }
    }
    assert!(moved > 1e-7, "{moved}");
}

#[test]
fn same_seed_same_log() {
    let dir = tempfile::tempdir().unwrap();
    let run = |name: &str, seed: &str| {
        let p = dir.path().join(name);
        let o = touchdown(&[
            "simulate",
            "--rig",
            DEFAULT_RIG,
            "--speed-rpm",
            "2000",
            "--delevitation-s",
            "0.1",
            "--duration",
            "0.1",
            "--delevitation-jitter-s",
            "1e-5",
            "--seed",
            seed,
            "--out",
            p.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", common::stderr(&o));
        std::fs::read(p).unwrap()
    };
    let a = run("a.csv", "7");
    let b = run("b.csv", "7");
    let c = run("c.csv", "8");
    assert!(a == b, "same seed, different logs");
    assert!(a != c, "different seeds, same log");
}

#[test]
fn bad_options_and_overrides_are_refused_naming_them() {
    let base = ["simulate", "--rig", DEFAULT_RIG, "--speed-rpm", "3000"];
    let with = |extra: &[&str]| -> Vec<String> {
        base.iter()
            .chain(extra)
            .map(|s| s.to_string())
            .collect::<Vec<_>>()
    };
    let check = |extra: &[&str], needles: &[&str]| {
        let args = with(extra);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        fails(&args, needles);
    };
    check(&["--duration=-1"], &["duration_s"]);
    check(&["--delevitation-s", "nan"], &["delevitation_s"]);
    check(
        &["--set", "backup_bearings[*].friction_coefficient=-0.2"],
        &["friction_coefficient"],
    );
    check(
        &["--set", "backup_bearings[0].no_such_key=1"],
        &["no_such_key"],
    );
    check(&["--set", "nonsense"], &["--set nonsense"]);
    check(&["--ensemble", "1"], &["--ensemble"]);
    fails(
        &["simulate", "--rig", DEFAULT_RIG, "--speed-rpm", "inf"],
        &["speed_rpm"],
    );
    let o = touchdown(&[
        "simulate",
        "--rig",
        "/no/such/rig.toml",
        "--speed-rpm",
        "3000",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(common::stderr(&o).contains("/no/such/rig.toml"));
}

/// Relative spread (sample std / mean) of an ensemble figure.
fn rel_spread(v: &serde_json::Value) -> f64 {
    v["std"].as_f64().unwrap() / v["mean"].as_f64().unwrap()
}

/// `--ensemble`: a drop that settles (1000 rpm into rocking) gives the same
/// Vval whatever the tiny perturbation (its Vvala moves a little: the
/// rocking at the bottom is lightly damped and keeps some of the first
/// bounces' amplitude); a drop that is not settled (a fast drop, low
/// friction, heavy unbalance: bouncing and forward whirl trade places)
/// reports a spread of Vval more than ten times larger rather than one
/// arbitrary value.
#[test]
fn ensemble_reports_spread_where_the_drop_is_multistable_and_none_where_settled() {
    let ens = |speed: &str, sets: &[&str]| {
        let mut args = vec![
            "simulate",
            "--rig",
            DEFAULT_RIG,
            "--speed-rpm",
            speed,
            "--delevitation-s",
            "0.3",
            "--duration",
            "1.5",
            "--ensemble",
            "6",
            "--json",
        ];
        for s in sets {
            args.push("--set");
            args.push(s);
        }
        json_ok(&args)
    };
    let settled = ens("1000", &[]);
    let wild = ens(
        "8000",
        &[
            "backup_bearings[*].friction_coefficient=0.05",
            "unbalance[0].magnitude_kg_m=5e-4",
        ],
    );
    assert_eq!(settled["succeeded"], 6);
    assert_eq!(wild["succeeded"], 6);
    let mut settled_max: f64 = 0.0;
    let mut wild_max: f64 = 0.0;
    for b in settled["bearings"].as_array().unwrap() {
        let (v, va) = (rel_spread(&b["vval"]), rel_spread(&b["vvala"]));
        assert!(v < 0.01 && va < 0.05, "settled drop spreads: {b}");
        assert_eq!(b["dominant_regimes"], serde_json::json!({"rocking": 6}));
        settled_max = settled_max.max(v);
    }
    for b in wild["bearings"].as_array().unwrap() {
        wild_max = wild_max.max(rel_spread(&b["vval"]));
    }
    assert!(
        wild_max > 0.04 && wild_max > 10.0 * settled_max,
        "multistable spread {wild_max}, settled {settled_max}: {wild}"
    );
    // Each member's own figures are reported too.
    assert_eq!(wild["members"].as_array().unwrap().len(), 6);
}

/// The textbook free fall through the CLI: straight, centred, at rest, AMBs
/// off at t = 0: first contact at sqrt(2c/g) = 7.1392 ms (between samples:
/// the penetration is interpolated), well within 0.5 %. From the levitated
/// equilibrium the sagging shaft springs back as it falls and its ends
/// (where the backup bearings are) touch earlier.
#[test]
fn free_fall_first_contact_at_sqrt_2c_over_g() {
    let run = |start: &str| {
        json_ok(&[
            "simulate",
            "--rig",
            DEFAULT_RIG,
            "--speed-rpm",
            "0",
            "--delevitation-s",
            "0",
            "--duration",
            "0.02",
            "--start",
            start,
            "--json",
        ])
    };
    let want = (2.0f64 * 0.25e-3 / 9.81).sqrt();
    let centred = run("centred");
    for b in centred["bearings"].as_array().unwrap() {
        let t = b["first_contact_s"].as_f64().unwrap();
        assert!((t / want - 1.0).abs() < 0.005, "{t} vs {want}");
    }
    let sagging = run("equilibrium");
    for b in sagging["bearings"].as_array().unwrap() {
        let t = b["first_contact_s"].as_f64().unwrap();
        assert!(t < want && t > 0.9 * want, "{t} vs {want}");
    }
}

/// The drop scenario's flags reach the model: the delevitation offset and
/// its direction put the rotor centre where they say before the drop (here
/// 0.5 of the clearance at 45 deg), and sensor noise shows in the logged
/// positions with its standard deviation (estimated from the levitated
/// part, where the true centre is steady at 0 rpm).
#[test]
fn angle_offset_and_noise_flags_reach_the_drop() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("drop.csv");
    let o = touchdown(&[
        "simulate",
        "--rig",
        DEFAULT_RIG,
        "--speed-rpm",
        "0",
        "--offset-angle-deg",
        "45",
        "--offset",
        "0.5",
        "--noise-m",
        "1e-6",
        "--seed",
        "3",
        "--delevitation-s",
        "0.3",
        "--duration",
        "0.05",
        "--out",
        log.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let text = std::fs::read_to_string(&log).unwrap();
    let rows: Vec<Vec<f64>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    // Levitated samples from 0.1 s to delevitation (columns 2, 3: bb_left).
    let lev: Vec<&Vec<f64>> = rows.iter().filter(|r| r[0] >= 0.1 && r[0] < 0.3).collect();
    let n = lev.len() as f64;
    let (mx, my) = (
        lev.iter().map(|r| r[2]).sum::<f64>() / n,
        lev.iter().map(|r| r[3]).sum::<f64>() / n,
    );
    let c = 0.25e-3;
    let a = std::f64::consts::FRAC_PI_4;
    assert!((mx - 0.5 * c * a.cos()).abs() < 0.02 * c, "x {mx}");
    assert!((my - 0.5 * c * a.sin()).abs() < 0.02 * c, "y {my}");
    let sx = (lev.iter().map(|r| (r[2] - mx).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    assert!(sx > 0.8e-6 && sx < 1.25e-6, "noise std {sx}");
    fails(
        &[
            "simulate",
            "--rig",
            DEFAULT_RIG,
            "--speed-rpm",
            "0",
            "--offset",
            "1.5",
        ],
        &["offset"],
    );
    fails(
        &[
            "simulate",
            "--rig",
            DEFAULT_RIG,
            "--speed-rpm",
            "0",
            "--noise-m=-1",
        ],
        &["sensor_noise_m"],
    );
}

/// `--angle-deg`: the AMBs switch off at the instant the centre of mass is
/// at the angle on its orbit, and `--json` says when and where it was
/// (the instant within the levitated revolution after `--delevitation-s`,
/// the first dropped sample at or just after it); an angle the orbit does
/// not pass is refused with exit status 2, naming the angles it passes;
/// without an orbit (0 rpm) the same.
#[test]
fn angle_deg_switches_off_at_the_centre_of_mass_angle() {
    let v = json_ok(&[
        "simulate",
        "--rig",
        DEFAULT_RIG,
        "--speed-rpm",
        "6000",
        "--angle-deg",
        "-45",
        "--delevitation-s",
        "0.2",
        "--duration",
        "0.02",
        "--json",
    ]);
    let off = &v["switch_off"];
    let t = off["t_s"].as_f64().unwrap();
    let got = off["centre_of_mass_angle_deg"].as_f64().unwrap();
    assert_eq!(off["target_angle_deg"].as_f64(), Some(-45.0));
    assert!((got - 315.0).abs() < 1e-6, "{got}");
    assert!(off["centre_of_mass_radius_m"].as_f64().unwrap() > 0.0);
    assert!((0.2..0.21).contains(&t), "{t}");
    let first = v["delevitation_s"].as_f64().unwrap();
    assert!(first >= t && first - t <= 1e-4 + 1e-12, "{first} vs {t}");
    fails(
        &[
            "simulate",
            "--rig",
            DEFAULT_RIG,
            "--speed-rpm",
            "1000",
            "--angle-deg",
            "90",
            "--duration",
            "0.1",
        ],
        &["angle_deg", "never reached", "from 242.4", "to 297.5"],
    );
    fails(
        &[
            "simulate",
            "--rig",
            DEFAULT_RIG,
            "--speed-rpm",
            "0",
            "--angle-deg",
            "90",
            "--duration",
            "0.1",
        ],
        &["angle_deg", "no orbit"],
    );
    // Without --angle-deg: at the time, and the angle is reported.
    let v = json_ok(&[
        "simulate",
        "--rig",
        DEFAULT_RIG,
        "--speed-rpm",
        "6000",
        "--delevitation-s",
        "0.2",
        "--duration",
        "0.02",
        "--json",
    ]);
    assert_eq!(v["switch_off"]["t_s"].as_f64(), Some(0.2));
    assert!(v["switch_off"]["target_angle_deg"].is_null());
    assert!(v["switch_off"]["centre_of_mass_angle_deg"]
        .as_f64()
        .is_some());
}

/// The shipped monitor configuration is always armed: its alert setpoint
/// must sit above what the default rig gives while healthy and levitated
/// at its top speed (the unbalance orbit's own sliding Vval), or it alarms
/// on a machine that is fine.
#[test]
fn shipped_monitor_setpoints_sit_above_levitated_running() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("levitated.csv");
    let o = touchdown(&[
        "simulate",
        "--rig",
        DEFAULT_RIG,
        "--speed-rpm",
        "6000",
        "--delevitation-s",
        "0.8",
        "--duration",
        "0.01",
        "--out",
        log.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let ana = json_ok(&[
        "analyze",
        log.to_str().unwrap(),
        "--rig",
        DEFAULT_RIG,
        "--start",
        "0.2",
        "--duration",
        "0.55",
        "--json",
    ]);
    let cfg: toml::Table = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../configs/monitor.toml"
    ))
    .unwrap()
    .parse()
    .unwrap();
    let alert = cfg["setpoints"]["vval"]["alert_per_s"].as_float().unwrap();
    for b in ana["bearings"].as_array().unwrap() {
        let v = b["vval_sliding_max"].as_f64().unwrap();
        // Levitated, the rotor does move: the unbalance orbit.
        assert!(
            v > 10.0 && v < 0.8 * alert,
            "{}: {v} vs alert {alert}",
            b["name"]
        );
    }
}

/// The regime record is one: `simulate --json` and `analyze --json` of the
/// drop log it wrote (`--start delevitation`) give per bearing the same
/// seconds per regime, dominant and final regime, window and changes (their
/// times from the event start, delevitation for both). The drop, 8000 rpm
/// with low friction and five times the default unbalance, bounces and
/// whirls forward in turns, so the record has changes to compare.
#[test]
fn simulate_and_analyze_of_its_log_give_one_regime_record() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("drop.csv");
    let log_s = log.to_str().unwrap();
    let sim = json_ok(&[
        "simulate",
        "--rig",
        DEFAULT_RIG,
        "--speed-rpm",
        "8000",
        "--delevitation-s",
        "0.05",
        "--duration",
        "0.5",
        "--set",
        "backup_bearings[*].friction_coefficient=0.05",
        "--set",
        "unbalance[0].magnitude_kg_m=5e-4",
        "--out",
        log_s,
        "--json",
    ]);
    let ana = json_ok(&[
        "analyze",
        log_s,
        "--rig",
        DEFAULT_RIG,
        "--start",
        "delevitation",
        "--json",
    ]);
    let keys = [
        "rocking_s",
        "bouncing_s",
        "forward_whirl_s",
        "backward_whirl_s",
        "free_s",
        "dominant",
        "final",
        "window_s",
        "changes",
        "whirls",
    ];
    let (sb, ab) = (
        sim["bearings"].as_array().unwrap(),
        ana["bearings"].as_array().unwrap(),
    );
    assert_eq!(sb.len(), 2);
    for (s, a) in sb.iter().zip(ab) {
        let (rs, ra) = (&s["regimes"], &a["regimes"]);
        let mut names: Vec<&String> = rs.as_object().unwrap().keys().collect();
        names.sort();
        let mut want = keys.to_vec();
        want.sort();
        assert_eq!(names, want, "{rs}");
        assert_eq!(ra.as_object().unwrap().len(), keys.len(), "analyze: {ra}");
        // Numbers to 1e-9 (analyze fits its sampling rate to the time
        // column), names exactly.
        let same = |x: &serde_json::Value, y: &serde_json::Value, k: &str| match (
            x.as_f64(),
            y.as_f64(),
        ) {
            (Some(x), Some(y)) => assert!((x - y).abs() < 1e-9, "{k}: {rs} vs {ra}"),
            _ => assert_eq!(x, y, "{k}: {rs} vs {ra}"),
        };
        for k in &keys[..8] {
            same(&rs[k], &ra[k], k);
        }
        let changes = rs["changes"].as_array().unwrap();
        let analyzed = ra["changes"].as_array().unwrap();
        assert_eq!(changes.len(), analyzed.len(), "{rs} vs {ra}");
        for (c, d) in changes.iter().zip(analyzed) {
            same(
                &c["since_event_start_s"],
                &d["since_event_start_s"],
                "change time",
            );
            same(&c["regime"], &d["regime"], "change regime");
        }
        // The whirl runs: the same runs, their times and travel from the
        // same positions; their spin ratio from the log's speed column
        // (rpm, as written) against the simulation's own speed.
        let (runs, analyzed_runs) = (
            rs["whirls"].as_array().unwrap(),
            ra["whirls"].as_array().unwrap(),
        );
        assert_eq!(runs.len(), analyzed_runs.len(), "{rs} vs {ra}");
        assert!(!runs.is_empty(), "{rs}");
        for (r, q) in runs.iter().zip(analyzed_runs) {
            for k in [
                "since_event_start_s",
                "duration_s",
                "turns",
                "whirl_hz",
                "regime",
            ] {
                same(&r[k], &q[k], k);
            }
            let (x, y) = (
                r["spin_ratio"].as_f64().unwrap(),
                q["spin_ratio"].as_f64().unwrap(),
            );
            assert!(
                x > 0.0 && (x / y - 1.0).abs() < 1e-6,
                "spin ratio {x} vs {y}"
            );
        }
        assert!(changes.len() >= 3, "{rs}");
        assert_eq!(changes[0]["since_event_start_s"], 0.0);
        assert!(
            changes.iter().any(|c| c["regime"] == "forward_whirl"),
            "{rs}"
        );
        assert_eq!(rs["final"], changes.last().unwrap()["regime"]);
        let total: f64 = keys[..5].iter().map(|k| rs[k].as_f64().unwrap()).sum();
        assert!((total - 0.5).abs() < 1e-9, "{rs}");
    }
}

/// On a stderr that is not a terminal (a pipe here), `--ensemble` prints
/// the members done as plain lines, a single drop its simulated time;
/// `--no-progress` prints neither.
#[test]
fn progress_lines_on_a_piped_stderr() {
    let base = [
        "simulate",
        "--rig",
        DEFAULT_RIG,
        "--speed-rpm",
        "3000",
        "--delevitation-s",
        "0.05",
        "--duration",
        "0.1",
    ];
    let run = |extra: &[&str]| {
        let mut args = base.to_vec();
        args.extend_from_slice(extra);
        let o = touchdown(&args);
        assert!(o.status.success(), "{}", common::stderr(&o));
        common::stderr(&o)
    };
    let err = run(&[
        "--ensemble",
        "2",
        "--threads",
        "1",
        "--progress-interval-s",
        "0.001",
    ]);
    assert!(
        err.lines().any(
            |l| l.starts_with("ensemble: 1/2 members done (50 %), 0 failed, ")
                && l.ends_with(" s left")
        ),
        "{err}"
    );
    assert!(
        err.lines().any(
            |l| l.starts_with("ensemble: 2/2 members done (100 %), 0 failed, ")
                && l.ends_with(" s elapsed")
        ),
        "{err}"
    );
    let err = run(&["--ensemble", "2", "--no-progress"]);
    assert!(!err.contains("members done"), "{err}");
    let err = run(&["--progress-interval-s", "0.001"]);
    assert!(
        err.lines()
            .any(|l| l.starts_with("simulate: t = ") && l.contains(" s of 0.15 s simulated (")),
        "{err}"
    );
    let err = run(&["--progress-interval-s", "0.001", "--no-progress"]);
    assert!(!err.contains("simulate: t = "), "{err}");
}
