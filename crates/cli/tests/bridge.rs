//! The bridges with real processes and real iceoryx2 services: a
//! `touchdown monitor`, `touchdown ingest udp` / `ingest stdin` fed by this
//! test process (the DAQ), and this process as the controller that reads
//! the alerts and, over UDP, the monitor's `[outputs] udp` datagrams.
//!
//! Every test uses its own service prefix, so they run in parallel.

mod common;

use common::{LiveRig, Proc, BIN, SHIPPED_LOG};
use std::io::{BufRead, BufReader, Write as _};
use std::net::UdpSocket;
use std::path::Path;
use std::process::{ChildStderr, Command, Stdio};
use std::time::{Duration, Instant};
use touchdown_droplog::{AnalyzeOptions, Clearances};
use touchdown_feed::wire::{decode_alerts, encode_samples, SAMPLE_BYTES};
use touchdown_feed::{alert_kind, monotonic_ns, Alert, Ipc, Sample};
use touchdown_replay::{LogFileSource, Source};

const FS: f64 = 10_000.0;
const R: f64 = 250e-6;

impl LiveRig {
    /// A monitor on this rig's prefix: 2 bearings of clearance R, window
    /// 1000, Vval setpoints `alert`/`danger`, latching; `extra` appended.
    fn monitor(&self, alert: f64, danger: f64, extra: &str) -> Proc {
        let text = format!(
            "fs_hz = {FS}\nwindow_samples = 1000\nstatus_rate_hz = 50\n\
             [services]\nprefix = \"{}\"\n\
             [[bearing]]\nname = \"de\"\nplane = 0\nclearance_m = {R}\n\
             [[bearing]]\nname = \"nde\"\nplane = 1\nclearance_m = {R}\n\
             [setpoints.vval]\nalert_per_s = {alert}\ndanger_per_s = {danger}\n\
             [capture]\non = \"never\"\n\
             [runtime]\nunconfined = \"warn\"\n[commands]\nsocket = {:?}\n{extra}\n",
            self.prefix,
            self.path("monitor.sock")
        );
        let cfg = self.path("monitor.toml");
        std::fs::write(&cfg, text).expect("write config");
        self.start_monitor(&cfg, None)
    }

    /// `touchdown ingest udp` on a free loopback port; the port.
    fn udp_bridge(&self) -> (Proc, std::net::SocketAddr, BufReader<ChildStderr>) {
        let mut p = Proc::start(
            "ingest udp",
            Command::new(BIN).args([
                "ingest",
                "udp",
                "--bind",
                "127.0.0.1:0",
                "--prefix",
                &self.prefix,
                "--report-s",
                "0",
                "--json",
            ]),
        );
        let mut err = BufReader::new(p.child().stderr.take().expect("stderr"));
        let mut line = String::new();
        err.read_line(&mut line).expect("banner");
        let addr = line
            .split("listening on ")
            .nth(1)
            .and_then(|r| r.split_whitespace().next())
            .and_then(|a| a.parse().ok())
            .unwrap_or_else(|| panic!("no address in {line:?}"));
        (p, addr, err)
    }

    /// The alerts subscriber of a controller.
    fn alerts(
        &self,
    ) -> (
        touchdown_feed::PubSub<Alert>,
        iceoryx2::port::subscriber::Subscriber<Ipc, Alert, ()>,
    ) {
        let svc = touchdown_feed::open_alerts(&self.node, &self.names.alerts).expect("alerts");
        let sub = svc.subscriber_builder().create().expect("alert subscriber");
        (svc, sub)
    }
}

/// The bridge's `--json` counters.
fn counters(out: &str) -> serde_json::Value {
    serde_json::from_str(out).unwrap_or_else(|e| panic!("{e}: {out:?}"))
}

/// A levitated orbit, 5 um round the centre at 83 Hz: moving (no
/// flat-line), far below any setpoint.
fn orbit(k: u64) -> Sample {
    let mut s = Sample::new(k, k as f64 / FS, 5000.0, true, 2);
    let a = k as f64 * 2.0 * std::f64::consts::PI * 83.3 / FS;
    s.xy_m[0] = [5e-6 * a.cos(), 5e-6 * a.sin()];
    s.xy_m[1] = [4e-6 * a.cos(), 4e-6 * a.sin()];
    s
}

fn datagram(samples: &[Sample]) -> Vec<u8> {
    let mut buf = vec![];
    encode_samples(samples, &mut buf);
    buf
}

