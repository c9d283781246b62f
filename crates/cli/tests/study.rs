//! `touchdown study merge` and `study plot` on results folders made by the
//! study library (the `run` subcommand arrives with the simulator).

mod common;

use common::touchdown;
use std::path::Path;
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
