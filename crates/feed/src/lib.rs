//! # touchdown-feed: the live path's messages and services over iceoryx2
//!
//! docs/design.md section 4. Every message is `#[repr(C)]`, fixed size and free of
//! pointers, so iceoryx2 can hand it from one process to another in shared
//! memory without copying or serialising. Each message type carries a
//! `#[type_name("touchdown::<Type>/v<N>")]`: iceoryx2 compares the type name
//! *and* size and alignment of the payload when a service is opened, so a
//! peer built with another layout fails to connect
//! ([`FeedError::IncompatibleMessage`], naming both sides) instead of
//! misreading bytes. Whoever changes a message's layout bumps its version
//! ([`SAMPLE_TYPE`], [`ALERT_TYPE`], [`STATUS_TYPE`]).
//!
//! ## Services
//!
//! | default name | pattern | direction | what |
//! | --- | --- | --- | --- |
//! | `touchdown/samples` | publish-subscribe [`Sample`] | replay/DAQ -> monitor, viewers | one message per acquisition instant |
//! | `touchdown/wake` | event | sample publishers, the monitor's command thread -> monitor | "a sample (id 1) was sent / a command (id 2) was accepted" |
//! | `touchdown/alerts` | publish-subscribe [`Alert`] | monitor -> controller, loggers | alarm transitions with their details |
//! | `touchdown/relevitate` | event | monitor -> AMB controller | the wake-up to re-levitate (id 1) |
//! | `touchdown/status` | publish-subscribe [`Status`] | monitor -> dashboards, `monitor status` | periodic state |
//!
//! Commands to the monitor (reset, arm, inhibit, ...) do not travel over
//! iceoryx2: a publish-subscribe service says nothing about who sent a
//! message. They go over the monitor's UNIX socket, which knows its peer's
//! uid (`crates/monitor/src/commands.rs`).
//!
//! [`ServiceNames`] holds them; [`ServiceNames::with_prefix`] moves the whole
//! set (tests use a unique prefix each so they run in parallel).
//!
//! ## Why an extra "wake" event
//!
//! An iceoryx2 subscriber cannot block on its own: it can only poll. A
//! protection monitor that busy-polls burns a core for nothing at 10 kHz, so
//! every sample publisher notifies the `wake` event right after each send,
//! and the monitor blocks on its listener (a socket receive). That costs a
//! syscall per sample on each side (about 20 us round trip on a 2-core
//! machine) and almost no CPU between samples. A busy-poll mode can be built
//! on the same services (poll `receive()`); it trades a core for ~5 us.
//!
//! ## QoS, one function per service
//!
//! iceoryx2 treats the QoS given on open as a minimum requirement, so the
//! two sides must ask for the same. Each service here has exactly one
//! `open_*` function that both sides call, with the QoS in one place.
//!
//! Samples: safe overflow *off*, an 8192-sample subscriber buffer (0.8 s at
//! 10 kHz, 8 ms at 1 M samples/s). The publisher picks its back-pressure: a paced source
//! ([`Backpressure::Discard`]) never blocks its clock: a sample that finds a
//! full buffer is dropped, which the monitor sees as a sequence gap and
//! counts (docs/design.md section 2); an unpaced source
//! ([`Backpressure::Block`]) waits until the subscriber has room, so nothing
//! is lost. With safe overflow on, the *oldest* sample would be overwritten
//! instead; also a gap, but the publisher could never be lossless.
//!
//! ## Dead peers
//!
//! A peer that exits cleanly is seen at once (its notifier-dropped event,
//! [`event_id::PEER_DROPPED`]). A peer killed with SIGKILL leaves its
//! node, ports and shared memory behind; iceoryx2 notices only when some
//! process runs dead-node clean-up ([`cleanup_dead_nodes`]): then listeners
//! get [`event_id::PEER_DEAD`] and the resources are removed. The monitor
//! runs it at start (so a restart after `kill -9` just works) and on its
//! watchdog tick; independently, its feed watchdog reports a feed lost when
//! no sample arrives in time, dead peer or not.
//!
//! ## Example
//!
//! A sample of two planes, as a `TDS1` datagram ([`wire`]) and back:
//!
//! ```
//! use touchdown_feed::{wire, Sample};
//!
//! // Sequence 7 at t = 0.7 ms, 6000 rpm, AMB on, two planes.
//! let mut s = Sample::new(7, 0.7e-3, 6000.0, true, 2);
//! s.xy_m[0] = [12e-6, -3e-6];
//! s.xy_m[1] = [-8e-6, 5e-6];
//!
//! let mut datagram = Vec::new();
//! wire::encode_samples(&[s], &mut datagram);
//! assert_eq!(datagram.len(), wire::HEADER_BYTES + wire::SAMPLE_BYTES);
//!
//! let mut back = Vec::new();
//! let count = wire::decode_samples(&datagram, |d| back.push(d)).unwrap();
//! assert_eq!(count, 1);
//! assert_eq!(back[0].seq, 7);
//! assert!(back[0].amb_on());
//! assert_eq!(back[0].xy_m[1], [-8e-6, 5e-6]);
//! ```

