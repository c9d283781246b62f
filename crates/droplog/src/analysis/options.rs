//! What to analyse and how: the options of an analysis and the clearances
//! of its bearings.

use crate::columns::{BearingSpec, LengthUnit};
use crate::error::SettingError;

/// Clearance radii (metres): one per bearing and/or one for all, given
/// explicitly, and defaults by bearing name (e.g. from a rig file) used where
/// nothing explicit applies.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Clearances {
    /// The clearance of every bearing without one of its own, m.
    pub all_m: Option<f64>,
    /// Clearances given for named bearings, m.
    pub per_bearing_m: Vec<(String, f64)>,
    /// Clearances by bearing name used where none is given, m.
    pub defaults_m: Vec<(String, f64)>,
}

impl Clearances {
    /// Adds one clearance argument: `METRES` (for all bearings) or
    /// `NAME=METRES` (for bearing `NAME`).
    pub fn add_arg(&mut self, arg: &str) -> Result<(), SettingError> {
        let parse = |v: &str| -> Result<f64, SettingError> {
            let c: f64 = v
                .trim()
                .parse()
                .map_err(|_| SettingError::ClearanceNotANumber {
                    arg: arg.to_string(),
                    text: v.to_string(),
                })?;
            if c.is_finite() && c > 0.0 {
                Ok(c)
            } else {
                Err(SettingError::ClearanceNotPositive {
                    arg: arg.to_string(),
                })
            }
        };
        match arg.split_once('=') {
            Some((name, v)) => {
                let name = name.trim();
                if self
                    .per_bearing_m
                    .iter()
                    .any(|(n, _)| n.eq_ignore_ascii_case(name))
                {
                    return Err(SettingError::ClearanceTwice {
                        bearing: Some(name.to_string()),
                    });
                }
                self.per_bearing_m.push((name.to_string(), parse(v)?));
            }
            None => {
                if self.all_m.is_some() {
                    return Err(SettingError::ClearanceTwice { bearing: None });
                }
                self.all_m = Some(parse(arg)?);
            }
        }
        Ok(())
    }

    pub(super) fn for_bearing(&self, name: &str) -> Option<f64> {
        // Exact name first, then ignoring ASCII case (`DE` and `de`).
        let find = |list: &[(String, f64)]| {
            list.iter()
                .find(|(n, _)| n == name)
                .or_else(|| list.iter().find(|(n, _)| n.eq_ignore_ascii_case(name)))
                .map(|(_, c)| *c)
        };
        find(&self.per_bearing_m)
            .or(self.all_m)
            .or_else(|| find(&self.defaults_m))
    }
}

/// What to analyse and how.
#[derive(Debug, Clone)]
pub struct AnalyzeOptions {
    /// Explicit bearings; empty: found by the `<name>_x`/`<name>_y` convention.
    pub bearings: Vec<BearingSpec>,
    /// The bearings' radial clearances `r`, the length the figures are in.
    pub clearances: Clearances,
    /// Unit of position columns without a unit suffix.
    pub length_unit: LengthUnit,
    /// Sampling rate; `None`: inferred from the time column.
    pub fs_hz: Option<f64>,
    /// Time column (default `t`); unit from its suffix (`_ms`, `_us`, else s).
    pub time_column: Option<String>,
    /// The event starts at the first sample with `t >= start_s`.
    pub start_s: Option<f64>,
    /// The event starts at delevitation: the first sample whose AMB-state
    /// column reads 0 after one that did not (or the first sample, if the log
    /// starts with the AMBs off).
    pub start_at_delevitation: bool,
    /// The AMB-state column (1 = levitated, 0 = off); default `amb_on` when
    /// the log has it. Read leniently: a field that does not parse is
    /// "unknown", not a bad row.
    pub amb_column: Option<String>,
    /// The event spans `duration_s * fs` segments.
    pub duration_s: Option<f64>,
    /// Tumbling (and sliding) window, segments.
    pub window: u64,
    /// The window as a time instead (s): `round(window_s * fs)` segments.
    pub window_s: Option<f64>,
    /// Bad rows become missing samples instead of errors.
    pub skip_bad_rows: bool,
    /// Known sensor noise (standard deviation per axis, m).
    pub noise_sigma_m: Option<f64>,
    /// The field delimiter of a text log (`b','` by default).
    pub delimiter: u8,
    /// Parsing threads (0: one per core).
    pub threads: usize,
    /// Rotor spin direction seen from the log's axes: +1 counter-clockwise
    /// (the convention), -1 clockwise. Sets forward vs backward whirl.
    pub spin_sign: f64,
    /// Window of the regime classification, s (its time resolution).
    pub regime_window_s: f64,
    /// Full turns round the clearance in one direction that make a whirl.
    pub whirl_turns: f64,
}

impl Default for AnalyzeOptions {
    fn default() -> Self {
        AnalyzeOptions {
            bearings: vec![],
            clearances: Clearances::default(),
            length_unit: LengthUnit::Metre,
            fs_hz: None,
            time_column: None,
            start_s: None,
            start_at_delevitation: false,
            amb_column: None,
            duration_s: None,
            window: 1000,
            window_s: None,
            skip_bad_rows: false,
            noise_sigma_m: None,
            delimiter: b',',
            threads: 0,
            spin_sign: 1.0,
            regime_window_s: touchdown_severity::DEFAULT_WINDOW_S,
            whirl_turns: touchdown_severity::DEFAULT_WHIRL_TURNS,
        }
    }
}
