//! # touchdown-view: the live web view of running monitors
//!
//! A separate process from the monitor (`touchdown view`): it only
//! *subscribes* to a monitor's `samples`, `status` and `alerts` services,
//! so nothing it does (a slow page, a crash) can touch the monitor's sample
//! loop. Commands (reset, arm, ...) go to the monitor over its UNIX command
//! socket, exactly as `touchdown monitor reset` sends them, and only with
//! the view's token.
//!
//! ## Threads
//!
//! iceoryx2 ports are not `Send`, so each monitor's subscribers live on a
//! std thread of their own ([`source`]): it polls them every few
//! milliseconds, keeps the orbit trails, trends, alarm list and the
//! captured transient, and publishes a ready-serialised [`source::Snapshot`]
//! through a `tokio::sync::watch` channel. The HTTP side ([`server`], axum
//! on a single-threaded tokio runtime) only forwards those snapshots: to
//! `GET /api/state` and to every page over Server-Sent Events.
//!
//! ## Safe by default
//!
//! The server binds to loopback unless told otherwise. Commands need the
//! token ([`token`]) made at start, printed and written to a file only the
//! view's user can read; without it the page is read-only.
//!
//! # Example
//!
//! What the page draws of the shipped monitor config (configs/monitor.toml:
//! two backup bearings, a Vval danger setpoint of 120 1/s), read without
//! starting the view:
//!
//! ```
//! use touchdown_monitor::MonitorConfig;
//! use touchdown_view::MonitorSpec;
//!
//! let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs/monitor.toml");
//! let cfg = MonitorConfig::load(path.as_ref())?;
//! let spec = MonitorSpec::from_config(&cfg, "monitor.toml");
//! let details = spec.config.expect("a config");
//! let names: Vec<&str> = details.bearings.iter().map(|b| b.name.as_str()).collect();
//! assert_eq!(names, ["bb_left", "bb_right"]);
//! assert_eq!(details.vval_danger_per_s, 120.0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![warn(missing_docs)]

mod host;
mod server;
mod source;
mod token;

use std::net::SocketAddr;
use std::path::PathBuf;
use touchdown_feed::ServiceNames;
use touchdown_monitor::MonitorConfig;

/// An error of the view.
#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    /// The HTTP server cannot bind its address (in use, not allowed).
    #[error("cannot listen on {addr}: {error}")]
    Listen {
        /// The address asked for.
        addr: SocketAddr,
        /// The system's reason.
        error: std::io::Error,
    },
    /// The command token cannot be written to its file.
    #[error("token file {path}: {error}")]
    Token {
        /// The token file.
        path: PathBuf,
        /// The system's reason.
        error: std::io::Error,
    },
    /// A thread of the view (a monitor's source, the HTTP server) cannot be
    /// started, or stopped while starting.
    #[error("cannot start the {what} thread: {error}")]
    Thread {
        /// Which thread: `source` or `HTTP`.
        what: &'static str,
        /// The system's reason.
        error: std::io::Error,
    },
    /// A monitor's services cannot be subscribed to.
    #[error("monitor {label}: {error}")]
    Feed {
        /// The monitor, as the page calls it.
        label: String,
        /// The feed's reason.
        error: touchdown_feed::FeedError,
    },
    /// The view was given no monitor to show.
    #[error("no monitor to show: no service prefix and no monitor config given")]
    NoMonitor,
}

/// What the view knows of one monitor's bearing beyond its status message.
#[derive(Debug, Clone, PartialEq)]
pub struct BearingInfo {
    /// The bearing's name in the monitor's config.
    pub name: String,
    /// Index of its plane in the sample message.
    pub plane: usize,
    /// Radial clearance, m.
    pub clearance_m: f64,
}

/// A monitor to show.
#[derive(Debug, Clone)]
pub struct MonitorSpec {
    /// What the page calls it (its service prefix, or the config's file name).
    pub label: String,
    /// The names of its `samples`, `status` and `alerts` services.
    pub services: ServiceNames,
    /// Its command socket.
    pub socket: PathBuf,
    /// From its config: bearings (plane, clearance), setpoints and capture
    /// folder. Without a config the view shows plane `i` for bearing `i`,
    /// scales orbits to the data, and learns setpoints from alerts.
    pub config: Option<MonitorDetails>,
}

/// The parts of a monitor's config the page draws.
#[derive(Debug, Clone)]
pub struct MonitorDetails {
    /// The monitored backup bearings.
    pub bearings: Vec<BearingInfo>,
    /// The Vval alert setpoint, 1/s (`None`: no alert level).
    pub vval_alert_per_s: Option<f64>,
    /// The Vval danger setpoint, 1/s: the trip.
    pub vval_danger_per_s: f64,
    /// The Vvala alert setpoint, 1/s (`None`: none).
    pub vvala_alert_per_s: Option<f64>,
    /// The Vvala danger setpoint, 1/s (`None`: none).
    pub vvala_danger_per_s: Option<f64>,
    /// Where the monitor writes its captured drop logs (`None`: captures off).
    pub capture_dir: Option<PathBuf>,
    /// Span the monitor captures before its trigger, s.
    pub pre_trigger_s: f64,
    /// Span the monitor captures after its trigger, s.
    pub post_trigger_s: f64,
}

