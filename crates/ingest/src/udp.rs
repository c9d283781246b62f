//! `touchdown ingest udp`: `TDS1` datagrams ([`touchdown_feed::wire`]) from
//! a UDP socket into the sample feed.
//!
//! Each datagram is checked whole, then its samples are published in order
//! (each stamped with `sent_ns`) and the wake event is notified once per
//! datagram. The bridge never waits for a subscriber: the feed's
//! [`Backpressure::Discard`] drops a sample a full subscriber cannot take
//! (the monitor counts the gap). Loss before the bridge (the network, a full
//! socket buffer) shows as forward jumps of `seq`, counted in
//! [`Counters::missing`].

use crate::{Counters, Event, IngestError};
use std::net::{SocketAddr, UdpSocket};
use std::os::fd::AsRawFd;
use std::time::Duration;
use touchdown_feed::wire::{decode_samples, MAX_DATAGRAM};
use touchdown_feed::{Backpressure, SamplePublisher, ServiceNames};

/// The socket receive buffer asked for: some 0.4 s of 10 kHz single-sample
/// datagrams (the kernel caps it at `net.core.rmem_max`; [`UdpBridge::bind`]
/// reports what it got).
pub const RECEIVE_BUFFER: usize = 4 << 20;

/// How often a blocked receive looks at the stop flag and the report clock.
const POLL: Duration = Duration::from_millis(50);

/// A UDP socket bound for samples and the publisher they go to.
pub struct UdpBridge {
    socket: UdpSocket,
    addr: SocketAddr,
    publisher: SamplePublisher,
    _node: iceoryx2::node::Node<touchdown_feed::Ipc>,
    counters: Counters,
    buf: Vec<u8>,
    receive_buffer: usize,
}

impl UdpBridge {
    /// Binds `bind` (`HOST:PORT`; port 0 picks one) and opens the sample
    /// feed `names` as its one publisher.
    pub fn bind(bind: &str, names: &ServiceNames) -> Result<Self, IngestError> {
        let err = |what, error| IngestError::Socket {
            addr: bind.into(),
            what,
            error,
        };
        let socket = UdpSocket::bind(bind).map_err(|e| err("cannot bind", e))?;
        socket
            .set_read_timeout(Some(POLL))
            .map_err(|e| err("cannot set a receive timeout", e))?;
        let receive_buffer = set_receive_buffer(&socket, RECEIVE_BUFFER);
        let addr = socket
            .local_addr()
            .map_err(|e| err("cannot read its address", e))?;
        let node = touchdown_feed::node(
            &format!("touchdown-ingest-udp-{}", std::process::id()),
            false,
        )?;
        let publisher = SamplePublisher::new(&node, names, Backpressure::Discard)?;
        Ok(UdpBridge {
            socket,
            addr,
            publisher,
            _node: node,
            counters: Counters::default(),
            buf: vec![0; MAX_DATAGRAM + 1],
            receive_buffer,
        })
    }

    /// The bound address (the port chosen for port 0).
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// The socket's receive buffer as the kernel set it, bytes.
    pub fn receive_buffer(&self) -> usize {
        self.receive_buffer
    }

    /// What the bridge has received and published so far.
    pub fn counters(&self) -> &Counters {
        &self.counters
    }

    /// Receives and publishes until `stop()` says so, reporting every
    /// `report_every` (and once more at the end) through `on`.
    pub fn run(
        &mut self,
        report_every: Duration,
        stop: impl Fn() -> bool,
        mut on: impl FnMut(Event<'_>),
    ) -> Result<Counters, IngestError> {
        let period = report_every.as_nanos() as u64;
        let mut next_report = touchdown_feed::monotonic_ns().saturating_add(period);
        while !stop() {
            match self.socket.recv_from(&mut self.buf) {
                Ok((len, from)) => self.datagram(len, from, &mut on)?,
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock
                            | std::io::ErrorKind::TimedOut
                            | std::io::ErrorKind::Interrupted
                    ) =>
                {
                    // Quiet: pick up subscribers that appeared meanwhile.
                    self.publisher.update_connections()?;
                }
                Err(error) => {
                    return Err(IngestError::Socket {
                        addr: self.addr.to_string(),
                        what: "receive failed",
                        error,
                    })
                }
            }
            if period > 0 && touchdown_feed::monotonic_ns() >= next_report {
                next_report = touchdown_feed::monotonic_ns().saturating_add(period);
                on(Event::Report {
                    counters: &self.counters,
                    last: false,
                });
            }
        }
        on(Event::Report {
            counters: &self.counters,
            last: true,
        });
        Ok(self.counters)
    }

    /// One datagram of `len` bytes in `buf`.
    fn datagram(
        &mut self,
        len: usize,
        from: SocketAddr,
        on: &mut impl FnMut(Event<'_>),
    ) -> Result<(), IngestError> {
        self.counters.received += 1;
        let counters = &mut self.counters;
        let publisher = &self.publisher;
        let mut failed = None;
        let decoded = if len > MAX_DATAGRAM {
            Err(format!(
                "more than the {MAX_DATAGRAM} bytes of a UDP datagram"
            ))
        } else {
            decode_samples(&self.buf[..len], |s| {
                if failed.is_some() {
                    return;
                }
                counters.sequence(s.seq);
                match publisher.send_quiet(s) {
                    Ok(0) => counters.undelivered += 1,
                    Ok(_) => {}
                    Err(e) => failed = Some(e),
                }
                counters.published += 1;
            })
            .map_err(|e| e.to_string())
        };
        if let Some(e) = failed {
            return Err(e.into());
        }
        match decoded {
            Ok(0) => {}
            Ok(_) => self.publisher.wake()?,
            Err(why) => {
                self.counters.malformed += 1;
                on(Event::Malformed {
                    from: from.to_string(),
                    why,
                    counters: &self.counters,
                });
            }
        }
        Ok(())
    }
}

/// Asks for a receive buffer of `bytes`; returns what the kernel set.
fn set_receive_buffer(socket: &UdpSocket, bytes: usize) -> usize {
    let fd = socket.as_raw_fd();
    let want = libc::c_int::try_from(bytes).unwrap_or(libc::c_int::MAX);
    let size = std::mem::size_of::<libc::c_int>() as libc::socklen_t;
    // SAFETY: a valid socket and an int option of the size given.
    unsafe {
        libc::setsockopt(
            fd,
            libc::SOL_SOCKET,
            libc::SO_RCVBUF,
            (&want as *const libc::c_int).cast(),
            size,
        );
    }
    let mut got: libc::c_int = 0;
    let mut len = size;
    // SAFETY: a valid socket, an int out-parameter and its length.
    let r = unsafe {
        libc::getsockopt(
            fd,
            libc::SOL_SOCKET,
            libc::SO_RCVBUF,
            (&mut got as *mut libc::c_int).cast(),
            &mut len,
        )
    };
    if r == 0 {
        got.max(0) as usize
    } else {
        0
    }
}
