//! Faults a rig operator injected, each of which once crashed, aborted or
//! hung `touchdown`: now every one is a message naming what is wrong (the
//! key, flag or cell, and what it would cost) and a plain exit status,
//! never a panic (101), an abort (134) or a hang.

mod common;

use common::*;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

/// Runs `touchdown` with standard output (or standard error) on
/// `/dev/full`, a disk that is always full.
fn to_full_disk(args: &[&str], stream: &str) -> Output {
    let full = || Stdio::from(File::options().write(true).open("/dev/full").unwrap());
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_touchdown"));
    cmd.args(args);
    match stream {
        "stdout" => cmd.stdout(full()).stderr(Stdio::piped()),
        _ => cmd.stdout(Stdio::null()).stderr(full()),
    };
    cmd.output().expect("run touchdown")
}

/// Expects exit status `status` and every needle in standard error.
fn fails_with(o: &Output, status: i32, needles: &[&str]) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(status), "{err}");
    for n in needles {
        assert!(err.contains(n), "{n:?} not in {err}");
    }
}

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

// 1. A full disk: exit status 1 naming the stream or file, not a panic.

#[test]
fn a_full_disk_on_standard_output_is_an_error_not_a_panic() {
    let analyze = ["analyze", SHIPPED_LOG, "--rig", DEFAULT_RIG];
    let json = ["analyze", SHIPPED_LOG, "--rig", DEFAULT_RIG, "--json"];
    let check = ["rig", "check", DEFAULT_RIG];
    let unbalance = ["rig", "unbalance", DEFAULT_RIG, "--speeds-rpm", "3000"];
    for args in [&analyze[..], &json, &check, &unbalance] {
        let o = to_full_disk(args, "stdout");
        fails_with(
            &o,
            1,
            &[
                "cannot write the output of `touchdown ",
                "to standard output",
                "No space left on device",
            ],
        );
        assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
    }
    let o = to_full_disk(&check, "stdout");
    fails_with(&o, 1, &["`touchdown rig check`"]);
}

#[test]
fn a_full_disk_on_standard_error_still_exits_1() {
    // The warnings of a log read as metres go to standard error; with
    // nowhere to say it, the status is all there is.
    let dir = tmp();
    let mut log = String::from("t,a_x,a_y\n");
    for i in 0..2000 {
        log += &format!("{},{},0\n", i as f64 * 1e-4, 100.0 + (i % 7) as f64);
    }
    let p = write(dir.path(), "um.csv", &log);
    let o = to_full_disk(&["analyze", s(&p), "--clearance", "250e-6"], "stderr");
    assert_eq!(o.status.code(), Some(1));
}

#[test]
fn a_full_disk_under_a_file_output_is_an_error_naming_the_file() {
    let sim = [
        "simulate",
        "--rig",
        DEFAULT_RIG,
        "--speed-rpm",
        "3000",
        "--delevitation-s",
        "0.01",
        "--duration",
        "0.02",
    ];
    let o = touchdown(&[&sim[..], &["--out", "/dev/full"]].concat());
    fails_with(&o, 1, &["/dev/full", "No space left on device"]);
    // A plot file on a full disk (a link to /dev/full with the extension).
    let dir = tmp();
    let png = dir.path().join("orbit.png");
    std::os::unix::fs::symlink("/dev/full", &png).unwrap();
    let o = touchdown(&[
        "plot",
        "orbit",
        SHIPPED_LOG,
        "--rig",
        DEFAULT_RIG,
        "--out",
        s(&png),
    ]);
    fails_with(&o, 1, &["orbit.png", "No space left on device"]);
}