#[test]
fn udp_bridge_at_10_khz_for_60_s_loses_nothing_or_counts_every_loss() {
    let rig = LiveRig::new("tdbridge-rate");
    let mon = rig.monitor(1e5, 2e5, "");
    let (bridge, addr, _err) = rig.udp_bridge();
    let tx = UdpSocket::bind("127.0.0.1:0").expect("sender");
    let n: u64 = 600_000;
    let period_ns = (1e9 / FS) as u64;
    let t0 = monotonic_ns() + 10_000_000;
    for k in 0..n {
        touchdown_replay::sleep_until(t0 + k * period_ns);
        tx.send_to(&datagram(&[orbit(k)]), addr).expect("send");
    }
    // The monitor has taken in what reached it.
    let st = rig.wait_status(
        |s| s.last_seq == n - 1 || s.received + s.missing >= n,
        Duration::from_secs(10),
    );
    let (ok, out, err) = bridge.stop();
    assert!(ok, "{err}");
    let c = counters(&out);
    let num = |k: &str| c[k].as_u64().unwrap_or_else(|| panic!("{k} in {c}"));
    eprintln!(
        "10 kHz x 60 s over UDP: bridge {c}; monitor received {} missing {}",
        st.received, st.missing
    );
    assert_eq!(num("malformed"), 0);
    assert_eq!(num("backwards"), 0);
    assert_eq!(num("received"), num("published"), "one sample per datagram");
    // Every sample sent is published or counted missing, exactly.
    assert_eq!(num("last_seq"), n - 1, "the last datagram arrived");
    assert_eq!(num("published") + num("missing"), n);
    assert_eq!(num("undelivered"), 0, "the monitor was there throughout");
    // And at the monitor: what it did not get, it counted.
    assert_eq!(st.last_seq, n - 1);
    assert_eq!(st.received + st.missing, n);
    assert!(st.received <= num("published"));
    drop(mon);
}

#[test]
fn a_malformed_datagram_is_counted_and_reported_never_published() {
    let rig = LiveRig::new("tdbridge-malformed");
    let mon = rig.monitor(1e5, 2e5, "");
    let (bridge, addr, mut err_pipe) = rig.udp_bridge();
    let tx = UdpSocket::bind("127.0.0.1:0").expect("sender");
    let good: Vec<Sample> = (0..10).map(orbit).collect();
    let later: Vec<Sample> = (10..20).map(orbit).collect();
    // Samples far in the sequence: published, they would show as a jump.
    let stray: Vec<Sample> = (1000..1005).map(orbit).collect();
    tx.send_to(&datagram(&good), addr).expect("send");
    let mut magic = datagram(&stray);
    magic[..4].copy_from_slice(b"TDX1");
    let mut short = datagram(&stray);
    short.truncate(short.len() - 1);
    let mut planes = datagram(&stray);
    planes[8 + 2 * SAMPLE_BYTES + std::mem::offset_of!(Sample, planes)] = 9;
    let tiny = b"TDS".to_vec();
    for d in [&magic, &short, &planes, &tiny] {
        tx.send_to(d, addr).expect("send");
    }
    tx.send_to(&datagram(&later), addr).expect("send");
    let st = rig.wait_status(|s| s.received >= 20, Duration::from_secs(10));
    std::thread::sleep(Duration::from_millis(100));
    let (ok, out, _) = bridge.stop();
    let mut err = String::new();
    std::io::Read::read_to_string(&mut err_pipe, &mut err).expect("stderr");
    assert!(ok, "{err}");
    let c = counters(&out);
    assert_eq!(c["received"], 6);
    assert_eq!(c["malformed"], 4);
    assert_eq!(c["published"], 20);
    assert_eq!(c["missing"], 0);
    assert_eq!(c["backwards"], 0);
    assert_eq!(c["last_seq"], 19);
    // Each refusal is reported with its sender and reason.
    let refused: Vec<&str> = err.lines().filter(|l| l.contains("refused")).collect();
    assert_eq!(refused.len(), 4, "{err}");
    assert!(
        refused[0].contains("magic") && refused[0].contains("127.0.0.1:"),
        "{err}"
    );
    assert!(refused[1].contains("expected"), "{err}");
    assert!(refused[2].contains("planes = 9"), "{err}");
    assert!(refused[3].contains("3 bytes"), "{err}");
    assert!(err.contains("4 malformed (not published)"), "{err}");
    // The monitor saw exactly the good ones, in sequence.
    let st = rig.wait_status(|s| s.count > st.count, Duration::from_secs(5));
    assert_eq!((st.received, st.missing, st.last_seq), (20, 0, 19));
    assert_eq!(st.sequence_restarts, 0);
    drop(mon);
}

/// The recorded log's samples, mapped as replay maps them.
fn recorded() -> Vec<Sample> {
    let opts = AnalyzeOptions {
        clearances: Clearances {
            all_m: Some(R),
            ..Clearances::default()
        },
        ..AnalyzeOptions::default()
    };
    let mut src = LogFileSource::open(Path::new(SHIPPED_LOG), &opts).expect("open log");
    let mut out = vec![];
    while let Some(s) = src.next_sample().expect("sample") {
        out.push(s);
    }
    out
}

/// The trip's seq with `touchdown replay --unpaced` (the reference).
fn replay_trip_seq(tag: &str, sp: f64) -> u64 {
    let rig = LiveRig::new(&format!("tdbridge-{tag}"));
    let mon = rig.monitor(sp / 2.0, sp, "");
    let (_svc, sub) = rig.alerts();
    rig.replay_unpaced(SHIPPED_LOG, R);
    let trips = trips_within(&sub, Duration::from_secs(5), 1);
    drop(mon);
    trips[0].seq
}

