//! The HTTP side: axum on a single-threaded tokio runtime of its own thread.
//!
//! | route | what |
//! | --- | --- |
//! | `GET /` | the page (assets embedded in the binary: rig networks are offline) |
//! | `GET /api/state` | one JSON snapshot: per monitor and bearing |
//! | `GET /api/events` | Server-Sent Events: `frame` (~40/s per monitor), `alerts`, `transient` |
//! | `POST /api/command` | `{"monitor": i, "command": "reset"}` with the token header |
//! | `GET /captures/{monitor}/{file}` | a drop log the monitor captured at the last trip |
//!
//! Every route first checks the request's `Host` header
//! ([`AllowedHosts`](crate::host::AllowedHosts)): a name the view does not
//! know gets `421 Misdirected Request`, so a page of another site cannot
//! read or command the view through DNS rebinding.

use crate::host::AllowedHosts;
use crate::source::Snapshot;
use crate::{token, MonitorSpec, ViewError};
use axum::extract::{Path, Request, State};
use axum::http::{header, HeaderMap, StatusCode};
use axum::middleware::{self, Next};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::serve::ListenerExt;
use axum::{Json, Router};
use futures_util::stream::{self, Stream, StreamExt};
use serde_json::json;
use std::convert::Infallible;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Duration;
use tokio::sync::watch;

/// What the server serves: the monitors and their snapshots.
pub struct Hub {
    /// The monitors, in the page's order.
    pub monitors: Vec<MonitorSpec>,
    /// Each monitor's snapshots, in the same order.
    pub snapshots: Vec<watch::Receiver<Arc<Snapshot>>>,
    /// The command token a request must carry to send a command.
    pub token: String,
    /// The `Host` names a request may give.
    pub hosts: AllowedHosts,
}

struct App {
    hub: Hub,
    pages: Arc<AtomicUsize>,
}

/// The running server.
pub struct Server {
    addr: SocketAddr,
    shutdown: Option<tokio::sync::oneshot::Sender<()>>,
    thread: Option<std::thread::JoinHandle<()>>,
    pages: Arc<AtomicUsize>,
}

const INDEX_HTML: &str = include_str!("../assets/index.html");
const APP_JS: &str = include_str!("../assets/app.js");
const STYLE_CSS: &str = include_str!("../assets/style.css");
const UPLOT_JS: &str = include_str!("../assets/uplot/uPlot.iife.min.js");
const UPLOT_CSS: &str = include_str!("../assets/uplot/uPlot.min.css");
const UPLOT_LICENSE: &str = include_str!("../assets/uplot/LICENSE");

/// How long a command waits for the monitor's answer.
const COMMAND_TIMEOUT: Duration = Duration::from_secs(2);

impl Server {
    /// Binds `addr` (so a taken port is an error here, at start) and serves
    /// on a thread of its own.
    pub fn start(addr: SocketAddr, hub: Hub) -> Result<Server, ViewError> {
        let listen = |error| ViewError::Listen { addr, error };
        let std_listener = std::net::TcpListener::bind(addr).map_err(listen)?;
        std_listener.set_nonblocking(true).map_err(listen)?;
        let bound = std_listener.local_addr().map_err(listen)?;
        let runtime = tokio::runtime::Builder::new_current_thread()
            .enable_io()
            .enable_time()
            .build()
            .map_err(|error| ViewError::Thread {
                what: "HTTP runtime",
                error,
            })?;
        let pages = Arc::new(AtomicUsize::new(0));
        let app = Arc::new(App {
            hub,
            pages: pages.clone(),
        });
        let (shutdown, stopped) = tokio::sync::oneshot::channel::<()>();
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        let thread = std::thread::Builder::new()
            .name("view-http".into())
            .spawn(move || {
                runtime.block_on(async move {
                    let listener = match tokio::net::TcpListener::from_std(std_listener) {
                        Ok(l) => {
                            let _ = ready_tx.send(Ok(()));
                            // Each event goes out when written: without
                            // TCP_NODELAY a small event behind another one
                            // waits for the page's delayed ACK (up to 40 ms
                            // on Linux), a trip's frame too.
                            l.tap_io(|tcp| {
                                let _ = tcp.set_nodelay(true);
                            })
                        }
                        Err(e) => {
                            let _ = ready_tx.send(Err(e));
                            return;
                        }
                    };
                    let _ = axum::serve(listener, router(app))
                        .with_graceful_shutdown(async move {
                            let _ = stopped.await;
                        })
                        .await;
                })
            })
            .map_err(|error| ViewError::Thread {
                what: "HTTP",
                error,
            })?;
        match ready_rx.recv() {
            Ok(Ok(())) => {}
            Ok(Err(error)) => return Err(ViewError::Listen { addr, error }),
            Err(_) => {
                return Err(ViewError::Thread {
                    what: "HTTP",
                    error: std::io::Error::other("it stopped at start"),
                })
            }
        }
        Ok(Server {
            addr: bound,
            shutdown: Some(shutdown),
            thread: Some(thread),
            pages,
        })
    }

