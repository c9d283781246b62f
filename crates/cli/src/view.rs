//! `touchdown view`: the live web view of running monitors (the library is
//! `touchdown_view`; this parses the options and prints where it serves).

use crate::Failure;
use anyhow::anyhow;
use clap::Args;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;
use touchdown_monitor::MonitorConfig;
use touchdown_view::{MonitorSpec, View, ViewOptions};

#[derive(Args, Debug)]
pub struct ViewArgs {
    /// Address to serve the page on. Loopback by default: another address
    /// shows the rig to the network (commands still need the token).
    #[arg(long, value_name = "ADDR", default_value = "127.0.0.1:8080")]
    pub listen: SocketAddr,
    /// Service prefix of a monitor to show (repeatable). Without its config
    /// the view assumes bearing i on plane i, draws orbits without the
    /// clearance circle and learns the setpoints from alerts.
    #[arg(long, value_name = "PREFIX")]
    pub prefix: Vec<String>,
    /// Config of a monitor to show (repeatable): its services, command
    /// socket, bearings' planes and clearances, setpoints and capture folder.
    #[arg(long, value_name = "FILE")]
    pub config: Vec<PathBuf>,
    /// Where to write the command token (mode 0600). Default:
    /// $XDG_RUNTIME_DIR/touchdown-view-<port>.token, or that name in the
    /// current folder.
    #[arg(long, value_name = "FILE")]
    pub token_file: Option<PathBuf>,
    /// A DNS name the page may be opened by (repeatable). IP addresses,
    /// localhost and this machine's host name always work; any other name
    /// in a request's Host header is refused (421), so a page of another
    /// site cannot reach the view through DNS rebinding.
    #[arg(long, value_name = "NAME")]
    pub allow_host: Vec<String>,
}

static STOP: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_: libc::c_int) {
    STOP.store(true, Ordering::Relaxed);
}

/// The monitors `--config` and `--prefix` name (the default prefix when
/// neither is given).
pub fn monitors(configs: &[PathBuf], prefixes: &[String]) -> anyhow::Result<Vec<MonitorSpec>> {
    let mut out = Vec::new();
    for path in configs {
        let cfg = MonitorConfig::load(path)?;
        out.push(MonitorSpec::from_config(&cfg, &label_of(path, &cfg)));
    }
    for p in prefixes {
        if p.trim_end_matches('/').is_empty() {
            return Err(anyhow!("--prefix {p:?}: empty"));
        }
        out.push(MonitorSpec::from_prefix(p));
    }
    if out.is_empty() {
        out.push(MonitorSpec::from_prefix(touchdown_feed::DEFAULT_PREFIX));
    }
    Ok(out)
}

/// A config's monitor is called by its status service's prefix.
fn label_of(path: &Path, cfg: &MonitorConfig) -> String {
    cfg.services
        .status
        .strip_suffix("/status")
        .map_or_else(|| path.display().to_string(), str::to_string)
}

/// The default token file for a view on `listen`.
pub fn default_token_file(listen: &SocketAddr) -> PathBuf {
    let dir = std::env::var_os("XDG_RUNTIME_DIR")
        .map(PathBuf::from)
        .filter(|d| d.is_dir())
        .unwrap_or_else(|| PathBuf::from("."));
    dir.join(format!("touchdown-view-{}.token", listen.port()))
}

/// Prints where `view` serves, its token and its monitors.
pub fn announce(view: &View, monitors: &[MonitorSpec]) -> anyhow::Result<()> {
    errln!("view: serving {}", view.url())?;
    if !view.addr().ip().is_loopback() {
        errln!(
            "view: WARNING: {} is not a loopback address: anyone on that network can watch (commands still need the token)",
            view.addr()
        )?;
    }
    errln!(
        "view: command token {} (also in {}, readable by this user only); without it the page is read-only",
        view.token(),
        view.token_file().display()
    )?;
    for (i, m) in monitors.iter().enumerate() {
        errln!(
            "view: monitor {i}: {} (status {}, commands {}{})",
            m.label,
            m.services.status,
            m.socket.display(),
            if m.config.is_some() {
                ""
            } else {
                "; no config: planes assumed, clearance unknown"
            }
        )?;
    }
    Ok(())
}

pub fn run(args: &ViewArgs) -> Result<(), Failure> {
    touchdown_feed::quiet_iceoryx2_logs();
    let monitors = monitors(&args.config, &args.prefix)?;
    for name in &args.allow_host {
        if name.is_empty() || name.contains([':', '/', ' ', '[', ']']) {
            return Err(anyhow!(
                "--allow-host {name:?}: give a DNS name without scheme or port \
                 (e.g. rig-view.plant.local)"
            )
            .into());
        }
    }
    let token_file = args
        .token_file
        .clone()
        .unwrap_or_else(|| default_token_file(&args.listen));
    let view = View::start(ViewOptions {
        listen: args.listen,
        monitors: monitors.clone(),
        token_file,
        allowed_hosts: args.allow_host.clone(),
    })
    .map_err(|e| Failure {
        status: 1,
        error: e.into(),
    })?;
    // SAFETY: the handler only stores to an atomic (async-signal-safe).
    unsafe {
        libc::signal(libc::SIGINT, on_signal as *const () as libc::sighandler_t);
        libc::signal(libc::SIGTERM, on_signal as *const () as libc::sighandler_t);
    }
    announce(&view, &monitors)?;
    // The URL on standard output, for scripts.
    outln!("{}", view.url())?;
    crate::output::flush()?;
    while !STOP.load(Ordering::Relaxed) {
        if let Some(e) = view.source_error() {
            view.stop();
            return Err(Failure {
                status: 1,
                error: anyhow!("view stopped: {e}"),
            });
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    errln!("view: stopping")?;
    view.stop();
    Ok(())
}
