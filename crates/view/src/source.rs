//! One monitor's feed, as the page shows it: the subscriber thread and the
//! snapshots it publishes.
//!
//! The thread owns the iceoryx2 subscribers (ports are not `Send`) and polls
//! them every [`POLL`]: it drains every sample (the samples service never
//! overwrites: a subscriber that falls behind makes a paced source drop
//! samples for it alone, and holds up an unpaced one, so the view drains
//! all of them at once), keeps the orbit trails decimated to at most
//! [`TRAIL_POINTS`] points each, the 10 s trend of the status figures, the
//! alarm list and, after a trip, the captured transient. Every [`FRAME`]
//! while messages arrive ([`IDLE_FRAME`] while none do), and at once when
//! an alert arrives, it serialises a [`Snapshot`] and
//! hands it to the HTTP side through a `watch` channel; the async side
//! never serialises or touches a port.

use crate::{MonitorDetails, MonitorSpec, ViewError};
use serde_json::{json, Value};
use std::collections::VecDeque;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tokio::sync::watch;
use touchdown_feed::{
    alert_kind, bearing_flags as bf, figure, level, monotonic_ns, status_flags as sf, Alert,
    Sample, Status, MAX_PLANES,
};

/// How often the subscribers are polled.
pub const POLL: Duration = Duration::from_millis(4);
/// How often a frame is published (40 frames/s).
pub const FRAME: Duration = Duration::from_millis(25);
/// How often a frame is published while nothing arrives.
pub const IDLE_FRAME: Duration = Duration::from_millis(250);
/// Span of the orbit trail, s.
pub const TRAIL_S: f64 = 0.2;
/// Points of a trail at most (the server's decimation).
pub const TRAIL_POINTS: usize = 200;
/// Span of the trend, s.
pub const TREND_S: f64 = 10.0;
/// Alarm list length.
pub const ALERTS_KEPT: usize = 100;
/// Points per second of the captured transient's orbit.
pub const TRANSIENT_RATE_HZ: f64 = 2000.0;
/// A status older than this: its monitor is not running (as `monitor status`).
pub const STALE_NS: u64 = 1_500_000_000;

/// What a page gets of one monitor, serialised once for all pages.
#[derive(Debug, Clone)]
pub struct Snapshot {
    /// The live frame (JSON): state, trails, trend, counters.
    pub frame: Arc<str>,
    /// The state alone (JSON), for `GET /api/state`.
    pub state: Value,
    /// The alarm list (JSON).
    pub alerts: Arc<str>,
    /// The alarm list's version, +1 per change.
    pub alerts_version: u64,
    /// The last captured transient (JSON, `null` before a trip).
    pub transient: Arc<str>,
    /// The transient's version, +1 per completed transient.
    pub transient_version: u64,
    /// Drop logs of the last trip found in the capture folder (file names).
    pub captures: Vec<String>,
}

/// A running source thread.
pub struct Source {
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
    rx: watch::Receiver<Arc<Snapshot>>,
    error: Arc<Mutex<Option<String>>>,
}

impl Source {
    /// Opens the monitor's services on a new thread; returns once they are
    /// open (or with the reason they are not).
    pub fn start(index: usize, spec: MonitorSpec) -> Result<Source, ViewError> {
        let stop = Arc::new(AtomicBool::new(false));
        let error = Arc::new(Mutex::new(None));
        let (tx, rx) = watch::channel(Arc::new(Feed::new(index, &spec).snapshot()));
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        let label = spec.label.clone();
        let thread = {
            let stop = stop.clone();
            let error = error.clone();
            std::thread::Builder::new()
                .name(format!("view-source-{index}"))
                .spawn(move || run(index, spec, tx, stop, error, ready_tx))
                .map_err(|error| ViewError::Thread {
                    what: "source",
                    error,
                })?
        };
        match ready_rx.recv() {
            Ok(Ok(())) => Ok(Source {
                stop,
                thread: Some(thread),
                rx,
                error,
            }),
            Ok(Err(error)) => {
                let _ = thread.join();
                Err(ViewError::Feed { label, error })
            }
            Err(_) => {
                let _ = thread.join();
                Err(ViewError::Thread {
                    what: "source",
                    error: std::io::Error::other("it stopped before opening the services"),
                })
            }
        }
    }

    /// A receiver of its snapshots.
    pub fn subscribe(&self) -> watch::Receiver<Arc<Snapshot>> {
        self.rx.clone()
    }

    /// Why it stopped, if it did.
    pub fn error(&self) -> Option<String> {
        self.error.lock().ok().and_then(|e| e.clone())
    }

