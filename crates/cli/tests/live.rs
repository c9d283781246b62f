//! The live path with real processes and real iceoryx2 services: a
//! `touchdown monitor` daemon, `touchdown replay` (or, for samples a log
//! cannot carry, this test process as the DAQ), and this test process as
//! the AMB controller: it listens on `relevitate` and reads `alerts` and
//! `status`, exactly as a controller or dashboard would.
//!
//! Every test uses its own service prefix, so they run in parallel; every
//! process is killed when its guard drops.

mod common;

use common::{LiveRig, Proc, BIN, SHIPPED_LOG};
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};
use touchdown_droplog::SampleObserver;
use touchdown_feed::{alert_kind, event_id, figure, level, status_flags as sf, Alert, Ipc, Sample};
use touchdown_severity::LiveSeverity;

const FS: f64 = 10_000.0;
const R: f64 = 250e-6;

impl LiveRig {
    /// A monitor config: 2 bearings of clearance R, window 1000.
    fn config(&self, setpoints: &str, alarm: &str, channel: &str) -> PathBuf {
        let text = format!(
            "fs_hz = {FS}\nwindow_samples = 1000\nstatus_rate_hz = 50\n\
             [services]\nprefix = \"{}\"\n\
             [[bearing]]\nname = \"de\"\nplane = 0\nclearance_m = {R}\n\
             [[bearing]]\nname = \"nde\"\nplane = 1\nclearance_m = {R}\n\
             [setpoints.vval]\n{setpoints}\n[alarm]\n{alarm}\n[channel]\n{channel}\n\
             [capture]\ndir = \"{}\"\npre_trigger_s = 0.05\npost_trigger_s = 0.05\n\
             [runtime]\nunconfined = \"warn\"\n[commands]\nsocket = {:?}\n",
            self.prefix,
            self.path("captures").display(),
            self.path("monitor.sock")
        );
        let p = self.path("monitor.toml");
        std::fs::write(&p, text).expect("write config");
        p
    }

    fn monitor(&self, config: &Path) -> Proc {
        self.start_monitor(config, Some("info"))
    }

    fn replay(&self, log: &Path, extra: &[&str]) -> Proc {
        let child = Command::new(BIN)
            .args(["replay", "--log"])
            .arg(log)
            .args(["--clearance", &R.to_string(), "--prefix", &self.prefix])
            .args(extra)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start replay");
        Proc::new("replay", child)
    }

    fn run(&self, args: &[&str]) -> Output {
        Command::new(BIN)
            .args(args)
            .args(["--prefix", &self.prefix])
            .output()
            .expect("run touchdown")
    }

    /// `touchdown monitor <cmd>` to this rig's monitor (its socket from the
    /// config `LiveRig::config` wrote).
    fn command(&self, cmd: &str) -> Output {
        let out = Command::new(BIN)
            .args(["monitor", cmd, "--config"])
            .arg(self.path("monitor.toml"))
            .output()
            .expect("run touchdown");
        if out.status.success() {
            let text = String::from_utf8_lossy(&out.stdout);
            assert!(text.starts_with(&format!("accepted {cmd} pid ")), "{text}");
        }
        out
    }

    /// This process as the AMB controller.
    fn controller(&self) -> Controller {
        let alerts = touchdown_feed::open_alerts(&self.node, &self.names.alerts).expect("alerts");
        let relev = touchdown_feed::open_relevitate(&self.node, &self.names.relevitate)
            .expect("relevitate");
        let sub = alerts
            .subscriber_builder()
            .create()
            .expect("alert subscriber");
        let _ = sub.has_samples();
        let listener = relev
            .listener_builder()
            .create()
            .expect("relevitate listener");
        Controller {
            sub,
            listener,
            alerts: vec![],
            relevitates: 0,
            _a: alerts,
            _r: relev,
        }
    }
}

struct Controller {
    sub: iceoryx2::port::subscriber::Subscriber<Ipc, Alert, ()>,
    listener: iceoryx2::port::listener::Listener<Ipc>,
    alerts: Vec<Alert>,
    relevitates: u64,
    _a: touchdown_feed::PubSub<Alert>,
    _r: touchdown_feed::Event,
}

impl Controller {
    fn poll(&mut self) {
        let mut n = 0;
        let _ = self.listener.try_wait(|e| {
            if e.id.as_value() == event_id::RELEVITATE {
                n += 1;
            }
        });
        self.relevitates += n;
        while let Some(a) = self.sub.receive().expect("receive alert") {
            self.alerts.push(*a);
        }
    }

