//! The soak's feed process (`touchdown bench soak-feed`, hidden): publishes
//! the plan's samples at its sampling rate, slot `k` at `t0 + k / fs`, and
//! keeps its counters in a file both processes map, so the supervisor knows
//! exactly which slots it sent even after a SIGKILL.

use super::plan::{Content, Plan};
use crate::error::bail;
use crate::{BenchError, Result};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};
use touchdown_feed::{monotonic_ns, Backpressure, SamplePublisher, ServiceNames};

/// How to run the soak's feed process (`touchdown bench soak-feed`, which
/// `bench soak` starts).
#[derive(Debug, Clone)]
pub struct SoakFeedOptions {
    /// The plan (JSON, written by `touchdown bench soak`).
    pub plan: PathBuf,
    /// The shared counter file.
    pub counters: PathBuf,
    /// Start the sequence at 0 (a restarted source).
    pub restart_seq: bool,
    /// Otherwise seq = slot - this (the offset of the feed before: the
    /// sequence goes on counting slots across the restart).
    pub seq_offset: u64,
}

/// Indices of the shared counters.
pub mod counter {
    /// 1 once the feed has chosen its first slot.
    pub const READY: usize = 0;
    pub const FIRST_SLOT: usize = 1;
    /// seq = slot - OFFSET.
    pub const OFFSET: usize = 2;
    /// Slot + 1 of the sample being sent (stored before the send).
    pub const IN_FLIGHT: usize = 3;
    /// Slot + 1 of the last sample sent (stored after the send).
    pub const DONE: usize = 4;
    pub const SENT: usize = 5;
    /// CLOCK_MONOTONIC of slot 0, ns, as this feed used it.
    pub const T0: usize = 6;
    /// Set by the supervisor while it stalls the feed (and a moment after):
    /// lateness then is injected.
    pub const STALL_INJECTED: usize = 7;
    /// Episodes of sends later than the plan's `late_ns` that the
    /// supervisor did not inject (the feed process starved of CPU).
    pub const LATE_EPISODES: usize = 8;
    /// The latest of those sends, ns after its due time.
    pub const LATE_MAX_NS: usize = 9;
    /// The slot of that send.
    pub const LATE_MAX_SLOT: usize = 10;
    pub const LEN: usize = 16;
}

/// Counters in a file mapped shared by the feed and the supervisor: plain
/// atomics in the page cache, no system call per update, and whatever the
/// feed stored survives its SIGKILL.
pub struct Counters {
    ptr: *mut AtomicU64,
}

impl Counters {
    /// Maps `path` (created zeroed if `create`).
    pub fn open(path: &Path, create: bool) -> Result<Self> {
        use std::os::fd::AsRawFd;
        let f = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(create)
            .truncate(create)
            .open(path)
            .map_err(|source| BenchError::CounterFile {
                path: path.to_path_buf(),
                source,
            })?;
        let len = counter::LEN * 8;
        f.set_len(len as u64)?;
        // SAFETY: a fresh shared mapping of a file of `len` bytes; the
        // mapping outlives the descriptor, which may close.
        let p = unsafe {
            libc::mmap(
                std::ptr::null_mut(),
                len,
                libc::PROT_READ | libc::PROT_WRITE,
                libc::MAP_SHARED,
                f.as_raw_fd(),
                0,
            )
        };
        if p == libc::MAP_FAILED {
            bail!(
                "cannot map {}: {}",
                path.display(),
                std::io::Error::last_os_error()
            );
        }
        Ok(Counters { ptr: p.cast() })
    }

    fn at(&self, i: usize) -> &AtomicU64 {
        assert!(i < counter::LEN);
        // SAFETY: `i` is inside the page-aligned mapping of LEN u64s, which
        // lives as long as self; AtomicU64 has u64's layout.
        unsafe { &*self.ptr.add(i) }
    }

    pub fn get(&self, i: usize) -> u64 {
        self.at(i).load(Ordering::Acquire)
    }

    pub fn set(&self, i: usize, v: u64) {
        self.at(i).store(v, Ordering::Release)
    }
}

impl Drop for Counters {
    fn drop(&mut self) {
        // SAFETY: unmapping our own mapping once.
        unsafe { libc::munmap(self.ptr.cast(), counter::LEN * 8) };
    }
}