    /// Stops the thread and waits for it.
    pub fn stop(mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn run(
    index: usize,
    spec: MonitorSpec,
    tx: watch::Sender<Arc<Snapshot>>,
    stop: Arc<AtomicBool>,
    error: Arc<Mutex<Option<String>>>,
    ready: std::sync::mpsc::Sender<Result<(), touchdown_feed::FeedError>>,
) {
    let port = |service| touchdown_feed::port_error(service, "subscriber");
    let names = &spec.services;
    let opened = (|| {
        let node = touchdown_feed::node(
            &format!("touchdown-view-{}-{index}", std::process::id()),
            false,
        )?;
        let samples = touchdown_feed::open_samples(&node, &names.samples)?
            .subscriber_builder()
            .create()
            .map_err(port(&names.samples))?;
        let status = touchdown_feed::open_status(&node, &names.status)?
            .subscriber_builder()
            .create()
            .map_err(port(&names.status))?;
        let alerts = touchdown_feed::open_alerts(&node, &names.alerts)?
            .subscriber_builder()
            .create()
            .map_err(port(&names.alerts))?;
        Ok((node, samples, status, alerts))
    })();
    let (_node, samples, status, alerts) = match opened {
        Ok(o) => {
            let _ = ready.send(Ok(()));
            o
        }
        Err(e) => {
            let _ = ready.send(Err(e));
            return;
        }
    };
    let mut feed = Feed::new(index, &spec);
    let mut last_frame = Instant::now();
    let mut fresh = false;
    while !stop.load(Ordering::Relaxed) {
        let mut urgent = false;
        let before = (feed.received, feed.status_rx_ns);
        let failed = drain(&samples, &names.samples, |s| feed.sample(s))
            .and_then(|()| drain(&status, &names.status, |s| feed.status(s)))
            .and_then(|()| {
                drain(&alerts, &names.alerts, |a| {
                    feed.alert(a);
                    urgent = true;
                })
            })
            .err();
        if let Some(f) = failed {
            if let Ok(mut e) = error.lock() {
                *e = Some(f);
            }
            return;
        }
        fresh |= (feed.received, feed.status_rx_ns) != before;
        // A frame per FRAME while anything arrives, one per IDLE_FRAME
        // while nothing does (the status age still moves), at once on an
        // alert.
        let due = if fresh { FRAME } else { IDLE_FRAME };
        if urgent || last_frame.elapsed() >= due {
            fresh = false;
            last_frame = Instant::now();
            feed.tick();
            if tx.send(Arc::new(feed.snapshot())).is_err() {
                return;
            }
        }
        std::thread::sleep(POLL);
    }
}

/// One point of a trail or transient: sample time, s, and `(x, y)` per
/// bearing, m.
#[derive(Debug, Clone, Copy)]
struct Point {
    t_s: f64,
    xy: [[f64; 2]; MAX_PLANES],
    amb_on: bool,
}

/// How long a trip's clear alert that no status confirms hides the trip
/// the newest status still shows.
pub const PENDING_CLEAR: Duration = Duration::from_secs(1);

/// The trip state an alert said, ahead of the status.
#[derive(Debug, Clone, Copy)]
struct Pending {
    /// Tripped (a trip alert) or not (the trip's clear).
    tripped: bool,
    /// Which status reflects it.
    until: Reflected,
    /// When the view got the alert.
    since: Instant,
}

/// Which status is newer than an alert.
#[derive(Debug, Clone, Copy)]
enum Reflected {
    /// One the monitor sent at or after this CLOCK_MONOTONIC instant, ns
    /// (the alert's decision time).
    SentAfter(u64),
    /// One that counts at least this many resets (a clear by a reset).
    ResetsAtLeast(u64),
}

impl Pending {
    fn reflected_by(&self, s: &Status) -> bool {
        match self.until {
            Reflected::SentAfter(ns) => s.sent_ns >= ns,
            Reflected::ResetsAtLeast(n) => s.resets >= n,
        }
    }
}

/// One alarm-list row.
#[derive(Debug, Clone)]
struct AlertRow {
    wall_ms: f64,
    alert: Alert,
}

/// A trip's capture in the view: the orbit and the monitor's Vval around it.
#[derive(Debug, Clone)]
struct Transient {
    trip: Alert,
    /// Decimated samples from `pre_trigger_s` before the trip on.
    points: Vec<Point>,
    /// The monitor's sliding Vval per bearing at its status instants:
    /// `(last sample time, vval per bearing)`.
    vval: Vec<(f64, [f64; MAX_PLANES])>,
    /// Sample time the AMBs came back on after the trip (re-levitation).
    relevitated_t_s: Option<f64>,
    /// Sample time up to which it records.
    end_t_s: f64,
    complete: bool,
    /// Sequence numbers of the episode's danger raises (capture triggers).
    triggers: Vec<u64>,
    captures: Vec<String>,
    completed_at: Option<Instant>,
}

/// The state built from one monitor's messages.
struct Feed {
    index: usize,
    spec: MonitorSpec,
    started: Instant,
    status: Option<Status>,
    status_rx_ns: u64,
    /// The orbit trail (all planes of each kept sample).
    trail: VecDeque<Point>,
    /// Decimated recent samples (the transient's pre-trigger span).
    recent: VecDeque<Point>,
    last_recent_t: f64,
    last_trail_t: f64,
    /// Trend: (view time s, vval, vvala per bearing).
    trend: VecDeque<(f64, [f64; MAX_PLANES], [f64; MAX_PLANES])>,
    /// Status Vval by sample time, for the transient's pre-trigger span.
    recent_vval: VecDeque<(f64, [f64; MAX_PLANES])>,
    alerts: VecDeque<AlertRow>,
    alerts_version: u64,
    alerts_json: Arc<str>,
    /// Latest trip alert.
    trip: Option<Alert>,
    /// The trip state the alerts say, until a status reflects it.
    pending: Option<Pending>,
    /// Danger raises since the last reset (capture triggers).
    danger_seqs: Vec<u64>,
    /// Setpoints seen in alerts: vval alert, vval danger, vvala alert, vvala danger.
    learned: [Option<f64>; 4],
    transient: Option<Transient>,
    transient_version: u64,
    transient_json: Arc<str>,
    transient_serialized: u64,
    // The view's own view of the feed.
    received: u64,
    missing: u64,
    last_seq: Option<u64>,
    last_sample_t: f64,
    last_amb_on: bool,
    latency_max_ns: u64,
    latency_last_ns: u64,
    frames: u64,
}

impl Feed {
    fn new(index: usize, spec: &MonitorSpec) -> Self {
        Feed {
            index,
            spec: spec.clone(),
            started: Instant::now(),
            status: None,
            status_rx_ns: 0,
            trail: VecDeque::new(),
            recent: VecDeque::new(),
            last_recent_t: f64::NEG_INFINITY,
            last_trail_t: f64::NEG_INFINITY,
            trend: VecDeque::new(),
            recent_vval: VecDeque::new(),
            alerts: VecDeque::new(),
            alerts_version: 0,
            alerts_json: Arc::from("[]"),
            trip: None,
            pending: None,
            danger_seqs: vec![],
            learned: [None; 4],
            transient: None,
            transient_version: 0,
            transient_json: Arc::from("null"),
            transient_serialized: 0,
            received: 0,
            missing: 0,
            last_seq: None,
            last_sample_t: f64::NAN,
            last_amb_on: true,
            latency_max_ns: 0,
            latency_last_ns: 0,
            frames: 0,
        }
    }

    fn details(&self) -> Option<&MonitorDetails> {
        self.spec.config.as_ref()
    }

    fn pre_trigger_s(&self) -> f64 {
        self.details().map_or(0.5, |d| d.pre_trigger_s)
    }

    fn post_trigger_s(&self) -> f64 {
        self.details().map_or(1.0, |d| d.post_trigger_s)
    }

    fn sample(&mut self, s: &Sample) {
        let now = monotonic_ns();
        self.received += 1;
        if let Some(last) = self.last_seq {
            if s.seq > last + 1 {
                self.missing += s.seq - last - 1;
            }
            if s.seq <= last {
                // The source restarted (a new replay): a new time base.
                self.trail.clear();
                self.recent.clear();
                self.recent_vval.clear();
                self.last_trail_t = f64::NEG_INFINITY;
                self.last_recent_t = f64::NEG_INFINITY;
            }
        }
        self.last_seq = Some(s.seq);
        if s.sent_ns > 0 {
            let l = now.saturating_sub(s.sent_ns);
            self.latency_last_ns = l;
            self.latency_max_ns = self.latency_max_ns.max(l);
        }
        let p = Point {
            t_s: s.t_s,
            xy: s.xy_m,
            amb_on: s.amb_on(),
        };
        self.last_sample_t = s.t_s;
        // Trail: one point per TRAIL_S / TRAIL_POINTS of sample time.
        if s.t_s - self.last_trail_t >= TRAIL_S / TRAIL_POINTS as f64 {
            self.last_trail_t = s.t_s;
            self.trail.push_back(p);
            while self.trail.front().is_some_and(|f| s.t_s - f.t_s > TRAIL_S) {
                self.trail.pop_front();
            }
        }
        // Transient: decimated to TRANSIENT_RATE_HZ; the AMB edge at full rate.
        let keep = s.t_s - self.last_recent_t >= 1.0 / TRANSIENT_RATE_HZ;
        if let Some(tr) = self.transient.as_mut().filter(|t| !t.complete) {
            if p.amb_on && !self.last_amb_on && tr.relevitated_t_s.is_none() {
                tr.relevitated_t_s = Some(s.t_s);
            }
            if keep {
                tr.points.push(p);
            }
            if s.t_s >= tr.end_t_s {
                tr.complete = true;
                tr.completed_at = Some(Instant::now());
                self.transient_version += 1;
            }
        }
        self.last_amb_on = p.amb_on;
        if keep {
            self.last_recent_t = s.t_s;
            self.recent.push_back(p);
            let pre = self.pre_trigger_s();
            while self.recent.front().is_some_and(|f| s.t_s - f.t_s > pre) {
                self.recent.pop_front();
            }
        }
    }

    fn status(&mut self, s: &Status) {
        self.status_rx_ns = monotonic_ns();
        self.status = Some(*s);
        if self.pending.as_ref().is_some_and(|p| p.reflected_by(s)) {
            self.pending = None;
        }
        let n = (s.bearings as usize).min(MAX_PLANES);
        let mut vval = [f64::NAN; MAX_PLANES];
        let mut vvala = [f64::NAN; MAX_PLANES];
        for i in 0..n {
            vval[i] = s.bearing[i].vval_per_s;
            vvala[i] = s.bearing[i].vvala_per_s;
        }
        let t = self.started.elapsed().as_secs_f64();
        self.trend.push_back((t, vval, vvala));
        while self.trend.front().is_some_and(|f| t - f.0 > TREND_S) {
            self.trend.pop_front();
        }
        self.recent_vval.push_back((s.last_t_s, vval));
        let pre = self.pre_trigger_s();
        while self
            .recent_vval
            .front()
            .is_some_and(|f| s.last_t_s - f.0 > pre + 0.2)
        {
            self.recent_vval.pop_front();
        }
        if let Some(tr) = self.transient.as_mut().filter(|t| !t.complete) {
            tr.vval.push((s.last_t_s, vval));
        }
    }

    fn alert(&mut self, a: &Alert) {
        let wall_ms = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0.0, |d| d.as_secs_f64() * 1e3);
        self.alerts.push_front(AlertRow { wall_ms, alert: *a });
        self.alerts.truncate(ALERTS_KEPT);
        self.alerts_version += 1;
        self.alerts_json = Arc::from(self.alerts_value().to_string());
        if a.kind == alert_kind::RAISED {
            let slot = match (a.figure, a.level) {
                (figure::VVAL, level::ALERT) => Some(0),
                (figure::VVAL, level::DANGER) => Some(1),
                (figure::VVALA, level::ALERT) => Some(2),
                (figure::VVALA, level::DANGER) => Some(3),
                _ => None,
            };
            if let Some(i) = slot {
                self.learned[i] = Some(a.setpoint);
            }
            if a.level == level::DANGER {
                self.danger_seqs.push(a.seq);
            }
        }
        match a.kind {
            alert_kind::RELEVITATE | alert_kind::TRIP_INHIBITED => {
                self.trip = Some(*a);
                self.pending = Some(Pending {
                    tripped: true,
                    until: Reflected::SentAfter(a.decided_ns),
                    since: Instant::now(),
                });
                self.start_transient(a);
            }
            alert_kind::CLEARED if a.bearing == u32::MAX && a.level == level::DANGER => {
                self.trip_cleared(a);
            }
            alert_kind::RESET => {
                self.danger_seqs.clear();
            }
            _ => {}
        }
    }

    /// The monitor's trip cleared (by a reset whose vote no longer held,
    /// or a non-latching trip whose vote went): pending until a status
    /// sent at or after its decision time arrives. A clear without a
    /// decision time (0) waits for a status that counts one reset more
    /// than the newest one the view holds (a status sent before the reset
    /// counts fewer).
    fn trip_cleared(&mut self, a: &Alert) {
        let Some(st) = self.status.as_ref() else {
            self.pending = None;
            return;
        };
        if a.decided_ns == 0 && st.flags & sf::TRIPPED == 0 {
            // The newest status already says not tripped.
            self.pending = None;
            return;
        }
        let until = if a.decided_ns > 0 {
            Reflected::SentAfter(a.decided_ns)
        } else {
            Reflected::ResetsAtLeast(st.resets + 1)
        };
        self.pending = Some(Pending {
            tripped: false,
            until,
            since: Instant::now(),
        });
    }

    fn start_transient(&mut self, a: &Alert) {
        let pre = self.pre_trigger_s();
        let points: Vec<Point> = self
            .recent
            .iter()
            .filter(|p| p.t_s >= a.t_s - pre)
            .copied()
            .collect();
        let vval = self
            .recent_vval
            .iter()
            .filter(|v| v.0 >= a.t_s - pre)
            .copied()
            .collect();
        let mut triggers = self.danger_seqs.clone();
        triggers.push(a.seq);
        self.transient = Some(Transient {
            trip: *a,
            points,
            vval,
            relevitated_t_s: None,
            end_t_s: a.t_s + self.post_trigger_s(),
            complete: false,
            triggers,
            captures: vec![],
            completed_at: None,
        });
        self.transient_version += 1;
    }

    /// Per frame: the transient's capture files, a transient whose feed
    /// stopped before its end.
    fn tick(&mut self) {
        self.frames += 1;
        let feed_stopped = self
            .status
            .as_ref()
            .is_some_and(|s| s.flags & sf::FEED_OK == 0);
        let dir = self.details().and_then(|d| d.capture_dir.clone());
        if let Some(tr) = self.transient.as_mut() {
            if !tr.complete && feed_stopped {
                tr.complete = true;
                tr.completed_at = Some(Instant::now());
                self.transient_version += 1;
            }
            // The monitor finishes its drop log once the post-trigger span
            // has arrived: look for it for a while after that.
            let looking = tr
                .completed_at
                .is_some_and(|c| c.elapsed() < Duration::from_secs(10));
            if looking && self.frames % 20 == 0 {
                if let Some(dir) = dir {
                    let found = find_captures(&dir, &tr.triggers);
                    if found != tr.captures {
                        tr.captures = found;
                        self.transient_version += 1;
                    }
                }
            }
        }
        if self.transient.is_some() && self.transient_serialized != self.transient_version {
            self.transient_json = Arc::from(self.transient_value().to_string());
            self.transient_serialized = self.transient_version;
        }
    }
}

/// The drop logs in `dir` the monitor wrote for triggers `seqs`
/// (`drop-seq<N>-...csv`).
fn find_captures(dir: &std::path::Path, seqs: &[u64]) -> Vec<String> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return vec![];
    };
    let mut found: Vec<String> = entries
        .filter_map(|e| e.ok())
        .filter_map(|e| e.file_name().into_string().ok())
        .filter(|name| {
            name.ends_with(".csv")
                && seqs
                    .iter()
                    .any(|s| name.starts_with(&format!("drop-seq{s}-")))
        })
        .collect();
    found.sort();
    found
}

