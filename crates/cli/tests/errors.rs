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
    let mut cmd = Command::new(BIN);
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

// 2. Sizes derived from a rig, refused by `rig check` before anything is
// allocated.

fn default_rig_with(from: &str, to: &str) -> String {
    let text = std::fs::read_to_string(DEFAULT_RIG).unwrap();
    assert!(text.contains(from), "{from:?} not in the default rig");
    text.replacen(from, to, 1)
}

#[test]
fn a_sampling_rate_beyond_reason_is_refused_by_rig_check() {
    let dir = tmp();
    let rig = write(
        dir.path(),
        "fs.toml",
        &default_rig_with("fs_hz = 10000.0", "fs_hz = 1e12"),
    );
    fails(
        &["rig", "check", s(&rig)],
        &[
            "fs_hz: 1e12 Hz",
            "7.0e12 samples",
            "PB of drop log",
            "at most 1e6 Hz",
        ],
    );
    // And simulate refuses it the same way, at once (it used to allocate
    // until the process aborted).
    fails(
        &[
            "simulate",
            "--rig",
            DEFAULT_RIG,
            "--speed-rpm",
            "3000",
            "--set",
            "fs_hz=1e12",
        ],
        &["fs_hz: 1e12 Hz", "7.0e12 samples"],
    );
}

#[test]
fn a_tiny_finite_element_is_refused_by_rig_check() {
    let dir = tmp();
    let rig = write(
        dir.path(),
        "mesh.toml",
        &default_rig_with("max_element_length_m = 0.02", "max_element_length_m = 1e-7"),
    );
    fails(
        &["rig", "check", s(&rig)],
        &[
            "mesh.max_element_length_m",
            "7000000 elements of the 0.7 m shaft",
            "28000004 DOF",
            "PB per dense model matrix",
            "more than the 500 elements",
            "give at least 1.",
        ],
    );
}

#[test]
fn a_run_of_too_many_samples_is_refused_before_it_starts() {
    let t0 = std::time::Instant::now();
    fails(
        &[
            "simulate",
            "--rig",
            DEFAULT_RIG,
            "--speed-rpm",
            "3000",
            "--duration",
            "1e6",
        ],
        &[
            "duration_s",
            "1.0e10 samples",
            "TB of drop log",
            "more than the 1e8",
        ],
    );
    fails(
        &[
            "simulate",
            "--rig",
            DEFAULT_RIG,
            "--speed-rpm",
            "3000",
            "--ensemble",
            "1000000000",
        ],
        &["--ensemble 1000000000", "more than the 10000 members"],
    );
    assert!(t0.elapsed().as_secs_f64() < 10.0, "{:?}", t0.elapsed());
}

// 3. Studies: counts checked before the plan is expanded; a window that no
// run can fill.

fn study(dir: &Path, name: &str, body: &str) -> PathBuf {
    let rig = Path::new(DEFAULT_RIG).canonicalize().unwrap();
    write(
        dir,
        name,
        &format!("rig = {:?}\n{body}", rig.to_str().unwrap()),
    )
}

#[test]
fn a_study_of_a_billion_runs_is_refused_by_study_check() {
    let dir = tmp();
    let one_axis = study(
        dir.path(),
        "axis.toml",
        "[scenario]\nspeed_rpm = 3000.0\n[[axes]]\npath = \"backup_bearings[*].friction_coefficient\"\n\
         linear = { from = 0.1, to = 0.2, count = 1000000000 }\n",
    );
    fails(
        &["study", "check", s(&one_axis)],
        &[
            "axis \"backup_bearings[*].friction_coefficient\"",
            "1000000000 values",
            "GB to list them",
            "more than the 100000 runs",
        ],
    );
    let grid = study(
        dir.path(),
        "grid.toml",
        "replicates = 100\n[scenario]\nspeed_rpm = 3000.0\n\
         [[axes]]\npath = \"backup_bearings[*].friction_coefficient\"\nlinear = { from = 0.1, to = 0.2, count = 100 }\n\
         [[axes]]\npath = \"scenario.speed_rpm\"\nlinear = { from = 1000.0, to = 2000.0, count = 100 }\n",
    );
    fails(
        &["study", "check", s(&grid)],
        &[
            "a 100 x 100 grid times replicates = 100 is 1000000 runs",
            "MB to plan them",
        ],
    );
}