    /// Polls until `done` or the timeout.
    fn until(&mut self, timeout: Duration, done: impl Fn(&Controller) -> bool) -> bool {
        let start = Instant::now();
        loop {
            self.poll();
            if done(self) {
                return true;
            }
            if start.elapsed() > timeout {
                return false;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    fn of(&self, kind: u32) -> Vec<Alert> {
        self.alerts
            .iter()
            .filter(|a| a.kind == kind)
            .copied()
            .collect()
    }
}

/// Runs a replay to its end while the controller listens.
fn replay_to_end(rig: &LiveRig, ctl: &mut Controller, log: &Path, extra: &[&str]) -> Output {
    let mut p = rig.replay(log, extra);
    while p.alive() {
        ctl.poll();
        std::thread::sleep(Duration::from_millis(2));
    }
    let out = p.wait(Duration::from_secs(1));
    assert!(
        out.status.success(),
        "replay failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Let the monitor drain and the alerts arrive.
    ctl.until(Duration::from_millis(300), |_| false);
    out
}

/// The offline sliding Vval of a log: per row `(seq, dval per bearing)`,
/// through the same column mapping as analyze.
struct Offline {
    engines: Vec<LiveSeverity>,
    xy: Vec<[f64; 2]>,
    rows: Vec<(u64, Vec<touchdown_severity::FixedRadii>)>,
}

impl SampleObserver for Offline {
    fn sample(&mut self, _t: f64, b: usize, x: f64, y: f64, _d: Option<f64>) {
        self.xy[b] = [x, y];
    }
    fn row(&mut self, seq: u64, _t: f64, _speed: Option<f64>, _amb: Option<bool>) {
        let d = self
            .engines
            .iter_mut()
            .zip(&self.xy)
            .map(|(e, &[x, y])| e.push(seq, x, y).expect("offline push").dval)
            .collect();
        self.rows.push((seq, d));
    }
}

fn offline(log: &Path) -> Offline {
    let mut clearances = touchdown_droplog::Clearances::default();
    clearances.add_arg(&R.to_string()).unwrap();
    let opts = touchdown_droplog::AnalyzeOptions {
        clearances,
        threads: 1,
        ..Default::default()
    };
    let mut o = Offline {
        engines: (0..2)
            .map(|_| LiveSeverity::new(R, 1000, FS).unwrap())
            .collect(),
        xy: vec![[0.0; 2]; 2],
        rows: vec![],
    };
    touchdown_droplog::analyze(log, &opts, &mut o).expect("offline analysis");
    o
}

impl Offline {
    /// First seq at which bearing `b`'s sliding Vval reaches `sp`.
    fn first_at(&self, b: usize, sp: f64) -> Option<u64> {
        let thr = self.engines[b].vval_threshold(sp);
        self.rows.iter().find(|(_, d)| d[b] >= thr).map(|(s, _)| *s)
    }
}

/// Circular motion at a prescribed Vval (1/s) per sample: bearing profiles.
fn write_log(path: &Path, n: u64, vval: impl Fn(u64) -> [f64; 2]) {
    let mut w = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    writeln!(w, "t,speed_rpm,de_x,de_y,nde_x,nde_y").unwrap();
    let step = 0.2f64;
    let mut phase = [0.0f64; 2];
    for i in 0..n {
        let v = vval(i);
        write!(w, "{},5000", i as f64 / FS).unwrap();
        for b in 0..2 {
            // chord per sample = v * R / fs on a circle of radius a:
            // 2 a sin(step/2) = chord.
            let a = v[b] * R / FS / (2.0 * (step / 2.0).sin());
            phase[b] += step;
            write!(w, ",{:e},{:e}", a * phase[b].cos(), a * phase[b].sin()).unwrap();
        }
        writeln!(w).unwrap();
    }
}

fn trip_seq(ctl: &Controller) -> Vec<u64> {
    ctl.of(alert_kind::RELEVITATE)
        .iter()
        .map(|a| a.seq)
        .collect()
}

#[test]
fn recorded_drop_relevitates_on_exactly_the_offline_crossing_sample() {
    let rig = LiveRig::new("tdtest-exact");
    let log = Path::new(SHIPPED_LOG);
    let off = offline(log);
    let sp = 40.0;
    let want = [off.first_at(0, sp), off.first_at(1, sp)]
        .into_iter()
        .flatten()
        .min()
        .expect("the recorded drop crosses");
    let cfg = rig.config(&format!("alert_per_s = 20\ndanger_per_s = {sp}"), "", "");
    let mon = rig.monitor(&cfg);
    let mut ctl = rig.controller();
    replay_to_end(&rig, &mut ctl, log, &["--unpaced"]);
    assert_eq!(trip_seq(&ctl), vec![want]);
    assert_eq!(ctl.relevitates, 1, "one relevitate wake-up");
    let trip = ctl.of(alert_kind::RELEVITATE)[0];
    assert_eq!((trip.figure, trip.level), (figure::VVAL, level::DANGER));
    assert!(trip.value >= sp && trip.setpoint == sp);
    assert_eq!(trip.window, 1000);
    // First-out: the alert level came first, on the bearing that got there.
    let first = ctl
        .alerts
        .iter()
        .find(|a| a.first_out == 1)
        .expect("a first-out");
    assert_eq!(first.level, level::ALERT);
    assert_eq!(trip.first_out_bearing, first.bearing);
    let st = rig.wait_status(|s| s.received == 30_001, Duration::from_secs(5));
    assert_eq!(st.missing, 0, "unpaced replay is lossless");
    assert_eq!(st.timebase_errors, 0, "the log's times agree with fs");
    assert_ne!(st.flags & sf::TRIPPED, 0);
    drop(mon);
    let _ = rig.dir.path();
}

#[test]
fn below_the_setpoints_nothing_is_raised() {
    let rig = LiveRig::new("tdtest-below");
    let cfg = rig.config("alert_per_s = 500\ndanger_per_s = 1000", "", "");
    let _mon = rig.monitor(&cfg);
    let mut ctl = rig.controller();
    replay_to_end(&rig, &mut ctl, Path::new(SHIPPED_LOG), &["--unpaced"]);
    assert!(ctl.of(alert_kind::RAISED).is_empty(), "{:?}", ctl.alerts);
    assert!(ctl.of(alert_kind::RELEVITATE).is_empty());
    assert_eq!(ctl.relevitates, 0);
    let st = rig.wait_status(|s| s.received == 30_001, Duration::from_secs(5));
    assert_eq!(st.flags & sf::TRIPPED, 0);
    assert_eq!(st.alerts + st.dangers + st.trips, 0);
}

#[test]
fn a_delay_of_d_samples_delays_the_trip_by_exactly_d() {
    let rig = LiveRig::new("tdtest-delay");
    let log = Path::new(SHIPPED_LOG);
    let off = offline(log);
    let base = [off.first_at(0, 40.0), off.first_at(1, 40.0)]
        .into_iter()
        .flatten()
        .min()
        .unwrap();
    let d = 37;
    let cfg = rig.config(&format!("danger_per_s = 40\ndelay_samples = {d}"), "", "");
    let _mon = rig.monitor(&cfg);
    let mut ctl = rig.controller();
    replay_to_end(&rig, &mut ctl, log, &["--unpaced"]);
    assert_eq!(trip_seq(&ctl), vec![base + d]);
}

#[test]
fn latching_holds_until_reset() {
    let rig = LiveRig::new("tdtest-latch");
    let log = rig.path("burst.csv");
    // de: 10 /s, a burst of 80 /s, then 10 /s again; nde quiet.
    write_log(&log, 8000, |i| {
        [
            if (3000..5000).contains(&i) {
                80.0
            } else {
                10.0
            },
            5.0,
        ]
    });
    let cfg = rig.config("danger_per_s = 40", "latching = true", "");
    let _mon = rig.monitor(&cfg);
    let mut ctl = rig.controller();
    replay_to_end(&rig, &mut ctl, &log, &["--unpaced"]);
    assert_eq!(ctl.of(alert_kind::RELEVITATE).len(), 1);
    let st = rig.wait_status(|s| s.received == 8000, Duration::from_secs(5));
    assert_ne!(
        st.flags & sf::TRIPPED,
        0,
        "latched after the burst has passed"
    );
    assert_ne!(
        st.bearing[0].flags & touchdown_feed::bearing_flags::VVAL_DANGER,
        0
    );
    assert!(st.bearing[0].vval_per_s < 20.0);
    let out = rig.command("reset");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let st = rig.wait_status(|s| s.resets == 1, Duration::from_secs(5));
    assert_eq!(st.flags & sf::TRIPPED, 0, "reset clears the latch");
    assert_eq!(st.first_out_bearing, u32::MAX);
    assert!(ctl.until(Duration::from_secs(2), |c| !c
        .of(alert_kind::RESET)
        .is_empty()));
    // Status from the command line agrees.
    let out = rig.run(&["monitor", "status", "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(v["tripped"], false);
    assert_eq!(v["resets"], 1);
    // The keys analyze and simulate use: the sliding maximum since arming.
    assert_eq!(
        v["bearings"][0]["vval_sliding_max"].as_f64(),
        Some(st.bearing[0].vval_max_per_s),
        "{v}"
    );
    assert!(v["bearings"][0].get("vval_max").is_none(), "{v}");
}

#[test]
fn hysteresis_clears_where_it_should() {
    let rig = LiveRig::new("tdtest-hyst");
    let log = rig.path("ramp.csv");
    // de ramps 10 -> 70 /s and back down; nde quiet.
    let n = 12_000u64;
    write_log(&log, n, |i| {
        let up = if i < n / 2 { i } else { n - i } as f64 / (n / 2) as f64;
        [10.0 + 60.0 * up, 5.0]
    });
    let off = offline(&log);
    let (sp, h) = (40.0, 6.0);
    let set = off.engines[0].vval_threshold(sp);
    let clear = off.engines[0].vval_threshold(sp - h);
    let up = off.rows.iter().find(|(_, d)| d[0] >= set).unwrap().0;
    let down = off
        .rows
        .iter()
        .find(|(s, d)| *s > up && d[0] < clear)
        .unwrap()
        .0;
    let cfg = rig.config(
        &format!("danger_per_s = {sp}\nhysteresis_per_s = {h}"),
        "latching = false",
        "",
    );
    let _mon = rig.monitor(&cfg);
    let mut ctl = rig.controller();
    replay_to_end(&rig, &mut ctl, &log, &["--unpaced"]);
    assert_eq!(trip_seq(&ctl), vec![up]);
    let cleared: Vec<u64> = ctl
        .of(alert_kind::CLEARED)
        .iter()
        .filter(|a| a.bearing == 0 && a.level == level::DANGER)
        .map(|a| a.seq)
        .collect();
    assert_eq!(cleared, vec![down]);
    // Not at the setpoint itself: inside the hysteresis band it holds.
    let below_sp = off
        .rows
        .iter()
        .find(|(s, d)| *s > up && d[0] < set)
        .unwrap()
        .0;
    assert!(below_sp < down);
    let st = rig.wait_status(|s| s.received == n, Duration::from_secs(5));
    assert_eq!(st.flags & sf::TRIPPED, 0, "non-latching trip cleared");
}

#[test]
fn two_of_two_voting_needs_both_bearings() {
    let rig = LiveRig::new("tdtest-vote");
    let one = rig.path("one.csv");
    let both = rig.path("both.csv");
    write_log(&one, 6000, |i| [if i > 2000 { 80.0 } else { 10.0 }, 10.0]);
    write_log(&both, 6000, |i| {
        [
            if i > 2000 { 80.0 } else { 10.0 },
            if i > 3500 { 80.0 } else { 10.0 },
        ]
    });
    let cfg = rig.config("danger_per_s = 40", "votes = 2\nlatching = false", "");
    let _mon = rig.monitor(&cfg);
    let mut ctl = rig.controller();
    replay_to_end(&rig, &mut ctl, &one, &["--unpaced"]);
    assert!(
        ctl.of(alert_kind::RELEVITATE).is_empty(),
        "one bearing is not enough"
    );
    assert!(ctl
        .of(alert_kind::RAISED)
        .iter()
        .any(|a| a.bearing == 0 && a.level == level::DANGER));
    let off = offline(&both);
    let want = off
        .first_at(0, 40.0)
        .unwrap()
        .max(off.first_at(1, 40.0).unwrap());
    replay_to_end(&rig, &mut ctl, &both, &["--unpaced"]);
    assert_eq!(
        trip_seq(&ctl),
        vec![want],
        "the second bearing completes the vote"
    );
    assert_eq!(ctl.relevitates, 1);
}

#[test]
fn replay_killed_mid_stream_feed_lost_then_resumes() {
    let rig = LiveRig::new("tdtest-kill-replay");
    let watchdog_ms = 50.0;
    let cfg = rig.config(
        "danger_per_s = 1000",
        "",
        &format!("watchdog_ms = {watchdog_ms}"),
    );
    let mut mon = rig.monitor(&cfg);
    let mut ctl = rig.controller();
    let replay = rig.replay(Path::new(SHIPPED_LOG), &["--loop", "--rate", "4"]);
    // Past the end of the first pass: looping continues the sequence (no
    // restart of the feed) and the time base. (A paced replay never waits
    // for a slow subscriber: a debug-build monitor on a loaded machine may
    // miss samples at 40 kHz, seen as gaps, which is fine here.)
    let st = rig.wait_status(|s| s.received > 32_000, Duration::from_secs(15));
    assert_eq!(st.timebase_errors, 0);
    ctl.poll();
    assert!(
        ctl.of(alert_kind::FEED_RESTORED).is_empty(),
        "{:?}",
        ctl.alerts
    );
    replay.signal(libc::SIGKILL);
    let killed = Instant::now();
    let _ = replay.wait(Duration::from_secs(2));
    assert!(
        ctl.until(Duration::from_secs(2), |c| !c
            .of(alert_kind::FEED_LOST)
            .is_empty()),
        "feed lost reported"
    );
    let lost = ctl.of(alert_kind::FEED_LOST)[0];
    // Silent time when it was declared: the watchdog plus at most one tick
    // (12.5 ms here), plus scheduling slack on a loaded test machine (the
    // figure is reported, not a timing test).
    assert!(lost.value * 1e3 >= watchdog_ms, "{}", lost.value);
    assert!(lost.value * 1e3 <= watchdog_ms + 1000.0, "{}", lost.value);
    assert_eq!(lost.setpoint * 1e3, watchdog_ms);
    assert!(killed.elapsed() < Duration::from_secs(1));
    assert!(mon.alive(), "the monitor keeps running");
    let st = rig.wait_status(|s| s.flags & sf::FEED_OK == 0, Duration::from_secs(2));
    assert_eq!(
        st.bearing[0].flags & touchdown_feed::bearing_flags::CHANNEL_OK,
        0
    );
    let before = st.received;
    // A new publisher: the feed resumes.
    let out = {
        let p = rig.replay(
            Path::new(SHIPPED_LOG),
            &["--max-samples", "3000", "--rate", "4"],
        );
        p.wait(Duration::from_secs(20))
    };
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(ctl.until(Duration::from_secs(2), |c| !c
        .of(alert_kind::FEED_RESTORED)
        .is_empty()));
    let st = rig.wait_status(|s| s.received >= before + 3000, Duration::from_secs(5));
    // (A paced replay on a loaded test machine may stall past the watchdog
    // once more; that is a real feed loss, not a fault of the monitor.)
    assert!(st.feed_losses >= 1);
    assert!(mon.alive());
}

#[test]
fn monitor_killed_with_sigkill_restarts_cleanly_and_sees_the_feed() {
    let rig = LiveRig::new("tdtest-kill-monitor");
    let cfg = rig.config("danger_per_s = 40", "", "");
    let mon = rig.monitor(&cfg);
    // A feed that keeps running through the monitor's death.
    let replay = rig.replay(Path::new(SHIPPED_LOG), &["--loop", "--rate", "2"]);
    let pid = mon.pid() as u32;
    rig.wait_status(
        |s| s.pid == pid && s.received > 1000,
        Duration::from_secs(10),
    );
    mon.signal(libc::SIGKILL);
    let _ = mon.wait(Duration::from_secs(2));
    // Restart on the same services: the dead node's leftovers are removed,
    // and the running publisher connects to the new subscriber.
    let mon = rig.monitor(&cfg);
    let pid = mon.pid() as u32;
    let st = rig.wait_status(
        |s| s.pid == pid && s.received > 2000,
        Duration::from_secs(10),
    );
    assert_ne!(st.flags & sf::FEED_OK, 0);
    drop(replay);
    // And it still relevitates on a fresh replay (reset first: the looping
    // feed may have reached its drop and latched a trip already).
    let mut ctl = rig.controller();
    rig.wait_status(
        |s| s.pid == pid && s.flags & sf::FEED_OK == 0,
        Duration::from_secs(5),
    );
    let out = rig.command("reset");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let before = rig
        .wait_status(
            |s| s.pid == pid && s.resets == 1 && s.flags & sf::TRIPPED == 0,
            Duration::from_secs(5),
        )
        .trips;
    replay_to_end(&rig, &mut ctl, Path::new(SHIPPED_LOG), &["--unpaced"]);
    let st = rig.wait_status(|s| s.pid == pid && s.trips > before, Duration::from_secs(5));
    assert!(st.trips > before);
    assert!(ctl.relevitates >= 1);
    // And it stops cleanly on SIGTERM.
    mon.signal(libc::SIGTERM);
    let out = mon.wait(Duration::from_secs(5));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains("monitor stopped"));
}

/// This process as the DAQ: a lossless publisher, connected to the monitor.
fn daq_publisher(rig: &LiveRig) -> touchdown_feed::SamplePublisher {
    let publisher = touchdown_feed::SamplePublisher::new(
        &rig.node,
        &rig.names,
        touchdown_feed::Backpressure::Block,
    )
    .expect("publisher");
    let start = Instant::now();
    while publisher.subscribers() == 0 && start.elapsed() < Duration::from_secs(5) {
        std::thread::sleep(Duration::from_millis(5));
    }
    publisher.update_connections().unwrap();
    std::thread::sleep(Duration::from_millis(100));
    publisher
}

/// This process as the DAQ: samples no log can carry (NaN).
fn publish_faulty(rig: &LiveRig, kind: &str) {
    let publisher = daq_publisher(rig);
    for i in 0..4000u64 {
        let mut s = Sample::new(i, i as f64 / FS, 5000.0, false, 2);
        let w = 0.2 * i as f64;
        let a = 10.0 * R / FS / (2.0 * 0.1f64.sin()); // 10 /s circle
        s.xy_m = [[a * w.cos(), a * w.sin()]; 4];
        if i >= 2000 {
            s.xy_m[0] = match kind {
                "nan" => [f64::NAN, 0.0],
                "range" => [4.0 * R, 0.0],
                _ => [0.1 * R, -0.1 * R],
            };
        }
        publisher.send(s).expect("send");
    }
}

#[test]
fn faulty_samples_make_the_channel_not_ok_without_relevitate_unless_fail_safe() {
    for (kind, bit) in [
        ("nan", touchdown_feed::bearing_flags::FAULT_NON_FINITE),
        ("range", touchdown_feed::bearing_flags::FAULT_RANGE),
        ("flat", touchdown_feed::bearing_flags::FAULT_FLATLINE),
    ] {
        for fail_safe in [false, true] {
            let rig = LiveRig::new(&format!("tdtest-fault-{kind}-{fail_safe}"));
            let cfg = rig.config(
                "danger_per_s = 40",
                if fail_safe {
                    "fault_action = \"relevitate\""
                } else {
                    ""
                },
                "flatline_samples = 200\nwatchdog_ms = 1000",
            );
            let _mon = rig.monitor(&cfg);
            let mut ctl = rig.controller();
            publish_faulty(&rig, kind);
            let st = rig.wait_status(|s| s.received == 4000, Duration::from_secs(5));
            ctl.until(Duration::from_millis(200), |_| false);
            let faults = ctl.of(alert_kind::CHANNEL_FAULT);
            assert!(!faults.is_empty(), "{kind}: reported");
            // Every sample refused from 2000 on: refusing at once (still
            // OK), not OK after the run of 20; a flat line after 200.
            let not_ok = faults
                .iter()
                .find(|a| a.fault & touchdown_feed::bearing_flags::FAULT_MASK != 0)
                .expect("not OK reported");
            assert_eq!((not_ok.bearing, not_ok.fault & bit), (0, bit), "{kind}");
            let want_at = if kind == "flat" { 2200 } else { 2019 };
            assert_eq!(not_ok.seq, want_at, "{kind}");
            if kind != "flat" {
                assert_eq!((faults[0].seq, faults[0].fault), (2000, bit << 8), "{kind}");
            }
            assert_eq!(
                st.bearing[0].flags & touchdown_feed::bearing_flags::CHANNEL_OK,
                0,
                "{kind}"
            );
            assert_ne!(
                st.bearing[1].flags & touchdown_feed::bearing_flags::CHANNEL_OK,
                0,
                "{kind}"
            );
            if fail_safe {
                assert_eq!(trip_seq(&ctl), vec![want_at], "{kind}: fail-safe trips");
                assert_eq!(ctl.relevitates, 1, "{kind}");
            } else {
                assert!(trip_seq(&ctl).is_empty(), "{kind}: no false relevitate");
                assert_eq!(ctl.relevitates, 0, "{kind}");
            }
        }
    }
}

#[test]
fn the_capture_is_a_drop_log_that_analyze_reads() {
    let rig = LiveRig::new("tdtest-capture");
    let cfg = rig.config("danger_per_s = 40", "", "");
    let mon = rig.monitor(&cfg);
    let mut ctl = rig.controller();
    replay_to_end(&rig, &mut ctl, Path::new(SHIPPED_LOG), &["--unpaced"]);
    let trip = ctl.of(alert_kind::RELEVITATE)[0];
    mon.signal(libc::SIGINT);
    let out = mon.wait(Duration::from_secs(5));
    assert!(out.status.success());
    let caps: Vec<_> = std::fs::read_dir(rig.path("captures"))
        .expect("capture dir")
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(caps.len(), 1, "{caps:?}");
    let name = caps[0].file_name().unwrap().to_string_lossy().to_string();
    assert!(name.contains(&format!("seq{}", trip.seq)), "{name}");
    let out = Command::new(BIN)
        .arg("analyze")
        .arg(&caps[0])
        .args(["--clearance", &R.to_string(), "--window", "100", "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    // 0.05 s before the trigger and 0.05 s after it at 10 kHz; a danger
    // raise during the capture (the other bearing) extends it.
    let last = ctl
        .of(alert_kind::RAISED)
        .iter()
        .filter(|a| a.level == level::DANGER && (trip.seq..trip.seq + 500).contains(&a.seq))
        .map(|a| a.seq)
        .max()
        .unwrap();
    assert_eq!(v["event"]["samples"], 1000 + last - trip.seq, "{v}");
    let start = v["event"]["start_s"].as_f64().unwrap();
    assert!((start - (trip.t_s - 0.05)).abs() < 1e-9, "{start}");
}

#[test]
fn an_old_peer_is_refused_with_a_clear_message() {
    use iceoryx2::prelude::*;
    #[derive(Debug, Clone, Copy, ZeroCopySend)]
    #[repr(C)]
    #[type_name("touchdown::Sample/v0")]
    struct OldSample {
        seq: u64,
        x: f64,
    }
    let rig = LiveRig::new("tdtest-oldpeer");
    let _old = rig
        .node
        .service_builder(&rig.names.samples.as_str().try_into().unwrap())
        .publish_subscribe::<OldSample>()
        .open_or_create()
        .unwrap();
    let cfg = rig.config("danger_per_s = 40", "", "");
    let out = Command::new(BIN)
        .args(["monitor", "--config"])
        .arg(&cfg)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("another message type or layout"), "{err}");
    assert!(err.contains("touchdown::Sample/v1"), "{err}");
}

#[test]
fn the_event_log_can_be_json_lines() {
    let rig = LiveRig::new("tdtest-jsonlog");
    let cfg = rig.config("danger_per_s = 40", "", "");
    let log = rig.path("events.jsonl");
    let mut text = std::fs::read_to_string(&cfg).unwrap();
    text += &format!("[log]\nformat = \"json\"\nfile = \"{}\"\n", log.display());
    std::fs::write(&cfg, text).unwrap();
    let mon = rig.monitor(&cfg);
    let mut ctl = rig.controller();
    replay_to_end(&rig, &mut ctl, Path::new(SHIPPED_LOG), &["--unpaced"]);
    let trip = ctl.of(alert_kind::RELEVITATE)[0];
    mon.signal(libc::SIGTERM);
    assert!(mon.wait(Duration::from_secs(5)).status.success());
    let lines: Vec<serde_json::Value> = std::fs::read_to_string(&log)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).expect("a JSON line"))
        .collect();
    let relev = lines
        .iter()
        .find(|v| v["fields"]["message"] == "RELEVITATE")
        .expect("a RELEVITATE event");
    assert_eq!(relev["fields"]["seq"], trip.seq);
    assert_eq!(relev["fields"]["bearing"], "de");
    assert!(lines
        .iter()
        .any(|v| v["fields"]["message"] == "monitor stopped"));
}

#[test]
fn the_monitor_survives_an_interrupted_wait_and_stops_on_sigterm() {
    let rig = LiveRig::new("tdtest-sigstop");
    let cfg = rig.config("danger_per_s = 40", "", "watchdog_ms = 1000");
    let mut mon = rig.monitor(&cfg);
    // SIGSTOP/SIGCONT interrupts the blocking wait (EINTR): not a stop request.
    mon.signal(libc::SIGSTOP);
    std::thread::sleep(Duration::from_millis(50));
    mon.signal(libc::SIGCONT);
    std::thread::sleep(Duration::from_millis(200));
    assert!(mon.alive(), "an interrupted wait must not end the monitor");
    let mut ctl = rig.controller();
    replay_to_end(&rig, &mut ctl, Path::new(SHIPPED_LOG), &["--unpaced"]);
    assert_eq!(ctl.of(alert_kind::RELEVITATE).len(), 1);
    let t = Instant::now();
    mon.signal(libc::SIGTERM);
    let out = mon.wait(Duration::from_secs(5));
    assert!(out.status.success());
    assert!(
        t.elapsed() < Duration::from_secs(1),
        "stops within a tick or so"
    );
}

#[test]
fn arming_and_inhibit_by_command() {
    let rig = LiveRig::new("tdtest-cmd");
    let cfg = rig.config("danger_per_s = 40", "arming = \"command\"", "");
    let _mon = rig.monitor(&cfg);
    let mut ctl = rig.controller();
    replay_to_end(&rig, &mut ctl, Path::new(SHIPPED_LOG), &["--unpaced"]);
    assert!(trip_seq(&ctl).is_empty(), "not armed: no trip");
    let st = rig.wait_status(|s| s.received == 30_001, Duration::from_secs(5));
    assert_eq!(st.flags & sf::ARMED, 0);
    // Armed and inhibited: the trip is recorded and reported, no relevitate.
    for cmd in ["arm", "inhibit"] {
        let out = rig.command(cmd);
        assert!(
            out.status.success(),
            "{cmd}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let st = rig.wait_status(
        |s| s.flags & sf::ARMED != 0 && s.flags & sf::INHIBITED != 0,
        Duration::from_secs(5),
    );
    assert_eq!(st.flags & sf::TRIPPED, 0);
    replay_to_end(&rig, &mut ctl, Path::new(SHIPPED_LOG), &["--unpaced"]);
    assert_eq!(ctl.relevitates, 0, "inhibited");
    assert_eq!(ctl.of(alert_kind::TRIP_INHIBITED).len(), 1);
    assert!(!ctl.of(alert_kind::INHIBITED).is_empty());
    // Lifting the inhibit with the trip latched relevitates then.
    let out = rig.command("uninhibit");
    assert!(out.status.success());
    assert!(ctl.until(Duration::from_secs(3), |c| c.relevitates == 1));
    assert_eq!(ctl.of(alert_kind::RELEVITATE).len(), 1);
}

#[test]
fn armed_on_amb_off_the_window_starts_at_the_drop() {
    let rig = LiveRig::new("tdtest-ambofff");
    let log = Path::new(SHIPPED_LOG);
    // Offline: the event starts at the drop (t = 1.0 s, seq 10000).
    let off = offline(log);
    let mut live = [
        LiveSeverity::new(R, 1000, FS).unwrap(),
        LiveSeverity::new(R, 1000, FS).unwrap(),
    ];
    let thr = live[0].vval_threshold(40.0);
    let samples = {
        // Re-read the positions through the same mapping.
        struct Xy(Vec<(u64, [[f64; 2]; 2])>, [[f64; 2]; 2]);
        impl SampleObserver for Xy {
            fn sample(&mut self, _t: f64, b: usize, x: f64, y: f64, _d: Option<f64>) {
                self.1[b] = [x, y];
            }
            fn row(&mut self, seq: u64, _t: f64, _s: Option<f64>, _amb: Option<bool>) {
                self.0.push((seq, self.1));
            }
        }
        let mut o = Xy(vec![], [[0.0; 2]; 2]);
        let mut clearances = touchdown_droplog::Clearances::default();
        clearances.add_arg(&R.to_string()).unwrap();
        let opts = touchdown_droplog::AnalyzeOptions {
            clearances,
            threads: 1,
            ..Default::default()
        };
        touchdown_droplog::analyze(log, &opts, &mut o).unwrap();
        o.0
    };
    let want = samples
        .iter()
        .filter(|(seq, _)| *seq >= 10_000)
        .find(|(seq, xy)| {
            let d0 = live[0].push(*seq, xy[0][0], xy[0][1]).unwrap().dval;
            let d1 = live[1].push(*seq, xy[1][0], xy[1][1]).unwrap().dval;
            d0 >= thr || d1 >= thr
        })
        .map(|(s, _)| *s)
        .expect("crosses after the drop");
    let cfg = rig.config("danger_per_s = 40", "arming = \"amb-off\"", "");
    let _mon = rig.monitor(&cfg);
    let mut ctl = rig.controller();
    replay_to_end(&rig, &mut ctl, log, &["--unpaced", "--amb-off-at", "1.0"]);
    assert_eq!(trip_seq(&ctl), vec![want]);
    let armed = ctl.of(alert_kind::ARMED);
    assert_eq!(armed.len(), 1);
    assert_eq!(armed[0].seq, 10_000, "armed on the first AMB-off sample");
    assert!(
        want > off.first_at(0, 40.0).unwrap(),
        "later than always-armed"
    );
}

/// The shipped drop log's rows: (t, speed, [[x, y]; 2] in m, amb_on).
fn recorded_rows() -> Vec<(f64, f64, [[f64; 2]; 2], bool)> {
    let text = std::fs::read_to_string(SHIPPED_LOG).expect("shipped log");
    text.lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|c| c.parse().expect("number")).collect();
            let um = 1e-6;
            (
                v[0],
                v[1],
                [[v[2] * um, v[3] * um], [v[4] * um, v[5] * um]],
                v[6] != 0.0,
            )
        })
        .collect()
}

/// This process as the DAQ: the shipped drop, every row of it, sample `seq`
/// at time `t(seq)`, with positions changed by `alter(seq, xy)`; lossless.
fn publish_recorded(
    rig: &LiveRig,
    t: impl Fn(u64) -> f64,
    alter: impl Fn(u64, [[f64; 2]; 2]) -> [[f64; 2]; 2],
) -> u64 {
    let rows = recorded_rows().len() as u64;
    publish_rows(rig, rows, |k| k, t, alter)
}

/// This process as the DAQ: the first `n` rows of the shipped drop, row `k`
/// sent as sequence number `seq(k)` at time `t(k)`, its positions changed
/// by `alter(k, xy)`; lossless. Returns `n`.
fn publish_rows(
    rig: &LiveRig,
    n: u64,
    seq: impl Fn(u64) -> u64,
    t: impl Fn(u64) -> f64,
    alter: impl Fn(u64, [[f64; 2]; 2]) -> [[f64; 2]; 2],
) -> u64 {
    let publisher = daq_publisher(rig);
    let rows = recorded_rows();
    for (k, (_, speed, xy, amb)) in (0..n).zip(rows.iter()) {
        let mut s = Sample::new(seq(k), t(k), *speed, *amb, 2);
        let xy = alter(k, *xy);
        s.xy_m[0] = xy[0];
        s.xy_m[1] = xy[1];
        // A burst of 64, then a wake-up: fast and well inside the buffer.
        publisher.send_quiet(s).expect("send");
        if k % 64 == 63 {
            publisher.wake().expect("wake");
        }
    }
    publisher.wake().expect("wake");
    n
}

/// The shipped configuration's setpoints (configs/monitor.toml).
const SHIPPED_SETPOINTS: &str = "alert_per_s = 80\ndanger_per_s = 120\nhysteresis_per_s = 2";

#[test]
fn glitching_probes_do_not_blind_the_trip() {
    let off = offline(Path::new(SHIPPED_LOG));
    let clean = [off.first_at(0, 120.0), off.first_at(1, 120.0)]
        .into_iter()
        .flatten()
        .min()
        .expect("the shipped drop crosses 120 /s");
    let drop_at = (1.0 * FS) as u64;
    for every in [8u64, 4] {
        let rig = LiveRig::new(&format!("tdtest-glitch-{every}"));
        let cfg = rig.config(SHIPPED_SETPOINTS, "", "");
        let _mon = rig.monitor(&cfg);
        let mut ctl = rig.controller();
        // From the drop on, one sample in `every` is 4 clearances out on
        // both bearings (eddy-current probes at impact).
        let n = publish_recorded(
            &rig,
            |seq| seq as f64 / FS,
            |seq, xy| {
                if seq >= drop_at && seq % every == 0 {
                    [[4.0 * R, 0.0], [0.0, -4.0 * R]]
                } else {
                    xy
                }
            },
        );
        let st = rig.wait_status(|s| s.received == n, Duration::from_secs(10));
        ctl.until(Duration::from_millis(300), |_| false);
        let trips = trip_seq(&ctl);
        assert_eq!(trips.len(), 1, "1 in {every}: {trips:?}");
        assert!(
            trips[0].abs_diff(clean) <= 50,
            "1 in {every}: trip at {} vs clean {clean}",
            trips[0]
        );
        assert_eq!(ctl.relevitates, 1);
        for b in 0..2u32 {
            // (The feed lost at the end of the log is another matter.)
            let faults: Vec<Alert> = ctl
                .of(alert_kind::CHANNEL_FAULT)
                .into_iter()
                .filter(|a| {
                    a.bearing == b && a.fault & touchdown_feed::bearing_flags::FAULT_FEED == 0
                })
                .collect();
            assert_eq!(faults.len(), 1, "1 in {every}, bearing {b}: one alert");
            assert_eq!(
                faults[0].fault,
                touchdown_feed::bearing_flags::GLITCH_RANGE,
                "refusing, still OK"
            );
            assert_eq!(faults[0].seq, drop_at);
            let flags = st.bearing[b as usize].flags;
            assert_ne!(flags & touchdown_feed::bearing_flags::CHANNEL_OK, 0);
        }
        assert!(st.faults > 0 && st.missing == 0);
    }
}

#[test]
fn a_feed_at_the_wrong_rate_is_not_ok_within_a_tenth_of_a_second() {
    for fail_safe in [false, true] {
        let rig = LiveRig::new(&format!("tdtest-rate-{fail_safe}"));
        let cfg = rig.config(
            SHIPPED_SETPOINTS,
            if fail_safe {
                "fault_action = \"relevitate\""
            } else {
                ""
            },
            "",
        );
        let _mon = rig.monitor(&cfg);
        let mut ctl = rig.controller();
        // A DAQ set to 20 kHz into the 10 kHz configuration.
        let n = publish_recorded(&rig, |seq| seq as f64 / (2.0 * FS), |_, xy| xy);
        let st = rig.wait_status(|s| s.received == n, Duration::from_secs(10));
        ctl.until(Duration::from_millis(300), |_| false);
        let tb = ctl.of(alert_kind::TIMEBASE);
        assert_eq!(tb.len(), 1, "reported once");
        // Within 0.1 s of the feed's samples (2000 at 20 kHz).
        assert!(tb[0].seq <= 2000, "{}", tb[0].seq);
        assert!(
            (tb[0].value - 2.0 * FS).abs() < 0.01 * FS,
            "{}",
            tb[0].value
        );
        assert_eq!(st.flags & sf::FEED_OK, 0, "feed not OK");
        assert!((st.measured_rate_hz - 2.0 * FS).abs() < 0.01 * FS);
        // Wrong figures on every bearing: relevitate at once, whatever
        // the fault action, naming the feed, the rate and fs_hz.
        let trips = ctl.of(alert_kind::RELEVITATE);
        assert_eq!(trips.len(), 1, "fail-safe {fail_safe}");
        assert_eq!(trips[0].seq, tb[0].seq);
        assert_eq!(trips[0].figure, figure::FEED);
        assert!((trips[0].value - 2.0 * FS).abs() < 0.01 * FS);
        assert_eq!(trips[0].setpoint, FS);
    }
}

#[test]
fn a_second_source_is_refused_naming_the_first() {
    let rig = LiveRig::new("tdtest-two-sources");
    let cfg = rig.config(SHIPPED_SETPOINTS, "", "");
    let _mon = rig.monitor(&cfg);
    let first = rig.replay(Path::new(SHIPPED_LOG), &["--loop"]);
    rig.wait_status(|s| s.received > 1000, Duration::from_secs(10));
    let second = rig.replay(Path::new(SHIPPED_LOG), &[]);
    let out = second.wait(Duration::from_secs(10));
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("already has its publisher")
            && err.contains(&format!("pid {}", first.pid()))
            && err.contains(&rig.names.samples),
        "{err}"
    );
    let st = rig.wait_status(|s| s.received > 5000, Duration::from_secs(10));
    assert_eq!(st.sequence_restarts, 0);
    assert_ne!(st.flags & sf::FEED_OK, 0);
}

#[test]
fn a_second_monitor_on_the_same_services_refuses_to_start() {
    let rig = LiveRig::new("tdtest-two-monitors");
    let cfg = rig.config(SHIPPED_SETPOINTS, "", "");
    let first = rig.monitor(&cfg);
    let out = Command::new(BIN)
        .args(["monitor", "--config"])
        .arg(&cfg)
        .output()
        .expect("second monitor");
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(&format!("another monitor (pid {})", first.pid()))
            && err.contains(&rig.names.status),
        "{err}"
    );
    // The first one is untouched and still the one reporting.
    let pid = first.pid() as u32;
    rig.wait_status(|s| s.pid == pid, Duration::from_secs(2));
}

