//! `touchdown simulate` as a user runs it: the real binary on the shipped
//! rig; its drop log read back by `touchdown analyze`.

mod common;
use common::{fails, json_ok, touchdown, DEFAULT_RIG};

/// A short drop (0.2 s levitated, 0.3 s of drop): the figures simulate
/// prints are those `analyze --start delevitation` computes from the drop
/// log it wrote, bit for bit, and the log has the columns of DESIGN
/// section 3 plus the per-bearing race speed, normal force, penetration
/// and the AMB flag.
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
         bb_right_race_speed_rpm,bb_right_normal_force_n,bb_right_penetration_m,amb_on"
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