    /// The address the server listens on (the port chosen, if 0 was asked).
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Pages connected to the event stream now.
    pub fn pages(&self) -> usize {
        self.pages.load(Ordering::Relaxed)
    }

    /// Stops serving (open event streams end) and joins the thread.
    pub fn stop(mut self) {
        if let Some(s) = self.shutdown.take() {
            let _ = s.send(());
        }
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn router(app: Arc<App>) -> Router {
    Router::new()
        .route(
            "/",
            get(|| async { asset("text/html; charset=utf-8", INDEX_HTML) }),
        )
        .route(
            "/assets/app.js",
            get(|| async { asset("text/javascript; charset=utf-8", APP_JS) }),
        )
        .route(
            "/assets/style.css",
            get(|| async { asset("text/css; charset=utf-8", STYLE_CSS) }),
        )
        .route(
            "/assets/uPlot.iife.min.js",
            get(|| async { asset("text/javascript; charset=utf-8", UPLOT_JS) }),
        )
        .route(
            "/assets/uPlot.min.css",
            get(|| async { asset("text/css; charset=utf-8", UPLOT_CSS) }),
        )
        .route(
            "/assets/uPlot.LICENSE.txt",
            get(|| async { asset("text/plain; charset=utf-8", UPLOT_LICENSE) }),
        )
        .route("/api/state", get(state))
        .route("/api/events", get(events))
        .route("/api/command", post(command))
        .route("/captures/{monitor}/{file}", get(capture))
        .layer(middleware::from_fn_with_state(app.clone(), check_host))
        .with_state(app)
}

/// Answers only requests whose `Host` the view knows (DNS rebinding).
async fn check_host(State(app): State<Arc<App>>, req: Request, next: Next) -> Response {
    let host = req
        .headers()
        .get(header::HOST)
        .and_then(|v| v.to_str().ok());
    match host {
        Some(h) if app.hub.hosts.allows(h) => next.run(req).await,
        Some(h) => refuse(
            StatusCode::MISDIRECTED_REQUEST,
            format!(
                "host {h:?} is not this view's: open it by its IP address, as localhost, \
                 or by a name given with `touchdown view --allow-host NAME`"
            ),
        ),
        None => refuse(
            StatusCode::BAD_REQUEST,
            "the request has no Host header".into(),
        ),
    }
}

fn asset(content_type: &'static str, body: &'static str) -> Response {
    (
        [
            (header::CONTENT_TYPE, content_type),
            (header::CACHE_CONTROL, "no-cache"),
        ],
        body,
    )
        .into_response()
}

async fn state(State(app): State<Arc<App>>) -> Response {
    let monitors: Vec<serde_json::Value> = app
        .hub
        .snapshots
        .iter()
        .map(|rx| rx.borrow().state.clone())
        .collect();
    Json(json!({ "monitors": monitors })).into_response()
}

/// Counts a connected page while its event stream lives.
struct PageGuard(Arc<AtomicUsize>);

impl PageGuard {
    fn new(pages: Arc<AtomicUsize>) -> Self {
        pages.fetch_add(1, Ordering::Relaxed);
        PageGuard(pages)
    }
}

impl Drop for PageGuard {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::Relaxed);
    }
}

/// One page's event stream.
struct Stream1 {
    rxs: Vec<watch::Receiver<Arc<Snapshot>>>,
    alerts: Vec<u64>,
    transient: Vec<u64>,
    first: bool,
    _page: PageGuard,
}

