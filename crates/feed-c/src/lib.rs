//! # touchdown-feed-c: the live path for C and C++ programs
//!
//! A C ABI (`libtouchdown_feed.so` / `.a`, header `include/touchdown_feed.h`)
//! over `touchdown-feed`, so a DAQ or AMB controller written in C or C++
//! publishes samples zero-copy into the monitor's feed and waits on
//! relevitate without iceoryx2's own C/C++ bindings. The message structs
//! are `touchdown-feed`'s own (`#[repr(C)]`), written into the header by
//! cbindgen (`tests/header.rs` fails when the checked-in header is stale).
//! The contract in words: `docs/integration.md`.
//!
//! ## Conventions of the ABI
//!
//! * Every function that can fail returns an `int32_t`: [`TD_OK`], the
//!   non-error [`TD_NONE`] (nothing within the timeout, nothing new), or a
//!   negative `TD_ERR_*`; [`td_last_error`] then tells what and where.
//! * Handles are opaque pointers, made by `td_*_open` and given back with
//!   the matching `td_*_free` (NULL is accepted and ignored).
//! * A handle belongs to the thread that opened it: iceoryx2 ports are not
//!   thread-safe, so use (and free) each handle on one thread.
//! * No Rust panic crosses the boundary: each call catches one and returns
//!   [`TD_ERR_INTERNAL`].
//!
//! ## Example
//!
//! The calls a C DAQ loop makes, here from Rust (the `rlib` is the same
//! library): open the feed, loan a sample in shared memory, fill it, send
//! it, free the handle; a bad argument is a return code and a message.
//!
//! ```
//! use std::ffi::{CStr, CString};
//! use std::ptr;
//! use touchdown_feed::*;
//!
//! let prefix = CString::new(format!("td-doc-{}", std::process::id())).unwrap();
//! let mut publisher: *mut td_publisher = ptr::null_mut();
//! unsafe {
//!     // Backpressure 7 is neither discard nor block.
//!     assert_eq!(td_publisher_open(prefix.as_ptr(), 7, &mut publisher), TD_ERR_ARGUMENT);
//!     let message = CStr::from_ptr(td_last_error()).to_string_lossy();
//!     assert!(message.contains("backpressure 7"), "{message}");
//!
//!     assert_eq!(
//!         td_publisher_open(prefix.as_ptr(), TD_BACKPRESSURE_DISCARD, &mut publisher),
//!         TD_OK
//!     );
//!     let mut sample: *mut Sample = ptr::null_mut();
//!     assert_eq!(td_publisher_loan(publisher, &mut sample), TD_OK);
//!     (*sample).seq = 1;
//!     (*sample).t_s = 1e-4;
//!     (*sample).planes = 1;
//!     (*sample).xy_m[0] = [10e-6, -240e-6];
//!     let mut delivered = usize::MAX;
//!     assert_eq!(td_publisher_send(publisher, &mut delivered), TD_OK);
//!     assert_eq!(delivered, 0); // no monitor is listening here
//!     td_publisher_free(publisher);
//! }
//! ```

#![warn(missing_docs)]
// The opaque handles carry their C names (`td_publisher`, ...).
#![allow(non_camel_case_types)]

pub mod consts;

pub use consts::*;
pub use feed::{Alert, BearingStatus, Sample, Status};

