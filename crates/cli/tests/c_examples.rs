//! The C examples (`examples/c/`) against a real `touchdown monitor`: each
//! is compiled with `cc` against `include/touchdown_feed.h` and the
//! staticlib of `touchdown-feed-c`, and run as its own process.
//!
//! How the staticlib is found: `touchdown-feed-c` is a dev-dependency of
//! this crate, so cargo builds it, all its crate types included, before
//! this test binary, into the same `deps` directory as this executable; a
//! cdylib/staticlib package's outputs there carry no hash
//! (`libtouchdown_feed.a`). So the test links against the library of the
//! very build it belongs to, without running cargo from inside cargo
//! (which would wait on the build directory's lock held by `cargo test`).

mod common;

use common::{LiveRig, Proc, SHIPPED_LOG};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::Duration;
use touchdown_feed::{alert_kind, Alert, Ipc};

const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
const R: f64 = 250e-6;

/// `examples/c/<name>.c` compiled into `dir`; returns the executable.
fn compile(name: &str, dir: &Path) -> PathBuf {
    let deps = std::env::current_exe()
        .expect("test executable")
        .parent()
        .expect("its directory")
        .to_path_buf();
    let lib = deps.join("libtouchdown_feed.a");
    assert!(
        lib.exists(),
        "{} not found: it is built as a dev-dependency of touchdown-cli (crates/feed-c)",
        lib.display()
    );
    let exe = dir.join(name);
    let out = Command::new("cc")
        .args(["-std=c11", "-O2", "-Wall", "-Wextra", "-Werror"])
        .arg(format!("-I{ROOT}/include"))
        .arg(format!("{ROOT}/examples/c/{name}.c"))
        .arg(&lib)
        // What a Rust staticlib needs from the system on Linux.
        .args(["-lgcc_s", "-lutil", "-lrt", "-lpthread", "-lm", "-ldl"])
        .arg("-o")
        .arg(&exe)
        .output()
        .expect("run cc (a C compiler is needed for these tests)");
    assert!(
        out.status.success(),
        "cc {name}.c failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    exe
}

impl LiveRig {
    /// A monitor on the rig's prefix (two bearings `de`, `nde` of clearance
    /// R on planes 0 and 1, window 1000, the test's setpoints).
    fn monitor(&self, setpoints: &str) -> Proc {
        let d = self.dir.path();
        let config = d.join("monitor.toml");
        let text = format!(
            "fs_hz = 10000\nwindow_samples = 1000\nstatus_rate_hz = 50\n\
             [services]\nprefix = \"{}\"\n\
             [[bearing]]\nname = \"de\"\nplane = 0\nclearance_m = {R}\n\
             [[bearing]]\nname = \"nde\"\nplane = 1\nclearance_m = {R}\n\
             [setpoints.vval]\n{setpoints}\n\
             [capture]\non = \"never\"\n\
             [runtime]\nunconfined = \"warn\"\n[commands]\nsocket = {:?}\n",
            self.prefix,
            d.join("monitor.sock")
        );
        std::fs::write(&config, text).expect("write config");
        self.start_monitor(&config, None)
    }

    /// A reader of the monitor's alerts from now on (64 kept unread).
    fn alert_reader(&self) -> AlertReader {
        let svc = touchdown_feed::open_alerts(&self.node, &self.names.alerts).expect("alerts");
        let sub = svc.subscriber_builder().create().expect("subscriber");
        // Skip the history: alerts from before.
        while sub.receive().expect("receive alert").is_some() {}
        AlertReader { sub, _svc: svc }
    }

    fn run(&self, exe: &Path, args: &[&str], name: &'static str) -> Output {
        Proc::start(name, Command::new(exe).args(args)).wait(Duration::from_secs(60))
    }
}

struct AlertReader {
    sub: iceoryx2::port::subscriber::Subscriber<Ipc, Alert, ()>,
    _svc: touchdown_feed::PubSub<Alert>,
}

impl AlertReader {
    /// The seq of every relevitate alert received since the last call.
    fn trip_seqs(&self) -> Vec<u64> {
        let mut seqs = vec![];
        while let Some(a) = self.sub.receive().expect("receive alert") {
            if a.kind == alert_kind::RELEVITATE {
                seqs.push(a.seq);
            }
        }
        seqs
    }
}

#[test]
fn the_c_daq_loop_feeds_the_monitor_every_sample_at_10_khz() {
    let rig = LiveRig::new("tdtest-c-daq");
    let daq = compile("daq", rig.dir.path());
    let _mon = rig.monitor("alert_per_s = 500\ndanger_per_s = 1000");
    let out = rig.run(&daq, &[&rig.prefix, SHIPPED_LOG], "daq");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "daq failed: {}{text}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        text.contains("sent 30001 samples at 10000 Hz (2 planes)"),
        "{text}"
    );
    let st = rig.wait_status(|s| s.received == 30_001, Duration::from_secs(5));
    assert_eq!((st.last_seq, st.missing), (30_000, 0), "{st:#?}");
    assert_eq!(st.timebase_errors, 0, "the log's times at 10 kHz");
    assert!(
        (st.last_t_s - 3.0).abs() < 1e-9,
        "the log's last time: {}",
        st.last_t_s
    );
    // The positions arrived in metres: the figures are those of the log
    // (the shipped drop's sliding Vval reaches about 150 /s on bb_right).
    let vmax = st.bearing[1].vval_max_per_s;
    assert!(vmax > 50.0 && vmax < 500.0, "{vmax}");
}

/// The shipped drop log published by the C controller trips the monitor on
/// the same sample as `touchdown replay` of the same log, and the
/// controller, waiting on relevitate between its cycles, is woken and reads
/// the alert of that sample.
#[test]
fn the_c_controller_trips_on_the_sample_replay_trips_on_and_hears_relevitate() {
    let setpoints = "alert_per_s = 20\ndanger_per_s = 40";
    let by_replay = {
        let rig = LiveRig::new("tdtest-c-ctl-replay");
        let _mon = rig.monitor(setpoints);
        let alerts = rig.alert_reader();
        rig.replay_unpaced(SHIPPED_LOG, R);
        rig.wait_status(|s| s.received == 30_001, Duration::from_secs(5));
        alerts.trip_seqs()
    };
    assert_eq!(by_replay.len(), 1, "replay: one trip, {by_replay:?}");

    let rig = LiveRig::new("tdtest-c-ctl");
    let controller = compile("controller", rig.dir.path());
    let _mon = rig.monitor(setpoints);
    let alerts = rig.alert_reader();
    let out = rig.run(&controller, &[&rig.prefix, SHIPPED_LOG], "controller");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "controller exit {:?}: {}{text}",
        out.status.code(),
        String::from_utf8_lossy(&out.stderr)
    );
    let st = rig.wait_status(|s| s.received == 30_001, Duration::from_secs(5));
    assert_eq!(st.missing, 0, "{st:#?}");
    let by_monitor = alerts.trip_seqs();
    assert_eq!(
        by_monitor, by_replay,
        "the monitor fed by C trips where replay's did"
    );
    let line = text
        .lines()
        .find(|l| l.starts_with("controller: relevitate "))
        .unwrap_or_else(|| panic!("no relevitate line: {text}"));
    assert!(
        line.contains(&format!("seq={} ", by_replay[0])) && line.contains("figure=vval"),
        "{line} (the trip was at seq {})",
        by_replay[0]
    );
    assert_eq!(
        text.matches("controller: relevitate ").count(),
        1,
        "one relevitate: {text}"
    );
}