/// A float for JSON: `null` when not finite.
fn num(v: f64) -> Value {
    if v.is_finite() {
        json!(v)
    } else {
        Value::Null
    }
}

/// A length in m as um, rounded to 0.01 um (the page draws um).
fn um(v: f64) -> Value {
    num((v * 1e8).round() / 100.0)
}

fn alarm_of(flags: u32) -> &'static str {
    if flags & (bf::VVAL_DANGER | bf::VVALA_DANGER) != 0 {
        "danger"
    } else if flags & (bf::VVAL_ALERT | bf::VVALA_ALERT) != 0 {
        "alert"
    } else {
        "none"
    }
}

impl Feed {
    /// Bearing `i`'s plane and clearance (from the config; else plane `i`,
    /// clearance unknown).
    fn bearing_info(&self, i: usize) -> (usize, Option<f64>) {
        match self.details().and_then(|d| d.bearings.get(i)) {
            Some(b) => (b.plane, Some(b.clearance_m)),
            None => (i, None),
        }
    }

    /// Whether the monitor's voted trip is active. Alerts come at once,
    /// status a few times a second: the trip alert and the trip's clear
    /// alert decide until a status published after them arrives; from then
    /// on the status does. A reset alert alone clears nothing (the monitor
    /// keeps a trip whose vote still holds and then sends no clear). A
    /// clear that no status confirms within [`PENDING_CLEAR`] gives way to
    /// the status again: towards the trip, never away from it.
    fn tripped(&self) -> bool {
        let status = self
            .status
            .as_ref()
            .is_some_and(|s| s.flags & sf::TRIPPED != 0);
        match &self.pending {
            Some(p) if p.tripped => true,
            Some(p) if p.since.elapsed() < PENDING_CLEAR => false,
            _ => status,
        }
    }