use feed::{Backpressure, FeedError, Ipc, LoanedSample, ServiceNames};
use iceoryx2::node::Node;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::subscriber::Subscriber;
use std::cell::RefCell;
use std::ffi::{c_char, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::Duration;

/// Name of the iceoryx2 nodes this library makes.
const NODE_NAME: &str = "touchdown-feed-c";

/// A failed call: its return code and message.
struct Failure {
    code: i32,
    message: String,
}

impl Failure {
    fn new(code: i32, message: impl Into<String>) -> Self {
        Failure {
            code,
            message: message.into(),
        }
    }
}

impl From<FeedError> for Failure {
    fn from(e: FeedError) -> Self {
        let code = match e {
            FeedError::ServiceName { .. } | FeedError::NodeName { .. } => TD_ERR_ARGUMENT,
            FeedError::IncompatibleMessage { .. } | FeedError::IncompatibleService { .. } => {
                TD_ERR_INCOMPATIBLE
            }
            FeedError::InUse { .. } => TD_ERR_IN_USE,
            FeedError::Node(_) | FeedError::Open { .. } | FeedError::Port { .. } => TD_ERR_OPEN,
            FeedError::Io { .. } | FeedError::Poll(_) => TD_ERR_IO,
        };
        Failure::new(code, e.to_string())
    }
}

thread_local! {
    static LAST_ERROR: RefCell<CString> = RefCell::new(CString::default());
}

fn set_last_error(message: &str) {
    // A NUL inside a message would cut it; show it as a space instead.
    let text = CString::new(message.replace('\0', " ")).unwrap_or_default();
    LAST_ERROR.with(|e| *e.borrow_mut() = text);
}

/// Runs `f`, turning its error into the return code (and the thread's last
/// error) and a panic into [`TD_ERR_INTERNAL`].
fn guard(what: &str, f: impl FnOnce() -> Result<i32, Failure>) -> i32 {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(code)) => code,
        Ok(Err(failure)) => {
            set_last_error(&format!("{what}: {}", failure.message));
            failure.code
        }
        Err(panic) => {
            let why = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown cause".into());
            set_last_error(&format!("{what}: internal error (panic: {why})"));
            TD_ERR_INTERNAL
        }
    }
}

fn null(what: &str) -> Failure {
    Failure::new(TD_ERR_ARGUMENT, format!("{what} is NULL"))
}

/// The service names under `prefix` (NULL: the default `touchdown`).
///
/// # Safety
/// `prefix` is NULL or a NUL-terminated string.
unsafe fn names(prefix: *const c_char) -> Result<ServiceNames, Failure> {
    if prefix.is_null() {
        return Ok(ServiceNames::default());
    }
    // SAFETY: the caller passes a NUL-terminated string.
    let text = unsafe { CStr::from_ptr(prefix) }
        .to_str()
        .map_err(|_| Failure::new(TD_ERR_ARGUMENT, "the service prefix is not UTF-8"))?;
    if text.trim_end_matches('/').is_empty() {
        return Err(Failure::new(TD_ERR_ARGUMENT, "the service prefix is empty"));
    }
    Ok(ServiceNames::with_prefix(text))
}

fn node() -> Result<Node<Ipc>, Failure> {
    feed::quiet_iceoryx2_logs();
    Ok(feed::node(NODE_NAME, false)?)
}

/// Stores `value` boxed in `*out`.
///
/// # Safety
/// `out` is a valid pointer to write a pointer to (checked for NULL).
unsafe fn hand_out<T>(out: *mut *mut T, value: T) {
    // SAFETY: checked non-NULL by every caller before the work is done.
    unsafe { *out = Box::into_raw(Box::new(value)) };
}

/// Frees a handle made by [`hand_out`].
///
/// # Safety
/// `handle` is NULL or came from [`hand_out`] and is not used again.
unsafe fn free<T>(what: &str, handle: *mut T) {
    if handle.is_null() {
        return;
    }
    guard(what, || {
        // SAFETY: the caller's contract.
        drop(unsafe { Box::from_raw(handle) });
        Ok(TD_OK)
    });
}

/// The message of the last call on this thread that failed (one line, what
/// and where); "" if none has. The text stays valid until the next failing
/// call on this thread; copy it to keep it. Successful calls leave it.
#[no_mangle]
pub extern "C" fn td_last_error() -> *const c_char {
    LAST_ERROR.with(|e| e.borrow().as_ptr())
}