#![warn(missing_docs)]

// `wire` is a namespace: the UDP datagram format (`wire::encode_samples`,
// `wire::MAX_DATAGRAM`).
mod latency;
mod msg;
pub mod wire;

pub use latency::{Histogram, BUCKET_NS};
pub use msg::{
    alert_kind, bearing_flags, command_kind, figure, level, name_field, name_str, sample_flags,
    status_flags, Alert, BearingStatus, Sample, Status, ALERT_TYPE, MAX_PLANES, NAME_LEN,
    SAMPLE_TYPE, STATUS_TYPE,
};

use iceoryx2::node::CleanupState;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::{event as ev, publish_subscribe as ps};
use std::time::Duration;

/// The iceoryx2 service flavour used throughout: inter-process, ports not
/// `Send` (each port lives on the thread that made it).
pub type Ipc = ipc::Service;
/// A publish-subscribe service of payload `T`.
pub type PubSub<T> = ps::PortFactory<Ipc, T, ()>;
/// An event service.
pub type Event = ev::PortFactory<Ipc>;

/// Ids of the events this crate's event services carry.
pub mod event_id {
    /// `wake`: a sample was sent on `samples`.
    pub const SAMPLE: usize = 1;
    /// `wake`: the monitor's command thread accepted a command (it is
    /// waiting in the monitor's own queue).
    pub const COMMAND: usize = 2;
    /// `relevitate`: re-levitate now (the alert message has the details).
    pub const RELEVITATE: usize = 1;
    /// Any event service: a notifier was dropped (its process exited cleanly
    /// or closed the port).
    pub const PEER_DROPPED: usize = 3;
    /// Any event service: a notifier's process died (seen after dead-node
    /// clean-up).
    pub const PEER_DEAD: usize = 4;
    /// Largest id in use. Kept small on purpose: a listener collects its
    /// events by sweeping one atomic counter per possible id on *every*
    /// wake-up (256 of them at iceoryx2's default: 11 % of the monitor's
    /// CPU at 10 kHz, measured with `perf record`).
    pub const MAX: usize = 4;
}

/// Subscriber buffer of the sample service: 0.8 s at 10 kHz, 8 ms at
/// 1 M samples/s: what a paced publisher that never waits
/// ([`Backpressure::Discard`]) needs to lose nothing across the few-ms
/// stalls a virtual machine's host inflicts on the monitor (`touchdown
/// bench live` measures it: 0.25 M samples/s without loss with 1024).
pub const SAMPLE_BUFFER: usize = 8192;
/// Alerts kept for late-joining subscribers.
pub const ALERT_HISTORY: usize = 16;

/// An iceoryx2 error kept as the source of a [`FeedError`]. Messages show it
/// as iceoryx2 names it (its variant, e.g.
/// `PublishSubscribeOpenError(IncompatibleAttributes)`).
pub type Iceoryx2Error = Box<dyn std::error::Error + Send + Sync + 'static>;

