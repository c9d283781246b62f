//! `touchdown`: rotor-drop severity for active-magnetic-bearing machines.
//!
//! A thin binary: each subcommand parses its options and calls the library
//! crates. Exit status 0 on success, 2 on bad input (a malformed log, an
//! impossible option), 1 when the system fails (I/O, including a write to a
//! full disk or a closed standard output: [`output`]).

#[macro_use]
mod output;

mod analyze;
mod bench;
mod demo;
mod flags;
mod ingest;
mod logargs;
mod monitor;
mod plot;
mod replay;
mod rig;
mod simulate;
mod soak;
mod study;
mod view;

use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "touchdown", version, about = "Rotor-drop severity (Vval) for active-magnetic-bearing machines", long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Vval, Vvala and the sliding maximum per bearing of a drop log.
    Analyze(analyze::AnalyzeArgs),
    /// Orbit and Vval plots of a drop log (PNG or SVG).
    #[command(subcommand)]
    Plot(plot::PlotCommand),
    /// Simulate a drop: its drop log, Vval and Vvala per backup bearing,
    /// whirl regimes, orbit plot; `--ensemble N` for multistable drops.
    Simulate(simulate::SimulateArgs),
    /// Parametric studies: check and run study files (sharded, resumable), merge shards, plot results.
    #[command(subcommand)]
    Study(study::StudyCommand),
    /// The live monitor daemon (`--config FILE`), or a command to a running one.
    Monitor(monitor::MonitorArgs),
    /// Play a recorded (--log) or simulated (--sim) drop into the sample feed as if it were live.
    Replay(Box<replay::ReplayArgs>),
    /// The closed loop in one command: a monitor and a simulated 5000 rpm drop it catches.
    Demo(demo::DemoArgs),
    /// Bridges into the sample feed: UDP datagrams, CSV lines on standard input.
    #[command(subcommand)]
    Ingest(ingest::IngestCommand),
    /// Benchmarks of the live path on this machine.
    #[command(subcommand)]
    Bench(bench::BenchCommand),
    /// Rig files: check, closed-loop modes (Campbell), unbalance response, simulation benchmark.
    #[command(subcommand)]
    Rig(rig::RigCommand),
    /// The live web view of running monitors: orbits, Vval gauges and trends, alarms, trip, commands.
    View(view::ViewArgs),
}

/// An error with the exit status it calls for.
pub struct Failure {
    pub status: u8,
    pub error: anyhow::Error,
}

impl<E: Into<anyhow::Error>> From<E> for Failure {
    fn from(e: E) -> Self {
        let error: anyhow::Error = e.into();
        use touchdown_study::ResultsError;
        let results_io = |e: &ResultsError| matches!(e, ResultsError::Io { .. });
        use touchdown_plot::PlotError;
        let plot_io = |e: &PlotError| matches!(e, PlotError::Draw { .. });
        let status = match error.downcast_ref::<touchdown_droplog::LogError>() {
            Some(e) if !e.is_bad_input() => 1,
            Some(_) => 2,
            None if error.downcast_ref::<std::io::Error>().is_some() => 1,
            None if error.downcast_ref::<output::WriteError>().is_some() => 1,
            // Drawing or writing a plot file (its input was checked).
            None if error.downcast_ref::<PlotError>().is_some_and(plot_io) => 1,
            None if error.downcast_ref::<ResultsError>().is_some_and(results_io) => 1,
            None => 2,
        };
        Failure { status, error }
    }
}

/// `--threads N`: a count up to [`touchdown_severity::max_threads`]
/// (0: one per core), refused above it before any thread starts.
pub fn threads_arg(text: &str) -> Result<usize, String> {
    let n: usize = text
        .trim()
        .parse()
        .map_err(|_| format!("{text:?} is not a whole number of threads"))?;
    touchdown_severity::resolve_threads(n)?;
    Ok(n)
}

/// `--progress-interval-s S`: seconds between progress lines, > 0.
pub fn progress_interval_arg(text: &str) -> Result<f64, String> {
    let s: f64 = text
        .trim()
        .parse()
        .map_err(|_| format!("{text:?} is not a number of seconds"))?;
    if s > 0.0 && s.is_finite() {
        Ok(s)
    } else {
        Err(format!("{text:?}: must be > 0 s"))
    }
}

/// Lets a report command die quietly when its reader goes away
/// (`touchdown analyze ... | head`), as Unix tools do, instead of failing on
/// a broken pipe. The long-running live commands keep Rust's default (the
/// signal ignored, the write failing), so a closed log pipe cannot kill the
/// monitor.
fn default_sigpipe() {
    // SAFETY: setting a signal's disposition to the default at start-up,
    // before any other thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

fn main() -> ExitCode {
    let matches = Cli::command().get_matches();
    let cli = match Cli::from_arg_matches(&matches) {
        Ok(cli) => cli,
        Err(e) => e.exit(),
    };
    // `rig check`, `study run`, ...: the subcommand path, for messages.
    let mut name = Vec::new();
    let mut m = &matches;
    while let Some((sub, next)) = m.subcommand() {
        name.push(sub.to_string());
        m = next;
    }
    output::set_command(name.join(" "));
    if !matches!(
        cli.command,
        Command::Monitor(_)
            | Command::Replay(_)
            | Command::Demo(_)
            | Command::View(_)
            | Command::Ingest(_)
    ) {
        default_sigpipe();
    }
    let result = match cli.command {
        Command::Analyze(args) => analyze::run(&args),
        Command::Plot(cmd) => plot::run(&cmd),
        Command::Simulate(args) => simulate::run(&args),
        Command::Study(cmd) => study::run(&cmd),
        Command::Monitor(args) => monitor::run(&args),
        Command::Replay(args) => replay::run(&args),
        Command::Demo(args) => demo::run(&args),
        Command::Ingest(cmd) => ingest::run(&cmd),
        Command::Bench(cmd) => bench::run(&cmd),
        Command::Rig(cmd) => rig::run(&cmd),
        Command::View(args) => view::run(&args),
    };
    // What `print!` left in standard output's buffer is written now, so
    // that a failure to write it is an error too, not lost at exit.
    let result = result.and_then(|()| Ok(output::flush()?));
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            // Nothing is left to tell if standard error fails too; the
            // status still says it.
            output::note(format_args!(
                "touchdown: error: {}",
                flags::message(&f.error)
            ));
            ExitCode::from(f.status)
        }
    }
}

#[cfg(test)]
mod tests {
    /// Every subcommand's flags are well formed (clap checks them only when
    /// that subcommand is parsed: a clash in `replay` would otherwise show
    /// first when someone runs it).
    #[test]
    fn the_command_line_is_well_formed() {
        use clap::CommandFactory;
        super::Cli::command().debug_assert();
    }
}