#[test]
fn captures_never_overwrite_and_an_unwritable_dir_is_refused_at_start() {
    let rig = LiveRig::new("tdtest-capture-names");
    // A capture directory that cannot be made (a file is in the way).
    let blocked = rig.path("not-a-dir");
    std::fs::write(&blocked, "x").unwrap();
    let cfg = rig.config(SHIPPED_SETPOINTS, "", "");
    let text = std::fs::read_to_string(&cfg).unwrap().replace(
        &format!("dir = \"{}\"", rig.path("captures").display()),
        &format!("dir = \"{}\"", blocked.join("captures").display()),
    );
    let bad = rig.path("bad.toml");
    std::fs::write(&bad, text).unwrap();
    let out = Command::new(BIN)
        .args(["monitor", "--config"])
        .arg(&bad)
        .output()
        .expect("monitor");
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("capture.dir") && err.contains("not-a-dir"),
        "{err}"
    );
    // The same drop twice (reset between): two captures, neither lost.
    let mon = rig.monitor(&cfg);
    let mut ctl = rig.controller();
    for pass in 1..=2 {
        replay_to_end(&rig, &mut ctl, Path::new(SHIPPED_LOG), &["--unpaced"]);
        assert_eq!(ctl.relevitates, pass);
        let out = rig.command("reset");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        rig.wait_status(|s| s.flags & sf::TRIPPED == 0, Duration::from_secs(5));
    }
    mon.signal(libc::SIGTERM);
    let _ = mon.wait(Duration::from_secs(5));
    let mut names: Vec<String> = std::fs::read_dir(rig.path("captures"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort_by_key(|n| n.len());
    assert_eq!(names.len(), 2, "{names:?}");
    let stem = names[0].trim_end_matches(".csv");
    assert_eq!(names[1], format!("{stem}-2.csv"), "{names:?}");
}

#[test]
fn a_reset_while_the_feed_is_lost_raises_nothing_until_real_danger() {
    let rig = LiveRig::new("tdtest-reset-lost");
    let cfg = rig.config(SHIPPED_SETPOINTS, "", "watchdog_ms = 50");
    let _mon = rig.monitor(&cfg);
    let mut ctl = rig.controller();
    // The drop trips; its DAQ stops in the middle of the violent part.
    let n = publish_recorded(&rig, |seq| seq as f64 / FS, |_, xy| xy);
    rig.wait_status(|s| s.received == n, Duration::from_secs(10));
    assert!(ctl.until(Duration::from_secs(2), |c| c.relevitates == 1));
    rig.wait_status(|s| s.flags & sf::FEED_OK == 0, Duration::from_secs(2));
    let out = rig.command("reset");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let st = rig.wait_status(|s| s.resets == 1, Duration::from_secs(5));
    assert_eq!(st.flags & sf::TRIPPED, 0, "nothing to evaluate: cleared");
    // The next feed: the levitated first 0.9 s of the log (36-43 /s).
    replay_to_end(
        &rig,
        &mut ctl,
        Path::new(SHIPPED_LOG),
        &["--max-samples", "9000"],
    );
    let st = rig.wait_status(|s| s.received >= n + 9000, Duration::from_secs(5));
    assert_eq!(
        ctl.relevitates,
        1,
        "no relevitate from the reset: {:?}",
        trip_seq(&ctl)
    );
    assert_eq!(st.flags & sf::TRIPPED, 0);
    // Every relevitate named its cause.
    for t in ctl.of(alert_kind::RELEVITATE) {
        assert!(t.bearing < 2 && t.figure == figure::VVAL, "{t:?}");
        assert!(t.value >= 120.0 && t.setpoint == 120.0, "{t:?}");
    }
}

#[test]
fn a_sequence_storm_is_one_fault_not_a_flood_and_trips() {
    let rig = LiveRig::new("tdtest-storm");
    let cfg = rig.config(SHIPPED_SETPOINTS, "", "watchdog_ms = 1000");
    let mon = rig.monitor(&cfg);
    let mut ctl = rig.controller();
    // Two counters through one publisher (a DAQ with two acquisition
    // threads): the sequence goes back on every other sample.
    publish_rows(
        &rig,
        20_000,
        |k| if k % 2 == 0 { 1_000_000 + k } else { k },
        |k| k as f64 / FS,
        |_, xy| xy,
    );
    let st = rig.wait_status(|s| s.received == 20_000, Duration::from_secs(10));
    ctl.until(Duration::from_millis(300), |_| false);
    assert!(st.sequence_restarts >= 9_000, "{}", st.sequence_restarts);
    assert_eq!(st.flags & sf::FEED_OK, 0);
    assert_eq!(
        ctl.of(alert_kind::RELEVITATE).len(),
        1,
        "wrong figures trip"
    );
    assert!(ctl.of(alert_kind::SEQUENCE_RESTART).len() <= 1);
    mon.signal(libc::SIGTERM);
    let out = mon.wait(Duration::from_secs(5));
    let log = String::from_utf8_lossy(&out.stderr);
    assert!(log.lines().count() < 100, "{} lines", log.lines().count());
}

/// systemd supervision: `READY=1` once the monitor is up, `WATCHDOG=1`
/// every half `WATCHDOG_USEC` from its sample loop, none while the process
/// is stopped (a hung loop), `STOPPING=1` at SIGTERM. The test is systemd:
/// it binds the datagram socket it names in `NOTIFY_SOCKET`.
#[test]
fn systemd_notifications_ready_watchdog_and_stopping() {
    use std::os::unix::net::UnixDatagram;
    let rig = LiveRig::new("tdtest-sdnotify");
    let cfg = rig.config("danger_per_s = 40", "", "");
    let path = rig.path("notify.sock");
    let sock = UnixDatagram::bind(&path).expect("bind notify socket");
    sock.set_read_timeout(Some(Duration::from_millis(20)))
        .unwrap();
    // Pings every 50 ms.
    let child = Command::new(BIN)
        .args(["monitor", "--config"])
        .arg(&cfg)
        .env("NOTIFY_SOCKET", &path)
        .env("WATCHDOG_USEC", "100000")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start monitor");
    let mon = Proc::new("monitor", child);
    // Messages received within `span`.
    let collect = |span: Duration| {
        let start = Instant::now();
        let mut got = vec![];
        let mut buf = [0u8; 256];
        while start.elapsed() < span {
            if let Ok(n) = sock.recv(&mut buf) {
                got.push(String::from_utf8_lossy(&buf[..n]).to_string());
            }
        }
        got
    };
    let first = collect(Duration::from_secs(10));
    let ready = first.iter().position(|m| m == "READY=1").expect("READY=1");
    assert!(
        first[..ready].iter().all(|m| m != "WATCHDOG=1"),
        "ready before the first ping: {first:?}"
    );
    let pings = collect(Duration::from_secs(1))
        .iter()
        .filter(|m| *m == "WATCHDOG=1")
        .count();
    assert!((10..=25).contains(&pings), "{pings} pings in 1 s at 50 ms");
    mon.signal(libc::SIGSTOP);
    collect(Duration::from_millis(100));
    let stopped = collect(Duration::from_millis(500));
    assert!(
        stopped.is_empty(),
        "pings from a stopped monitor: {stopped:?}"
    );
    mon.signal(libc::SIGCONT);
    let resumed = collect(Duration::from_millis(500));
    assert!(resumed.iter().any(|m| m == "WATCHDOG=1"), "{resumed:?}");
    mon.signal(libc::SIGTERM);
    let last = collect(Duration::from_secs(3));
    assert!(last.iter().any(|m| m == "STOPPING=1"), "{last:?}");
    let out = mon.wait(Duration::from_secs(5));
    assert!(out.status.success());
}

/// A command to a monitor that is not running says so and exits 1.
#[test]
fn a_command_without_a_monitor_fails_clearly() {
    let rig = LiveRig::new("tdtest-nomon");
    rig.config("danger_per_s = 40", "", "");
    let out = rig.command("reset");
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("no monitor is listening on") && err.contains("monitor.sock"),
        "{err}"
    );
}
