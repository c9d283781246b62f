//! `touchdown demo`: the closed loop of a safe drop test in one command.
//!
//! Two processes of this same binary: a monitor (its own config, written
//! into the output folder, with service names unique to this demo so two
//! demos never meet) and `replay --sim` dropping the rotor of the default
//! rig at 5000 rpm with `--relevitate-on-alert`. The demo itself is a
//! dashboard: it prints the monitor's status (per-bearing sliding Vval) a
//! few times a second, the relevitate alert when it comes, and replay's
//! report of the re-levitation; then it leaves the monitor's capture of the
//! transient (a drop log) and its orbit and Vval plots, the delevitation,
//! the trip and the re-levitation marked, in the output folder. Both
//! children are stopped on any error and on Ctrl-C (guards kill them when
//! dropped).

use crate::Failure;
use anyhow::{anyhow, bail, Context};
use clap::Args;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use touchdown_feed::{alert_kind, bearing_flags as bf, status_flags as sf, ServiceNames};

/// The default rig, shipped inside the binary so the demo runs anywhere.
const DEFAULT_RIG: &str = include_str!("../../../configs/rigs/default.toml");

#[derive(Args, Debug)]
pub struct DemoArgs {
    /// Output folder: the monitor's config and event log (monitor.log),
    /// replay's report (replay.log), the captured drop log, its orbit plot
    /// and its Vval plot.
    #[arg(long, value_name = "DIR", default_value = "touchdown-demo")]
    pub out: PathBuf,
    /// Rotor speed at the drop, rpm.
    #[arg(long, value_name = "RPM", default_value_t = 5000.0)]
    pub speed_rpm: f64,
    /// Danger setpoint of the sliding Vval, 1/s (the monitor raises
    /// relevitate above it). The default sits above the levitated rotor's
    /// unbalance orbit (about 45 /s at 5000 rpm) and is crossed within
    /// milliseconds of the first impacts.
    #[arg(long, value_name = "PER_S", default_value_t = 60.0)]
    pub danger_per_s: f64,
    /// Status lines per second.
    #[arg(long, value_name = "HZ", default_value_t = 4.0)]
    pub status_hz: f64,
    /// Also serve the live view (`touchdown view`) of the demo's monitor:
    /// its address is printed, the drop waits (up to --view-wait-s) for a
    /// page to open, and the view stays up after the drop until Ctrl-C.
    #[arg(long)]
    pub view: bool,
    /// Address of the view (with --view).
    #[arg(
        long,
        value_name = "ADDR",
        default_value = "127.0.0.1:8080",
        requires = "view"
    )]
    pub listen: std::net::SocketAddr,
    /// How long the drop waits for a page to open, s (with --view).
    #[arg(long, value_name = "S", default_value_t = 30.0, requires = "view")]
    pub view_wait_s: f64,
    /// One JSON object on stdout at the end (capture, orbit and Vval plots,
    /// the trip, the final monitor status); the dashboard stays on stderr.
    #[arg(long)]
    pub json: bool,
}

static INTERRUPTED: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_: libc::c_int) {
    INTERRUPTED.store(true, Ordering::Relaxed);
}

/// A child process: SIGTERM, then SIGKILL after a grace time, when dropped.
struct Guard {
    child: Option<Child>,
    name: &'static str,
}

