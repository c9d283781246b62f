//! Studies end to end on the default rig, with a run function that goes
//! through the whole rig pipeline (overrides, validation, mesh, mass
//! properties): shards, resume, thread counts and bad study files.

use std::path::{Path, PathBuf};
use toml::Table;
use touchdown_sim::rig_with_overrides;
use touchdown_sim::RigSummary;
use touchdown_study::read_results;
use touchdown_study::{merge, run_study, Plan, Run, RunOutcome, Shard, StudySpec};

fn rig_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/rigs/default.toml")
}

fn no_scenario_rules(_: &Table) -> Result<(), String> {
    Ok(())
}

fn study(dir: &Path, body: &str) -> Result<StudySpec, String> {
    let text = format!(
        "name = \"test\"\nrig = {:?}\n{body}",
        rig_path().display().to_string()
    );
    let p = dir.join("study.toml");
    std::fs::write(&p, text).unwrap();
    StudySpec::from_file(&p, &no_scenario_rules).map_err(|e| e.to_string())
}

const SWEEP: &str = r#"
combine = "grid"
replicates = 2
[[axes]]
path = "disks[central_disk].mass_kg"
linear = { from = 1.0, to = 5.0, count = 5 }
[[axes]]
path = "backup_bearings[*].radial_clearance_m"
log = { from = 1e-5, to = 1e-4, count = 3 }
"#;

/// Mass and centre of gravity of the rig with the run's values.
fn metrics(spec: &StudySpec, plan: &Plan) -> impl Fn(&Run) -> RunOutcome + Sync {
    let rig_text = spec.rig_text.clone();
    let axes = plan.axes.clone();
    move |run: &Run| {
        let overrides: Vec<_> = axes
            .iter()
            .cloned()
            .zip(run.values.iter().cloned())
            .collect();
        let rig = rig_with_overrides(&rig_text, &overrides).map_err(|e| e.to_string())?;
        let s = RigSummary::of(&rig).map_err(|e| e.to_string())?;
        let clearance = rig.backup_bearings[0].radial_clearance_m;
        Ok(vec![
            s.total_mass_kg,
            s.centre_of_gravity_z_m,
            clearance,
            run.seed as f64,
        ])
    }
}

fn names() -> Vec<String> {
    ["mass_kg", "cg_z_m", "clearance_m", "seed"]
        .iter()
        .map(|s| s.to_string())
        .collect()
}

#[test]
fn grid_order_values_and_seeds() {
    let dir = tempfile::tempdir().unwrap();
    let spec = study(dir.path(), SWEEP).unwrap();
    let plan = Plan::of(&spec);
    assert_eq!(plan.runs.len(), 5 * 3 * 2);
    // First axis slowest, last fastest, replicates innermost.
    assert_eq!(plan.runs[0].values[0].as_float(), Some(1.0));
    assert_eq!(
        plan.runs[2].values[1].as_float().map(|v| (v * 1e7).round()),
        Some(316.0)
    );
    assert_eq!(plan.runs[6].values[0].as_float(), Some(2.0));
    assert_eq!(plan.runs[5].values[1].as_float(), Some(1e-4));
    let seeds: std::collections::HashSet<u64> = plan.runs.iter().map(|r| r.seed).collect();
    assert_eq!(seeds.len(), plan.runs.len(), "distinct seeds");
    assert_eq!(Plan::of(&spec), plan, "deterministic");
}