/// An error of the live path's IPC.
#[derive(Debug, thiserror::Error)]
pub enum FeedError {
    /// `name` is not a valid iceoryx2 service name.
    #[error("invalid iceoryx2 service name {name:?}: {source:?}")]
    ServiceName {
        /// The name as given.
        name: String,
        /// Why iceoryx2 refused it.
        source: Iceoryx2Error,
    },
    /// `name` is not a valid iceoryx2 node name.
    #[error("invalid iceoryx2 node name {name:?}")]
    NodeName {
        /// The name as given.
        name: String,
        /// Why iceoryx2 refused it.
        source: Iceoryx2Error,
    },
    /// iceoryx2 could not create the process's node.
    #[error("cannot create the iceoryx2 node: {0:?}")]
    Node(#[source] Iceoryx2Error),
    /// The service exists with another payload type name, size or alignment.
    #[error(
        "service {service:?} exists with another message type or layout than this program's \
         {expected} ({size} bytes): the peer runs a different touchdown version (or another \
         program uses the name). Run the same touchdown version on both sides, or choose \
         other service names"
    )]
    IncompatibleMessage {
        /// The service name.
        service: String,
        /// This program's type name of the payload ([`SAMPLE_TYPE`], ...).
        expected: &'static str,
        /// This program's payload size, bytes.
        size: usize,
        /// iceoryx2's refusal.
        source: Iceoryx2Error,
    },
    /// The service exists with another messaging pattern or QoS than asked
    /// for.
    #[error(
        "service {service:?} exists with incompatible settings (QoS): {source:?}. The peer runs \
         a different touchdown version, or another program uses the name"
    )]
    IncompatibleService {
        /// The service name.
        service: String,
        /// iceoryx2's refusal, naming the setting.
        source: Iceoryx2Error,
    },
    /// Opening or creating the service failed for another reason.
    #[error("cannot open service {service:?}: {source:?}")]
    Open {
        /// The service name.
        service: String,
        /// iceoryx2's error.
        source: Iceoryx2Error,
    },
    /// A port could not be created on an open service ([`port_error`]).
    #[error("cannot create a {port} on service {service:?}: {source:?}")]
    Port {
        /// The service name.
        service: String,
        /// "publisher", "subscriber", "notifier", "listener".
        port: &'static str,
        /// iceoryx2's error.
        source: Iceoryx2Error,
    },
    /// The service's one publisher (or notifier) is taken by a live process.
    #[error(
        "service {service:?} already has its {role}{holder}: one source per feed (a second \
         {role} would interleave with the first); stop the other one first"
    )]
    InUse {
        /// The service name.
        service: String,
        /// "publisher", "notifier".
        role: &'static str,
        /// ", pid N" of the process holding it, when it can be told.
        holder: String,
    },
    /// Sending, receiving or waiting on an open port failed.
    #[error("{what} on service {service:?} failed: {source:?}")]
    Io {
        /// The service name.
        service: String,
        /// "send", "receive", "wait", ... .
        what: &'static str,
        /// iceoryx2's error.
        source: Iceoryx2Error,
    },
    /// Polling an event listener's descriptor failed.
    #[error("poll on service \"event listener\" failed: {0}")]
    Poll(#[source] std::io::Error),
}

impl FeedError {
    /// [`FeedError::Io`]: `what` on `service` failed with iceoryx2's `e`.
    pub fn io<E: std::error::Error + Send + Sync + 'static>(
        service: &str,
        what: &'static str,
        e: E,
    ) -> Self {
        FeedError::Io {
            service: service.into(),
            what,
            source: Box::new(e),
        }
    }
}

/// The error of creating a `port` ("publisher", "subscriber", "notifier",
/// "listener") on `service`, for `map_err`:
/// `svc.subscriber_builder().create().map_err(port_error(name, "subscriber"))`.
pub fn port_error<'a, E: std::error::Error + Send + Sync + 'static>(
    service: &'a str,
    port: &'static str,
) -> impl FnOnce(E) -> FeedError + 'a {
    move |e| FeedError::Port {
        service: service.into(),
        port,
        source: Box::new(e),
    }
}

/// The names of the live path's services.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServiceNames {
    /// Publish-subscribe [`Sample`]: the feed.
    pub samples: String,
    /// Event: "a sample was sent / a command was accepted".
    pub wake: String,
    /// Publish-subscribe [`Alert`]: the monitor's alarm transitions.
    pub alerts: String,
    /// Event: the monitor's wake-up to the AMB controller to re-levitate.
    pub relevitate: String,
    /// Publish-subscribe [`Status`]: the monitor's periodic state.
    pub status: String,
}