/// CLOCK_MONOTONIC in nanoseconds: the clock of `sent_ns`, `decided_ns`
/// and the status's times, the same in every process on the machine.
#[no_mangle]
pub extern "C" fn td_monotonic_ns() -> u64 {
    feed::monotonic_ns()
}

/// The sending side of the sample feed (opaque): a publisher on
/// `<prefix>/samples` and a notifier on `<prefix>/wake`.
pub struct td_publisher {
    // Dropped before the publisher that lent it.
    loan: Option<LoanedSample>,
    publisher: feed::SamplePublisher,
    _node: Node<Ipc>,
}

/// Opens the sample feed under `prefix` (NULL: `touchdown`) as its one
/// publisher, with `backpressure` `TD_BACKPRESSURE_DISCARD` (paced sources:
/// never block, a full buffer is a sequence gap) or `TD_BACKPRESSURE_BLOCK`
/// (wait for room: lossless). Creates the services if no monitor has yet.
/// `TD_ERR_IN_USE` while another live process publishes on the feed.
///
/// # Safety
/// `prefix` is NULL or a NUL-terminated string; `out` points to writable
/// storage for the handle.
#[no_mangle]
pub unsafe extern "C" fn td_publisher_open(
    prefix: *const c_char,
    backpressure: i32,
    out: *mut *mut td_publisher,
) -> i32 {
    guard("td_publisher_open", || {
        if out.is_null() {
            return Err(null("out"));
        }
        let backpressure = match backpressure {
            TD_BACKPRESSURE_DISCARD => Backpressure::Discard,
            TD_BACKPRESSURE_BLOCK => Backpressure::Block,
            other => {
                return Err(Failure::new(
                    TD_ERR_ARGUMENT,
                    format!(
                        "backpressure {other} is neither TD_BACKPRESSURE_DISCARD (0) nor \
                         TD_BACKPRESSURE_BLOCK (1)"
                    ),
                ))
            }
        };
        // SAFETY: the caller's contract.
        let names = unsafe { names(prefix) }?;
        let node = node()?;
        let publisher = feed::SamplePublisher::new(&node, &names, backpressure)?;
        // SAFETY: `out` checked above.
        unsafe {
            hand_out(
                out,
                td_publisher {
                    loan: None,
                    publisher,
                    _node: node,
                },
            )
        };
        Ok(TD_OK)
    })
}

/// Loans a sample in shared memory, all zero (`planes` 0, AMB flag off,
/// `speed_rpm` NaN), and stores its address in `*sample`: fill it in place,
/// then `td_publisher_send` sends it without a copy. One loan at a time
/// (`TD_ERR_STATE` for a second before the first is sent). The pointer is
/// valid until that send or `td_publisher_free`.
///
/// # Safety
/// `publisher` is a live handle of this thread; `sample` points to writable
/// storage for a pointer.
#[no_mangle]
pub unsafe extern "C" fn td_publisher_loan(
    publisher: *mut td_publisher,
    sample: *mut *mut Sample,
) -> i32 {
    guard("td_publisher_loan", || {
        // SAFETY: the caller's contract (NULL checked).
        let p = unsafe { publisher.as_mut() }.ok_or_else(|| null("publisher"))?;
        if sample.is_null() {
            return Err(null("sample"));
        }
        if p.loan.is_some() {
            return Err(Failure::new(
                TD_ERR_STATE,
                "a loaned sample is not sent yet (one loan at a time)",
            ));
        }
        let loan = p.loan.insert(p.publisher.loan()?);
        // SAFETY: checked above; the sample lives in shared memory until
        // it is sent or the handle freed.
        unsafe { *sample = loan.payload_mut() as *mut Sample };
        Ok(TD_OK)
    })
}