    fn first_out(&self, s: &Status) -> Value {
        if s.first_out_bearing == u32::MAX && s.first_out_figure == 0 {
            return Value::Null;
        }
        let bearing = s
            .bearing
            .get(s.first_out_bearing as usize)
            .map_or("-".to_string(), |b| b.name().to_string());
        json!({
            "bearing": bearing,
            "figure": figure::name(s.first_out_figure),
            "level": level::name(s.first_out_level),
        })
    }

    /// The `GET /api/state` part: per monitor and bearing.
    fn state_value(&self) -> Value {
        let now = monotonic_ns();
        let running = self
            .status
            .as_ref()
            .is_some_and(|s| now.saturating_sub(s.sent_ns) < STALE_NS);
        let (bearings, st) = match &self.status {
            Some(s) => {
                let n = (s.bearings as usize).min(MAX_PLANES);
                let b: Vec<Value> = s.bearing[..n]
                    .iter()
                    .map(|b| {
                        json!({
                            "name": b.name(),
                            "vval": num(b.vval_per_s),
                            "vvala": num(b.vvala_per_s),
                            "vval_max": num(b.vval_max_per_s),
                            "noise_floor": num(b.noise_floor_per_s),
                            "alarm": alarm_of(b.flags),
                            "channel_ok": b.flags & bf::CHANNEL_OK != 0,
                            "fault": b.flags & bf::FAULT_MASK,
                            "refusing": b.flags & bf::GLITCH_MASK != 0,
                        })
                    })
                    .collect();
                (b, Some(s))
            }
            None => (vec![], None),
        };
        let trip = self.trip.as_ref().map(|a| {
            json!({
                "seq": a.seq,
                "t_s": a.t_s,
                "bearing": a.bearing_name(),
                "figure": figure::name(a.figure),
                "value": num(a.value),
                "setpoint": num(a.setpoint),
                "inhibited": a.kind == alert_kind::TRIP_INHIBITED,
                "decided_ns": a.decided_ns,
            })
        });
        json!({
            "label": self.spec.label,
            "status_service": self.spec.services.status,
            "monitor_running": running,
            "status_age_ms": st.map(|s| now.saturating_sub(s.sent_ns) as f64 * 1e-6),
            "pid": st.map(|s| s.pid),
            "feed_ok": st.is_some_and(|s| s.flags & sf::FEED_OK != 0),
            "armed": st.is_some_and(|s| s.flags & sf::ARMED != 0),
            "inhibited": st.is_some_and(|s| s.flags & sf::INHIBITED != 0),
            "latching": st.is_some_and(|s| s.flags & sf::LATCHING != 0),
            "tripped": self.tripped(),
            "first_out": st.map_or(Value::Null, |s| self.first_out(s)),
            "last_trip": trip,
            "bearings": bearings,
        })
    }

