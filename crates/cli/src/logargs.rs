//! Options shared by every subcommand that reads a drop log.

use clap::{Args, ValueEnum};
use std::path::PathBuf;
use touchdown_droplog::{AnalyzeOptions, BearingSpec, Clearances, LengthUnit};
use touchdown_severity::{DEFAULT_WHIRL_TURNS, DEFAULT_WINDOW_S};

#[derive(Args, Debug, Clone)]
pub struct LogArgs {
    /// The drop log, its format by its extension: CSV with a header row
    /// (`-` reads standard input, with --fs), .csv.gz, .csv.zst, .tdms
    /// (channels `group/channel`), .lvm, .mat (v5/v7), .parquet, .arrow.
    pub log: PathBuf,
    #[command(flatten)]
    pub mapping: LogMapping,
    /// Window of the whirl-regime classification, s: its time resolution.
    #[arg(long, value_name = "S", default_value_t = DEFAULT_WINDOW_S, allow_hyphen_values = true)]
    pub regime_window_s: f64,
    /// Full turns round the clearance in one direction, in contact and
    /// without a reversal, that make a whirl.
    #[arg(long, value_name = "N", default_value_t = DEFAULT_WHIRL_TURNS, allow_hyphen_values = true)]
    pub whirl_turns: f64,
}

impl LogArgs {
    pub fn options(&self) -> anyhow::Result<AnalyzeOptions> {
        Ok(AnalyzeOptions {
            regime_window_s: self.regime_window_s,
            whirl_turns: self.whirl_turns,
            ..self.mapping.options()?
        })
    }
}

/// A drop log and how its columns map to bearings, units and the event:
/// what an orbit needs (no Vval window, no regime classification).
#[derive(Args, Debug, Clone)]
pub struct LogColumnsArgs {
    /// The drop log, its format by its extension: CSV with a header row
    /// (`-` reads standard input, with --fs), .csv.gz, .csv.zst, .tdms
    /// (channels `group/channel`), .lvm, .mat (v5/v7), .parquet, .arrow.
    pub log: PathBuf,
    #[command(flatten)]
    pub columns: LogColumns,
}

/// How the columns of a drop log map to bearings, units and the event:
/// what an orbit needs.
#[derive(Args, Debug, Clone)]
pub struct LogColumns {
    /// A bearing given explicitly: NAME=XCOL,YCOL (repeatable). Without it,
    /// bearings are the column pairs <name>_x, <name>_y (optional unit
    /// suffix _m, _mm or _um).
    #[arg(long = "bearing", value_name = "NAME=XCOL,YCOL")]
    pub bearings: Vec<BearingSpec>,
    /// Radial clearance in metres: NAME=METRES for one bearing (repeatable),
    /// or METRES for all.
    #[arg(
        long = "clearance",
        value_name = "[NAME=]METRES",
        required_unless_present = "rig",
        allow_hyphen_values = true
    )]
    pub clearances: Vec<String>,
    /// Take clearances from this rig file's backup bearings (by name);
    /// --clearance overrides.
    #[arg(long, value_name = "RIG.toml")]
    pub rig: Option<PathBuf>,
    /// Unit of position columns that carry no unit suffix.
    #[arg(long, value_name = "m|mm|um", default_value = "m")]
    pub length_unit: LengthUnit,
    /// Sampling rate, Hz (default: inferred from the time column).
    #[arg(long = "fs", value_name = "HZ", allow_hyphen_values = true)]
    pub fs_hz: Option<f64>,
    /// Name of the time column (default `t`; a suffix _ms or _us sets its unit).
    #[arg(long, value_name = "NAME")]
    pub time_column: Option<String>,
    /// The event starts at the first sample with t >= S seconds, or with
    /// `delevitation` at the first sample whose AMB-state column reads 0
    /// after one that did not.
    #[arg(
        long = "start",
        value_name = "S|delevitation",
        allow_hyphen_values = true
    )]
    pub start: Option<StartArg>,
    /// The AMB-state column (1 levitated, 0 off; default `amb_on` if present).
    #[arg(long, value_name = "NAME")]
    pub amb_column: Option<String>,
    /// The event spans D*fs segments (D*fs+1 samples); default: to the end.
    #[arg(
        long = "duration",
        visible_alias = "duration-s",
        value_name = "D",
        allow_hyphen_values = true
    )]
    pub duration_s: Option<f64>,
    /// Turn bad rows into missing samples (counted and reported) instead of
    /// stopping at the first.
    #[arg(long)]
    pub skip_bad_rows: bool,
    /// Field delimiter (one character; `tab` for a tab).
    #[arg(long, value_name = "CHAR", default_value = ",")]
    pub delimiter: String,
    /// Parsing threads (0: one per core).
    #[arg(long, value_name = "N", default_value_t = 0, value_parser = crate::threads_arg)]
    pub threads: usize,
}