#[test]
fn a_window_no_run_can_fill_is_refused_by_study_check() {
    let dir = tmp();
    let short = study(
        dir.path(),
        "window.toml",
        "[scenario]\nspeed_rpm = 3000.0\ndelevitation_s = 0.01\nduration_s = 0.02\nwindow = 1000\n\
         [[axes]]\npath = \"backup_bearings[*].friction_coefficient\"\nvalues = [0.1, 0.2]\n",
    );
    fails(
        &["study", "check", s(&short)],
        &[
            "window = 1000 samples is longer than the drop",
            "duration_s = 0.02 s",
            "fs_hz = 10000 Hz is 200 segments",
        ],
    );
    // The rate is the run's: an axis over fs_hz that leaves too few
    // segments is caught on its run.
    let by_rate = study(
        dir.path(),
        "rate.toml",
        "[scenario]\nspeed_rpm = 3000.0\ndelevitation_s = 0.01\nduration_s = 0.2\nwindow = 1000\n\
         [[axes]]\npath = \"fs_hz\"\nvalues = [10000.0, 2000.0]\n",
    );
    fails(
        &["study", "check", s(&by_rate)],
        &["run 1 (fs_hz = 2000", "fs_hz = 2000 Hz is 400 segments"],
    );
}

// 4. Replay: a bounded lookahead, and signals end every wait.

#[test]
fn a_lookahead_of_a_billion_seconds_is_refused() {
    let prefix = format!("tderr-look-{}", std::process::id());
    fails(
        &[
            "replay",
            "--sim",
            DEFAULT_RIG,
            "--speed-rpm",
            "3000",
            "--lookahead-s",
            "1e9",
            "--wait-for",
            "0",
            "--prefix",
            &prefix,
        ],
        &[
            "--lookahead-s 1000000000",
            "1.0e13 samples at 10000 Hz",
            "PB of queue",
            "MiB) replay keeps ahead",
        ],
    );
}