async fn events(State(app): State<Arc<App>>) -> Sse<impl Stream<Item = Result<Event, Infallible>>> {
    let n = app.hub.snapshots.len();
    let labels: Vec<String> = app.hub.monitors.iter().map(|m| m.label.clone()).collect();
    let hello = json!({ "monitors": labels }).to_string();
    let st = Stream1 {
        rxs: app.hub.snapshots.clone(),
        alerts: vec![u64::MAX; n],
        transient: vec![u64::MAX; n],
        first: true,
        _page: PageGuard::new(app.pages.clone()),
    };
    let updates = stream::unfold(st, |mut st| async move {
        // The monitor whose snapshot changed (`changed()` marks it seen;
        // the others are asked with `has_changed()`).
        let mut woke = None;
        if !st.first {
            let (res, index) = {
                let waits = st.rxs.iter_mut().map(|r| Box::pin(r.changed()));
                let (res, index, rest) = futures_util::future::select_all(waits).await;
                drop(rest);
                (res, index)
            };
            // A source that stopped ends the stream (the page reconnects).
            res.ok()?;
            woke = Some(index);
        }
        let first = std::mem::replace(&mut st.first, false);
        let mut out = Vec::new();
        for (i, rx) in st.rxs.iter_mut().enumerate() {
            if !first && woke != Some(i) && !rx.has_changed().unwrap_or(false) {
                continue;
            }
            let snap = rx.borrow_and_update().clone();
            // The frame first: it carries the trip, which the page shows
            // before it draws the alarm list and the transient.
            out.push(Event::default().event("frame").data(&*snap.frame));
            if snap.alerts_version != st.alerts[i] {
                st.alerts[i] = snap.alerts_version;
                out.push(Event::default().event("alerts").data(&*snap.alerts));
            }
            if snap.transient_version != st.transient[i] {
                st.transient[i] = snap.transient_version;
                out.push(Event::default().event("transient").data(format!(
                    "{{\"monitor\":{i},\"transient\":{}}}",
                    snap.transient
                )));
            }
        }
        Some((stream::iter(out.into_iter().map(Ok)), st))
    })
    .flatten();
    let hello = stream::once(async move { Ok(Event::default().event("hello").data(hello)) });
    Sse::new(hello.chain(updates)).keep_alive(KeepAlive::default())
}

#[derive(serde::Deserialize)]
struct CommandRequest {
    monitor: usize,
    command: String,
}

fn refuse(status: StatusCode, error: String) -> Response {
    (status, Json(json!({ "ok": false, "error": error }))).into_response()
}

async fn command(
    State(app): State<Arc<App>>,
    headers: HeaderMap,
    Json(req): Json<CommandRequest>,
) -> Response {
    let given = headers.get(token::HEADER).and_then(|v| v.to_str().ok());
    match given {
        None => {
            return refuse(
                StatusCode::UNAUTHORIZED,
                "commands need the view's token (printed by `touchdown view` at start and \
                 written to its token file); the page is read-only without it"
                    .into(),
            )
        }
        Some(t) if !token::matches(t, &app.hub.token) => {
            return refuse(
                StatusCode::FORBIDDEN,
                "wrong token: use the one this view printed at its start".into(),
            )
        }
        Some(_) => {}
    }
    let Some(spec) = app.hub.monitors.get(req.monitor) else {
        return refuse(
            StatusCode::BAD_REQUEST,
            format!(
                "no monitor {} (this view shows {})",
                req.monitor,
                app.hub.monitors.len()
            ),
        );
    };
    if touchdown_feed::command_kind::parse(&req.command).is_none() {
        return refuse(
            StatusCode::BAD_REQUEST,
            format!(
                "unknown command {:?}: reset, arm, disarm, inhibit or uninhibit",
                req.command
            ),
        );
    }
    let socket = spec.socket.clone();
    let name = req.command.clone();
    let sent = tokio::task::spawn_blocking(move || {
        touchdown_monitor::send_command(&socket, &name, COMMAND_TIMEOUT)
    })
    .await;
    match sent {
        Ok(Ok(reply)) => Json(json!({ "ok": true, "reply": reply })).into_response(),
        Ok(Err(e)) => refuse(StatusCode::BAD_GATEWAY, e.to_string()),
        Err(e) => refuse(StatusCode::INTERNAL_SERVER_ERROR, e.to_string()),
    }
}

async fn capture(
    State(app): State<Arc<App>>,
    Path((monitor, file)): Path<(usize, String)>,
) -> Response {
    let not_found = |why: String| refuse(StatusCode::NOT_FOUND, why);
    let (Some(spec), Some(rx)) = (
        app.hub.monitors.get(monitor),
        app.hub.snapshots.get(monitor),
    ) else {
        return not_found(format!("no monitor {monitor}"));
    };
    // Only the drop logs found for the last trip, by exact name.
    if !rx.borrow().captures.contains(&file) {
        return not_found(format!(
            "{file:?} is not a capture of monitor {monitor}'s last trip"
        ));
    }
    let Some(dir) = crate::source::capture_dir(spec) else {
        return not_found(format!("monitor {monitor} has no capture folder"));
    };
    let path = dir.join(&file);
    match tokio::task::spawn_blocking(move || std::fs::read(path)).await {
        Ok(Ok(bytes)) => (
            [
                (header::CONTENT_TYPE, "text/csv; charset=utf-8".to_string()),
                (
                    header::CONTENT_DISPOSITION,
                    format!("attachment; filename=\"{file}\""),
                ),
            ],
            bytes,
        )
            .into_response(),
        Ok(Err(e)) => not_found(format!("{file}: {e}")),
        Err(e) => refuse(StatusCode::INTERNAL_SERVER_ERROR, e.to_string()),
    }
}