/// How the columns of a drop log map to bearings, units and the event, and
/// the Vval window (everything of [`LogArgs`] but the file and the regime
/// classification).
#[derive(Args, Debug, Clone)]
pub struct LogMapping {
    #[command(flatten)]
    pub columns: LogColumns,
    /// Window length for Vval, in segments.
    #[arg(long, value_name = "N", default_value_t = 1000)]
    pub window: u64,
    /// The window as a time, seconds (`round(S*fs)` segments), instead of --window.
    #[arg(
        long = "window-s",
        value_name = "S",
        conflicts_with = "window",
        allow_hyphen_values = true
    )]
    pub window_s: Option<f64>,
    /// Known sensor noise, standard deviation per axis in metres (default:
    /// estimated from the lead-in before --start, if there is one).
    #[arg(
        long = "noise-sigma-m",
        visible_alias = "noise-sigma",
        value_name = "M",
        allow_hyphen_values = true
    )]
    pub noise_sigma_m: Option<f64>,
    /// Rotor spin direction in the log's x-y axes (sets forward vs backward
    /// whirl).
    #[arg(long, value_enum, default_value_t = Spin::Ccw)]
    pub spin: Spin,
}

/// Spin direction seen in the x-y plane of the log.
#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Spin {
    /// Counter-clockwise (from +x towards +y), the convention.
    Ccw,
    /// Clockwise.
    Cw,
}

impl LogMapping {
    pub fn options(&self) -> anyhow::Result<AnalyzeOptions> {
        let columns = self.columns.options()?;
        if self.window == 0 {
            anyhow::bail!("--window 0: a window needs at least one segment");
        }
        Ok(AnalyzeOptions {
            window_s: self.window_s,
            window: self.window,
            noise_sigma_m: self.noise_sigma_m,
            spin_sign: if self.spin == Spin::Ccw { 1.0 } else { -1.0 },
            ..columns
        })
    }
}

impl LogColumns {
    /// The analysis options of these columns, the severity options at
    /// their defaults.
    pub fn options(&self) -> anyhow::Result<AnalyzeOptions> {
        let mut clearances = Clearances::default();
        for c in &self.clearances {
            clearances.add_arg(c)?;
        }
        if let Some(rig) = &self.rig {
            let rig = touchdown_sim::Rig::from_file(rig)
                .map_err(|e| anyhow::anyhow!("--rig {}: {e}", rig.display()))?;
            clearances.defaults_m = rig
                .backup_bearings
                .iter()
                .map(|b| (b.name.clone(), b.radial_clearance_m))
                .collect();
        }
        let delimiter = delimiter(&self.delimiter)?;
        Ok(AnalyzeOptions {
            bearings: self.bearings.clone(),
            clearances,
            length_unit: self.length_unit,
            fs_hz: self.fs_hz,
            time_column: self.time_column.clone(),
            start_s: match self.start {
                Some(StartArg::Time(s)) => Some(s),
                _ => None,
            },
            start_at_delevitation: self.start == Some(StartArg::Delevitation),
            amb_column: self.amb_column.clone(),
            duration_s: self.duration_s,
            skip_bad_rows: self.skip_bad_rows,
            delimiter,
            threads: self.threads,
            ..AnalyzeOptions::default()
        })
    }
}

/// `--start`: a time in seconds, or `delevitation`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StartArg {
    Time(f64),
    Delevitation,
}

impl std::str::FromStr for StartArg {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        if s.eq_ignore_ascii_case("delevitation") {
            return Ok(StartArg::Delevitation);
        }
        s.trim()
            .parse::<f64>()
            .map(StartArg::Time)
            .map_err(|_| format!("{s:?} is neither a time in seconds nor `delevitation`"))
    }
}

/// `--delimiter`: one ASCII character, or `tab`.
pub fn delimiter(text: &str) -> anyhow::Result<u8> {
    Ok(match text {
        "tab" | "\\t" | "\t" => b'\t',
        d if d.len() == 1 && d != "\"" && d != "\n" => d.as_bytes()[0],
        d => anyhow::bail!("--delimiter {d:?}: must be one ASCII character or `tab`"),
    })
}