/// Prefix of the default service names.
pub const DEFAULT_PREFIX: &str = "touchdown";

impl Default for ServiceNames {
    fn default() -> Self {
        ServiceNames::with_prefix(DEFAULT_PREFIX)
    }
}

impl ServiceNames {
    /// `<prefix>/samples`, `<prefix>/wake`, ... .
    pub fn with_prefix(prefix: &str) -> Self {
        let p = prefix.trim_end_matches('/');
        ServiceNames {
            samples: format!("{p}/samples"),
            wake: format!("{p}/wake"),
            alerts: format!("{p}/alerts"),
            relevitate: format!("{p}/relevitate"),
            status: format!("{p}/status"),
        }
    }
}

fn service_name(name: &str) -> Result<ServiceName, FeedError> {
    ServiceName::new(name).map_err(|e| FeedError::ServiceName {
        name: name.into(),
        source: Box::new(e),
    })
}

/// Creates an iceoryx2 node named `name`. `handle_signals`: whether
/// iceoryx2 WaitSets and `node.wait` report SIGINT/SIGTERM. touchdown's own
/// loops handle signals themselves and pass `false`.
pub fn node(name: &str, handle_signals: bool) -> Result<Node<Ipc>, FeedError> {
    let node_name = NodeName::new(name).map_err(|e| FeedError::NodeName {
        name: name.into(),
        source: Box::new(e),
    })?;
    NodeBuilder::new()
        .name(&node_name)
        .signal_handling_mode(if handle_signals {
            SignalHandlingMode::HandleTerminationRequests
        } else {
            SignalHandlingMode::Disabled
        })
        .create::<Ipc>()
        .map_err(|e| FeedError::Node(Box::new(e)))
}

/// Removes what dead nodes (processes killed without clean-up) left: their
/// ports in every service and their shared memory. Returns `(removed,
/// failed)`; a failure is a node of another user or one being cleaned by
/// another process.
pub fn cleanup_dead_nodes(node: &Node<Ipc>) -> (u64, u64) {
    let CleanupState {
        cleanups,
        failed_cleanups,
    } = node.try_cleanup_dead_nodes();
    (cleanups, failed_cleanups)
}

/// Lowers iceoryx2's own logging to errors unless `IOX2_LOG_LEVEL` says
/// otherwise (it warns about a missing config file on every start).
pub fn quiet_iceoryx2_logs() {
    set_log_level_from_env_or(LogLevel::Error);
}

/// Sorts a failed open of a publish-subscribe service: another payload type
/// or layout, other settings, or anything else.
fn pubsub_error(
    service: &str,
    expected: &'static str,
    size: usize,
    e: iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenOrCreateError,
) -> FeedError {
    use iceoryx2::service::builder::publish_subscribe::{
        PublishSubscribeOpenError as O, PublishSubscribeOpenOrCreateError as E,
    };
    let service = service.into();
    let source = Box::new(e);
    match e {
        E::PublishSubscribeOpenError(O::IncompatibleTypes) => FeedError::IncompatibleMessage {
            service,
            expected,
            size,
            source,
        },
        E::PublishSubscribeOpenError(
            O::IncompatibleMessagingPattern
            | O::IncompatibleAttributes
            | O::IncompatibleOverflowBehavior
            | O::DoesNotSupportRequestedMinBufferSize
            | O::DoesNotSupportRequestedMinHistorySize
            | O::DoesNotSupportRequestedMinSubscriberBorrowedSamples
            | O::DoesNotSupportRequestedAmountOfPublishers
            | O::DoesNotSupportRequestedAmountOfSubscribers
            | O::DoesNotSupportRequestedAmountOfNodes,
        ) => FeedError::IncompatibleService { service, source },
        _ => FeedError::Open { service, source },
    }
}

