//! Progress of a long run on standard error: an indicatif bar when
//! standard error is a terminal, plain lines otherwise (a log file, a
//! pipe, a batch job's output), or nothing.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::{IsTerminal, Write};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Seconds between progress lines on a standard error that is not a
/// terminal, unless told otherwise.
pub const PROGRESS_INTERVAL_S: f64 = 5.0;

/// How a long run shows its progress.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ProgressMode {
    /// Nothing.
    Off,
    /// A bar when standard error is a terminal, else a line at most every
    /// `interval` and one at the end.
    Auto {
        /// Time between lines on a standard error that is not a terminal.
        interval: Duration,
    },
}

impl ProgressMode {
    /// `Off` for `no_progress`, else `Auto` with a line every
    /// `interval_s` seconds ([`PROGRESS_INTERVAL_S`] when `None`).
    pub fn new(no_progress: bool, interval_s: Option<f64>) -> Self {
        if no_progress {
            return ProgressMode::Off;
        }
        let s = interval_s.unwrap_or(PROGRESS_INTERVAL_S);
        ProgressMode::Auto {
            interval: Duration::try_from_secs_f64(s)
                .unwrap_or(Duration::from_secs_f64(PROGRESS_INTERVAL_S)),
        }
    }
}

/// `true`: `Auto` with the default interval; `false`: `Off`.
impl From<bool> for ProgressMode {
    fn from(on: bool) -> Self {
        ProgressMode::new(!on, None)
    }
}

struct Lines {
    interval: Duration,
    last: Instant,
}

struct Counts {
    total: u64,
    done: u64,
    failed: u64,
    note: Option<String>,
    lines: Option<Lines>,
}

/// Progress of `total` tasks (runs, members): a bar, lines or nothing by
/// its [`ProgressMode`]. Safe to count from several threads.
pub struct Progress {
    /// What runs (`study`, `ensemble`): the first word of the lines.
    what: &'static str,
    /// The tasks' name in the lines (`runs`, `members`).
    unit: &'static str,
    start: Instant,
    bar: ProgressBar,
    counts: Mutex<Counts>,
}

impl Progress {
    /// Starts the clock on `total` tasks.
    pub fn new(what: &'static str, unit: &'static str, total: u64, mode: ProgressMode) -> Self {
        let (bar_on, lines) = match mode {
            ProgressMode::Off => (false, None),
            ProgressMode::Auto { interval } if !std::io::stderr().is_terminal() => (
                false,
                Some(Lines {
                    interval,
                    last: Instant::now(),
                }),
            ),
            ProgressMode::Auto { .. } => (true, None),
        };
        let bar = ProgressBar::with_draw_target(
            Some(total),
            if bar_on {
                ProgressDrawTarget::stderr()
            } else {
                ProgressDrawTarget::hidden()
            },
        );
        bar.set_style(
            ProgressStyle::with_template(&format!(
                "{{bar:40}} {{pos}}/{{len}} {unit}  {{per_sec}}  elapsed {{elapsed_precise}}  eta {{eta_precise}}  {{msg}}"
            ))
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        Progress {
            what,
            unit,
            start: Instant::now(),
            bar,
            counts: Mutex::new(Counts {
                total,
                done: 0,
                failed: 0,
                note: None,
                lines,
            }),
        }
    }

    fn counts(&self) -> std::sync::MutexGuard<'_, Counts> {
        match self.counts.lock() {
            Ok(c) => c,
            Err(p) => p.into_inner(),
        }
    }

    /// The bar's message: the note, then the failures if any.
    fn message(&self, c: &Counts) {
        let failed = (c.failed > 0).then(|| format!("{} failed", c.failed));
        let parts: Vec<&str> = c
            .note
            .iter()
            .map(String::as_str)
            .chain(failed.as_deref())
            .collect();
        self.bar.set_message(parts.join("  "));
    }

    /// Corrects the number of tasks, for a run whose count is known only
    /// as it goes (a calibration's optimiser that stops before its budget).
    pub fn set_total(&self, total: u64) {
        let mut c = self.counts();
        c.total = total;
        self.bar.set_length(total);
    }

    /// A figure of the run so far shown after the counts (on the bar, and
    /// at the end of each line: `..., best objective 0.0123`).
    pub fn set_note(&self, note: String) {
        let mut c = self.counts();
        c.note = Some(note);
        self.message(&c);
    }

    /// One task finished (`failed`: it failed).
    pub fn inc(&self, failed: bool) {
        let mut c = self.counts();
        c.done += 1;
        c.failed += u64::from(failed);
        if failed {
            self.message(&c);
        }
        self.bar.inc(1);
        let now = Instant::now();
        let due = c
            .lines
            .as_ref()
            .is_some_and(|l| now.duration_since(l.last) >= l.interval);
        if due && c.done < c.total {
            if let Some(l) = &mut c.lines {
                l.last = now;
            }
            self.line(&c);
        }
    }

    /// The end: clears the bar, or writes the last line.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
        let c = self.counts();
        if c.lines.is_some() {
            self.line(&c);
        }
    }

    /// `study: 12/40 runs done (30 %), 1 failed, 8.1 s elapsed, about 19 s left`
    /// (and `, NOTE` after it when there is a note).
    fn line(&self, c: &Counts) {
        let (done, failed, total) = (c.done, c.failed, c.total);
        let elapsed = self.start.elapsed().as_secs_f64();
        let percent = if total == 0 {
            100.0
        } else {
            100.0 * done as f64 / total as f64
        };
        let left = if done == 0 || done >= total {
            String::new()
        } else {
            let s = elapsed / done as f64 * (total - done) as f64;
            format!(", about {s:.0} s left")
        };
        let note = c.note.as_ref().map_or(String::new(), |n| format!(", {n}"));
        // A progress line that cannot be written must not stop the run.
        let _ = writeln!(
            std::io::stderr().lock(),
            "{}: {done}/{total} {} done ({percent:.0} %), {failed} failed, {elapsed:.1} s elapsed{left}{note}",
            self.what,
            self.unit,
        );
    }
}
