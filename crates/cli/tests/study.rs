//! `touchdown study`: `run` with real drops in real processes (shards,
//! threads, SIGKILL and resume, the same figures as `touchdown simulate`,
//! bad study files), `check` on the shipped studies, `merge` and `plot`.

mod common;

use common::{touchdown, BIN};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use touchdown_study::{run_study, Plan, Run, Shard, StudySpec};

#[test]
fn merge_and_plot_shards() {
    let dir = tempfile::tempdir().unwrap();
    let rig = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/rigs/default.toml");
    let study = dir.path().join("s.toml");
    std::fs::write(
        &study,
        format!(
            "name = \"mass sweep\"\nrig = {:?}\n[[axes]]\npath = \"disks[central_disk].mass_kg\"\nlinear = {{ from = 1.0, to = 3.0, count = 4 }}\n[[axes]]\npath = \"fs_hz\"\nvalues = [5000.0, 10000.0]\n",
            rig.display().to_string()
        ),
    )
    .unwrap();
    let spec = StudySpec::from_file(&study, &|_: &toml::Table| Ok(())).unwrap();
    let plan = Plan::of(&spec);
    let f = |r: &Run| Ok(vec![r.values[0].as_float().unwrap_or(0.0) * 2.0]);
    let names = vec!["twice_mass".to_string()];
    let mut dirs = vec![];
    for i in 1..=2 {
        let d = dir.path().join(format!("shard{i}"));
        run_study(
            &spec,
            &plan,
            &d,
            Shard::parse(&format!("{i}/2")).unwrap(),
            1,
            &names,
            false,
            f,
        )
        .unwrap();
        dirs.push(d.to_str().unwrap().to_string());
    }
    let merged = dir.path().join("merged");
    let o = touchdown(&[
        "study",
        "merge",
        &dirs[0],
        &dirs[1],
        "--out",
        merged.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("8 runs (0 failed)"));
    let merged_json = dir.path().join("merged-json");
    let o = touchdown(&[
        "study",
        "merge",
        &dirs[0],
        &dirs[1],
        "--out",
        merged_json.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["folders"], 2);
    assert_eq!(v["runs"], 8);
    assert_eq!(v["failed"], 0);
    assert_eq!(v["out"], merged_json.to_str().unwrap());
    assert!(v["parquet"].is_null());
    let fig = dir.path().join("fig.png");
    let o = touchdown(&[
        "study",
        "plot",
        merged.to_str().unwrap(),
        "--out",
        fig.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(&std::fs::read(&fig).unwrap()[..4], b"\x89PNG");
    // One shard alone is not the study.
    let o = touchdown(&[
        "study",
        "merge",
        &dirs[0],
        "--out",
        dir.path().join("m2").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("4 of 8 runs are missing"));
}

// ---------------------------------------------------------------------
// `touchdown study run`: real drops in real processes.

/// A study file in `dir` on the shipped rig with `body` (axes, scenario).
fn study_file(dir: &Path, name: &str, body: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(
        &p,
        format!(
            "name = \"{name}\"\nrig = {:?}\n{body}",
            common::DEFAULT_RIG.to_string()
        ),
    )
    .unwrap();
    p
}

/// A tiny sweep: 4 support stiffnesses x 2 drop speeds = 8 runs (3 shards
/// of 3, 3 and 2), 0.05 s levitated and 0.1 s of drop each.
const TINY: &str = r#"
[scenario]
speed_rpm = 3000.0
delevitation_s = 0.05
duration_s = 0.1
[[axes]]
path = "backup_bearings[*].support_stiffness_n_m"
log = { from = 1e6, to = 1e8, count = 4 }
[[axes]]
path = "scenario.speed_rpm"
values = [2000.0, 6000.0]
"#;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// `touchdown study run STUDY --out OUT ARGS...`, which must succeed.
fn study_run(study: &Path, out: &Path, args: &[&str]) -> String {
    let mut all = vec!["study", "run", s(study), "--out", s(out), "--no-progress"];
    all.extend_from_slice(args);
    let o = touchdown(&all);
    assert!(o.status.success(), "{all:?}: {}", common::stderr(&o));
    String::from_utf8_lossy(&o.stdout).to_string()
}

/// The data rows of a finished results table, as they are in the file,
/// which must be run order (they are appended as runs finish, then sorted).
fn rows(dir: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(dir.join("results.csv")).unwrap();
    let rows: Vec<String> = text.lines().skip(1).map(String::from).collect();
    let indices = run_indices(&rows);
    assert!(
        indices.windows(2).all(|w| w[0] < w[1]),
        "{}: rows not in run order: {indices:?}",
        dir.display()
    );
    rows
}

fn run_indices(rows: &[String]) -> Vec<usize> {
    rows.iter()
        .map(|r| r.split(',').next().unwrap().parse().unwrap())
        .collect()
}

#[test]
fn shards_merged_equal_the_unsharded_study_run_for_run() {
    let dir = tempfile::tempdir().unwrap();
    let study = study_file(dir.path(), "tiny", TINY);
    let whole = dir.path().join("whole");
    let said = study_run(&study, &whole, &["--threads", "2"]);
    assert!(
        said.contains("8 runs: 8 in this shard, 0 already done, 8 run now (0 failed)"),
        "{said}"
    );
    let reference = rows(&whole);
    assert_eq!(run_indices(&reference), (0..8).collect::<Vec<_>>());
    // Every run touched down and has its figures.
    for r in &reference {
        assert!(r.contains(",ok,,"), "{r}");
    }
    // Three shards on one thread each ({shard} names their folders).
    let pattern = dir.path().join("shard-{shard}");
    let mut dirs = vec![];
    for i in 1..=3 {
        let said = study_run(
            &study,
            &pattern,
            &["--shard", &format!("{i}/3"), "--threads", "1"],
        );
        let n = if i < 3 { 3 } else { 2 };
        assert!(
            said.contains(&format!("shard {i}/3: {n} in this shard")),
            "{said}"
        );
        let d = dir.path().join(format!("shard-{i}-of-3"));
        assert_eq!(rows(&d).len(), n);
        dirs.push(d);
    }
    let merged = dir.path().join("merged");
    let mut args = vec!["study", "merge"];
    args.extend(dirs.iter().map(|d| s(d)));
    args.extend(["--out", s(&merged)]);
    let o = touchdown(&args);
    assert!(o.status.success(), "{}", common::stderr(&o));
    // Run for run, value for value (the table prints every f64 so that it
    // reads back to the same bits): neither shards nor threads change a run.
    assert_eq!(rows(&merged), reference);
    // A shard folder is not reused for another shard.
    let o = touchdown(&[
        "study",
        "run",
        s(&study),
        "--out",
        s(&dirs[0]),
        "--shard",
        "2/3",
        "--no-progress",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", common::stderr(&o));
    assert!(
        common::stderr(&o).contains("shard 1/3, not 2/3"),
        "{}",
        common::stderr(&o)
    );
}

/// The CLI takes the shard from the batch systems' variables with
/// `--shard auto/N`: task K of a Slurm array or pod K of an Indexed Job
/// runs shard K+1; without --shard an array task is refused.
#[test]
fn shard_index_from_the_batch_system_environment() {
    let dir = tempfile::tempdir().unwrap();
    let study = study_file(dir.path(), "tiny", TINY);
    let run_env = |var: &str, k: usize, out: &Path, shard: Option<&str>| {
        let mut c = Command::new(BIN);
        c.args(["study", "run", s(&study), "--out", s(out), "--no-progress"]);
        if let Some(sh) = shard {
            c.args(["--shard", sh]);
        }
        c.env_remove("SLURM_ARRAY_TASK_ID")
            .env_remove("JOB_COMPLETION_INDEX")
            .env(var, k.to_string())
            .output()
            .unwrap()
    };
    for var in ["SLURM_ARRAY_TASK_ID", "JOB_COMPLETION_INDEX"] {
        for k in 0..3 {
            let auto = dir.path().join(format!("{var}-{k}"));
            let o = run_env(var, k, &auto, Some("auto/3"));
            assert!(o.status.success(), "{}", common::stderr(&o));
            let said = String::from_utf8_lossy(&o.stdout);
            assert!(
                said.contains(&format!("shard {}/3 ({var}={k})", k + 1)),
                "{said}"
            );
            let manifest = std::fs::read_to_string(auto.join("manifest.toml")).unwrap();
            assert!(manifest.contains(&format!("shard = \"{}/3\"", k + 1)));
            let explicit = dir.path().join(format!("explicit-{var}-{k}"));
            study_run(&study, &explicit, &["--shard", &format!("{}/3", k + 1)]);
            assert_eq!(rows(&auto), rows(&explicit));
        }
        let o = run_env(var, 3, &dir.path().join("beyond"), Some("auto/3"));
        assert_eq!(o.status.code(), Some(2));
        let o = run_env(var, 0, &dir.path().join("no-shard"), None);
        assert_eq!(o.status.code(), Some(2));
        assert!(
            common::stderr(&o).contains("--shard auto/N"),
            "{}",
            common::stderr(&o)
        );
        assert!(!dir.path().join("no-shard").exists());
    }
}

#[test]
fn killed_study_resumes_with_every_run_exactly_once() {
    let dir = tempfile::tempdir().unwrap();
    // 5 x 6 = 30 drops of 0.05 s + 0.5 s on one thread: seconds, while the
    // kill comes within milliseconds of the second row.
    let study = study_file(
        dir.path(),
        "kill",
        r#"
[scenario]
speed_rpm = 3000.0
delevitation_s = 0.05
duration_s = 0.5
[[axes]]
path = "backup_bearings[*].support_damping_n_s_m"
log = { from = 100.0, to = 5000.0, count = 5 }
[[axes]]
path = "scenario.speed_rpm"
linear = { from = 1000.0, to = 6000.0, count = 6 }
"#,
    );
    let out = dir.path().join("out");
    let mut child = Command::new(BIN)
        .args([
            "study",
            "run",
            s(&study),
            "--out",
            s(&out),
            "--threads",
            "1",
            "--no-progress",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let table = out.join("results.csv");
    let start = Instant::now();
    let rows_now = || {
        std::fs::read_to_string(&table)
            .map(|t| t.lines().count().saturating_sub(1))
            .unwrap_or(0)
    };
    while rows_now() < 2 {
        assert!(
            child.try_wait().unwrap().is_none(),
            "finished before the kill"
        );
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "no rows written"
        );
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().unwrap(); // SIGKILL
    let status = child.wait().unwrap();
    use std::os::unix::process::ExitStatusExt;
    assert_eq!(status.signal(), Some(libc::SIGKILL));
    let text = std::fs::read(&table).unwrap();
    let complete = text.iter().filter(|&&b| b == b'\n').count() - 1;
    assert!((2..30).contains(&complete), "{complete} rows at the kill");
    // Again: it skips what is there (a row torn by the kill is dropped and
    // its run done again) and finishes.
    let said = study_run(&study, &out, &["--threads", "2"]);
    let done: usize = said
        .split(" already done")
        .next()
        .and_then(|s| s.rsplit(", ").next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("{said}"));
    assert!(done >= complete && done < 30, "{said}");
    assert!(
        said.contains(&format!("{} run now (0 failed)", 30 - done)),
        "{said}"
    );
    let resumed = rows(&out);
    assert_eq!(run_indices(&resumed), (0..30).collect::<Vec<_>>());
    // And the runs are those of an uninterrupted study.
    let clean = dir.path().join("clean");
    study_run(&study, &clean, &["--threads", "2"]);
    assert_eq!(resumed, rows(&clean));
    // A third invocation has nothing left to do.
    let said = study_run(&study, &out, &[]);
    assert!(said.contains("30 already done, 0 run now"), "{said}");
}

/// Parses a results table into (header, rows of cells).
fn table(dir: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(dir.join("results.csv")).unwrap();
    let mut lines = text.lines();
    let head = lines.next().unwrap().split(',').map(String::from).collect();
    let mut rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    rows.sort_by_key(|r| r[0].parse::<usize>().unwrap());
    (head, rows)
}

/// Checks every metric cell of a run against `simulate --json` output: a
/// `<bearing>.<figure>` column is the bearing's figure (or its regime
/// time), `final_speed_rpm` the drop's; an empty cell is JSON null.
fn assert_metrics_match(head: &[String], row: &[String], sim: &serde_json::Value) {
    let first = head.iter().position(|h| h == "reason").unwrap() + 1;
    for (col, cell) in head[first..].iter().zip(&row[first..]) {
        let v = match col.split_once('.') {
            None => sim[col.as_str()].clone(),
            Some((bearing, figure)) => {
                let b = sim["bearings"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .find(|b| b["name"] == bearing)
                    .unwrap_or_else(|| panic!("no bearing {bearing} in {sim}"));
                if b.get(figure).is_some() {
                    b[figure].clone()
                } else {
                    b["regimes"][figure].clone()
                }
            }
        };
        assert!(
            v.is_number() || v.is_null(),
            "{col}: not in simulate's JSON ({v})"
        );
        let study: Option<f64> = (!cell.is_empty()).then(|| cell.parse().unwrap());
        assert_eq!(study, v.as_f64(), "{col}: study {cell:?}, simulate {v}");
    }
}

#[test]
fn a_sweep_equals_simulate_for_the_same_parameters() {
    let dir = tempfile::tempdir().unwrap();
    let study = study_file(
        dir.path(),
        "sweep",
        r#"
[scenario]
speed_rpm = 3000.0
delevitation_s = 0.05
duration_s = 0.1
seed = 7
[[axes]]
path = "backup_bearings[*].friction_coefficient"
values = [0.1, 0.3]
[[axes]]
path = "scenario.speed_rpm"
values = [2000.0, 5000.0]
"#,
    );
    let out = dir.path().join("out");
    study_run(&study, &out, &[]);
    let (head, rows) = table(&out);
    assert_eq!(rows.len(), 4);
    for row in &rows {
        let (mu, rpm) = (&row[4], &row[5]);
        assert_eq!(row[3], "7", "the seed column is the drop's seed");
        let sim = common::json_ok(&[
            "simulate",
            "--rig",
            common::DEFAULT_RIG,
            "--speed-rpm",
            rpm,
            "--delevitation-s",
            "0.05",
            "--duration",
            "0.1",
            "--seed",
            "7",
            "--set",
            &format!("backup_bearings[*].friction_coefficient={mu}"),
            "--json",
        ]);
        assert_metrics_match(&head, row, &sim);
    }
    // Replicates are the members of `simulate --ensemble`.
    let study = study_file(
        dir.path(),
        "replicates",
        r#"
replicates = 3
seed = 11
[scenario]
speed_rpm = 4000.0
delevitation_s = 0.05
duration_s = 0.1
[[axes]]
path = "backup_bearings[*].support_stiffness_n_m"
values = [3e6]
"#,
    );
    let out = dir.path().join("replicates-out");
    study_run(&study, &out, &[]);
    let (head, rows) = table(&out);
    let ens = common::json_ok(&[
        "simulate",
        "--rig",
        common::DEFAULT_RIG,
        "--speed-rpm",
        "4000",
        "--delevitation-s",
        "0.05",
        "--duration",
        "0.1",
        "--seed",
        "11",
        "--set",
        "backup_bearings[*].support_stiffness_n_m=3e6",
        "--ensemble",
        "3",
        "--json",
    ]);
    let members = ens["members"].as_array().unwrap();
    assert_eq!(rows.len(), 3);
    for (row, member) in rows.iter().zip(members) {
        assert_metrics_match(&head, row, member);
    }
    // The replicates differ (a multistable-drop study shows a spread).
    assert_ne!(rows[0][8..], rows[1][8..]);
}

#[test]
fn bad_study_files_give_their_error_and_run_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = "[scenario]\nspeed_rpm = 3000.0\ndelevitation_s = 0.05\nduration_s = 0.1\n";
    let cases: &[(&str, &str, &[&str])] = &[
        (
            "unknown rig key",
            "[[axes]]\npath = \"backup_bearings[*].stiffness\"\nvalues = [1e7]",
            &["axis backup_bearings[*].stiffness", "stiffness"],
        ),
        (
            "unknown table",
            "[[axes]]\npath = \"bearings[*].support_stiffness_n_m\"\nvalues = [1e7]",
            &["no key \"bearings\""],
        ),
        (
            "unknown scenario key",
            "[[axes]]\npath = \"scenario.speed\"\nvalues = [1000.0]",
            &["axis scenario.speed", "unknown field `speed`"],
        ),
        (
            "unknown bearing",
            "[[axes]]\npath = \"backup_bearings[bb_middle].support_stiffness_n_m\"\nvalues = [1e7]",
            &["no entry named \"bb_middle\""],
        ),
        (
            "empty axis",
            "[[axes]]\npath = \"backup_bearings[*].support_stiffness_n_m\"\nvalues = []",
            &["axis backup_bearings[*].support_stiffness_n_m: no values"],
        ),
        (
            "empty range",
            "[[axes]]\npath = \"backup_bearings[*].support_stiffness_n_m\"\nlog = { from = 1e6, to = 1e8, count = 0 }",
            &["count must be >= 1"],
        ),
        (
            "rig refuses a value",
            "[[axes]]\npath = \"backup_bearings[*].support_stiffness_n_m\"\nvalues = [1e7, -1e6]",
            &["= -1000000.0", "support_stiffness_n_m"],
        ),
        (
            "scenario refuses a value",
            "[[axes]]\npath = \"scenario.duration_s\"\nvalues = [0.1, -1.0]",
            &["scenario.duration_s = -1.0", "duration_s must be > 0"],
        ),
        (
            "zipped axes of different lengths",
            "combine = \"zip\"\n[[axes]]\npath = \"backup_bearings[*].support_stiffness_n_m\"\nvalues = [1e6, 1e7]\n[[axes]]\npath = \"scenario.speed_rpm\"\nvalues = [1000.0, 2000.0, 3000.0]",
            &["zipped axes must be of equal length", "has 2 values", "has 3"],
        ),
        (
            // Each value is fine on its own; the rig refuses the pair (a
            // massless housing needs support damping).
            "a combination the rig refuses",
            "[[axes]]\npath = \"backup_bearings[*].housing_mass_kg\"\nvalues = [1.0, 0.0]\n[[axes]]\npath = \"backup_bearings[*].support_damping_n_s_m\"\nvalues = [1000.0, 0.0]",
            &["run 3 (backup_bearings[*].housing_mass_kg = 0", "needs support damping > 0"],
        ),
        (
            "seed twice",
            "seed = 3\n[[axes]]\npath = \"scenario.seed\"\nvalues = [1]",
            &["seed is given twice"],
        ),
    ];
    for (what, body, needles) in cases {
        let (pre, axes) = match body.find("[[axes]]") {
            Some(i) => body.split_at(i),
            None => ("", *body),
        };
        let study = study_file(dir.path(), "bad", &format!("{pre}{scenario}{axes}"));
        let out = dir.path().join("out");
        let o = touchdown(&["study", "run", s(&study), "--out", s(&out), "--no-progress"]);
        let err = common::stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{what}: {err}");
        for n in *needles {
            assert!(err.contains(n), "{what}: {n:?} not in {err}");
        }
        assert!(!out.exists(), "{what}: wrote {}", out.display());
    }
    // A scenario table that is no drop at all.
    let study = study_file(
        dir.path(),
        "bad",
        "[scenario]\nrpm = 3\n[[axes]]\npath = \"fs_hz\"\nvalues = [1e4]",
    );
    common::fails(
        &[
            "study",
            "run",
            s(&study),
            "--out",
            s(&dir.path().join("o2")),
        ],
        &["[scenario]", "rpm"],
    );
    assert!(!dir.path().join("o2").exists());
}

/// `scenario.angle_deg` is the delevitation angle of `simulate --angle-deg`
/// (the centre of mass's angle at the switch-off): a sweep over it gives
/// the figures simulate gives at each angle, and the angle shows in the
/// landing: at 2000 rpm (a 47 um orbit) the centre of mass at 0 deg is
/// moving up and lands later than at 180 deg, where it is moving down.
#[test]
fn an_angle_sweep_equals_simulate_at_each_angle() {
    let dir = tempfile::tempdir().unwrap();
    let study = study_file(
        dir.path(),
        "angles",
        r#"
[scenario]
speed_rpm = 2000.0
delevitation_s = 0.5
duration_s = 0.1
[[axes]]
path = "scenario.angle_deg"
values = [0.0, 180.0]
"#,
    );
    let out = dir.path().join("out");
    study_run(&study, &out, &[]);
    let (head, rows) = table(&out);
    assert_eq!(rows.len(), 2);
    let contact = head
        .iter()
        .position(|h| h == "bb_left.first_contact_s")
        .unwrap();
    for row in &rows {
        assert_eq!(row[head.iter().position(|h| h == "status").unwrap()], "ok");
        let sim = common::json_ok(&[
            "simulate",
            "--rig",
            common::DEFAULT_RIG,
            "--speed-rpm",
            "2000",
            "--angle-deg",
            &row[4],
            "--delevitation-s",
            "0.5",
            "--duration",
            "0.1",
            "--json",
        ]);
        assert_metrics_match(&head, row, &sim);
    }
    let at = |angle: &str| -> f64 {
        rows.iter().find(|r| r[4] == angle).unwrap()[contact]
            .parse()
            .unwrap()
    };
    let (up, down) = (at("0"), at("180"));
    println!("first contact: 0 deg {up} s, 180 deg {down} s");
    assert!(up > down + 1e-3, "{up} vs {down}");
}

/// Every shipped study parses, validates against the shipped rig and the
/// drop's rules, and plans the runs it says (without running them).
#[test]
fn shipped_studies_validate() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/studies");
    let expect = [
        ("support-stiffness-damping.toml", 1200),
        ("delevitation-angle.toml", 72),
        ("friction.toml", 60),
        ("race-inertia.toml", 15),
        ("unbalance.toml", 15),
    ];
    let mut found: Vec<String> = std::fs::read_dir(&root)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .filter(|n| n.ends_with(".toml"))
        .collect();
    found.sort();
    let mut listed: Vec<String> = expect.iter().map(|(n, _)| n.to_string()).collect();
    listed.sort();
    assert_eq!(found, listed, "a shipped study without a check here");
    for (name, runs) in expect {
        let o = touchdown(&["study", "check", s(&root.join(name))]);
        assert!(o.status.success(), "{name}: {}", common::stderr(&o));
        let said = String::from_utf8_lossy(&o.stdout);
        assert!(said.contains(&format!(" {runs} runs")), "{name}: {said}");
    }
}

// ---------------------------------------------------------------------
// The cluster job files of deploy/: their shard mapping is the CLI's.

const REPO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");

fn bash(script: &str) -> Command {
    let mut c = Command::new("bash");
    c.arg(Path::new(REPO).join(script));
    c.env_remove("SLURM_ARRAY_TASK_ID")
        .env_remove("JOB_COMPLETION_INDEX")
        .env_remove("SLURM_CPUS_PER_TASK");
    c
}

fn ok(o: std::process::Output, what: &str) -> String {
    assert!(
        o.status.success(),
        "{what}: {}\n{}",
        String::from_utf8_lossy(&o.stdout),
        common::stderr(&o)
    );
    String::from_utf8_lossy(&o.stdout).to_string()
}

/// study-array.sbatch run as Slurm runs the tasks of `--array=0-2` (their
/// environment), then study-merge.sbatch: the merged study is the unsharded
/// one, run for run, and its figures are drawn.
#[test]
fn slurm_job_scripts_run_the_shards_and_the_merge() {
    let dir = tempfile::tempdir().unwrap();
    let study = study_file(dir.path(), "tiny", TINY);
    let whole = dir.path().join("whole");
    study_run(&study, &whole, &[]);
    let out = dir.path().join("cluster");
    for k in 0..3 {
        let o = bash("deploy/slurm/study-array.sbatch")
            .env("SLURM_ARRAY_TASK_ID", k.to_string())
            .env("SLURM_ARRAY_TASK_COUNT", "3")
            .env("SLURM_CPUS_PER_TASK", "1")
            .env("STUDY", &study)
            .env("OUT", &out)
            .env("SHARDS", "3")
            .env("TOUCHDOWN", BIN)
            .output()
            .unwrap();
        let said = ok(o, "array task");
        assert!(
            said.contains(&format!("shard {}/3 (SLURM_ARRAY_TASK_ID={k})", k + 1)),
            "{said}"
        );
    }
    let o = bash("deploy/slurm/study-merge.sbatch")
        .env("OUT", &out)
        .env("SHARDS", "3")
        .env("TOUCHDOWN", BIN)
        .output()
        .unwrap();
    ok(o, "merge job");
    assert_eq!(rows(&out.join("merged")), rows(&whole));
    let png = std::fs::read(out.join("figures/study-bb_left_vval.png")).unwrap();
    assert_eq!(&png[..4], b"\x89PNG");
    // Without SHARDS the task refuses to start.
    let o = bash("deploy/slurm/study-array.sbatch")
        .env("SLURM_ARRAY_TASK_ID", "0")
        .env("STUDY", &study)
        .env("OUT", &out)
        .env_remove("SHARDS")
        .output()
        .unwrap();
    assert!(!o.status.success());
}

/// submit.sh with a stand-in `sbatch` on PATH that runs each job at once
/// (an array's tasks one after another, with the variables Slurm sets) and
/// logs the dependency: the array gets `--array=0-(N-1)`, the merge waits
/// for the array's job id, and the result is the unsharded study.
#[test]
fn slurm_submit_queues_the_array_then_the_merge() {
    let dir = tempfile::tempdir().unwrap();
    let study = study_file(dir.path(), "tiny", TINY);
    let whole = dir.path().join("whole");
    study_run(&study, &whole, &[]);
    let bin = dir.path().join("bin");
    std::fs::create_dir(&bin).unwrap();
    let log = dir.path().join("sbatch.log");
    let fake = bin.join("sbatch");
    std::fs::write(
        &fake,
        r#"#!/bin/bash
# A stand-in for Slurm's sbatch: runs the job now.
array= exports= script= jobs=${SBATCH_LOG%.log}.jobs
for a; do
    case $a in
        --array=*) array=${a#--array=} ;;
        --export=*) exports=${a#--export=} ;;
        --dependency=*) echo "dependency ${a#--dependency=}" >> "$SBATCH_LOG" ;;
        -*) ;;
        *) script=$a ;;
    esac
done
id=$((1000 + $(cat "$jobs" 2>/dev/null | wc -l)))
echo "$id" >> "$jobs"
(
    IFS=,
    for kv in $exports; do [ "$kv" = ALL ] || export "$kv"; done
    unset IFS
    if [ -n "$array" ]; then
        echo "array $id $array" >> "$SBATCH_LOG"
        lo=${array%-*} hi=${array#*-}
        for ((i = lo; i <= hi; i++)); do
            SLURM_ARRAY_JOB_ID=$id SLURM_ARRAY_TASK_ID=$i SLURM_ARRAY_TASK_COUNT=$((hi - lo + 1)) \
                SLURM_CPUS_PER_TASK=1 bash "$script" || exit 1
        done
    else
        echo "job $id" >> "$SBATCH_LOG"
        bash "$script"
    fi
) >> "$SBATCH_LOG.out" 2>&1 || exit 1
echo "$id"
"#,
    )
    .unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&fake, std::fs::Permissions::from_mode(0o755)).unwrap();
    let out = dir.path().join("cluster");
    let path = format!("{}:{}", bin.display(), std::env::var("PATH").unwrap());
    let o = bash("deploy/slurm/submit.sh")
        .args([s(&study), s(&out), "3"])
        .env("PATH", path)
        .env("SBATCH_LOG", &log)
        .env("TOUCHDOWN", BIN)
        .output()
        .unwrap();
    let said = ok(o, "submit.sh");
    assert!(
        said.contains("study array job 1000 (3 shards), merge job 1001"),
        "{said}"
    );
    let logged = std::fs::read_to_string(&log).unwrap();
    assert_eq!(
        logged,
        "array 1000 0-2\ndependency afterok:1000\njob 1001\n"
    );
    assert_eq!(rows(&out.join("merged")), rows(&whole));
    let o = bash("deploy/slurm/submit.sh")
        .args(["x", "y", "0"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}

/// The line `KEY: VALUE` of a manifest (the first, after trimming).
fn yaml_value<'a>(text: &'a str, key: &str) -> &'a str {
    text.lines()
        .filter_map(|l| l.trim().strip_prefix(key).and_then(|r| r.strip_prefix(':')))
        .map(str::trim)
        .next()
        .unwrap_or_else(|| panic!("no {key}: in the manifest"))
}

/// A container command, written as a one-line flow sequence (which is
/// JSON).
fn yaml_command(text: &str) -> Vec<String> {
    serde_json::from_str(yaml_value(text, "command")).expect("command as a JSON-style list")
}

/// The Indexed Job of deploy/k8s: its command run once for every
/// completion index (JOB_COMPLETION_INDEX = 0..completions-1), with its
/// mounts mapped to folders here, then the merge Job's command: the merged
/// study is the unsharded one.
#[test]
fn k8s_indexed_job_and_merge_job_run_the_study() {
    let k8s = Path::new(REPO).join("deploy/k8s");
    let job = std::fs::read_to_string(k8s.join("study-job.yaml")).unwrap();
    let merge = std::fs::read_to_string(k8s.join("merge-job.yaml")).unwrap();
    let pvc = std::fs::read_to_string(k8s.join("pvc.yaml")).unwrap();
    assert_eq!(yaml_value(&job, "completionMode"), "Indexed");
    let n: usize = yaml_value(&job, "completions").parse().unwrap();
    let command = yaml_command(&job);
    assert!(
        command
            .windows(2)
            .any(|w| w[0] == "--shard" && w[1] == format!("auto/{n}")),
        "--shard auto/{n} (the Job's completions) in {command:?}"
    );
    // The study in the command is a shipped one at the ConfigMaps' mounts,
    // where its rig path ../rigs/ resolves.
    let shipped = command
        .iter()
        .find(|a| a.starts_with("/configs/studies/"))
        .expect("a study under /configs/studies");
    assert!(Path::new(REPO).join(&shipped[1..]).exists(), "{shipped}");
    for mount in ["/configs/studies", "/configs/rigs", "/results"] {
        assert!(job.contains(&format!("mountPath: {mount}")), "{mount}");
    }
    let claim = yaml_value(&pvc, "name");
    assert_eq!(yaml_value(&job, "claimName"), claim);
    assert_eq!(yaml_value(&merge, "claimName"), claim);
    assert!(pvc.contains("ReadWriteMany"));

    let dir = tempfile::tempdir().unwrap();
    let study = study_file(dir.path(), "tiny", TINY);
    let whole = dir.path().join("whole");
    study_run(&study, &whole, &[]);
    let results = dir.path().join("results");
    let local = |a: &str| {
        if a == "touchdown" {
            BIN.to_string()
        } else if a == shipped {
            s(&study).to_string()
        } else {
            a.replace("/results", s(&results))
        }
    };
    let args: Vec<String> = command.iter().map(|a| local(a)).collect();
    for k in 0..n {
        let o = Command::new(&args[0])
            .args(&args[1..])
            .env_remove("SLURM_ARRAY_TASK_ID")
            .env("JOB_COMPLETION_INDEX", k.to_string())
            .output()
            .unwrap();
        let said = ok(o, "indexed pod");
        assert!(said.contains(&format!("shard {}/{n} (JOB_COMPLETION_INDEX={k})", k + 1)));
    }
    let merge_cmd = yaml_command(&merge);
    assert_eq!(merge_cmd[..2], ["sh", "-c"]);
    let script = merge_cmd[2]
        .replace("touchdown ", &format!("{BIN} "))
        .replace("/results", s(&results));
    let o = Command::new("sh").args(["-c", &script]).output().unwrap();
    let said = ok(o, "merge pod");
    assert!(said.contains(&format!("merged {n} folders")), "{said}");
    assert_eq!(rows(&results.join("support/merged")), rows(&whole));
    assert!(results
        .join("support/figures/study-final_speed_rpm.png")
        .exists());
}

/// The Jobs run the image that deploy/docker/Dockerfile builds, tagged
/// with the workspace's version as its build line says, and never pull it
/// (nobody publishes it); the image has the binary on PATH.
#[test]
fn k8s_jobs_run_the_local_image_the_dockerfile_builds() {
    let deploy = Path::new(REPO).join("deploy");
    let dockerfile = std::fs::read_to_string(deploy.join("docker/Dockerfile")).unwrap();
    let tag = format!("touchdown:{}", env!("CARGO_PKG_VERSION"));
    assert!(
        dockerfile.contains(&format!(
            "docker build -f deploy/docker/Dockerfile -t {tag} ."
        )),
        "the Dockerfile's build line tags {tag}"
    );
    // Multi-stage: the build stage and a runtime stage on the same Debian
    // release (the binary's glibc), the binary on PATH in the runtime.
    let froms: Vec<&str> = dockerfile
        .lines()
        .filter_map(|l| l.strip_prefix("FROM "))
        .collect();
    assert_eq!(froms.len(), 2, "{froms:?}");
    let release = |image: &str| {
        image
            .split([':', '-', ' '])
            .find(|w| ["bookworm", "trixie"].contains(w))
            .map(str::to_string)
    };
    assert!(release(froms[0]).is_some());
    assert_eq!(release(froms[0]), release(froms[1]), "{froms:?}");
    assert!(dockerfile.contains("cargo build --release --locked -p touchdown-cli"));
    assert!(dockerfile.contains("/src/target/release/touchdown /usr/local/bin/touchdown"));
    let ignore = std::fs::read_to_string(Path::new(REPO).join(".dockerignore")).unwrap();
    assert!(
        ignore.lines().any(|l| l == "target/"),
        "the build context leaves out target/"
    );
    for job in ["study-job.yaml", "merge-job.yaml"] {
        let text = std::fs::read_to_string(deploy.join("k8s").join(job)).unwrap();
        assert_eq!(yaml_value(&text, "image"), tag, "{job}");
        assert_eq!(yaml_value(&text, "imagePullPolicy"), "Never", "{job}");
    }
}

/// A one-axis study with replicates plots a line per bearing for every
/// figure (the replicates' mean and spread), one file per figure.
#[test]
fn one_axis_study_plots_a_line_per_bearing() {
    let dir = tempfile::tempdir().unwrap();
    let study = study_file(
        dir.path(),
        "friction",
        r#"
replicates = 2
[scenario]
speed_rpm = 5000.0
delevitation_s = 0.05
duration_s = 0.1
[[axes]]
path = "backup_bearings[*].friction_coefficient"
linear = { from = 0.1, to = 0.3, count = 3 }
"#,
    );
    let out = dir.path().join("out");
    study_run(&study, &out, &[]);
    let o = touchdown(&[
        "study",
        "plot",
        s(&out),
        "--out",
        s(&dir.path().join("f.svg")),
    ]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let (head, _) = table(&out);
    let figures: Vec<&str> = head
        .iter()
        .filter_map(|h| h.strip_prefix("bb_left."))
        .chain(["final_speed_rpm"])
        .collect();
    for f in &figures {
        let svg = std::fs::read_to_string(dir.path().join(format!("f-{f}.svg")))
            .unwrap_or_else(|e| panic!("f-{f}.svg: {e}"));
        if *f != "final_speed_rpm" {
            assert!(svg.contains("bb_left") && svg.contains("bb_right"), "{f}");
        }
    }
    let written = std::fs::read_dir(dir.path())
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "svg")
        })
        .count();
    assert_eq!(written, figures.len());
}

/// `study run --rig` runs a study on another rig than its `rig =`: here the
/// shipped rig with its backup-bearing clearance widened from 0.25 to
/// 0.4 mm, so the rotor falls farther before it touches (the free fall
/// `sqrt(2 c / g)`: 7.1 and 9.0 ms from the bearing centre). The manifest
/// names the rig the runs ran on and holds its text, with the study's own
/// rig beside it; the folder is not reused for the study on its own rig.
#[test]
fn study_run_on_another_rig() {
    let dir = tempfile::tempdir().unwrap();
    let study = study_file(
        dir.path(),
        "speeds",
        r#"
[scenario]
speed_rpm = 3000.0
delevitation_s = 0.05
duration_s = 0.1
[[axes]]
path = "scenario.speed_rpm"
values = [2000.0, 4000.0]
"#,
    );
    let default_text = std::fs::read_to_string(common::DEFAULT_RIG).unwrap();
    let wide_text = default_text.replace(
        "radial_clearance_m = 0.25e-3",
        "radial_clearance_m = 0.4e-3",
    );
    assert_eq!(wide_text.matches("radial_clearance_m = 0.4e-3").count(), 2);
    let wide = dir.path().join("wide.toml");
    std::fs::write(&wide, &wide_text).unwrap();

    let own = dir.path().join("own");
    let said = study_run(&study, &own, &[]);
    assert!(!said.contains(" on rig "), "{said}");
    let on_wide = dir.path().join("wide-out");
    let said = study_run(&study, &on_wide, &["--rig", s(&wide)]);
    assert!(
        said.contains(&format!(
            "study \"speeds\" on rig {} (instead of the study's ",
            wide.display()
        )),
        "{said}"
    );
    // The clearance change as the physics implies: later first contact, by
    // about sqrt(0.4 / 0.25) = 1.26 (the AMBs held the rotor a little below
    // centre, the same on both rigs).
    let (head, own_rows) = table(&own);
    let (wide_head, wide_rows) = table(&on_wide);
    assert_eq!(head, wide_head);
    let col = head
        .iter()
        .position(|h| h == "bb_left.first_contact_s")
        .unwrap();
    for (a, b) in own_rows.iter().zip(&wide_rows) {
        let (t0, t1): (f64, f64) = (a[col].parse().unwrap(), b[col].parse().unwrap());
        let ratio = t1 / t0;
        assert!(
            (ratio / (0.4f64 / 0.25).sqrt() - 1.0).abs() < 0.1,
            "first contact {t0} s on the shipped rig, {t1} s on the wide one: ratio {ratio}"
        );
    }
    // The manifest records the rig used, and the study's own.
    let manifest: toml::Table = std::fs::read_to_string(on_wide.join("manifest.toml"))
        .unwrap()
        .parse()
        .unwrap();
    assert_eq!(manifest["rig_path"].as_str(), Some(s(&wide)));
    assert_eq!(manifest["rig_text"].as_str(), Some(wide_text.as_str()));
    assert!(
        manifest["study_rig_path"]
            .as_str()
            .unwrap()
            .ends_with("default.toml"),
        "{manifest}"
    );
    let own_manifest: toml::Table = std::fs::read_to_string(own.join("manifest.toml"))
        .unwrap()
        .parse()
        .unwrap();
    assert!(
        own_manifest.get("study_rig_path").is_none(),
        "{own_manifest}"
    );
    // Results of one rig are not resumed on the other.
    let o = touchdown(&[
        "study",
        "run",
        s(&study),
        "--out",
        s(&on_wide),
        "--no-progress",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", common::stderr(&o));
    assert!(
        common::stderr(&o).contains("another study or rig"),
        "{}",
        common::stderr(&o)
    );
    // `check` takes it too; a rig that cannot be read is named.
    let o = touchdown(&["study", "check", s(&study), "--rig", s(&wide)]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout)
        .contains(&format!("rig {} (instead of the study's", wide.display())));
    let missing = dir.path().join("missing.toml");
    let o = touchdown(&[
        "study",
        "run",
        s(&study),
        "--out",
        s(&dir.path().join("m")),
        "--rig",
        s(&missing),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", common::stderr(&o));
    assert!(
        common::stderr(&o).contains("missing.toml"),
        "{}",
        common::stderr(&o)
    );
}

/// `study check --json`: the figures of the summary as one object.
#[test]
fn check_json_gives_the_plan() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/studies");
    let o = touchdown(&["study", "check", s(&root.join("friction.toml")), "--json"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["study"], "friction coefficient");
    assert_eq!(v["runs"], 60);
    assert_eq!(v["combine"], "grid");
    assert_eq!(v["replicates"], 4);
    assert!(v["study_rig"].is_null());
    assert!(v["rig"].as_str().unwrap().ends_with("default.toml"));
    let axis = &v["axes"][0];
    assert_eq!(axis["path"], "backup_bearings[*].friction_coefficient");
    assert_eq!(axis["values"].as_array().unwrap().len(), 15);
    assert_eq!(axis["values"][0], 0.05);
    assert_eq!(axis["values"][14], 0.4);
    assert_eq!(axis["logarithmic"], false);
    // 60 drops of 1 s levitated and 6 s.
    assert_eq!(v["simulated_s"], 420.0);
    assert_eq!(v["backup_bearings"].as_array().unwrap().len(), 2);
    assert_eq!(v["metrics"].as_array().unwrap().len(), 27);
    assert_eq!(v["metrics"][0], "bb_left.vval");
}

#[test]
fn run_json_and_progress_lines() {
    let dir = tempfile::tempdir().unwrap();
    let study = study_file(dir.path(), "tiny.toml", TINY);
    let out = dir.path().join("out");
    let o = touchdown(&[
        "study",
        "run",
        s(&study),
        "--out",
        s(&out),
        "--threads",
        "1",
        "--json",
        "--progress-interval-s",
        "0.001",
    ]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["study"], "tiny.toml");
    assert_eq!(v["file"], s(&study));
    assert_eq!(v["runs_total"], 8);
    assert_eq!(v["runs_in_shard"], 8);
    assert_eq!(v["already_done"], 0);
    assert_eq!(v["run_now"], 8);
    assert_eq!(v["failed"], 0);
    assert_eq!(v["failures"], serde_json::json!([]));
    assert_eq!(v["results"], s(&out.join("results.csv")));
    assert!(v["parquet"].is_null());
    assert!(v["shard"].is_null());
    assert_eq!(v["threads"], 1);
    assert!(v["elapsed_s"].as_f64().unwrap() > 0.0);
    // The progress on stderr only: a line per run at this interval, the
    // last one at the end.
    let err = common::stderr(&o);
    let lines: Vec<&str> = err.lines().filter(|l| l.starts_with("study: ")).collect();
    assert!(lines.len() >= 2, "{err}");
    assert!(
        lines[0].starts_with("study: 1/8 runs done (12 %), 0 failed, ")
            && lines[0].ends_with(" s left"),
        "{err}"
    );
    let last = lines[lines.len() - 1];
    assert!(
        last.starts_with("study: 8/8 runs done (100 %), 0 failed, ")
            && last.ends_with(" s elapsed"),
        "{err}"
    );
    // Resumed: nothing left to run; --no-progress: nothing on stderr.
    let o = touchdown(&[
        "study",
        "run",
        s(&study),
        "--out",
        s(&out),
        "--json",
        "--no-progress",
    ]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    assert_eq!(common::stderr(&o), "");
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["already_done"], 8);
    assert_eq!(v["run_now"], 0);
}