#[test]
fn shards_merged_equal_the_whole_study_run_for_run() {
    let dir = tempfile::tempdir().unwrap();
    let spec = study(dir.path(), SWEEP).unwrap();
    let plan = Plan::of(&spec);
    let f = metrics(&spec, &plan);
    let whole = dir.path().join("whole");
    let s = run_study(&spec, &plan, &whole, Shard::WHOLE, 2, &names(), false, &f).unwrap();
    assert_eq!((s.ran, s.failed, s.skipped), (30, 0, 0));
    let mut shard_dirs = vec![];
    for i in 1..=3 {
        let d = dir.path().join(format!("shard{i}"));
        let sh = Shard::parse(&format!("{i}/3")).unwrap();
        let s = run_study(&spec, &plan, &d, sh, 1, &names(), false, &f).unwrap();
        assert_eq!(s.ran, 10);
        shard_dirs.push(d);
    }
    let merged = dir.path().join("merged");
    let m = merge(&shard_dirs, &merged).unwrap();
    assert_eq!(m.runs, 30);
    let (_, a) = read_results(&whole).unwrap();
    let (_, b) = read_results(&merged).unwrap();
    let mut a = a;
    a.sort_by_key(|r| r.index);
    assert_eq!(a, b);
    // The physics went through: the central disk's mass moves the total.
    assert!(
        (a[0].metrics[0] - (7810.0 * std::f64::consts::PI * 0.015f64.powi(2) * 0.7 + 3.4)).abs()
            < 1e-9
    );
    // Missing and duplicated runs are refused.
    let err = merge(&shard_dirs[..2], &dir.path().join("m2"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("10 of 30 runs are missing"), "{err}");
    let err = merge(
        &[shard_dirs[0].clone(), shard_dirs[0].clone()],
        &dir.path().join("m3"),
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("is also in"), "{err}");
}

#[test]
fn resume_runs_every_run_exactly_once() {
    let dir = tempfile::tempdir().unwrap();
    let spec = study(dir.path(), SWEEP).unwrap();
    let plan = Plan::of(&spec);
    let f = metrics(&spec, &plan);
    let out = dir.path().join("out");
    // An interrupted first invocation: half the runs, then a torn row as a
    // kill mid-write would leave.
    let half = |r: &Run| {
        if r.index % 2 == 0 {
            f(r)
        } else {
            Err("interrupted".into())
        }
    };
    run_study(&spec, &plan, &out, Shard::WHOLE, 2, &names(), false, half).unwrap();
    let table = out.join("results.csv");
    let text = std::fs::read_to_string(&table).unwrap();
    let kept: String = text
        .lines()
        .filter(|l| !l.contains("interrupted"))
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(&table, format!("{kept}7,3,1,99,3.0,0.0003")).unwrap();
    let s = run_study(&spec, &plan, &out, Shard::WHOLE, 2, &names(), false, &f).unwrap();
    assert_eq!((s.skipped, s.ran), (15, 15));
    let (_, recs) = read_results(&out).unwrap();
    let mut idx: Vec<usize> = recs.iter().map(|r| r.index).collect();
    idx.sort();
    assert_eq!(idx, (0..30).collect::<Vec<_>>());
    // A third invocation has nothing to do.
    let s = run_study(&spec, &plan, &out, Shard::WHOLE, 1, &names(), false, &f).unwrap();
    assert_eq!((s.skipped, s.ran), (30, 0));
    // Another study in the same folder is refused.
    let other = study(dir.path(), &SWEEP.replace("count = 5", "count = 4")).unwrap();
    let err = run_study(
        &other,
        &Plan::of(&other),
        &out,
        Shard::WHOLE,
        1,
        &names(),
        false,
        &f,
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("another study"), "{err}");
    // So is a folder of another build of the code (its runs may differ).
    let manifest = out.join("manifest.toml");
    let text = std::fs::read_to_string(&manifest).unwrap();
    let older = text.replace(
        "code_version = \"touchdown ",
        "code_version = \"touchdown 0.0.9 ",
    );
    assert_ne!(older, text);
    std::fs::write(&manifest, &older).unwrap();
    let err = run_study(&spec, &plan, &out, Shard::WHOLE, 1, &names(), false, &f)
        .unwrap_err()
        .to_string();
    assert!(err.contains("another code version"), "{err}");
    // And shards of two builds do not merge.
    let fresh = dir.path().join("fresh");
    run_study(&spec, &plan, &fresh, Shard::WHOLE, 1, &names(), false, &f).unwrap();
    let err = merge(&[fresh, out.clone()], &dir.path().join("merged"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("one build"), "{err}");
}

#[test]
fn failures_are_recorded_and_the_study_goes_on() {
    let dir = tempfile::tempdir().unwrap();
    let spec = study(dir.path(), SWEEP).unwrap();
    let plan = Plan::of(&spec);
    let f = metrics(&spec, &plan);
    let out = dir.path().join("out");
    let flaky = |r: &Run| match r.index {
        3 => Err("integrator gave up at t = 1.234 s".into()),
        4 => panic!("non-finite state"),
        _ => f(r),
    };
    let s = run_study(&spec, &plan, &out, Shard::WHOLE, 2, &names(), false, flaky).unwrap();
    assert_eq!((s.ran, s.failed), (30, 2));
    let (_, recs) = read_results(&out).unwrap();
    let r3 = recs.iter().find(|r| r.index == 3).unwrap();
    assert_eq!(r3.reason, "integrator gave up at t = 1.234 s");
    assert!(r3.metrics.iter().all(|m| m.is_nan()));
    let r4 = recs.iter().find(|r| r.index == 4).unwrap();
    assert!(
        r4.reason.contains("panic: non-finite state"),
        "{}",
        r4.reason
    );
}

#[test]
fn results_do_not_depend_on_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let spec = study(dir.path(), SWEEP).unwrap();
    let plan = Plan::of(&spec);
    let f = metrics(&spec, &plan);
    let mut tables = vec![];
    for threads in [1, 2, 3] {
        let out = dir.path().join(format!("t{threads}"));
        run_study(
            &spec,
            &plan,
            &out,
            Shard::WHOLE,
            threads,
            &names(),
            false,
            &f,
        )
        .unwrap();
        let (_, mut r) = read_results(&out).unwrap();
        r.sort_by_key(|r| r.index);
        tables.push(r);
    }
    assert_eq!(tables[0], tables[1]);
    assert_eq!(tables[0], tables[2]);
}

#[test]
fn bad_study_files_are_refused_before_anything_runs() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        ("[[axes]]\npath = \"disks[2].colour\"\nvalues = [1.0]", "colour"),
        ("[[axes]]\npath = \"nothing.here\"\nvalues = [1.0]", "no key \"nothing\""),
        ("[[axes]]\npath = \"disks[2].mass_kg\"\nvalues = []", "no values"),
        ("[[axes]]\npath = \"disks[2].mass_kg\"\nlinear = { from = 1.0, to = 2.0, count = 0 }", "count must be >= 1"),
        ("[[axes]]\npath = \"disks[2].mass_kg\"\nvalues = [1.0, -2.0]", "disks[2].mass_kg"),
        ("[[axes]]\npath = \"disks[2].mass_kg\"\nlog = { from = 0.0, to = 2.0, count = 3 }", "bounds > 0"),
        (
            "combine = \"zip\"\n[[axes]]\npath = \"disks[2].mass_kg\"\nvalues = [1.0, 2.0]\n[[axes]]\npath = \"fs_hz\"\nvalues = [1e4]",
            "equal length",
        ),
        ("[[axes]]\npath = \"fs_hz\"\nvalues = [1e4]\n[[axes]]\npath = \"fs_hz\"\nvalues = [2e4]", "given twice"),
        ("[[axes]]\npath = \"fs_hz\"\nvalues = [1e4]\nlinear = { from = 1.0, to = 2.0, count = 2 }", "exactly one of"),
        ("axes = []", "at least one"),
        ("replicates = 0\n[[axes]]\npath = \"fs_hz\"\nvalues = [1e4]", "replicates"),
        ("colour = 3\n[[axes]]\npath = \"fs_hz\"\nvalues = [1e4]", "colour"),
    ];
    for (body, needle) in cases {
        let err = study(dir.path(), body).expect_err(body);
        assert!(err.contains(needle), "{body}: {needle:?} not in {err}");
    }
    // A scenario value the simulator's rules refuse.
    let rules = |t: &Table| match t.get("speed_rpm").and_then(|v| v.as_float()) {
        Some(s) if s < 0.0 => Err(format!("speed_rpm must be >= 0, got {s}")),
        _ => Ok(()),
    };
    let p = dir.path().join("s.toml");
    std::fs::write(
        &p,
        format!(
            "rig = {:?}\n[scenario]\nspeed_rpm = 5000.0\n[[axes]]\npath = \"scenario.speed_rpm\"\nvalues = [1000.0, -5.0]",
            rig_path().display().to_string()
        ),
    )
    .unwrap();
    let err = StudySpec::from_file(&p, &rules).unwrap_err().to_string();
    assert!(
        err.contains("scenario.speed_rpm = -5.0") && err.contains("must be >= 0"),
        "{err}"
    );
}

