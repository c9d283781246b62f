//! `touchdown study`: parametric studies over the drop simulator.
//!
//! `merge` and `plot` work on results folders; `run` arrives with
//! `touchdown simulate` (the study's run function is a drop simulation).

use crate::Failure;
use clap::{Args, Subcommand};
use std::path::PathBuf;

#[derive(Subcommand, Debug)]
pub enum StudyCommand {
    /// Join the results folders of a study's shards into one, checking that
    /// every run is there exactly once.
    Merge(MergeArgs),
    /// Heat maps (two or more axes) or line plots (one axis, or zipped) of a
    /// results folder, one figure per metric.
    Plot(PlotArgs),
}

#[derive(Args, Debug)]
pub struct MergeArgs {
    /// The shards' results folders.
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// The merged folder.
    #[arg(long)]
    pub out: PathBuf,
}

#[derive(Args, Debug)]
pub struct PlotArgs {
    /// A results folder (of `study run` or `study merge`).
    pub dir: PathBuf,
    /// Output file, .png or .svg; with several metrics, FIG-<metric>.png each.
    #[arg(long, value_name = "FIG")]
    pub out: PathBuf,
    /// Plot only this metric (repeatable; default all).
    #[arg(long = "metric", value_name = "NAME")]
    pub metrics: Vec<String>,
}

pub fn run(cmd: &StudyCommand) -> Result<(), Failure> {
    match cmd {
        StudyCommand::Merge(a) => {
            let s = touchdown_study::merge(&a.dirs, &a.out)?;
            println!(
                "merged {} folders into {}: {} runs ({} failed), none missing or duplicated",
                a.dirs.len(),
                a.out.display(),
                s.runs,
                s.failed
            );
        }
        StudyCommand::Plot(a) => {
            for f in touchdown_study::figures::plot_study(&a.dir, &a.out, &a.metrics)? {
                eprintln!("touchdown: wrote {}", f.display());
            }
        }
    }
    Ok(())
}