#[test]
fn a_replay_at_a_crawl_stops_on_sigterm_within_a_second() {
    let prefix = format!("tderr-crawl-{}", std::process::id());
    let mut child = Command::new(BIN)
        .args([
            "replay",
            "--log",
            SHIPPED_LOG,
            "--rig",
            DEFAULT_RIG,
            "--rate",
            "1e-9",
            "--wait-for",
            "0",
            "--prefix",
            &prefix,
            "--json",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Let it send its first sample and sleep towards the second (1e5 s
    // away at this rate).
    std::thread::sleep(std::time::Duration::from_millis(1500));
    assert!(
        child.try_wait().unwrap().is_none(),
        "replay ended by itself"
    );
    // SAFETY: signalling a child this test started.
    unsafe {
        libc::kill(child.id() as i32, libc::SIGTERM);
    }
    let t0 = std::time::Instant::now();
    let status = loop {
        if let Some(st) = child.try_wait().unwrap() {
            break st;
        }
        if t0.elapsed().as_secs_f64() > 5.0 {
            let _ = child.kill();
            panic!("replay --rate 1e-9 ignored SIGTERM for 5 s");
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    };
    let waited = t0.elapsed().as_secs_f64();
    let o = child.wait_with_output().unwrap();
    assert!(status.success(), "{}", stderr(&o));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["interrupted"], true, "{j}");
    assert_eq!(j["sent"], 1, "{j}");
    assert!(waited < 1.0, "replay took {waited:.2} s to stop on SIGTERM");
}

// 5. Thread counts.

#[test]
fn a_hundred_thousand_threads_are_refused_naming_the_flag() {
    let t0 = std::time::Instant::now();
    fails(
        &[
            "analyze",
            SHIPPED_LOG,
            "--rig",
            DEFAULT_RIG,
            "--threads",
            "100000",
        ],
        &[
            "'--threads <N>'",
            "100000 threads are more than the",
            "four per core",
        ],
    );
    fails(
        &[
            "simulate",
            "--rig",
            DEFAULT_RIG,
            "--speed-rpm",
            "3000",
            "--ensemble",
            "2",
            "--threads",
            "100000",
        ],
        &["'--threads <N>'", "100000 threads"],
    );
    let dir = tmp();
    fails(
        &[
            "study",
            "run",
            "configs/studies/friction.toml",
            "--out",
            s(dir.path()),
            "--threads",
            "100000",
        ],
        &["'--threads <N>'", "100000 threads"],
    );
    assert!(t0.elapsed().as_secs_f64() < 5.0, "{:?}", t0.elapsed());
}

// 6. Input quoted in messages is bounded.

#[test]
fn a_huge_cell_is_quoted_with_its_length_not_whole() {
    let dir = tmp();
    let cell = "9".repeat(50 << 20);
    let mut log = String::from("t,a_x,a_y\n0,0,0\n0.0001,0,0\n");
    log += &format!("0.0002,{cell}x,0\n");
    let p = write(dir.path(), "cell.csv", &log);
    let o = touchdown(&["analyze", s(&p), "--clearance", "250e-6"]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{}", &err[..err.len().min(500)]);
    assert!(err.len() < 400, "{} bytes of message", err.len());
    assert!(
        err.contains(&format!(
            "line 4: column 2 (a_x): \"{}\"…(52428801 bytes) is not a number",
            "9".repeat(80)
        )),
        "{err}"
    );

    // A header name of 1 MB, asked for as the time column.
    let name = "n".repeat(1 << 20);
    let p = write(
        dir.path(),
        "head.csv",
        &format!("t,a_x,a_y,{name}\n0,0,0,0\n"),
    );
    let o = touchdown(&[
        "analyze",
        s(&p),
        "--clearance",
        "250e-6",
        "--time-column",
        "missing",
    ]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        err.len() < 600,
        "{} bytes of message: {}",
        err.len(),
        &err[..600]
    );
    assert!(err.contains("(1048576 bytes)"), "{err}");
}

#[test]
fn a_huge_toml_value_or_line_is_quoted_bounded() {
    let dir = tmp();
    let long = "x".repeat(10 << 20);
    // A string where a number belongs.
    let rig = write(
        dir.path(),
        "value.toml",
        &default_rig_with("fs_hz = 10000.0", &format!("fs_hz = \"{long}\"")),
    );
    let o = touchdown(&["rig", "check", s(&rig)]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2));
    assert!(err.len() < 500, "{} bytes of message", err.len());
    assert!(err.contains("fs_hz") && err.contains("bytes)"), "{err}");
    // A line that is not TOML at all: the parser's own message would
    // repeat it and pad a caret under its end.
    let rig = write(dir.path(), "line.toml", &format!("fs_hz = 1{long}\n"));
    let o = touchdown(&["rig", "check", s(&rig)]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2));
    assert!(err.len() < 500, "{} bytes of message", err.len());
    assert!(err.contains("not valid TOML: line 1, column"), "{err}");
    // A material name of 1 MB, used twice as a plane name.
    let name = "m".repeat(1 << 20);
    let rig = write(
        dir.path(),
        "name.toml",
        &default_rig_with("name = \"central_disk\"", &format!("name = \"{name}\"")).replacen(
            "name = \"unbalance_disk\"",
            &format!("name = \"{name}\""),
            1,
        ),
    );
    let o = touchdown(&["rig", "check", s(&rig)]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2));
    assert!(err.len() < 500, "{} bytes of message", err.len());
    assert!(
        err.contains("is used twice") && err.contains("(1048576 bytes)"),
        "{err}"
    );
}

// 8. One plausible range for analyze's warning and the monitor.

#[test]
fn analyze_warns_about_every_sample_beyond_the_monitors_range() {
    assert_eq!(
        touchdown_severity::PLAUSIBLE_RANGE_CLEARANCES,
        touchdown_monitor::ChannelFile::default().range_clearances
    );
    // 4 clearances from the centre for 10 samples of 2001: beyond the
    // monitor's 3 (the old warning waited for 5).
    let dir = tmp();
    let mut log = String::from("t,a_x,a_y\n");
    for i in 0..2001 {
        let x = if (1000..1010).contains(&i) { 4.0 } else { 0.5 } * 250e-6;
        log += &format!("{},{x},0\n", i as f64 * 1e-4);
    }
    let p = write(dir.path(), "far.csv", &log);
    let j = json_ok(&["analyze", s(&p), "--clearance", "250e-6", "--json"]);
    let w = j["warnings"].to_string();
    assert!(
        w.contains(
            "10 samples put the rotor centre more than 3 clearances from the bearing centre"
        ),
        "{w}"
    );
    assert!(w.contains("the first at a (line 1002, t = 0.1 s)"), "{w}");
    assert!(w.contains("the farthest 4 clearances at a"), "{w}");
}

// Found by injecting more faults: a panic and a hang.

#[test]
fn an_endless_wait_or_an_impossible_speed_is_refused() {
    // `Duration::from_secs_f64(1e300)` panicked.
    let prefix = format!("tderr-wait-{}", std::process::id());
    fails(
        &[
            "replay",
            "--log",
            SHIPPED_LOG,
            "--rig",
            DEFAULT_RIG,
            "--wait-timeout",
            "1e300",
            "--wait-for",
            "0",
            "--prefix",
            &prefix,
        ],
        &["--wait-timeout 1e300: too long a wait"],
    );
    // The modal analysis at 5e299 rpm never returned.
    let t0 = std::time::Instant::now();
    fails(
        &["rig", "modes", DEFAULT_RIG, "--speeds-rpm", "0:1e300:3"],
        &["--speeds-rpm: 1e300 rpm is faster than the 1e6 rpm of any rotor"],
    );
    fails(
        &["simulate", "--rig", DEFAULT_RIG, "--speed-rpm", "2e6"],
        &["speed_rpm = 2e6 rpm: faster than the 1e6 rpm of any rotor"],
    );
    assert!(t0.elapsed().as_secs_f64() < 5.0);
}

/// A bad calibration file: exit 2, the message naming the file, the key and
/// what is wrong, before anything is simulated.
#[test]
fn rig_calibrate_refuses_bad_files_naming_file_and_key() {
    let dir = tmp();
    let good = format!(
        r#"rig = "{DEFAULT_RIG}"
[[parameters]]
key = "backup_bearings[*].support_stiffness_n_m"
min = 1e6
max = 1e8
scale = "log"
[[observations]]
speed_rpm = 2000
bearing = "bb_left"
sequence = [{{ regime = "rocking" }}]
"#
    );
    for (text, needles) in [
        (
            good.replace("support_stiffness_n_m", "support_stifness_n_m"),
            vec!["bad.toml", "parameters[0].key", "support_stifness_n_m"],
        ),
        (
            good.replace("min = 1e6", "min = 1e9"),
            vec!["bad.toml", "parameters[0].max", "reversed"],
        ),
        (
            good.replace("\"rocking\"", "\"wobbling\""),
            vec![
                "observations[0].sequence[0].regime",
                "wobbling",
                "forward_whirl",
            ],
        ),
        (
            format!("{good}[[observations]]\nlog = \"nowhere.csv\"\n"),
            vec!["observations[1].log", "nowhere.csv"],
        ),
    ] {
        let p = write(dir.path(), "bad.toml", &text);
        let o = touchdown(&[
            "rig",
            "calibrate",
            s(&p),
            "--report",
            s(&dir.path().join("r")),
        ]);
        fails_with(&o, 2, &needles);
        assert!(!dir.path().join("r").exists(), "nothing may run");
    }
}