/// Sorts a failed open of an event service: other settings, or anything
/// else.
fn event_error(
    service: &str,
    e: iceoryx2::service::builder::event::EventOpenOrCreateError,
) -> FeedError {
    use iceoryx2::service::builder::event::{EventOpenError as O, EventOpenOrCreateError as E};
    let service = service.into();
    let source = Box::new(e);
    match e {
        E::EventOpenError(
            O::IncompatibleMessagingPattern
            | O::IncompatibleAttributes
            | O::IncompatibleDeadline
            | O::IncompatibleNotifierCreatedEvent
            | O::IncompatibleNotifierDroppedEvent
            | O::IncompatibleNotifierDeadEvent
            | O::DoesNotSupportRequestedAmountOfNotifiers
            | O::DoesNotSupportRequestedAmountOfListeners
            | O::DoesNotSupportRequestedMaxEventId
            | O::DoesNotSupportRequestedAmountOfNodes,
        ) => FeedError::IncompatibleService { service, source },
        _ => FeedError::Open { service, source },
    }
}

/// How long a service open is retried while another process is in the
/// middle of creating or removing it (a little over the shipped iceoryx2
/// config's 1 s creation timeout).
const TRANSIENT_OPEN_RETRY: Duration = Duration::from_millis(1500);

/// Runs `open` until it succeeds, fails for a reason that is not
/// `transient`, or [`TRANSIENT_OPEN_RETRY`] has passed.
///
/// Opening a service that another process (another uid of the rig's group)
/// is creating at that moment fails with `InsufficientPermissions`:
/// iceoryx2 writes a new service's static config owner-only and opens it
/// to the group only once it is complete. A service whose last user just
/// left is `IsMarkedForDestruction` until it is gone, and one created and
/// removed in quick succession is `SystemInFlux`. All three pass within
/// milliseconds; a protection monitor that started at the same instant as
/// a `monitor status` must not give up on them.
fn retry_transient<T, E>(
    mut open: impl FnMut() -> Result<T, E>,
    transient: impl Fn(&E) -> bool,
) -> Result<T, E> {
    let start = std::time::Instant::now();
    loop {
        match open() {
            Err(e) if transient(&e) && start.elapsed() < TRANSIENT_OPEN_RETRY => {
                std::thread::sleep(Duration::from_millis(5));
            }
            other => return other,
        }
    }
}

fn pubsub_transient(
    e: &iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenOrCreateError,
) -> bool {
    use iceoryx2::service::builder::publish_subscribe::{
        PublishSubscribeCreateError as C, PublishSubscribeOpenError as O,
        PublishSubscribeOpenOrCreateError as E,
    };
    matches!(
        e,
        E::SystemInFlux
            | E::PublishSubscribeOpenError(O::InsufficientPermissions | O::IsMarkedForDestruction)
            | E::PublishSubscribeCreateError(C::IsBeingCreatedByAnotherInstance)
    )
}

fn event_transient(e: &iceoryx2::service::builder::event::EventOpenOrCreateError) -> bool {
    use iceoryx2::service::builder::event::{
        EventCreateError as C, EventOpenError as O, EventOpenOrCreateError as E,
    };
    matches!(
        e,
        E::SystemInFlux
            | E::EventOpenError(O::InsufficientPermissions | O::IsMarkedForDestruction)
            | E::EventCreateError(C::IsBeingCreatedByAnotherInstance)
    )
}

macro_rules! open_pubsub {
    ($node:expr, $name:expr, $ty:ty, $tyname:expr, |$b:ident| $qos:expr) => {{
        let name = $name;
        let service = service_name(name)?;
        retry_transient(
            || {
                let $b = $node.service_builder(&service).publish_subscribe::<$ty>();
                $qos.open_or_create()
            },
            pubsub_transient,
        )
        .map_err(|e| pubsub_error(name, $tyname, std::mem::size_of::<$ty>(), e))
    }};
}