/// The soak's feed process: publishes the plan's samples until killed
/// (returns only on an error). A late episode (sends later than the plan's
/// `late_ns` the supervisor did not inject) is told to `note` when it ends.
pub fn run_soak_feed(args: &SoakFeedOptions, note: &mut dyn FnMut(&str)) -> Result<()> {
    // SAFETY: prctl(2) on this process only. A supervisor that dies
    // (SIGKILL, say) takes its feed with it.
    unsafe { libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL) };
    let text = std::fs::read_to_string(&args.plan).map_err(|source| BenchError::PlanFile {
        path: args.plan.clone(),
        source,
    })?;
    let plan: Plan = serde_json::from_str(&text).map_err(|source| BenchError::PlanJson {
        path: args.plan.clone(),
        source,
    })?;
    let counters = Counters::open(&args.counters, false)?;
    touchdown_feed::quiet_iceoryx2_logs();
    let node = touchdown_feed::node(
        &format!("touchdown-soak-feed-{}", std::process::id()),
        false,
    )?;
    touchdown_feed::cleanup_dead_nodes(&node);
    let names = ServiceNames::with_prefix(&plan.prefix);
    let publisher = SamplePublisher::new(&node, &names, Backpressure::Discard)?;
    // Wait briefly for the monitor, so the first samples are not sent before
    // it is connected; a DAQ does not wait for long.
    let waited = Instant::now();
    while publisher.subscribers() == 0 && waited.elapsed() < Duration::from_secs(2) {
        std::thread::sleep(Duration::from_millis(5));
    }
    publisher.update_connections()?;
    std::thread::sleep(Duration::from_millis(20));
    let content = Content::new(&plan);
    let period_ns = 1e9 / plan.fs_hz;
    let now = monotonic_ns();
    // The first feed of a run starts its clock: slot 0 is now.
    let t0_ns = if plan.t0_ns == 0 { now } else { plan.t0_ns };
    let due = |slot: u64| t0_ns + (slot as f64 * period_ns) as u64;
    let mut slot = if now <= t0_ns {
        0
    } else {
        ((now - t0_ns) as f64 / period_ns).ceil() as u64
    };
    if slot < args.seq_offset {
        return Err(BenchError::SeqOffset {
            offset: args.seq_offset,
            first_slot: slot,
        });
    }
    let offset = if args.restart_seq {
        slot
    } else {
        args.seq_offset
    };
    counters.set(counter::FIRST_SLOT, slot);
    counters.set(counter::OFFSET, offset);
    counters.set(counter::DONE, slot);
    counters.set(counter::IN_FLIGHT, slot);
    counters.set(counter::T0, t0_ns);
    counters.set(counter::READY, 1);
    // SAFETY: prctl(PR_SET_TIMERSLACK) on the calling thread only.
    unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, 1u64, 0u64, 0u64, 0u64) };
    let mut sent = 0u64;
    let (mut late_episodes, mut late_max, mut was_late) = (0u64, 0u64, false);
    let mut episode = (0u64, 0u64);
    loop {
        touchdown_replay::sleep_until(due(slot));
        let late = monotonic_ns().saturating_sub(due(slot));
        let is_late = late > plan.late_ns && counters.get(counter::STALL_INJECTED) == 0;
        if is_late {
            if !was_late {
                late_episodes += 1;
                counters.set(counter::LATE_EPISODES, late_episodes);
            }
            if late > late_max {
                late_max = late;
                counters.set(counter::LATE_MAX_NS, late_max);
                counters.set(counter::LATE_MAX_SLOT, slot);
            }
        }
        if is_late {
            if !was_late {
                episode = (slot, 0);
            }
            episode.1 = episode.1.max(late);
        } else if was_late {
            note(&format!(
                "soak feed: late by up to {:.1} ms at slots {}..{} (t = {:.3} s)",
                episode.1 as f64 * 1e-6,
                episode.0,
                slot,
                episode.0 as f64 / plan.fs_hz
            ));
        }
        was_late = is_late;
        let mut s = content.sample(slot);
        s.seq = slot - offset;
        s.t_s = s.seq as f64 / plan.fs_hz;
        counters.set(counter::IN_FLIGHT, slot + 1);
        publisher.send(s)?;
        sent += 1;
        counters.set(counter::SENT, sent);
        counters.set(counter::DONE, slot + 1);
        slot += 1;
    }
}