/// Sends the loaned sample (its `sent_ns` is set to `td_monotonic_ns()`
/// just before) and wakes the monitor. Stores in `*delivered` (if not NULL)
/// the number of subscribers it reached. `TD_ERR_STATE` without a loan.
///
/// # Safety
/// `publisher` is a live handle of this thread; `delivered` is NULL or
/// points to writable storage.
#[no_mangle]
pub unsafe extern "C" fn td_publisher_send(
    publisher: *mut td_publisher,
    delivered: *mut usize,
) -> i32 {
    guard("td_publisher_send", || {
        // SAFETY: the caller's contract (NULL checked).
        let p = unsafe { publisher.as_mut() }.ok_or_else(|| null("publisher"))?;
        let loan = p.loan.take().ok_or_else(|| {
            Failure::new(TD_ERR_STATE, "no loaned sample to send (td_publisher_loan)")
        })?;
        let n = p.publisher.send_loaned(loan)?;
        if !delivered.is_null() {
            // SAFETY: the caller's contract.
            unsafe { *delivered = n };
        }
        Ok(TD_OK)
    })
}

/// Sends a copy of `*sample` (its `sent_ns` set just before) and wakes the
/// monitor; `*delivered` as in `td_publisher_send`. For callers that keep
/// their own sample; `td_publisher_loan` + `td_publisher_send` save the
/// copy.
///
/// # Safety
/// `publisher` is a live handle of this thread; `sample` points to a
/// `td_sample`; `delivered` is NULL or points to writable storage.
#[no_mangle]
pub unsafe extern "C" fn td_publisher_send_copy(
    publisher: *mut td_publisher,
    sample: *const Sample,
    delivered: *mut usize,
) -> i32 {
    guard("td_publisher_send_copy", || {
        // SAFETY: the caller's contract (NULL checked).
        let p = unsafe { publisher.as_mut() }.ok_or_else(|| null("publisher"))?;
        // SAFETY: the caller's contract (NULL checked).
        let s = unsafe { sample.as_ref() }.ok_or_else(|| null("sample"))?;
        let n = p.publisher.send(*s)?;
        if !delivered.is_null() {
            // SAFETY: the caller's contract.
            unsafe { *delivered = n };
        }
        Ok(TD_OK)
    })
}

/// Stores in `*count` the number of subscribers on the sample feed now (1
/// once the monitor is there).
///
/// # Safety
/// `publisher` is a live handle of this thread; `count` points to writable
/// storage.
#[no_mangle]
pub unsafe extern "C" fn td_publisher_subscribers(
    publisher: *const td_publisher,
    count: *mut usize,
) -> i32 {
    guard("td_publisher_subscribers", || {
        // SAFETY: the caller's contract (NULL checked).
        let p = unsafe { publisher.as_ref() }.ok_or_else(|| null("publisher"))?;
        if count.is_null() {
            return Err(null("count"));
        }
        // SAFETY: checked above.
        unsafe { *count = p.publisher.subscribers() };
        Ok(TD_OK)
    })
}

/// Closes the publisher (an unsent loan is given back). NULL is ignored.
///
/// # Safety
/// `publisher` is NULL or a handle of `td_publisher_open`, not used again.
#[no_mangle]
pub unsafe extern "C" fn td_publisher_free(publisher: *mut td_publisher) {
    // SAFETY: the caller's contract.
    unsafe { free("td_publisher_free", publisher) }
}

/// The controller's side of `<prefix>/relevitate` (opaque): a listener.
pub struct td_relevitate {
    listener: Listener<Ipc>,
    _service: feed::Event,
    _node: Node<Ipc>,
}