/// The `samples` service (both sides): safe overflow off (the publisher
/// chooses [`Backpressure`]), [`SAMPLE_BUFFER`] samples per subscriber, no
/// history (a sample is only worth something in time), **one publisher**
/// (a second source, a stray replay beside the DAQ, is refused instead of
/// interleaving its sequence with the first; [`SamplePublisher::new`]
/// removes a dead predecessor first) and 8 subscribers (the monitor and
/// viewers).
pub fn open_samples(node: &Node<Ipc>, name: &str) -> Result<PubSub<Sample>, FeedError> {
    open_pubsub!(node, name, Sample, SAMPLE_TYPE, |b| b
        .enable_safe_overflow(false)
        .subscriber_max_buffer_size(SAMPLE_BUFFER)
        .subscriber_max_borrowed_samples(4)
        .history_size(0)
        .max_publishers(1)
        .max_subscribers(8)
        .max_nodes(16))
}

/// The `alerts` service (both sides): safe overflow on (a slow logger never
/// holds up the monitor; it loses the oldest alerts instead), history of
/// [`ALERT_HISTORY`] alerts for a late-joining logger, one publisher (the
/// monitor).
pub fn open_alerts(node: &Node<Ipc>, name: &str) -> Result<PubSub<Alert>, FeedError> {
    open_pubsub!(node, name, Alert, ALERT_TYPE, |b| b
        .enable_safe_overflow(true)
        .subscriber_max_buffer_size(64)
        .history_size(ALERT_HISTORY)
        .max_publishers(1)
        .max_subscribers(16)
        .max_nodes(32))
}

/// The `status` service (both sides): safe overflow on, history 1, so a
/// `monitor status` that joins late gets the latest status at once; one
/// publisher: the one monitor of these services (a second monitor on the
/// same names is refused at start, naming the first one's pid).
pub fn open_status(node: &Node<Ipc>, name: &str) -> Result<PubSub<Status>, FeedError> {
    open_pubsub!(node, name, Status, STATUS_TYPE, |b| b
        .enable_safe_overflow(true)
        .subscriber_max_buffer_size(4)
        .history_size(1)
        .max_publishers(1)
        .max_subscribers(16)
        .max_nodes(32))
}

fn open_event(node: &Node<Ipc>, name: &str, max_notifiers: usize) -> Result<Event, FeedError> {
    let service = service_name(name)?;
    retry_transient(
        || {
            node.service_builder(&service)
                .event()
                .event_id_max_value(event_id::MAX)
                .notifier_dropped_event(EventId::new(event_id::PEER_DROPPED))
                .notifier_dead_event(EventId::new(event_id::PEER_DEAD))
                .max_notifiers(max_notifiers)
                .max_listeners(8)
                .max_nodes(32)
                .open_or_create()
        },
        event_transient,
    )
    .map_err(|e| event_error(name, e))
}

/// The `wake` event service (both sides): publishers of samples notify it
/// after each send, the monitor's command thread after each accepted
/// command; the monitor's sample loop blocks on it.
pub fn open_wake(node: &Node<Ipc>, name: &str) -> Result<Event, FeedError> {
    open_event(node, name, 16)
}

/// The `relevitate` event service (both sides). A controller waiting on it
/// also gets [`event_id::PEER_DEAD`] / [`event_id::PEER_DROPPED`] when its
/// monitor dies or exits: a protection channel that went away. One
/// notifier: only the monitor may wake a controller to re-levitate.
pub fn open_relevitate(node: &Node<Ipc>, name: &str) -> Result<Event, FeedError> {
    open_event(node, name, 1)
}

/// The pids of the processes whose nodes hold a publisher on `svc` (those
/// iceoryx2 can tell).
pub fn publisher_pids<T: std::fmt::Debug + ZeroCopySend>(svc: &PubSub<T>) -> Vec<i32> {
    let mut pids = vec![];
    svc.dynamic_config().list_publishers(|p| {
        if let Ok(pid) = p.node_id.pid::<Ipc>() {
            pids.push(pid.value());
        }
        CallbackProgression::Continue
    });
    pids
}

/// ", pid N" for an [`FeedError::InUse`] message.
fn holder_of(pids: &[i32]) -> String {
    match pids {
        [] => String::new(),
        [p] => format!(" (pid {p})"),
        _ => format!(" (pids {pids:?})"),
    }
}