fn trips_within(
    sub: &iceoryx2::port::subscriber::Subscriber<Ipc, Alert, ()>,
    timeout: Duration,
    n: usize,
) -> Vec<Alert> {
    let start = Instant::now();
    let mut trips = vec![];
    while trips.len() < n && start.elapsed() < timeout {
        while let Some(a) = sub.receive().expect("alert") {
            if a.kind == alert_kind::RELEVITATE {
                trips.push(*a);
            }
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    assert_eq!(trips.len(), n, "relevitate trips within {timeout:?}");
    trips
}

#[test]
fn the_recorded_drop_through_udp_trips_on_replays_sample_and_the_udp_alert_says_so() {
    let sp = 40.0;
    let want = replay_trip_seq("udpalert-ref", sp);
    let rig = LiveRig::new("tdbridge-udpalert");
    let rx = UdpSocket::bind("127.0.0.1:0").expect("alert receiver");
    rx.set_read_timeout(Some(Duration::from_secs(10)))
        .expect("timeout");
    let mon = rig.monitor(
        sp / 2.0,
        sp,
        &format!("[outputs]\nudp = \"{}\"", rx.local_addr().expect("addr")),
    );
    let (_svc, sub) = rig.alerts();
    let (bridge, addr, _err) = rig.udp_bridge();
    let tx = UdpSocket::bind("127.0.0.1:0").expect("sender");
    // In real time, 10 samples a datagram at 1 kHz.
    let samples = recorded();
    let t0 = monotonic_ns() + 10_000_000;
    for (i, chunk) in samples.chunks(10).enumerate() {
        touchdown_replay::sleep_until(t0 + i as u64 * 1_000_000);
        tx.send_to(&datagram(chunk), addr).expect("send");
    }
    let trips = trips_within(&sub, Duration::from_secs(5), 1);
    assert_eq!(trips[0].seq, want, "the same sample as with replay");
    // The UDP alert datagrams: the trip among them, with that seq.
    let mut buf = vec![0u8; 65_536];
    let mut udp_trips = vec![];
    let start = Instant::now();
    while udp_trips.is_empty() && start.elapsed() < Duration::from_secs(10) {
        let (len, _) = rx.recv_from(&mut buf).expect("an alert datagram");
        let alerts = decode_alerts(&buf[..len]).expect("a TDA1 datagram");
        assert!(!alerts.is_empty());
        udp_trips.extend(
            alerts
                .into_iter()
                .filter(|a| a.kind == alert_kind::RELEVITATE),
        );
    }
    assert_eq!(udp_trips.len(), 1);
    assert_eq!(
        udp_trips[0], trips[0],
        "the UDP alert is the iceoryx2 alert, field by field"
    );
    let (ok, out, err) = bridge.stop();
    assert!(ok, "{err}");
    let c = counters(&out);
    assert_eq!(c["published"], samples.len());
    assert_eq!(
        (c["missing"].as_u64(), c["malformed"].as_u64()),
        (Some(0), Some(0))
    );
    drop(mon);
}

#[test]
fn the_recorded_drop_through_stdin_trips_on_replays_sample() {
    let sp = 40.0;
    let want = replay_trip_seq("stdin-ref", sp);
    let rig = LiveRig::new("tdbridge-stdin");
    let mon = rig.monitor(sp / 2.0, sp, "");
    let (_svc, sub) = rig.alerts();
    let mut p = Proc::start(
        "ingest stdin",
        Command::new(BIN)
            .args(["ingest", "stdin", "--prefix", &rig.prefix, "--json"])
            .stdin(Stdio::piped()),
    );
    let text = std::fs::read_to_string(SHIPPED_LOG).expect("log");
    let mut lines = text.lines();
    let mut stdin = p.child().stdin.take().expect("stdin");
    writeln!(stdin, "{}", lines.next().expect("header")).expect("write");
    // A bad row: refused and reported, a missing slot for the monitor...
    // so the rows after it keep their slots: seq counts rows.
    let rows: Vec<&str> = lines.collect();
    for (k, row) in rows.iter().enumerate() {
        if k == 5 {
            writeln!(stdin, "0.0005,5000.0,oops,0,0,0,1").expect("write");
        } else {
            writeln!(stdin, "{row}").expect("write");
        }
        if k % 100 == 99 {
            // A pipe at about 10 rows per ms: a live source, not a file.
            std::thread::sleep(Duration::from_millis(1));
        }
    }
    drop(stdin);
    let (ok, out, err) = p.finish();
    assert!(ok, "{err}");
    let c = counters(&out);
    assert_eq!(c["received"], rows.len());
    assert_eq!(c["malformed"], 1);
    assert_eq!(c["published"], rows.len() - 1);
    assert_eq!(c["missing"], 1);
    assert!(
        err.contains("line 7") && err.contains("bb_left_x_um") && err.contains("not a number"),
        "{err}"
    );
    let trips = trips_within(&sub, Duration::from_secs(5), 1);
    assert_eq!(trips[0].seq, want, "the same sample as with replay");
    drop(mon);
}