#[test]
fn figures_of_a_grid_and_of_one_axis() {
    let dir = tempfile::tempdir().unwrap();
    let spec = study(dir.path(), SWEEP).unwrap();
    let plan = Plan::of(&spec);
    let f = metrics(&spec, &plan);
    let out = dir.path().join("grid");
    run_study(&spec, &plan, &out, Shard::WHOLE, 2, &names(), false, &f).unwrap();
    let files = touchdown_study::plot_study(&out, &dir.path().join("fig.svg"), &[]).unwrap();
    assert_eq!(files.len(), 4, "one per metric");
    let svg = std::fs::read_to_string(dir.path().join("fig-mass_kg.svg")).unwrap();
    assert!(
        svg.contains("central_disk mass (kg)") && svg.contains("radial clearance (m)"),
        "the axes in words with units"
    );
    let one = touchdown_study::plot_study(&out, &dir.path().join("m.png"), &["cg_z_m".to_string()])
        .unwrap();
    assert_eq!(one, vec![dir.path().join("m.png")]);
    let err = touchdown_study::plot_study(&out, &dir.path().join("m.png"), &["nope".to_string()])
        .unwrap_err();
    assert!(err.to_string().contains("no metric \"nope\""), "{err}");
    // One axis: a line plot.
    let spec1 = study(
        dir.path(),
        "[[axes]]\npath = \"disks[central_disk].mass_kg\"\nvalues = [1.0, 2.0, 4.0]",
    )
    .unwrap();
    let plan1 = Plan::of(&spec1);
    let f1 = metrics(&spec1, &plan1);
    let out1 = dir.path().join("line");
    run_study(&spec1, &plan1, &out1, Shard::WHOLE, 1, &names(), false, &f1).unwrap();
    let files =
        touchdown_study::plot_study(&out1, &dir.path().join("l.png"), &["mass_kg".to_string()])
            .unwrap();
    assert!(std::fs::metadata(&files[0]).unwrap().len() > 10_000);
    // Replicates: the seed differs between them, so its line has a band,
    // which the legend names with the number of replicates.
    let spec2 = study(
        dir.path(),
        "replicates = 2\n[[axes]]\npath = \"disks[central_disk].mass_kg\"\nvalues = [1.0, 2.0, 4.0]",
    )
    .unwrap();
    let plan2 = Plan::of(&spec2);
    let f2 = metrics(&spec2, &plan2);
    let out2 = dir.path().join("replicated");
    run_study(&spec2, &plan2, &out2, Shard::WHOLE, 1, &names(), false, &f2).unwrap();
    let files =
        touchdown_study::plot_study(&out2, &dir.path().join("r.svg"), &["seed".to_string()])
            .unwrap();
    let svg = std::fs::read_to_string(&files[0]).unwrap();
    assert!(
        svg.contains("shaded: mean \u{b1} 1 std over 2 replicates"),
        "the band named in the legend"
    );
}