/// Creates the one publisher a service admits. If it is taken, dead nodes
/// are cleaned up once (a predecessor killed with SIGKILL still holds it)
/// and it is tried again; a live holder is [`FeedError::InUse`], naming it.
pub fn sole_publisher<T: std::fmt::Debug + ZeroCopySend>(
    node: &Node<Ipc>,
    svc: &PubSub<T>,
    service: &str,
    create: impl Fn(
        &PubSub<T>,
    )
        -> Result<Publisher<Ipc, T, ()>, iceoryx2::port::publisher::PublisherCreateError>,
) -> Result<Publisher<Ipc, T, ()>, FeedError> {
    use iceoryx2::port::publisher::PublisherCreateError as E;
    match create(svc) {
        Ok(p) => return Ok(p),
        Err(E::ExceedsMaxSupportedPublishers) => {}
        Err(e) => return Err(port_error(service, "publisher")(e)),
    }
    cleanup_dead_nodes(node);
    create(svc).map_err(|e| match e {
        E::ExceedsMaxSupportedPublishers => FeedError::InUse {
            service: service.into(),
            role: "publisher",
            holder: holder_of(&publisher_pids(svc)),
        },
        e => port_error(service, "publisher")(e),
    })
}

/// What a sample publisher does when a subscriber's buffer is full.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Backpressure {
    /// Drop the sample for that subscriber (it sees a sequence gap); never
    /// block. For paced sources and real acquisition.
    Discard,
    /// Wait until the subscriber has room: lossless, but a stuck subscriber
    /// stalls the publisher. For unpaced replay and benchmarks.
    Block,
}

/// A sample loaned from a [`SamplePublisher`]'s shared memory
/// ([`SamplePublisher::loan`]).
pub type LoanedSample = iceoryx2::sample_mut::SampleMut<Ipc, Sample, ()>;

/// The sending side of the sample feed: a publisher plus the wake notifier.
pub struct SamplePublisher {
    publisher: Publisher<Ipc, Sample, ()>,
    notifier: iceoryx2::port::notifier::Notifier<Ipc>,
    service: String,
    // Keep the factories alive as long as the ports.
    _samples: PubSub<Sample>,
    _wake: Event,
}

impl SamplePublisher {
    /// Opens (or creates) the sample and wake services and a publisher and
    /// notifier on them. The sample service admits one publisher: while
    /// another live process publishes, this is [`FeedError::InUse`].
    pub fn new(
        node: &Node<Ipc>,
        names: &ServiceNames,
        backpressure: Backpressure,
    ) -> Result<Self, FeedError> {
        let samples = open_samples(node, &names.samples)?;
        let wake = open_wake(node, &names.wake)?;
        let strategy = match backpressure {
            Backpressure::Discard => BackpressureStrategy::DiscardData,
            Backpressure::Block => BackpressureStrategy::RetryUntilDelivered,
        };
        let publisher = sole_publisher(node, &samples, &names.samples, |svc| {
            svc.publisher_builder()
                .backpressure_strategy(strategy)
                .create()
        })?;
        let notifier = wake
            .notifier_builder()
            .default_event_id(EventId::new(event_id::SAMPLE))
            .create()
            .map_err(port_error(&names.wake, "notifier"))?;
        Ok(SamplePublisher {
            publisher,
            notifier,
            service: names.samples.clone(),
            _samples: samples,
            _wake: wake,
        })
    }

    /// Subscribers connected to the sample service right now.
    pub fn subscribers(&self) -> usize {
        self._samples.dynamic_config().number_of_subscribers()
    }

    /// Connects to subscribers that appeared since the last send.
    pub fn update_connections(&self) -> Result<(), FeedError> {
        self.publisher
            .update_connections()
            .map_err(|e| FeedError::io(&self.service, "connection update", e))
    }

    /// Sends one sample (its `sent_ns` is set to the monotonic clock just
    /// before the send) and notifies the wake event. Returns the number of
    /// subscribers it reached. Allocation-free.
    #[inline]
    pub fn send(&self, sample: Sample) -> Result<usize, FeedError> {
        let delivered = self.send_quiet(sample)?;
        self.wake()?;
        Ok(delivered)
    }