/// Opens a listener on `<prefix>/relevitate` (NULL: `touchdown`). Open it
/// before the monitor could trip: a notification sent before is not seen.
///
/// # Safety
/// `prefix` is NULL or a NUL-terminated string; `out` points to writable
/// storage for the handle.
#[no_mangle]
pub unsafe extern "C" fn td_relevitate_open(
    prefix: *const c_char,
    out: *mut *mut td_relevitate,
) -> i32 {
    guard("td_relevitate_open", || {
        if out.is_null() {
            return Err(null("out"));
        }
        // SAFETY: the caller's contract.
        let names = unsafe { names(prefix) }?;
        let node = node()?;
        let service = feed::open_relevitate(&node, &names.relevitate)?;
        let listener = service.listener_builder().create().map_err(|e| {
            Failure::new(
                TD_ERR_OPEN,
                format!("listener on {:?}: {e:?}", names.relevitate),
            )
        })?;
        // SAFETY: `out` checked above.
        unsafe {
            hand_out(
                out,
                td_relevitate {
                    listener,
                    _service: service,
                    _node: node,
                },
            )
        };
        Ok(TD_OK)
    })
}

/// The `TD_FIRED_*` bit of an event id of `relevitate`.
fn fired_bit(id: usize) -> u32 {
    match id {
        feed::event_id::RELEVITATE => TD_FIRED_RELEVITATE,
        feed::event_id::PEER_DROPPED | feed::event_id::PEER_DEAD => TD_FIRED_MONITOR_GONE,
        _ => 0,
    }
}

/// Stores `fired` and turns it into the return code.
///
/// # Safety
/// `out` points to writable storage (checked for NULL by the caller).
unsafe fn report_fired(fired: u32, out: *mut u32) -> i32 {
    // SAFETY: the caller's contract.
    unsafe { *out = fired };
    if fired == 0 {
        TD_NONE
    } else {
        TD_OK
    }
}

/// Waits up to `timeout_ns` for relevitate (or the monitor going away):
/// `TD_OK` with the `TD_FIRED_*` bits of what arrived in `*fired`, or
/// `TD_NONE` (and 0) when nothing did in time or a signal interrupted the
/// wait. Make this the idle wait between two control cycles (timeout: up
/// to the next cycle's deadline), so the controller is awake when the
/// notification comes. Two system calls per wake-up.
///
/// # Safety
/// `relevitate` is a live handle of this thread; `fired` points to writable
/// storage.
#[no_mangle]
pub unsafe extern "C" fn td_relevitate_wait(
    relevitate: *mut td_relevitate,
    timeout_ns: u64,
    fired: *mut u32,
) -> i32 {
    guard("td_relevitate_wait", || {
        // SAFETY: the caller's contract (NULL checked).
        let r = unsafe { relevitate.as_ref() }.ok_or_else(|| null("relevitate"))?;
        if fired.is_null() {
            return Err(null("fired"));
        }
        let mut bits = 0u32;
        feed::wait_for_events(&r.listener, Duration::from_nanos(timeout_ns), |e| {
            bits |= fired_bit(e.id.as_value())
        })?;
        // SAFETY: checked above.
        Ok(unsafe { report_fired(bits, fired) })
    })
}

/// Takes what arrived without waiting: `TD_OK` with the `TD_FIRED_*` bits
/// in `*fired`, or `TD_NONE` (and 0). For a control loop that checks once
/// per cycle (one system call).
///
/// # Safety
/// `relevitate` is a live handle of this thread; `fired` points to writable
/// storage.
#[no_mangle]
pub unsafe extern "C" fn td_relevitate_poll(
    relevitate: *mut td_relevitate,
    fired: *mut u32,
) -> i32 {
    guard("td_relevitate_poll", || {
        // SAFETY: the caller's contract (NULL checked).
        let r = unsafe { relevitate.as_ref() }.ok_or_else(|| null("relevitate"))?;
        if fired.is_null() {
            return Err(null("fired"));
        }
        let mut bits = 0u32;
        r.listener
            .try_wait(|e| bits |= fired_bit(e.id.as_value()))
            .map_err(|e| Failure::new(TD_ERR_IO, format!("relevitate poll: {e:?}")))?;
        // SAFETY: checked above.
        Ok(unsafe { report_fired(bits, fired) })
    })
}

