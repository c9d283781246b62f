//! `bench live`, the UDP path: samples sent as `TDS1` datagrams to a
//! `touchdown ingest udp` process on loopback, which publishes them to the
//! monitor. Measures the crossing sample's UDP send -> relevitate wake-up
//! (and the bridge's share of it), and the highest paced rate the bridge
//! carries with nothing lost.

use crate::error::{bail, failed, Result};
use crate::latency::Quantiles;
use crate::report::{UdpPacedRun, UdpReport};
use crate::session::{circle, relevitate_ports, step_sample, Session};
use std::io::{BufRead, BufReader, Read};
use std::net::{SocketAddr, UdpSocket};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use touchdown_feed::wire::encode_samples;
use touchdown_feed::Histogram;
use touchdown_feed::{alert_kind, monotonic_ns, ServiceNames};

/// A `touchdown ingest udp` child on a free loopback port.
struct Bridge {
    child: Child,
    addr: SocketAddr,
    err: BufReader<std::process::ChildStderr>,
}

impl Bridge {
    fn start(bin: &Path, names: &ServiceNames) -> Result<Bridge> {
        let prefix = names.samples.trim_end_matches("/samples");
        let mut child = Command::new(bin)
            .args([
                "ingest",
                "udp",
                "--bind",
                "127.0.0.1:0",
                "--report-s",
                "0",
                "--json",
            ])
            .args(["--prefix", prefix])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()?;
        let mut err = BufReader::new(child.stderr.take().ok_or_else(|| failed!("no stderr"))?);
        let mut line = String::new();
        err.read_line(&mut line)?;
        let addr = line
            .split("listening on ")
            .nth(1)
            .and_then(|r| r.split_whitespace().next())
            .and_then(|a| a.parse().ok())
            .ok_or_else(|| failed!("ingest udp did not start: {line}"))?;
        Ok(Bridge { child, addr, err })
    }

    /// Stops it (SIGTERM) and returns its final counters.
    fn stop(mut self) -> Result<serde_json::Value> {
        // SAFETY: kill(2) on our own child.
        unsafe { libc::kill(self.child.id() as i32, libc::SIGTERM) };
        let status = self.child.wait()?;
        let mut out = String::new();
        if let Some(mut o) = self.child.stdout.take() {
            o.read_to_string(&mut out)?;
        }
        if !status.success() {
            let mut err = String::new();
            let _ = self.err.read_to_string(&mut err);
            bail!("ingest udp failed: {err}");
        }
        Ok(serde_json::from_str(&out)?)
    }
}

