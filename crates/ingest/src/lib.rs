//! # touchdown-ingest: bridges into the sample feed
//!
//! For sources that cannot link `touchdown-feed` (or its C library): a
//! PLC-style controller or a DAQ on another machine that can only send UDP
//! ([`UdpBridge`], datagrams in the [`touchdown_feed::wire`] format), and
//! scripts or LabVIEW pipes that write CSV lines ([`run_stdin`], with the
//! drop log's column mapping of `touchdown analyze`).
//!
//! Both publish into `<prefix>/samples` (and notify `<prefix>/wake`) as a
//! paced source does: with [`touchdown_feed::Backpressure::Discard`], so a
//! slow or stuck subscriber never holds the bridge up; a sample it could not
//! take is a sequence gap the monitor counts. The bridge stamps `sent_ns`
//! when it publishes, so the monitor's latency figures start at the bridge.
//!
//! Nothing is taken in part: a malformed datagram or a CSV row with a bad
//! field is counted and reported, never published (the monitor sees the
//! missing slots as gaps).
//!
//! ## Example
//!
//! What a UDP sender puts in one datagram (`TDS1`, a little-endian `u32`
//! count, then the samples in the header's layout), and what the bridge
//! reads back out of it:
//!
//! ```
//! use touchdown_feed::{wire, Sample};
//!
//! let mut first = Sample::new(41, 0.0041, 6000.0, true, 2);
//! first.xy_m[0] = [12e-6, -3e-6];
//! let second = Sample::new(42, 0.0042, 6000.0, true, 2);
//! let mut datagram = Vec::new();
//! wire::encode_samples(&[first, second], &mut datagram);
//! assert_eq!(&datagram[..4], b"TDS1");
//!
//! let mut seen = Vec::new();
//! let count = wire::decode_samples(&datagram, |s| seen.push(s))?;
//! assert_eq!(count, 2);
//! assert_eq!((seen[0].seq, seen[0].xy_m[0]), (41, [12e-6, -3e-6]));
//! # Ok::<(), touchdown_feed::wire::WireError>(())
//! ```

#![warn(missing_docs)]

mod stdin;
mod udp;

pub use stdin::run_stdin;
pub use udp::{UdpBridge, RECEIVE_BUFFER};

use touchdown_feed::FeedError;

/// A failure of a bridge.
#[derive(Debug, thiserror::Error)]
pub enum IngestError {
    /// The sample feed (iceoryx2) refused to open its service or publish.
    #[error(transparent)]
    Feed(#[from] FeedError),
    /// A line of the CSV stream could not be read as a drop-log header or row.
    #[error(transparent)]
    Log(#[from] touchdown_droplog::LogError),
    /// The UDP socket could not be bound, configured or read.
    #[error("UDP socket {addr}: {what}: {error}")]
    Socket {
        /// The address the socket was to listen on (`host:port`).
        addr: String,
        /// The step that failed (`cannot bind`, `receive failed`, ...).
        what: &'static str,
        /// The operating system's error.
        error: std::io::Error,
    },
    /// The bridge's input or settings are unusable (a bad header, a bearing
    /// the feed does not carry); the message says what and where.
    #[error("{0}")]
    Input(String),
}

impl IngestError {
    /// Whether the error is the user's input (exit status 2) rather than the
    /// system (1).
    pub fn is_bad_input(&self) -> bool {
        match self {
            IngestError::Log(e) => e.is_bad_input(),
            IngestError::Input(_) => true,
            IngestError::Feed(_) | IngestError::Socket { .. } => false,
        }
    }
}

/// What a bridge has done so far.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counters {
    /// Datagrams (UDP) or data lines (stdin) received.
    pub received: u64,
    /// Of those, refused as malformed (none of their samples published).
    pub malformed: u64,
    /// Samples published.
    pub published: u64,
    /// Published samples that reached no subscriber (no monitor running).
    pub undelivered: u64,
    /// Missing sequence numbers: the sum of the forward jumps of `seq`
    /// beyond +1 (samples lost before the bridge, or refused rows).
    pub missing: u64,
    /// Samples whose `seq` did not go forward (a restarted source, or
    /// reordered datagrams); published as they are, the monitor reports a
    /// sequence restart.
    pub backwards: u64,
    /// The last sequence number published.
    pub last_seq: Option<u64>,
}

impl Counters {
    /// Counts `seq` as the next sample's.
    fn sequence(&mut self, seq: u64) {
        match self.last_seq {
            Some(last) if seq > last => self.missing += seq - last - 1,
            Some(_) => self.backwards += 1,
            None => {}
        }
        self.last_seq = Some(seq);
    }

    /// One line of text: the counters by name.
    pub fn text(&self) -> String {
        format!(
            "{} received, {} malformed (not published), {} samples published ({} reached no subscriber), {} missing in the sequence, {} went backwards, last seq {}",
            self.received,
            self.malformed,
            self.published,
            self.undelivered,
            self.missing,
            self.backwards,
            self.last_seq.map_or("-".into(), |s| s.to_string())
        )
    }
}

/// What a running bridge tells its caller.
#[derive(Debug)]
pub enum Event<'a> {
    /// The periodic report (and the last one, `last`, at the end).
    Report {
        /// The counters so far.
        counters: &'a Counters,
        /// Whether this is the final report, after the input ended or the
        /// bridge was stopped.
        last: bool,
    },
    /// Something was refused: where it came from (peer address or line
    /// number) and why.
    Malformed {
        /// Where the refused input came from: the peer's address (UDP) or
        /// `FILE line N` (stdin).
        from: String,
        /// Why it was refused.
        why: String,
        /// The counters, including this refusal.
        counters: &'a Counters,
    },
}