/// Closes the listener. NULL is ignored.
///
/// # Safety
/// `relevitate` is NULL or a handle of `td_relevitate_open`, not used
/// again.
#[no_mangle]
pub unsafe extern "C" fn td_relevitate_free(relevitate: *mut td_relevitate) {
    // SAFETY: the caller's contract.
    unsafe { free("td_relevitate_free", relevitate) }
}

/// A subscriber on `<prefix>/alerts` (opaque).
pub struct td_alerts {
    subscriber: Subscriber<Ipc, Alert, ()>,
    _service: feed::PubSub<Alert>,
    _node: Node<Ipc>,
}

/// A subscriber on `<prefix>/status` (opaque).
pub struct td_status_reader {
    subscriber: Subscriber<Ipc, Status, ()>,
    _service: feed::PubSub<Status>,
    _node: Node<Ipc>,
}

/// Opens a subscriber on `<prefix>/alerts` (NULL: `touchdown`). It gets
/// the last `TD_ALERT_HISTORY` alerts published before it joined, then
/// every new one (a reader more than 64 behind loses the oldest).
///
/// # Safety
/// `prefix` is NULL or a NUL-terminated string; `out` points to writable
/// storage for the handle.
#[no_mangle]
pub unsafe extern "C" fn td_alerts_open(prefix: *const c_char, out: *mut *mut td_alerts) -> i32 {
    guard("td_alerts_open", || {
        if out.is_null() {
            return Err(null("out"));
        }
        // SAFETY: the caller's contract.
        let names = unsafe { names(prefix) }?;
        let node = node()?;
        let service = feed::open_alerts(&node, &names.alerts)?;
        let subscriber = service.subscriber_builder().create().map_err(|e| {
            Failure::new(
                TD_ERR_OPEN,
                format!("subscriber on {:?}: {e:?}", names.alerts),
            )
        })?;
        // SAFETY: `out` checked above.
        unsafe {
            hand_out(
                out,
                td_alerts {
                    subscriber,
                    _service: service,
                    _node: node,
                },
            )
        };
        Ok(TD_OK)
    })
}

/// Receives one message: `Some` of a copy, `None` when none is waiting.
fn receive<T: Copy + std::fmt::Debug + iceoryx2::prelude::ZeroCopySend>(
    subscriber: &Subscriber<Ipc, T, ()>,
    what: &str,
) -> Result<Option<T>, Failure> {
    subscriber
        .receive()
        .map(|s| s.map(|s| *s))
        .map_err(|e| Failure::new(TD_ERR_IO, format!("receive on {what}: {e:?}")))
}

/// Receives everything waiting and keeps the newest.
fn receive_latest<T: Copy + std::fmt::Debug + iceoryx2::prelude::ZeroCopySend>(
    subscriber: &Subscriber<Ipc, T, ()>,
    what: &str,
) -> Result<Option<T>, Failure> {
    let mut latest = None;
    while let Some(m) = receive(subscriber, what)? {
        latest = Some(m);
    }
    Ok(latest)
}

/// Copies `value` to `*out` and turns it into the return code.
///
/// # Safety
/// `out` points to writable storage (checked for NULL by the caller).
unsafe fn report<T>(value: Option<T>, out: *mut T) -> i32 {
    match value {
        Some(v) => {
            // SAFETY: the caller's contract.
            unsafe { *out = v };
            TD_OK
        }
        None => TD_NONE,
    }
}

/// Copies the oldest alert not read yet to `*alert`: `TD_OK`, or `TD_NONE`
/// when there is none (then `*alert` is untouched). Read them in order to
/// see every transition.
///
/// # Safety
/// `alerts` is a live handle of this thread; `alert` points to writable
/// storage for a `td_alert`.
#[no_mangle]
pub unsafe extern "C" fn td_alerts_next(alerts: *mut td_alerts, alert: *mut Alert) -> i32 {
    guard("td_alerts_next", || {
        // SAFETY: the caller's contract (NULL checked).
        let a = unsafe { alerts.as_ref() }.ok_or_else(|| null("alerts"))?;
        if alert.is_null() {
            return Err(null("alert"));
        }
        let got = receive(&a.subscriber, "alerts")?;
        // SAFETY: checked above.
        Ok(unsafe { report(got, alert) })
    })
}

