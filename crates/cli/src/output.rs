//! The command's standard output and standard error.
//!
//! `println!` panics when the write fails (a full disk behind
//! `> report.json`, a closed pipe with SIGPIPE ignored): exit status 101 and
//! a backtrace instead of a message. Every line the subcommands print goes
//! through [`outln!`], [`out!`], [`errln!`] and [`err!`] here instead, which
//! return a [`WriteError`] naming the stream and the command whose output it
//! was (exit status 1, the system failing). [`note`] is for the live
//! commands' progress lines, which must never stop a monitor or a replay:
//! a failed note is dropped.

use std::fmt;
use std::io::Write;
use std::sync::OnceLock;

/// A write to standard output or standard error failed.
#[derive(Debug, thiserror::Error)]
#[error("cannot write the output of `touchdown {command}` to {stream}: {error}")]
pub struct WriteError {
    /// The subcommand (`analyze`, `rig check`, ...).
    pub command: String,
    /// `standard output` or `standard error`.
    pub stream: &'static str,
    pub error: std::io::Error,
}

static COMMAND: OnceLock<String> = OnceLock::new();

/// Names the running subcommand in write errors (once, at start-up).
pub fn set_command(name: String) {
    let _ = COMMAND.set(name);
}

fn failed(stream: &'static str, error: std::io::Error) -> WriteError {
    WriteError {
        command: COMMAND.get().cloned().unwrap_or_default(),
        stream,
        error,
    }
}

/// Writes to standard output.
pub fn stdout(args: fmt::Arguments) -> Result<(), WriteError> {
    std::io::stdout()
        .lock()
        .write_fmt(args)
        .map_err(|e| failed("standard output", e))
}

/// Writes to standard error.
pub fn stderr(args: fmt::Arguments) -> Result<(), WriteError> {
    std::io::stderr()
        .lock()
        .write_fmt(args)
        .map_err(|e| failed("standard error", e))
}

/// Flushes standard output (what `print!` left in its line buffer).
pub fn flush() -> Result<(), WriteError> {
    std::io::stdout()
        .lock()
        .flush()
        .map_err(|e| failed("standard output", e))
}

/// A line on standard error that may be lost: progress of the live
/// commands, which a full or closed standard error must not stop.
pub fn note(args: fmt::Arguments) {
    let _ = writeln!(std::io::stderr().lock(), "{args}");
}

/// `println!` that returns a [`WriteError`] instead of panicking.
#[macro_export]
macro_rules! outln {
    () => { $crate::output::stdout(format_args!("\n")) };
    ($($arg:tt)*) => { $crate::output::stdout(format_args!("{}\n", format_args!($($arg)*))) };
}

/// `print!` that returns a [`WriteError`] instead of panicking.
#[macro_export]
macro_rules! out {
    ($($arg:tt)*) => { $crate::output::stdout(format_args!($($arg)*)) };
}

/// `eprintln!` that returns a [`WriteError`] instead of panicking.
#[macro_export]
macro_rules! errln {
    ($($arg:tt)*) => { $crate::output::stderr(format_args!("{}\n", format_args!($($arg)*))) };
}

/// `eprint!` that returns a [`WriteError`] instead of panicking.
#[macro_export]
macro_rules! err {
    ($($arg:tt)*) => { $crate::output::stderr(format_args!($($arg)*)) };
}

/// A line on standard error that may be lost ([`note`]).
#[macro_export]
macro_rules! noteln {
    ($($arg:tt)*) => { $crate::output::note(format_args!($($arg)*)) };
}
