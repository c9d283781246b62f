//! A benchmark session: its temporary folder, its iceoryx2 node, the
//! monitors it starts (one per run, each on services of its own) and the
//! feeds it publishes.

use crate::error::{bail, failed, Result};
use crate::realtime::set_fifo;
use crate::spawn::Monitor;
use std::path::PathBuf;
use std::process::Stdio;
use std::time::{Duration, Instant};
use touchdown_feed::{Backpressure, Ipc, Sample, SamplePublisher, ServiceNames, Status};

/// A benchmark session: the monitors it starts and the feeds it publishes.
pub(crate) struct Session {
    /// The touchdown binary whose `monitor` and `ingest udp` it runs.
    pub(crate) bin: PathBuf,
    /// Monitor configs, command sockets and captures.
    pub(crate) dir: tempfile::TempDir,
    /// This process's iceoryx2 node.
    pub(crate) node: iceoryx2::node::Node<Ipc>,
    /// Runs so far (each monitor gets services and files of its own).
    pub(crate) run: u32,
    /// SCHED_FIFO priority of the monitor's sample loop and of this
    /// process's publisher and listener (0: normal scheduling).
    pub(crate) fifo: i32,
    /// The monitor's `runtime.cpu_dma_latency_us`.
    pub(crate) cpu_dma_latency_us: Option<u32>,
}

impl Session {
    pub(crate) fn names(&self) -> ServiceNames {
        ServiceNames::with_prefix(&format!(
            "touchdown-bench-{}-{}",
            std::process::id(),
            self.run
        ))
    }

    pub(crate) fn monitor(
        &mut self,
        window: u64,
        setpoints: &str,
        alarm: &str,
        busy: bool,
        capture: bool,
    ) -> Result<(Monitor, ServiceNames)> {
        self.run += 1;
        let names = self.names();
        let prefix = names.samples.trim_end_matches("/samples").to_string();
        // Captures armed (on alert, as configs/monitor.toml has them): every
        // sample also goes to the capture thread's pre-trigger ring.
        let capture = if capture {
            format!(
                "on = \"alert\"\ndir = {:?}",
                self.dir.path().join(format!("captures-{}", self.run))
            )
        } else {
            "on = \"never\"".to_string()
        };
        let cfg = format!(
            "fs_hz = 10000\nwindow_samples = {window}\nstatus_rate_hz = 10\n\
             [services]\nprefix = \"{prefix}\"\n\
             [[bearing]]\nname = \"de\"\nplane = 0\nclearance_m = 250e-6\n\
             [[bearing]]\nname = \"nde\"\nplane = 1\nclearance_m = 250e-6\n\
             [setpoints.vval]\n{setpoints}\n[alarm]\n{alarm}\n\
             [channel]\nflatline_samples = 0\nwatchdog_ms = 1000\n\
             [commands]\nsocket = {:?}\n\
             [capture]\n{capture}\n[runtime]\nunconfined = \"warn\"\nwait = \"{}\"\n{}",
            self.dir.path().join(format!("monitor-{}.sock", self.run)),
            if busy { "busy-poll" } else { "blocking" },
            self.cpu_dma_latency_us
                .map_or(String::new(), |us| format!("cpu_dma_latency_us = {us}\n"))
        );
        let path = self.dir.path().join(format!("monitor-{}.toml", self.run));
        std::fs::write(&path, cfg)?;
        let m = Monitor::start(&self.bin, &path, Stdio::null())?;
        self.status(&names, |_| true, Duration::from_secs(10))?;
        // The main thread (pid) is the sample loop.
        set_fifo(m.child.id() as i32, self.fifo)?;
        Ok((m, names))
    }

    pub(crate) fn status(
        &self,
        names: &ServiceNames,
        pred: impl Fn(&Status) -> bool,
        timeout: Duration,
    ) -> Result<Status> {
        let svc = touchdown_feed::open_status(&self.node, &names.status)?;
        let sub = svc
            .subscriber_builder()
            .create()
            .map_err(|e| failed!("status subscriber: {e:?}"))?;
        let start = Instant::now();
        while start.elapsed() < timeout {
            while let Ok(Some(s)) = sub.receive() {
                if pred(&s) {
                    return Ok(*s);
                }
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        bail!("the monitor did not report as expected within {timeout:?}")
    }
}

/// A sample publisher on `names`, once the monitor has subscribed.
pub(crate) fn publisher(
    node: &iceoryx2::node::Node<Ipc>,
    names: &ServiceNames,
    bp: Backpressure,
) -> Result<SamplePublisher> {
    let p = SamplePublisher::new(node, names, bp)?;
    let start = Instant::now();
    while p.subscribers() == 0 {
        if start.elapsed() > Duration::from_secs(5) {
            bail!("the monitor did not subscribe");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    p.update_connections()?;
    std::thread::sleep(Duration::from_millis(100));
    Ok(p)
}

/// A sample of a whirl of 20 um at both planes (0.2 rad per sample).
pub(crate) fn circle(i: u64) -> Sample {
    let mut s = Sample::new(i, i as f64 * 1e-4, 5000.0, false, 2);
    let w = 0.2 * i as f64;
    let a = 20e-6;
    s.xy_m[0] = [a * w.cos(), a * w.sin()];
    s.xy_m[1] = [a * w.sin(), a * w.cos()];
    s
}

/// The feed of phase 2: at rest for 30 samples, then half a clearance off
/// centre for 30 (window 10: Vval 500 /s for 10 samples, danger 250 /s).
pub(crate) fn step_sample(i: u64) -> Sample {
    let mut s = Sample::new(i, i as f64 * 1e-4, 5000.0, false, 2);
    let x = if (i / 30) % 2 == 0 { 0.0 } else { 125e-6 };
    s.xy_m[0] = [x, 0.0];
    s.xy_m[1] = [0.0, 0.0];
    s
}

/// Opens a relevitate listener and an alerts subscriber on `node`.
pub(crate) fn relevitate_ports(
    node: &iceoryx2::node::Node<Ipc>,
    names: &ServiceNames,
) -> Result<(
    iceoryx2::port::listener::Listener<Ipc>,
    iceoryx2::port::subscriber::Subscriber<Ipc, touchdown_feed::Alert, ()>,
)> {
    let relev = touchdown_feed::open_relevitate(node, &names.relevitate)?;
    let alerts = touchdown_feed::open_alerts(node, &names.alerts)?;
    let l = relev
        .listener_builder()
        .create()
        .map_err(|e| failed!("listener: {e:?}"))?;
    let sub = alerts
        .subscriber_builder()
        .create()
        .map_err(|e| failed!("alerts: {e:?}"))?;
    let _ = sub.has_samples();
    Ok((l, sub))
}