/// Copies the newest alert not read yet to `*alert`, skipping older unread
/// ones: `TD_OK`, or `TD_NONE` when there is none.
///
/// # Safety
/// `alerts` is a live handle of this thread; `alert` points to writable
/// storage for a `td_alert`.
#[no_mangle]
pub unsafe extern "C" fn td_alerts_latest(alerts: *mut td_alerts, alert: *mut Alert) -> i32 {
    guard("td_alerts_latest", || {
        // SAFETY: the caller's contract (NULL checked).
        let a = unsafe { alerts.as_ref() }.ok_or_else(|| null("alerts"))?;
        if alert.is_null() {
            return Err(null("alert"));
        }
        let got = receive_latest(&a.subscriber, "alerts")?;
        // SAFETY: checked above.
        Ok(unsafe { report(got, alert) })
    })
}

/// Closes the alert subscriber. NULL is ignored.
///
/// # Safety
/// `alerts` is NULL or a handle of `td_alerts_open`, not used again.
#[no_mangle]
pub unsafe extern "C" fn td_alerts_free(alerts: *mut td_alerts) {
    // SAFETY: the caller's contract.
    unsafe { free("td_alerts_free", alerts) }
}

/// Opens a subscriber on `<prefix>/status` (NULL: `touchdown`); the
/// monitor's latest status is there at once (history 1).
///
/// # Safety
/// `prefix` is NULL or a NUL-terminated string; `out` points to writable
/// storage for the handle.
#[no_mangle]
pub unsafe extern "C" fn td_status_open(
    prefix: *const c_char,
    out: *mut *mut td_status_reader,
) -> i32 {
    guard("td_status_open", || {
        if out.is_null() {
            return Err(null("out"));
        }
        // SAFETY: the caller's contract.
        let names = unsafe { names(prefix) }?;
        let node = node()?;
        let service = feed::open_status(&node, &names.status)?;
        let subscriber = service.subscriber_builder().create().map_err(|e| {
            Failure::new(
                TD_ERR_OPEN,
                format!("subscriber on {:?}: {e:?}", names.status),
            )
        })?;
        // SAFETY: `out` checked above.
        unsafe {
            hand_out(
                out,
                td_status_reader {
                    subscriber,
                    _service: service,
                    _node: node,
                },
            )
        };
        Ok(TD_OK)
    })
}

/// Copies the newest status not read yet to `*status`: `TD_OK`, or
/// `TD_NONE` when no new one came since the last call (the monitor sends
/// `status_rate_hz` a second; `count` and `sent_ns` tell them apart).
///
/// # Safety
/// `reader` is a live handle of this thread; `status` points to writable
/// storage for a `td_status`.
#[no_mangle]
pub unsafe extern "C" fn td_status_latest(
    reader: *mut td_status_reader,
    status: *mut Status,
) -> i32 {
    guard("td_status_latest", || {
        // SAFETY: the caller's contract (NULL checked).
        let r = unsafe { reader.as_ref() }.ok_or_else(|| null("reader"))?;
        if status.is_null() {
            return Err(null("status"));
        }
        let got = receive_latest(&r.subscriber, "status")?;
        // SAFETY: checked above.
        Ok(unsafe { report(got, status) })
    })
}

/// Closes the status subscriber. NULL is ignored.
///
/// # Safety
/// `reader` is NULL or a handle of `td_status_open`, not used again.
#[no_mangle]
pub unsafe extern "C" fn td_status_free(reader: *mut td_status_reader) {
    // SAFETY: the caller's contract.
    unsafe { free("td_status_free", reader) }
}