    /// Sends one sample without notifying the wake event. For bursts: send
    /// a batch quietly, then [`SamplePublisher::wake`] once. Keep batches
    /// well below [`SAMPLE_BUFFER`]: with [`Backpressure::Block`] a batch
    /// that fills a sleeping subscriber's buffer would wait for a wake-up
    /// that never comes (the monitor's tick would end it, late).
    #[inline]
    pub fn send_quiet(&self, mut sample: Sample) -> Result<usize, FeedError> {
        sample.sent_ns = monotonic_ns();
        self.publisher
            .send_copy(sample)
            .map_err(|e| FeedError::io(&self.service, "send", e))
    }

    /// Loans a sample in the publisher's shared memory, all zero (no planes,
    /// AMB flag off, speed NaN): the caller fills it in place and hands it
    /// to [`SamplePublisher::send_loaned`], so nothing is copied on the way
    /// to the subscribers. Dropping it unsent gives the memory back.
    #[inline]
    pub fn loan(&self) -> Result<LoanedSample, FeedError> {
        let uninit = self
            .publisher
            .loan_uninit()
            .map_err(|e| FeedError::io(&self.service, "loan", e))?;
        Ok(uninit.write_payload(Sample::new(0, 0.0, f64::NAN, false, 0)))
    }

    /// Sends a loaned sample (its `sent_ns` is set just before the send) and
    /// notifies the wake event, as [`SamplePublisher::send`] does. Returns
    /// the number of subscribers it reached.
    #[inline]
    pub fn send_loaned(&self, mut sample: LoanedSample) -> Result<usize, FeedError> {
        sample.payload_mut().sent_ns = monotonic_ns();
        let delivered = sample
            .send()
            .map_err(|e| FeedError::io(&self.service, "send", e))?;
        self.wake()?;
        Ok(delivered)
    }

    /// Notifies the wake event: "samples were sent".
    #[inline]
    pub fn wake(&self) -> Result<(), FeedError> {
        self.notifier
            .notify()
            .map(|_| ())
            .map_err(|e| FeedError::io(&self.service, "wake notification", e))
    }
}

/// Blocks until `listener` has a notification or `timeout` passes, then
/// collects what arrived (`on_event` once per event id, as iceoryx2's own
/// waits do) and returns how many ids fired (0: timed out or interrupted by
/// a signal, which the caller sees through its own flags).
///
/// The same as [`Listener::timed_wait`], at two syscalls per wake-up instead
/// of seven: iceoryx2's timed wait switches its socket to blocking mode and
/// sets a receive timeout on every call, then back to non-blocking to
/// empty it (`fcntl` x4, `setsockopt`, `recvfrom` x2). Here the socket stays
/// non-blocking: one `ppoll` on its descriptor waits, and
/// [`Listener::try_wait`] takes the notification (one `recvfrom`). At
/// 10 kHz that is the monitor's largest cost after the context switch
/// itself.
pub fn wait_for_events(
    listener: &Listener<Ipc>,
    timeout: Duration,
    on_event: impl FnMut(EventActivation),
) -> Result<u64, FeedError> {
    // SAFETY: the descriptor is only polled, never closed or kept: the
    // listener owns it and outlives this call.
    let fd = unsafe { listener.file_descriptor().native_handle() };
    let mut pfd = libc::pollfd {
        fd,
        events: libc::POLLIN,
        revents: 0,
    };
    let ts = libc::timespec {
        tv_sec: timeout.as_secs() as libc::time_t,
        tv_nsec: timeout.subsec_nanos() as libc::c_long,
    };
    // SAFETY: one valid pollfd, a valid timespec, no signal mask change.
    let r = unsafe { libc::ppoll(&mut pfd, 1, &ts, std::ptr::null()) };
    if r < 0 {
        let e = std::io::Error::last_os_error();
        if e.kind() == std::io::ErrorKind::Interrupted {
            return Ok(0);
        }
        return Err(FeedError::Poll(e));
    }
    if r == 0 {
        return Ok(0);
    }
    listener
        .try_wait(on_event)
        .map_err(|e| FeedError::io("event listener", "wait", e))
}

/// CLOCK_MONOTONIC in nanoseconds: one clock for every process on the
/// machine, so a sample's `sent_ns` and the receiver's clock compare.
#[inline]
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes the timespec we pass; CLOCK_MONOTONIC
    // always exists on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

#[cfg(test)]
mod tests;