    fn setpoints_value(&self) -> Value {
        let d = self.details();
        let pick =
            |cfg: Option<f64>, learned: Option<f64>| num(cfg.or(learned).unwrap_or(f64::NAN));
        json!({
            "vval_alert": pick(d.and_then(|d| d.vval_alert_per_s), self.learned[0]),
            "vval_danger": pick(d.map(|d| d.vval_danger_per_s), self.learned[1]),
            "vvala_alert": pick(d.and_then(|d| d.vvala_alert_per_s), self.learned[2]),
            "vvala_danger": pick(d.and_then(|d| d.vvala_danger_per_s), self.learned[3]),
            "from_config": d.is_some(),
        })
    }

    fn counters_value(&self) -> Value {
        let now_view = self.started.elapsed().as_secs_f64();
        let st = self.status.as_ref();
        json!({
            "received": st.map(|s| s.received),
            "missing": st.map(|s| s.missing),
            "faults": st.map(|s| s.faults),
            "alerts": st.map(|s| s.alerts),
            "dangers": st.map(|s| s.dangers),
            "trips": st.map(|s| s.trips),
            "resets": st.map(|s| s.resets),
            "feed_losses": st.map(|s| s.feed_losses),
            "sequence_restarts": st.map(|s| s.sequence_restarts),
            "measured_rate_hz": st.map_or(Value::Null, |s| num(s.measured_rate_hz)),
            "last_seq": st.map(|s| s.last_seq),
            "uptime_s": st.map(|s| s.uptime_s),
            "decision_p50_us": st.map(|s| s.decision_p50_ns as f64 * 1e-3),
            "decision_p99_us": st.map(|s| s.decision_p99_ns as f64 * 1e-3),
            "decision_max_us": st.map(|s| s.decision_max_ns as f64 * 1e-3),
            "view_received": self.received,
            "view_missing": self.missing,
            "view_latency_ms": self.latency_last_ns as f64 * 1e-6,
            "view_latency_max_ms": self.latency_max_ns as f64 * 1e-6,
            "view_uptime_s": now_view,
        })
    }