impl Drop for Bridge {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Crossing sample's UDP send -> relevitate wake-up in this process (the
/// control-loop waiter of the Rust path), and of it UDP send -> the
/// bridge's publish.
fn relevitate_wakeup(b: &mut Session, trips: u64) -> Result<[Quantiles; 2]> {
    let (_mon, names) = b.monitor(10, "danger_per_s = 250", "latching = false", false, false)?;
    let (l, sub) = relevitate_ports(&b.node, &names)?;
    let bridge = Bridge::start(&b.bin, &names)?;
    let tx = UdpSocket::bind("127.0.0.1:0")?;
    std::thread::sleep(Duration::from_millis(200));
    let limit = Instant::now() + Duration::from_secs(5 + trips * 30 / 10_000 * 2);
    let (mut total, mut leg) = (Histogram::new(), Histogram::new());
    let mut sent_at: Vec<u64> = Vec::new();
    let mut buf = Vec::new();
    let t0 = monotonic_ns() + 1_000_000;
    let mut i = 0u64;
    while total.count() < trips && Instant::now() < limit {
        let deadline = t0 + i * 100_000;
        loop {
            let now = monotonic_ns();
            if now >= deadline {
                break;
            }
            let mut woke = 0;
            touchdown_feed::wait_for_events(&l, Duration::from_nanos(deadline - now), |_| {
                woke += 1
            })?;
            if woke > 0 {
                let t = monotonic_ns();
                while let Ok(Some(a)) = sub.receive() {
                    if a.kind != alert_kind::RELEVITATE {
                        continue;
                    }
                    if let Some(&s) = sent_at.get(a.seq as usize) {
                        total.add(t.saturating_sub(s));
                        leg.add(a.sample_sent_ns.saturating_sub(s));
                    }
                }
            }
        }
        encode_samples(&[step_sample(i)], &mut buf);
        sent_at.push(monotonic_ns());
        tx.send_to(&buf, bridge.addr)?;
        i += 1;
    }
    bridge.stop()?;
    Ok([Quantiles::of(&total), Quantiles::of(&leg)])
}

/// A paced feed through the bridge at `rate_hz` for `seconds`: one
/// datagram every 100 us carrying `rate / 10 kHz` samples. Returns (sent,
/// bridge missing + malformed, monitor received, monitor missing).
fn paced(b: &mut Session, rate_hz: f64, seconds: f64) -> Result<(u64, u64, u64, u64)> {
    let (_mon, names) = b.monitor(1000, "danger_per_s = 1e6", "", false, false)?;
    let bridge = Bridge::start(&b.bin, &names)?;
    let tx = UdpSocket::bind("127.0.0.1:0")?;
    std::thread::sleep(Duration::from_millis(200));
    let per = (rate_hz / 10_000.0).round().max(1.0) as u64;
    let ticks = (seconds * 10_000.0) as u64;
    let mut batch = Vec::with_capacity(per as usize);
    let mut buf = Vec::new();
    let t0 = monotonic_ns() + 1_000_000;
    let mut i = 0u64;
    for tick in 0..ticks {
        touchdown_replay::sleep_until(t0 + tick * 100_000);
        batch.clear();
        batch.extend((i..i + per).map(circle));
        i += per;
        encode_samples(&batch, &mut buf);
        tx.send_to(&buf, bridge.addr)?;
    }
    // A last sample after a pause: any loss before it shows as a gap.
    std::thread::sleep(Duration::from_millis(20));
    encode_samples(&[circle(i)], &mut buf);
    tx.send_to(&buf, bridge.addr)?;
    i += 1;
    let st = b
        .status(
            &names,
            |s| s.received + s.missing >= i,
            Duration::from_secs(10),
        )
        .ok();
    let c = bridge.stop()?;
    let lost_before = c["missing"].as_u64().unwrap_or(u64::MAX)
        + c["malformed"].as_u64().unwrap_or(u64::MAX)
        + (i - c["last_seq"].as_u64().map_or(0, |s| s + 1));
    let (got, missing) = st.map_or((0, i), |s| (s.received, s.missing));
    Ok((i, lost_before, got, missing))
}

/// The UDP part of `bench live`: the relevitate wake-up through the bridge,
/// then paced feeds at rising rates until one loses samples.
pub(crate) fn run(
    b: &mut Session,
    trips: u64,
    progress: &mut dyn FnMut(&str),
) -> Result<UdpReport> {
    progress(&format!(
        "UDP bridge, relevitate wake-up, {trips} trips ..."
    ));
    let [total, leg] = relevitate_wakeup(b, trips)?;
    progress("UDP bridge, paced feed, 1 s per rate ...");
    let mut runs = vec![];
    let mut highest_ok = 0.0;
    for rate_hz in [100e3, 200e3, 400e3, 800e3, 1.6e6] {
        let (sent, lost_before, got, missing) = paced(b, rate_hz, 1.0)?;
        runs.push(UdpPacedRun {
            rate_hz,
            sent,
            lost_before_monitor: lost_before,
            received: got,
            missing,
        });
        if lost_before > 0 || missing > 0 || got < sent {
            break;
        }
        highest_ok = rate_hz;
    }
    Ok(UdpReport {
        relevitate_wakeup: total,
        udp_send_to_bridge_publish: leg,
        paced: runs,
        highest_lossless_rate_hz: highest_ok,
    })
}
