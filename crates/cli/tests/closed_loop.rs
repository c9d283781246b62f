//! The closed loop of a safe drop test without hardware, with real
//! processes and real iceoryx2 services: `touchdown monitor` with a low
//! danger setpoint, armed on the drop, and `touchdown replay --sim
//! configs/rigs/default.toml --relevitate-on-alert` dropping the rotor at
//! 5000 rpm. The monitor trips, replay switches the simulated AMBs back on
//! at that instant, and the rotor ends levitated near the centre; the same
//! drop without the flag ends on the backup bearings. This test process is
//! the AMB controller's seat: it reads the monitor's alerts.

mod common;

use common::{Proc, BIN, DEFAULT_RIG};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};
use touchdown_feed::{alert_kind, event_id, Alert, ServiceNames};

const R: f64 = 250e-6;

fn monitor_config(dir: &Path, prefix: &str) -> PathBuf {
    // Vval 60 /s: above the levitated unbalance orbit's (about 45 /s at
    // bb_left at 5000 rpm, so the re-levitated rotor does not trip again),
    // reached within milliseconds of the drop's first impacts.
    let text = format!(
        "fs_hz = 10000.0\nwindow_samples = 1000\nstatus_rate_hz = 20\n\
         [services]\nprefix = \"{prefix}\"\n\
         [[bearing]]\nname = \"bb_left\"\nplane = 0\nclearance_m = {R}\n\
         [[bearing]]\nname = \"bb_right\"\nplane = 1\nclearance_m = {R}\n\
         [setpoints.vval]\ndanger_per_s = 60.0\n\
         [alarm]\nlatching = true\narming = \"amb-off\"\n\
         [capture]\ndir = \"{}\"\non = \"never\"\n\
         [runtime]\nunconfined = \"warn\"\n[commands]\nsocket = {:?}\n",
        dir.join("captures").display(),
        dir.join("monitor.sock")
    );
    let p = dir.join("monitor.toml");
    std::fs::write(&p, text).expect("write config");
    p
}

fn replay_sim(prefix: &str, extra: &[&str]) -> Output {
    Command::new(BIN)
        .args(["replay", "--sim", DEFAULT_RIG, "--prefix", prefix])
        .args(["--speed-rpm", "5000", "--delevitation-s", "0.3"])
        .args(["--duration", "1.2", "--json"])
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .output()
        .expect("run replay")
}