    fn frame_value(&self) -> Value {
        let n = self
            .status
            .as_ref()
            .map_or(0, |s| (s.bearings as usize).min(MAX_PLANES));
        let names: Vec<String> = (0..n)
            .map(|i| {
                self.status
                    .as_ref()
                    .map_or(String::new(), |s| s.bearing[i].name().to_string())
            })
            .collect();
        let trails: Vec<Value> = (0..n)
            .map(|i| {
                let (plane, clearance) = self.bearing_info(i);
                let plane = plane.min(MAX_PLANES - 1);
                let xy: Vec<Value> = self
                    .trail
                    .iter()
                    .flat_map(|p| [um(p.xy[plane][0]), um(p.xy[plane][1])])
                    .collect();
                json!({
                    "name": names[i],
                    "plane": plane,
                    "plane_from_config": clearance.is_some(),
                    "clearance_um": clearance.map(|c| c * 1e6),
                    "xy_um": xy,
                })
            })
            .collect();
        let now_view = self.started.elapsed().as_secs_f64();
        let trend_t: Vec<Value> = self.trend.iter().map(|p| num(p.0 - now_view)).collect();
        let trend_vval: Vec<Vec<Value>> = (0..n)
            .map(|i| self.trend.iter().map(|p| num(p.1[i])).collect())
            .collect();
        json!({
            "monitor": self.index,
            "state": self.state_value(),
            "setpoints": self.setpoints_value(),
            "counters": self.counters_value(),
            "orbits": trails,
            "trend": {"t_s": trend_t, "vval": trend_vval},
            "sent_wall_ms": std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0.0, |d| d.as_secs_f64() * 1e3),
            "alerts_version": self.alerts_version,
            "transient_version": self.transient_version,
        })
    }

    fn alerts_value(&self) -> Value {
        let rows: Vec<Value> = self
            .alerts
            .iter()
            .map(|r| {
                let a = &r.alert;
                json!({
                    "wall_ms": r.wall_ms,
                    "t_s": a.t_s,
                    "seq": a.seq,
                    "bearing": if a.bearing == u32::MAX { "-" } else { a.bearing_name() },
                    "figure": figure::name(a.figure),
                    "level": level::name(a.level),
                    "kind": alert_kind::name(a.kind),
                    "value": num(a.value),
                    "setpoint": num(a.setpoint),
                    "first_out": a.first_out == 1,
                })
            })
            .collect();
        json!({"monitor": self.index, "alerts": rows})
    }

    fn transient_value(&self) -> Value {
        let Some(tr) = &self.transient else {
            return Value::Null;
        };
        let n = self
            .status
            .as_ref()
            .map_or(0, |s| (s.bearings as usize).min(MAX_PLANES));
        let t0 = tr.trip.t_s;
        let orbits: Vec<Value> = (0..n)
            .map(|i| {
                let (plane, clearance) = self.bearing_info(i);
                let plane = plane.min(MAX_PLANES - 1);
                let xy: Vec<Value> = tr
                    .points
                    .iter()
                    .flat_map(|p| [um(p.xy[plane][0]), um(p.xy[plane][1])])
                    .collect();
                json!({"clearance_um": clearance.map(|c| c * 1e6), "xy_um": xy})
            })
            .collect();
        let t: Vec<Value> = tr.points.iter().map(|p| num(p.t_s - t0)).collect();
        let vval_t: Vec<Value> = tr.vval.iter().map(|v| num(v.0 - t0)).collect();
        let vval: Vec<Vec<Value>> = (0..n)
            .map(|i| tr.vval.iter().map(|v| num(v.1[i])).collect())
            .collect();
        let names: Vec<String> = (0..n)
            .map(|i| {
                self.status
                    .as_ref()
                    .map_or(String::new(), |s| s.bearing[i].name().to_string())
            })
            .collect();
        json!({
            "monitor": self.index,
            "trip": {
                "seq": tr.trip.seq,
                "t_s": t0,
                "bearing": tr.trip.bearing_name(),
                "value": num(tr.trip.value),
                "setpoint": num(tr.trip.setpoint),
                "inhibited": tr.trip.kind == alert_kind::TRIP_INHIBITED,
            },
            "names": names,
            "complete": tr.complete,
            "relevitated_s": tr.relevitated_t_s.map(|r| r - t0),
            "t_s": t,
            "orbits": orbits,
            "vval_t_s": vval_t,
            "vval": vval,
            "captures": tr.captures,
        })
    }

    fn snapshot(&self) -> Snapshot {
        Snapshot {
            frame: Arc::from(self.frame_value().to_string()),
            state: self.state_value(),
            alerts: self.alerts_json.clone(),
            alerts_version: self.alerts_version,
            transient: self.transient_json.clone(),
            transient_version: self.transient_serialized,
            captures: self
                .transient
                .as_ref()
                .map_or(vec![], |t| t.captures.clone()),
        }
    }
}