impl Guard {
    fn pid(&self) -> u32 {
        self.child.as_ref().map_or(0, |c| c.id())
    }
    fn running(&mut self) -> bool {
        self.child
            .as_mut()
            .is_some_and(|c| matches!(c.try_wait(), Ok(None)))
    }
    /// Asks the child to stop (SIGINT: the monitor's clean exit) and waits.
    fn stop(&mut self, grace: Duration) -> Option<std::process::ExitStatus> {
        let mut c = self.child.take()?;
        // SAFETY: kill(2) on our own child's pid.
        unsafe {
            libc::kill(c.id() as i32, libc::SIGINT);
        }
        let t0 = Instant::now();
        loop {
            if let Ok(Some(s)) = c.try_wait() {
                return Some(s);
            }
            if t0.elapsed() > grace {
                let _ = c.kill();
                return c.wait().ok();
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }
}

impl Drop for Guard {
    fn drop(&mut self) {
        if self.child.is_some() {
            noteln!("demo: stopping {}", self.name);
            self.stop(Duration::from_secs(2));
        }
    }
}

/// Forwards a child's stderr lines, prefixed, on a thread of its own.
/// Forwards a child's standard error to ours, each line tagged, and keeps
/// it in `log` (the monitor's event log, replay's report) in the output
/// folder. A log file that cannot be written costs the file, not the demo.
fn forward(child: &mut Child, tag: &'static str, log: &Path) -> std::thread::JoinHandle<()> {
    use std::io::Write;
    let err = child.stderr.take();
    let mut file = std::fs::File::create(log)
        .map_err(|e| noteln!("demo: cannot write {}: {e}", log.display()))
        .ok();
    std::thread::spawn(move || {
        if let Some(err) = err {
            for line in BufReader::new(err).lines().map_while(Result::ok) {
                noteln!("{tag} {line}");
                if let Some(f) = &mut file {
                    if writeln!(f, "{line}").is_err() {
                        file = None;
                    }
                }
            }
        }
    })
}

fn monitor_config(out: &Path, prefix: &str, rig: &touchdown_sim::Rig, danger: f64) -> String {
    let mut s = format!(
        "# Written by `touchdown demo`: a monitor for the simulated drop.\n\
         fs_hz = {fs}\nwindow_samples = 1000\nstatus_rate_hz = 10.0\n\n\
         [services]\nprefix = \"{prefix}\"   # unique to this demo\n\n",
        fs = rig.fs_hz
    );
    for (i, b) in rig.backup_bearings.iter().enumerate() {
        s += &format!(
            "[[bearing]]\nname = \"{}\"\nplane = {i}\nclearance_m = {:e}\n\n",
            b.name, b.radial_clearance_m
        );
    }
    s += &format!(
        "[setpoints.vval]\ndanger_per_s = {danger:?}\n\n\
         [alarm]\nlatching = true\nvotes = 1\narming = \"amb-off\"   # armed on the drop\n\n\
         [capture]\ndir = \"{}\"\non = \"danger\"\npre_trigger_s = 0.3\npost_trigger_s = 1.0\n\n\
         [log]\nformat = \"human\"\n\n\
         # A demo on this machine's ordinary /dev/shm, not in the rig's confinement.\n\
         [runtime]\nunconfined = \"warn\"\n\n\
         [commands]\nsocket = \"{}\"\n",
        out.join("captures").display(),
        out.join("monitor.sock").display()
    );
    s
}

pub fn run(args: &DemoArgs) -> Result<(), Failure> {
    if !(args.status_hz > 0.0 && args.status_hz.is_finite()) {
        return Err(anyhow!("--status-hz {}: must be > 0", args.status_hz).into());
    }
    if !(args.view_wait_s >= 0.0 && args.view_wait_s.is_finite()) {
        return Err(anyhow!("--view-wait-s {}: must be >= 0", args.view_wait_s).into());
    }
    // SAFETY: the handler only stores to an atomic (async-signal-safe).
    unsafe {
        libc::signal(libc::SIGINT, on_signal as *const () as libc::sighandler_t);
        libc::signal(libc::SIGTERM, on_signal as *const () as libc::sighandler_t);
    }
    Ok(demo(args)?)
}

fn demo(args: &DemoArgs) -> anyhow::Result<()> {
    let exe = std::env::current_exe().context("cannot find the touchdown binary")?;
    let out = &args.out;
    std::fs::create_dir_all(out.join("captures"))
        .with_context(|| format!("cannot create {}", out.display()))?;
    // Captures of an earlier demo in the same folder would be mistaken for
    // this one's.
    for e in std::fs::read_dir(out.join("captures"))? {
        let p = e?.path();
        if p.extension().is_some_and(|x| x == "csv") {
            std::fs::remove_file(&p)?;
        }
    }
    let rig_path = out.join("rig.toml");
    std::fs::write(&rig_path, DEFAULT_RIG)?;
    let rig = touchdown_sim::Rig::from_toml_str(DEFAULT_RIG)?;
    let prefix = format!("touchdown-demo-{}", std::process::id());
    let names = ServiceNames::with_prefix(&prefix);
    let cfg = out.join("monitor.toml");
    std::fs::write(&cfg, monitor_config(out, &prefix, &rig, args.danger_per_s))?;
    errln!(
        "demo: rig {} ({} backup bearings, clearance {} um), drop at {} rpm; monitor danger setpoint Vval {} /s; services {prefix}/*; output in {}",
        rig.name.as_deref().unwrap_or("default"),
        rig.backup_bearings.len(),
        rig.backup_bearings
            .iter()
            .map(|b| format!("{:.0}", b.radial_clearance_m * 1e6))
            .collect::<Vec<_>>()
            .join("/"),
        args.speed_rpm,
        args.danger_per_s,
        out.display()
    )?;

    touchdown_feed::quiet_iceoryx2_logs();
    let node = touchdown_feed::node(&format!("touchdown-demo-{}", std::process::id()), false)?;
    touchdown_feed::cleanup_dead_nodes(&node);
    let status_svc = touchdown_feed::open_status(&node, &names.status)?;
    let status = status_svc
        .subscriber_builder()
        .create()
        .map_err(|e| anyhow!("status subscriber: {e:?}"))?;
    let alerts_svc = touchdown_feed::open_alerts(&node, &names.alerts)?;
    let alerts = alerts_svc
        .subscriber_builder()
        .create()
        .map_err(|e| anyhow!("alert subscriber: {e:?}"))?;
    let _ = alerts.has_samples();

    // 1. The monitor.
    let mut monitor = Guard {
        child: Some(
            Command::new(&exe)
                .args(["monitor", "--config"])
                .arg(&cfg)
                .stdin(Stdio::null())
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .spawn()
                .context("cannot start the monitor")?,
        ),
        name: "monitor",
    };
    let mon_log = forward(
        monitor.child.as_mut().expect("spawned"),
        "[monitor]",
        &out.join("monitor.log"),
    );
    let pid = monitor.pid();
    let t0 = Instant::now();
    loop {
        if INTERRUPTED.load(Ordering::Relaxed) {
            bail!("interrupted");
        }
        if !monitor.running() {
            bail!("the monitor exited at start (its messages are above)");
        }
        if t0.elapsed() > Duration::from_secs(10) {
            bail!("no status from the monitor within 10 s");
        }
        let mut seen = false;
        while let Some(s) = status.receive().map_err(|e| anyhow!("status: {e:?}"))? {
            seen |= s.pid == pid;
        }
        if seen {
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }

    // The view beside it, before the drop so a page sees all of it.
    let view = if args.view {
        let monitors = crate::view::monitors(std::slice::from_ref(&cfg), &[])?;
        let view = touchdown_view::View::start(touchdown_view::ViewOptions {
            listen: args.listen,
            monitors: monitors.clone(),
            token_file: out.join("view.token"),
            allowed_hosts: Vec::new(),
        })?;
        crate::view::announce(&view, &monitors)?;
        errln!(
            "demo: open {} now: the drop starts when a page is open ({} s at most)",
            view.url(),
            args.view_wait_s
        )?;
        let t0 = Instant::now();
        while view.pages() == 0 && t0.elapsed().as_secs_f64() < args.view_wait_s {
            if INTERRUPTED.load(Ordering::Relaxed) {
                view.stop();
                bail!("interrupted");
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        Some(view)
    } else {
        None
    };

    // 2. The simulated drop, caught on the monitor's relevitate event.
    let mut replay = Guard {
        child: Some(
            Command::new(&exe)
                .args(["replay", "--sim"])
                .arg(&rig_path)
                .args(["--speed-rpm", &args.speed_rpm.to_string()])
                .args(["--delevitation-s", "0.5", "--duration", "2.0"])
                .args(["--prefix", &prefix, "--relevitate-on-alert"])
                // The monitor and, with --view, the view's sample subscriber.
                .args(["--wait-for", if view.is_some() { "2" } else { "1" }])
                .stdin(Stdio::null())
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .spawn()
                .context("cannot start replay")?,
        ),
        name: "replay",
    };
    let replay_log = forward(
        replay.child.as_mut().expect("spawned"),
        "[replay]",
        &out.join("replay.log"),
    );

    // 3. Live figures until replay is done.
    let period = Duration::from_secs_f64(1.0 / args.status_hz);
    let mut next = Instant::now();
    let mut latest = None;
    let mut last_line: Option<String> = None;
    let mut trip = None;
    while replay.running() {
        if INTERRUPTED.load(Ordering::Relaxed) {
            bail!("interrupted");
        }
        if !monitor.running() {
            bail!("the monitor stopped while the drop ran");
        }
        while let Some(s) = status.receive().map_err(|e| anyhow!("status: {e:?}"))? {
            if s.pid == pid {
                latest = Some(*s);
            }
        }
        while let Some(a) = alerts.receive().map_err(|e| anyhow!("alerts: {e:?}"))? {
            if a.kind == alert_kind::RELEVITATE && trip.is_none() {
                errln!(
                    "demo: >>> RELEVITATE from the monitor: bearing {} Vval {:.1} /s >= {:.1} /s on sample {} (t = {:.4} s)",
                    a.bearing_name(),
                    a.value,
                    a.setpoint,
                    a.seq,
                    a.t_s
                )?;
                trip = Some(*a);
            }
        }
        if Instant::now() >= next {
            next += period;
            if let Some(s) = &latest {
                // A line only when it says something new (the monitor waits
                // for samples for a while before the drop starts).
                let line = status_line(s);
                if last_line.as_deref() != Some(line.as_str()) {
                    errln!("demo: {line}")?;
                    last_line = Some(line);
                }
            }
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let replay_status = replay.stop(Duration::from_secs(1));
    let _ = replay_log.join();
    if !replay_status.is_some_and(|s| s.success()) {
        bail!("replay failed ({replay_status:?}; its messages are above)");
    }
    // The capture: the monitor writes it once its post-trigger span is in.
    let t0 = Instant::now();
    let capture = loop {
        if let Some(p) = std::fs::read_dir(out.join("captures"))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .find(|p| p.extension().is_some_and(|x| x == "csv"))
        {
            break p;
        }
        if t0.elapsed() > Duration::from_secs(5) || INTERRUPTED.load(Ordering::Relaxed) {
            bail!(
                "no capture in {} (did the monitor trip?)",
                out.join("captures").display()
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    // The monitor's latest status (the queue holds a few: the newest last).
    while let Ok(Some(s)) = status.receive() {
        if s.pid == pid {
            latest = Some(*s);
        }
    }
    let trip = trip.ok_or_else(|| anyhow!("the monitor never raised relevitate"))?;
    if let Some(s) = &latest {
        errln!("demo: final monitor status: {}", status_line(s))?;
        errln!(
            "demo: (the max is since the drop armed the monitor: it includes the re-levitation, \
             the AMBs pulling the rotor back to the centre; the trip was at Vval {:.1} /s)",
            trip.value
        )?;
    }

    // 4. The orbit plot of the captured transient.
    let png = out.join("orbit.png");
    let plot = Command::new(&exe)
        .args(["plot", "orbit"])
        .arg(&capture)
        .arg("--rig")
        .arg(&rig_path)
        .arg("--out")
        .arg(&png)
        .args([
            "--title",
            &format!(
                "Drop at {} rpm caught by the monitor (trip on sample {})",
                args.speed_rpm, trip.seq
            ),
        ])
        .output()
        .context("cannot run plot")?;
    if !plot.status.success() {
        bail!(
            "plot orbit failed: {}",
            String::from_utf8_lossy(&plot.stderr)
        );
    }
    // 5. Its Vval over time with the danger setpoint.
    let vval_png = out.join("vval.png");
    let plot = Command::new(&exe)
        .args(["plot", "vval"])
        .arg(&capture)
        .arg("--rig")
        .arg(&rig_path)
        .arg("--setpoint")
        .arg(args.danger_per_s.to_string())
        .arg("--out")
        .arg(&vval_png)
        .args([
            "--title",
            &format!(
                "Drop at {} rpm caught by the monitor: Vval (trip on sample {})",
                args.speed_rpm, trip.seq
            ),
        ])
        .output()
        .context("cannot run plot")?;
    if !plot.status.success() {
        bail!(
            "plot vval failed: {}",
            String::from_utf8_lossy(&plot.stderr)
        );
    }
    errln!(
        "demo: done. Captured drop log {} (touchdown analyze {} --rig {}), orbit plot {}, Vval plot {}",
        capture.display(),
        capture.display(),
        rig_path.display(),
        png.display(),
        vval_png.display()
    )?;
    if args.json {
        // replay's report says whether the rotor was re-levitated.
        let relevitated = std::fs::read_to_string(out.join("replay.log"))
            .is_ok_and(|t| t.contains("RELEVITATED at sample"));
        let report = serde_json::json!({
            "out": out.display().to_string(),
            "capture": capture.display().to_string(),
            "orbit_plot": png.display().to_string(),
            "vval_plot": vval_png.display().to_string(),
            "rig": rig_path.display().to_string(),
            "speed_rpm": args.speed_rpm,
            "danger_per_s": args.danger_per_s,
            "trip": {
                "bearing": a_name(&trip),
                "level": "relevitate",
                "seq": trip.seq,
                "t_s": trip.t_s,
                "vval_sliding_max": trip.value,
                "setpoint_per_s": trip.setpoint,
                "relevitated": relevitated,
            },
            "final_status": latest.as_ref().map(status_json),
        });
        outln!("{}", serde_json::to_string_pretty(&report)?)?;
    }
    if let Some(view) = view {
        errln!(
            "demo: the view stays up at {} with the monitor (reset, arm, ... with the token in {}); Ctrl-C to stop",
            view.url(),
            view.token_file().display()
        )?;
        while !INTERRUPTED.load(Ordering::Relaxed) && monitor.running() {
            std::thread::sleep(Duration::from_millis(100));
        }
        view.stop();
    }
    monitor.stop(Duration::from_secs(5));
    let _ = mon_log.join();
    Ok(())
}

/// The bearing an alert names.
fn a_name(a: &touchdown_feed::Alert) -> String {
    a.bearing_name().to_string()
}

/// The figures of [`status_line`] as JSON.
fn status_json(s: &touchdown_feed::Status) -> serde_json::Value {
    let bearings: Vec<serde_json::Value> = s
        .bearing
        .iter()
        .take(s.bearings as usize)
        .map(|b| {
            serde_json::json!({
                "name": b.name(),
                "vval_per_s": b.vval_per_s,
                "vval_max_per_s": b.vval_max_per_s,
                "danger": b.flags & bf::VVAL_DANGER != 0,
            })
        })
        .collect();
    serde_json::json!({
        "t_s": s.last_t_s,
        "tripped": s.flags & sf::TRIPPED != 0,
        "armed": s.flags & sf::ARMED != 0,
        "received": s.received,
        "bearings": bearings,
    })
}

fn status_line(s: &touchdown_feed::Status) -> String {
    let state = if s.flags & sf::TRIPPED != 0 {
        "TRIPPED"
    } else if s.flags & sf::ARMED != 0 {
        "armed"
    } else {
        "levitated, not armed"
    };
    if s.received == 0 {
        return "monitor up, waiting for samples".into();
    }
    let mut line = format!("t = {:.2} s  {state:<20}", s.last_t_s);
    for b in s.bearing.iter().take(s.bearings as usize) {
        line += &format!(
            "  {}: Vval {:6.1} /s (max {:6.1}){}",
            b.name(),
            b.vval_per_s,
            b.vval_max_per_s,
            if b.flags & bf::VVAL_DANGER != 0 {
                " DANGER"
            } else {
                ""
            }
        );
    }
    line
}