fn json(o: &Output) -> serde_json::Value {
    assert!(
        o.status.success(),
        "replay failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).expect("replay JSON")
}

#[test]
fn relevitate_on_alert_catches_the_dropped_rotor_and_it_ends_levitated_at_the_centre() {
    touchdown_feed::quiet_iceoryx2_logs();
    let dir = tempfile::tempdir().unwrap();
    let prefix = format!("tdtest-closed-loop-{}", std::process::id());
    let names = ServiceNames::with_prefix(&prefix);
    let node = touchdown_feed::node("tdtest-closed-loop", false).unwrap();
    let cfg = monitor_config(dir.path(), &prefix);
    let mon = Proc::new(
        "monitor",
        Command::new(BIN)
            .args(["monitor", "--config"])
            .arg(&cfg)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start monitor"),
    );
    // The controller's seat: alerts and the relevitate event.
    let alerts = touchdown_feed::open_alerts(&node, &names.alerts).unwrap();
    let sub = alerts.subscriber_builder().create().unwrap();
    let _ = sub.has_samples();
    let relev = touchdown_feed::open_relevitate(&node, &names.relevitate).unwrap();
    let listener = relev.listener_builder().create().unwrap();

    // replay waits for the monitor's subscription (--wait-for 1).
    let out = replay_sim(&prefix, &["--relevitate-on-alert"]);
    let v = json(&out);
    let mut trips: Vec<Alert> = vec![];
    let mut wakeups = 0;
    let start = Instant::now();
    while start.elapsed() < Duration::from_millis(500) {
        let _ = listener.try_wait(|e| {
            if e.id.as_value() == event_id::RELEVITATE {
                wakeups += 1;
            }
        });
        while let Some(a) = sub.receive().unwrap() {
            if a.kind == alert_kind::RELEVITATE {
                trips.push(*a);
            }
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    drop(mon);
    let sim = &v["sim"];
    println!("{}", serde_json::to_string_pretty(sim).unwrap());
    assert_eq!(trips.len(), 1, "{trips:?}");
    assert_eq!(wakeups, 1);
    let trip = trips[0];
    // The drop is at 0.3 s (sample 3000); the monitor trips after it.
    assert!(trip.seq > 3000, "{}", trip.seq);
    let k = sim["relevitated"]["sample"].as_u64().expect("relevitated");
    let t = sim["relevitated"]["t_s"].as_f64().unwrap();
    println!(
        "trip on sample {} (t = {} s), re-levitated at sample {k} ({} samples later)",
        trip.seq,
        trip.t_s,
        k - trip.seq
    );
    // At the first sample replay fetched after the notification: a few
    // sample periods on this shared machine (the monitor's decision and
    // the wake-up take tens to hundreds of microseconds); 20 ms allowed.
    assert!(k > trip.seq && k <= trip.seq + 200, "{k} vs {}", trip.seq);
    assert!((t - k as f64 / 1e4).abs() < 1e-9);
    assert_eq!(sim["final_amb_on"], true);
    for b in sim["final"].as_array().unwrap() {
        let centre = b["tail_centre_clearances"].as_f64().unwrap();
        let radius = b["tail_max_radius_clearances"].as_f64().unwrap();
        let force = b["tail_max_normal_force_n"].as_f64().unwrap();
        // Levitated about the centre: the orbit's centre within 5 % of the
        // clearance, the unbalance orbit (about 0.09 c at bb_left) well
        // inside it, no contact over the last 0.1 s.
        assert!(centre < 0.05, "{b}");
        assert!(radius < 0.2, "{b}");
        assert_eq!(force, 0.0, "{b}");
    }

    // The same drop without the flag: nobody catches it.
    let v = json(&replay_sim(&format!("{prefix}-open"), &["--wait-for", "0"]));
    let sim = &v["sim"];
    assert!(sim["relevitated"].is_null());
    assert_eq!(sim["final_amb_on"], false);
    for b in sim["final"].as_array().unwrap() {
        let radius = b["tail_max_radius_clearances"].as_f64().unwrap();
        assert!(radius > 0.95, "{b}");
    }
}

/// `touchdown demo --out DIR`: both processes start, the drop is caught,
/// the folder holds the captured drop log (which `analyze` reads: two
/// bearings, a drop in it) and its orbit plot (a PNG).
#[test]
fn the_demo_leaves_a_capture_that_analyze_reads_and_its_orbit_plot() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("tmp");
    let o = Command::new(BIN)
        .arg("demo")
        .arg("--out")
        .arg(&out)
        .arg("--json")
        .output()
        .expect("run demo");
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(o.status.success(), "demo failed: {err}");
    // --json: one object on stdout, the dashboard on stderr.
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap_or_else(|e| {
        panic!("{e}: {}", String::from_utf8_lossy(&o.stdout));
    });
    assert_eq!(v["orbit_plot"], out.join("orbit.png").to_str().unwrap());
    assert_eq!(v["vval_plot"], out.join("vval.png").to_str().unwrap());
    let demo = v.clone();
    assert!(v["capture"].as_str().unwrap().ends_with(".csv"), "{v}");
    assert_eq!(v["trip"]["level"], "relevitate");
    assert!(
        v["trip"]["bearing"].as_str().unwrap().starts_with("bb_"),
        "{v}"
    );
    assert!(v["trip"]["seq"].as_u64().is_some(), "{v}");
    assert!(
        v["trip"]["vval_sliding_max"].as_f64().unwrap()
            >= v["trip"]["setpoint_per_s"].as_f64().unwrap(),
        "{v}"
    );
    assert_eq!(v["trip"]["relevitated"], true);
    assert_eq!(v["final_status"]["tripped"], true);
    assert_eq!(v["final_status"]["bearings"].as_array().unwrap().len(), 2);
    assert!(err.contains("RELEVITATE"), "{err}");
    assert!(err.contains("RELEVITATED at sample"), "{err}");
    // Each status line says something new; the last one is the monitor's
    // state after the trip (latched), not a stale one from before it.
    let status_lines: Vec<&str> = err
        .lines()
        .filter(|l| l.starts_with("demo: t = ") || l.starts_with("demo: monitor up"))
        .collect();
    assert!(
        status_lines.windows(2).all(|w| w[0] != w[1]),
        "{status_lines:#?}"
    );
    let last = err
        .lines()
        .find(|l| l.starts_with("demo: final monitor status:"))
        .unwrap_or_else(|| panic!("{err}"));
    assert!(last.contains("TRIPPED"), "{last}");
    assert!(err.contains("it includes the re-levitation"), "{err}");
    // The monitor's event log and replay's report are in the folder.
    let log = std::fs::read_to_string(out.join("monitor.log")).unwrap();
    assert!(log.contains("RELEVITATE"), "{log}");
    let replay = std::fs::read_to_string(out.join("replay.log")).unwrap();
    assert!(replay.contains("RELEVITATED at sample"), "{replay}");
    let caps: Vec<PathBuf> = std::fs::read_dir(out.join("captures"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "csv"))
        .collect();
    assert_eq!(caps.len(), 1, "{caps:?}");
    assert_eq!(v["capture"], caps[0].to_str().unwrap());
    let a = Command::new(BIN)
        .arg("analyze")
        .arg(&caps[0])
        .arg("--rig")
        .arg(out.join("rig.toml"))
        .arg("--json")
        .output()
        .unwrap();
    assert!(a.status.success(), "{}", String::from_utf8_lossy(&a.stderr));
    let v: serde_json::Value = serde_json::from_slice(&a.stdout).unwrap();
    let bearings = v["bearings"].as_array().unwrap();
    assert_eq!(bearings.len(), 2, "{v}");
    // The capture holds the drop: the rotor reached its backup bearing.
    let png = std::fs::read(out.join("orbit.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    assert!(png.len() > 10_000);
    assert_eq!(
        image::open(out.join("vval.png"))
            .unwrap()
            .to_rgb8()
            .dimensions(),
        touchdown_plot::vval_canvas_size(2)
    );
    // The capture's figures mark the trip at the sample the monitor named.
    let svg = out.join("vval.svg");
    let p = Command::new(BIN)
        .args(["plot", "vval"])
        .arg(&caps[0])
        .arg("--rig")
        .arg(out.join("rig.toml"))
        .arg("--out")
        .arg(&svg)
        .output()
        .unwrap();
    assert!(p.status.success(), "{}", String::from_utf8_lossy(&p.stderr));
    let svg = std::fs::read_to_string(&svg).unwrap();
    let trip = format!(
        "monitor trip ({}, danger), t = {:.4} s",
        demo["trip"]["bearing"].as_str().unwrap(),
        demo["trip"]["t_s"].as_f64().unwrap()
    );
    assert!(svg.contains(&trip), "{trip}");
    assert!(svg.contains("delevitation (AMBs off), t = 0.5000 s"));
    assert!(svg.contains("re-levitation (AMBs on), t = "));
    let text = std::fs::read_to_string(&caps[0]).unwrap();
    let mut cols = text.lines().next().unwrap().split(',');
    let ix = cols.position(|c| c == "bb_left_x").unwrap();
    let max_r = text
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<f64> = l.split(',').map(|x| x.parse().unwrap_or(0.0)).collect();
            f[ix].hypot(f[ix + 1])
        })
        .fold(0.0f64, f64::max);
    assert!(max_r > 0.9 * R, "{max_r}");
}

/// Processes but `except` whose command line mentions `needle`.
fn processes_mentioning(needle: &str, except: u32) -> Vec<String> {
    let mut found = vec![];
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let name = e.file_name().to_string_lossy().to_string();
        if !name.chars().all(|c| c.is_ascii_digit()) || name == except.to_string() {
            continue;
        }
        if let Ok(cmd) = std::fs::read(e.path().join("cmdline")) {
            let cmd = String::from_utf8_lossy(&cmd).replace('\0', " ");
            if cmd.contains(needle) {
                found.push(format!("{name}: {cmd}"));
            }
        }
    }
    found
}

/// Ctrl-C (SIGINT to the demo alone, so its own clean-up is what is
/// tested) while the drop runs: the demo exits non-zero and leaves neither
/// its monitor nor its replay running.
#[test]
fn an_interrupted_demo_stops_both_children() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("interrupted");
    let needle = out.to_string_lossy().to_string();
    let mut demo = Command::new(BIN)
        .arg("demo")
        .arg("--out")
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start demo");
    let pid = demo.id();
    // Until both children run (replay's command line names the rig copy in
    // the output folder, the monitor's its config there).
    let t0 = Instant::now();
    while processes_mentioning(&needle, pid).len() < 2 {
        assert!(t0.elapsed() < Duration::from_secs(20), "children never ran");
        std::thread::sleep(Duration::from_millis(20));
    }
    // SAFETY: kill(2) on our own child's pid.
    unsafe {
        libc::kill(demo.id() as i32, libc::SIGINT);
    }
    let t0 = Instant::now();
    let status = loop {
        if let Some(s) = demo.try_wait().unwrap() {
            break s;
        }
        if t0.elapsed() > Duration::from_secs(10) {
            let _ = demo.kill();
            panic!("the demo did not stop on SIGINT");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let err = String::from_utf8_lossy(&demo.wait_with_output().unwrap().stderr).to_string();
    assert!(!status.success(), "{err}");
    assert!(err.contains("interrupted"), "{err}");
    let left = processes_mentioning(&needle, pid);
    println!("{err}");
    assert!(left.is_empty(), "still running: {left:?}\n{err}");
}