/// The capture folder of a monitor, if the view knows it.
pub fn capture_dir(spec: &MonitorSpec) -> Option<PathBuf> {
    spec.config.as_ref().and_then(|d| d.capture_dir.clone())
}

/// Takes every message waiting on `subscriber`, oldest first, into `each`;
/// a failed receive is the message naming the service.
fn drain<T: std::fmt::Debug + iceoryx2::prelude::ZeroCopySend>(
    subscriber: &iceoryx2::port::subscriber::Subscriber<touchdown_feed::Ipc, T, ()>,
    service: &str,
    mut each: impl FnMut(&T),
) -> Result<(), String> {
    loop {
        match subscriber.receive() {
            Ok(Some(m)) => each(&m),
            Ok(None) => return Ok(()),
            Err(e) => return Err(format!("receiving on {service}: {e:?}")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use touchdown_feed::name_field;
    use touchdown_feed::BearingStatus;

    fn spec() -> MonitorSpec {
        let mut s = MonitorSpec::from_prefix("tdtest-view-unit");
        s.config = Some(MonitorDetails {
            bearings: vec![crate::BearingInfo {
                name: "de".into(),
                plane: 1,
                clearance_m: 250e-6,
            }],
            vval_alert_per_s: Some(80.0),
            vval_danger_per_s: 120.0,
            vvala_alert_per_s: None,
            vvala_danger_per_s: None,
            capture_dir: None,
            pre_trigger_s: 0.05,
            post_trigger_s: 0.05,
        });
        s
    }

    fn sample(seq: u64, amb_on: bool) -> Sample {
        let mut s = Sample::new(seq, seq as f64 * 1e-4, 5000.0, amb_on, 2);
        s.xy_m[0] = [1e-6, 0.0];
        s.xy_m[1] = [seq as f64 * 1e-9, -2e-6];
        s
    }

    fn status(tripped: bool, vval: f64) -> Status {
        let mut st = Status::zeroed();
        st.bearings = 1;
        st.sent_ns = monotonic_ns();
        st.flags = sf::FEED_OK | if tripped { sf::TRIPPED } else { 0 };
        st.bearing[0] = BearingStatus {
            vval_per_s: vval,
            name: name_field("de"),
            flags: bf::CHANNEL_OK,
            ..BearingStatus::ZERO
        };
        st
    }

    fn alert(kind: u32, seq: u64) -> Alert {
        Alert {
            seq,
            t_s: seq as f64 * 1e-4,
            sample_sent_ns: 0,
            decided_ns: 7,
            value: 121.0,
            setpoint: 120.0,
            window: 1000,
            bearing: 0,
            figure: figure::VVAL,
            level: level::DANGER,
            kind,
            fault: 0,
            first_out: 0,
            first_out_bearing: u32::MAX,
            first_out_figure: 0,
            first_out_level: 0,
            _pad: 0,
            bearing_name: name_field("de"),
        }
    }

    #[test]
    fn the_trail_spans_its_time_at_most_its_points_on_the_configured_plane() {
        let mut f = Feed::new(0, &spec());
        f.status(&status(false, 10.0));
        for seq in 0..10_000 {
            f.sample(&sample(seq, true));
        }
        assert!(f.trail.len() <= TRAIL_POINTS + 1, "{}", f.trail.len());
        assert!(f.trail.len() >= TRAIL_POINTS / 2, "{}", f.trail.len());
        let span = f.trail.back().unwrap().t_s - f.trail.front().unwrap().t_s;
        assert!(span <= TRAIL_S && span > 0.9 * TRAIL_S, "{span}");
        let frame = f.frame_value();
        let xy = frame["orbits"][0]["xy_um"].as_array().unwrap();
        // Plane 1 of the last point: x = seq * 1e-9 m, y = -2 um.
        assert_eq!(xy[xy.len() - 1].as_f64(), Some(-2.0));
        assert_eq!(frame["orbits"][0]["clearance_um"].as_f64(), Some(250.0));
    }

    #[test]
    fn the_trip_shows_at_its_alert_and_clears_at_its_clear_or_a_newer_status() {
        let mut f = Feed::new(0, &spec());
        let stale = status(false, 10.0);
        f.status(&stale);
        assert!(!f.tripped());
        let mut trip = alert(alert_kind::RELEVITATE, 100);
        trip.decided_ns = monotonic_ns();
        f.alert(&trip);
        assert!(f.tripped(), "the alert comes before the next status");
        f.status(&stale);
        assert!(
            f.tripped(),
            "a status sent before the decision does not clear it"
        );
        let mut st = status(true, 130.0);
        f.status(&st);
        assert!(f.tripped());
        // A reset that leaves the trip standing (its vote holds): the
        // monitor sends the reset alert and no clear.
        f.alert(&alert(alert_kind::RESET, 200));
        assert!(f.tripped(), "a reset alone clears nothing");
        // A reset that clears it: reset, then the trip's clear.
        let mut cleared = alert(alert_kind::CLEARED, 200);
        (cleared.bearing, cleared.decided_ns) = (u32::MAX, 0);
        f.alert(&cleared);
        assert!(!f.tripped(), "the clear comes before the next status");
        f.status(&st);
        assert!(
            !f.tripped(),
            "a status from before the reset does not bring it back"
        );
        st.resets = 1;
        f.status(&st);
        assert!(
            f.tripped(),
            "a status after the reset that says tripped wins"
        );
        st.flags &= !sf::TRIPPED;
        f.status(&st);
        assert!(!f.tripped());
        let v = f.state_value();
        assert_eq!(v["last_trip"]["seq"].as_u64(), Some(100));
        assert_eq!(v["bearings"][0]["vval"].as_f64(), Some(130.0));
    }

    #[test]
    fn a_clear_no_status_confirms_gives_way_to_the_status() {
        let mut f = Feed::new(0, &spec());
        f.status(&status(true, 130.0));
        let mut cleared = alert(alert_kind::CLEARED, 200);
        (cleared.bearing, cleared.decided_ns) = (u32::MAX, monotonic_ns());
        f.alert(&cleared);
        assert!(!f.tripped());
        f.pending.as_mut().unwrap().since -= PENDING_CLEAR;
        assert!(f.tripped(), "the status still says tripped");
    }

    #[test]
    fn the_transient_holds_the_span_around_the_trip_and_the_relevitation() {
        let mut f = Feed::new(0, &spec());
        f.status(&status(false, 10.0));
        for seq in 0..2000 {
            f.sample(&sample(seq, seq < 1500));
        }
        // The trip on sample 1999 (t = 0.1999 s); the AMBs come back at 2100.
        f.alert(&alert(alert_kind::RELEVITATE, 1999));
        for seq in 2000..3000 {
            f.sample(&sample(seq, seq >= 2100));
        }
        f.tick();
        let tr = f.transient.as_ref().unwrap();
        assert!(tr.complete);
        let first = tr.points.first().unwrap().t_s;
        let last = tr.points.last().unwrap().t_s;
        assert!((first - (0.1999 - 0.05)).abs() < 1e-3, "{first}");
        assert!((last - (0.1999 + 0.05)).abs() < 1e-3, "{last}");
        assert_eq!(tr.relevitated_t_s, Some(2100.0 * 1e-4));
        let v: Value = serde_json::from_str(&f.transient_json).unwrap();
        assert!((v["relevitated_s"].as_f64().unwrap() - 0.0101).abs() < 1e-9);
    }
}