impl MonitorSpec {
    /// The monitor on service prefix `prefix`, with its default command
    /// socket.
    pub fn from_prefix(prefix: &str) -> Self {
        MonitorSpec {
            label: prefix.trim_end_matches('/').to_string(),
            services: ServiceNames::with_prefix(prefix),
            socket: touchdown_monitor::default_socket(prefix),
            config: None,
        }
    }

    /// The monitor that runs `cfg` (loaded from `path`).
    pub fn from_config(cfg: &MonitorConfig, label: &str) -> Self {
        let capture_on = cfg.capture.on != touchdown_monitor::CaptureOn::Never;
        MonitorSpec {
            label: label.to_string(),
            services: cfg.services.clone(),
            socket: cfg.commands.socket.clone(),
            config: Some(MonitorDetails {
                bearings: cfg
                    .bearings
                    .iter()
                    .map(|b| BearingInfo {
                        name: b.name.clone(),
                        plane: b.plane,
                        clearance_m: b.clearance_m,
                    })
                    .collect(),
                vval_alert_per_s: cfg.vval.alert_per_s,
                vval_danger_per_s: cfg.vval.danger_per_s,
                vvala_alert_per_s: cfg.vvala.as_ref().and_then(|v| v.alert_per_s),
                vvala_danger_per_s: cfg.vvala.as_ref().map(|v| v.danger_per_s),
                capture_dir: capture_on.then(|| cfg.capture.dir.clone()),
                pre_trigger_s: cfg.capture.pre_trigger_s,
                post_trigger_s: cfg.capture.post_trigger_s,
            }),
        }
    }
}

/// How to run the view.
#[derive(Debug, Clone)]
pub struct ViewOptions {
    /// Address to listen on (port 0: any free port).
    pub listen: SocketAddr,
    /// The monitors to show, in the page's order.
    pub monitors: Vec<MonitorSpec>,
    /// Where the command token is written (mode 0600).
    pub token_file: PathBuf,
    /// Names besides IP literals, `localhost` and this machine's host name
    /// that a request may give as its `Host` (see [`host`]).
    pub allowed_hosts: Vec<String>,
}

/// A running view: its sources' threads and the HTTP server's.
pub struct View {
    addr: SocketAddr,
    token: String,
    token_file: PathBuf,
    server: server::Server,
    sources: Vec<source::Source>,
}

impl View {
    /// Starts the sources and the server; returns once it listens.
    pub fn start(opts: ViewOptions) -> Result<View, ViewError> {
        if opts.monitors.is_empty() {
            return Err(ViewError::NoMonitor);
        }
        let token = token::generate().map_err(|error| ViewError::Token {
            path: opts.token_file.clone(),
            error,
        })?;
        token::write(&opts.token_file, &token).map_err(|error| ViewError::Token {
            path: opts.token_file.clone(),
            error,
        })?;
        // A view that does not start leaves no token behind.
        let started = Self::serve(&opts, &token);
        let (server, sources) = match started {
            Ok(s) => s,
            Err(e) => {
                let _ = std::fs::remove_file(&opts.token_file);
                return Err(e);
            }
        };
        Ok(View {
            addr: server.addr(),
            token,
            token_file: opts.token_file,
            server,
            sources,
        })
    }

    fn serve(
        opts: &ViewOptions,
        token: &str,
    ) -> Result<(server::Server, Vec<source::Source>), ViewError> {
        let mut sources = Vec::new();
        for (i, m) in opts.monitors.iter().enumerate() {
            match source::Source::start(i, m.clone()) {
                Ok(s) => sources.push(s),
                Err(e) => {
                    for s in sources {
                        s.stop();
                    }
                    return Err(e);
                }
            }
        }
        let hub = server::Hub {
            monitors: opts.monitors.clone(),
            snapshots: sources.iter().map(|s| s.subscribe()).collect(),
            token: token.to_string(),
            hosts: host::AllowedHosts::new(&opts.allowed_hosts),
        };
        match server::Server::start(opts.listen, hub) {
            Ok(server) => Ok((server, sources)),
            Err(e) => {
                for s in sources {
                    s.stop();
                }
                Err(e)
            }
        }
    }

    /// The address it listens on.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// The page's address, `http://ADDR/`.
    pub fn url(&self) -> String {
        format!("http://{}/", self.addr)
    }

    /// The command token.
    pub fn token(&self) -> &str {
        &self.token
    }

    /// Where the command token was written.
    pub fn token_file(&self) -> &std::path::Path {
        &self.token_file
    }

    /// Pages connected now.
    pub fn pages(&self) -> usize {
        self.server.pages()
    }

    /// The first source error, if a source thread stopped (its monitor's
    /// services could not be opened).
    pub fn source_error(&self) -> Option<String> {
        self.sources.iter().find_map(|s| s.error())
    }

    /// Stops the server and the sources, and removes the token file.
    pub fn stop(self) {
        self.server.stop();
        for s in self.sources {
            s.stop();
        }
        let _ = std::fs::remove_file(&self.token_file);
    }
}
