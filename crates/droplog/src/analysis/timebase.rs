//! The time base of a log: the sample slot of each row, and the sampling
//! rate fitted to the time column.

use super::{AnalyzeOptions, Input};
use crate::error::{LogError, RowProblem, SettingError};
use crate::reader::{for_each_row, Flow, ReadPlan};
use std::path::Path;

/// Intervals of the time column used to infer the sampling rate.
const FS_PROBE_INTERVALS: u64 = 10_000;
/// Time-spacing jitter that earns a warning.
const JITTER_LIMIT: f64 = 0.01;

/// Streaming least-squares fit of `t = t0 + slot / fs`: the sampling rate as
/// the inverse slope, from every sample rather than two end points, so that
/// jitter and rounded timestamps average out. Sums are of offsets from the
/// first point; for slots that increase steadily the centred sums lose only
/// a factor of about 4 to cancellation, so plain sums suffice and no
/// division is needed per sample.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct RateFit {
    origin: Option<(u64, f64)>,
    n: f64,
    sum_k: f64,
    sum_t: f64,
    sum_kk: f64,
    sum_kt: f64,
}

impl RateFit {
    #[inline]
    fn push(&mut self, slot: u64, t: f64) {
        let (k0, t0) = *self.origin.get_or_insert((slot, t));
        let (k, t) = (slot.wrapping_sub(k0) as i64 as f64, t - t0);
        self.n += 1.0;
        self.sum_k += k;
        self.sum_t += t;
        self.sum_kk += k * k;
        self.sum_kt += k * t;
    }

    /// Samples in the fit.
    pub(super) fn samples(&self) -> u64 {
        self.n as u64
    }

    /// `1 / slope`, Hz, when the fit is defined and increasing.
    pub(super) fn rate(&self) -> Option<f64> {
        let s_kk = self.sum_kk - self.sum_k * self.sum_k / self.n;
        let s_kt = self.sum_kt - self.sum_k * self.sum_t / self.n;
        let slope = s_kt / s_kk;
        (self.n >= 2.0 && slope.is_finite() && slope > 0.0).then(|| 1.0 / slope)
    }
}

/// Infers the sampling rate from the first [`FS_PROBE_INTERVALS`] intervals
/// of the time column: the median interval places each row in its sample
/// slot (rows missing from the log leave gaps, as do rows that cannot be
/// read), then a least-squares fit of time against slot gives the rate. The
/// main pass refines it over the whole event.
pub(super) fn infer_fs(
    input: Input<'_>,
    opts: &AnalyzeOptions,
    t_col: usize,
    t_scale: f64,
) -> Result<f64, LogError> {
    let path = input.path();
    let src = input.open(opts.delimiter)?;
    let unit = src.row_unit;
    let plan = ReadPlan::new(&src.header, opts.delimiter, &[t_col]);
    let mut times: Vec<f64> = Vec::new();
    let mut first_bad: Option<(u64, RowProblem)> = None;
    let stats = for_each_row(src, &plan, 1, |row| {
        match row.values {
            Ok(v) => times.push(v[0] * t_scale),
            Err(p) => {
                first_bad.get_or_insert((row.line, p.clone()));
            }
        }
        Ok(if times.len() as u64 > FS_PROBE_INTERVALS {
            Flow::Stop
        } else {
            Flow::Continue
        })
    })?;
    if stats.rows == 0 {
        return Err(LogError::NoData {
            path: path.to_path_buf(),
        });
    }
    if times.len() < 2 {
        return Err(match first_bad {
            // The rows are unreadable: say where and why.
            Some((line, problem)) if !opts.skip_bad_rows || times.is_empty() => LogError::BadRow {
                path: path.to_path_buf(),
                line,
                unit,
                problem,
            },
            _ => SettingError::RateNotInferred {
                path: path.to_path_buf(),
                why: "fewer than two readable rows: cannot infer the sampling rate from the time column"
                    .into(),
            }
            .into(),
        });
    }
    let mut dts: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
    dts.sort_by(f64::total_cmp);
    let median = dts[dts.len() / 2];
    if median.is_nan() || median <= 0.0 {
        return Err(not_increasing(path));
    }
    // Place the rows as the main pass does (wild or out-of-order
    // timestamps left out), then fit.
    let rough = 1.0 / median;
    let mut base = TimeBase::new(rough, true, (rough.ceil() as u64).max(4000));
    for (i, &t) in times.iter().enumerate() {
        let _ = base.slot(i as u64, t);
    }
    let fit = base.fit;
    fit.rate()
        .map(snap_rate)
        .ok_or_else(|| not_increasing(path))
}

/// A time column that gives no rate: it does not increase.
fn not_increasing(path: &Path) -> LogError {
    SettingError::RateNotInferred {
        path: path.to_path_buf(),
        why: "the time column does not increase: cannot infer the sampling rate".into(),
    }
    .into()
}

/// Which sample slot each row holds. With a time column the slot follows
/// the timestamps: a row `dt` after the previous one is `round(dt * fs)`
/// slots on, so rows missing from the log become missing samples (docs/design.md
/// section 2) instead of shifting the time base. Without one, a row's slot
/// is its row index (bad rows included).
pub(super) struct TimeBase {
    pub(super) fs_hz: f64,
    pub(super) use_t: bool,
    pub(super) prev: Option<(u64, f64)>,
    pub(super) fit: RateFit,
    pub(super) jitter_count: u64,
    pub(super) jitter_max: f64,
    pub(super) jitter_max_abs_s: f64,
    pub(super) missing_from_log: u64,
    /// Largest gap (samples) and the row index after it.
    pub(super) largest_gap: (u64, u64),
    /// Jumps larger than this many samples need the next row to confirm.
    pub(super) max_jump: u64,
    /// Time of a row refused for jumping ahead, awaiting the next row.
    pub(super) pending_jump: Option<f64>,
    /// Squared deviations of one-sample intervals from `1/fs`, in samples.
    pub(super) dev2_sum: f64,
    pub(super) dev2_count: u64,
}

impl TimeBase {
    pub(super) fn new(fs_hz: f64, use_t: bool, max_jump: u64) -> Self {
        TimeBase {
            max_jump,
            pending_jump: None,
            dev2_sum: 0.0,
            dev2_count: 0,
            fs_hz,
            use_t,
            prev: None,
            fit: RateFit::default(),
            jitter_count: 0,
            jitter_max: 0.0,
            jitter_max_abs_s: 0.0,
            missing_from_log: 0,
            largest_gap: (0, 0),
        }
    }

    /// Relative standard error of the fitted rate: timestamps with
    /// independent jitter of `sigma` (from consecutive intervals, whose
    /// deviations have variance `2 sigma^2`) give a least-squares slope error
    /// of `sigma / sqrt(S_kk)`.
    pub(super) fn rate_rel_error(&self) -> f64 {
        if self.dev2_count < 2 || self.fit.n < 3.0 {
            return 0.0;
        }
        let sigma_slots = (self.dev2_sum / self.dev2_count as f64 / 2.0).sqrt();
        let s_kk = self.fit.sum_kk - self.fit.sum_k * self.fit.sum_k / self.fit.n;
        sigma_slots / s_kk.sqrt()
    }

    /// The slot of a readable row at time `t` (row `index`), or why its
    /// timestamp cannot be used (the row is then a bad row).
    ///
    /// A timestamp that does not advance is refused. A jump of more than
    /// `max_jump` slots is taken as a gap only when the next row continues
    /// from it; a row that jumps and is followed by one back on the old time
    /// base was a wild timestamp, refused alone.
    pub(super) fn slot(&mut self, index: u64, t: f64) -> Result<u64, RowProblem> {
        if !self.use_t {
            return Ok(index);
        }
        let pending = self.pending_jump.take();
        let slot = match self.prev {
            None => 0,
            Some((ps, pt)) => {
                let steps = (t - pt) * self.fs_hz;
                // Round half up without libm (`f64::round` is a call on
                // baseline x86-64); saturating for absurd jumps.
                let inc = if steps > 0.0 {
                    (steps + 0.5).min(1e18) as u64
                } else {
                    0
                };
                if inc < 1 {
                    return Err(RowProblem::TimeNotIncreasing {
                        t_s: t,
                        previous_s: pt,
                    });
                }
                let continues_jump =
                    pending.is_some_and(|tp| ((t - tp) * self.fs_hz - 1.0).abs() < 0.5);
                if inc - 1 > self.max_jump && !continues_jump {
                    self.pending_jump = Some(t);
                    return Err(RowProblem::TimeJump {
                        t_s: t,
                        previous_s: pt,
                    });
                }
                if inc - 1 > MAX_GAP_SLOTS {
                    return Err(RowProblem::TimeJump {
                        t_s: t,
                        previous_s: pt,
                    });
                }
                if inc == 1 {
                    let dev = (steps - 1.0).abs();
                    self.dev2_sum += dev * dev;
                    self.dev2_count += 1;
                    if dev > JITTER_LIMIT {
                        self.jitter_count += 1;
                        self.jitter_max = self.jitter_max.max(dev);
                        self.jitter_max_abs_s = self.jitter_max_abs_s.max(dev / self.fs_hz);
                    }
                } else {
                    self.missing_from_log += inc - 1;
                    if inc - 1 > self.largest_gap.0 {
                        self.largest_gap = (inc - 1, index);
                    }
                }
                ps + inc
            }
        };
        self.prev = Some((slot, t));
        self.fit.push(slot, t);
        Ok(slot)
    }
}

/// Gaps in a log longer than this many samples are refused rather than
/// filled with missing samples (memory would follow the gap).
const MAX_GAP_SLOTS: u64 = 100_000_000;

/// The shortest decimal (at most 9 significant digits) within 2e-9 of a
/// fitted rate: timestamps written with a few decimals (or rounded to the
/// microsecond) fit their nominal rate to within about 1e-10, and the
/// nominal rate is what the log was taken at. A rate that is not close to a
/// short decimal is kept as fitted.
fn snap_rate(fs: f64) -> f64 {
    snap_rate_within(fs, 2e-9)
}

/// As [`snap_rate`], within `tolerance` (relative): the fit's own
/// uncertainty when the timestamps jitter, so that a rate the data cannot
/// tell from a short decimal is that decimal.
pub(super) fn snap_rate_within(fs: f64, tolerance: f64) -> f64 {
    if !(fs.is_finite() && fs > 0.0) {
        return fs;
    }
    let magnitude = fs.log10().floor() as i32;
    for digits in 1..=9 {
        let scale = 10f64.powi(digits - 1 - magnitude);
        let candidate = (fs * scale).round() / scale;
        if (candidate / fs - 1.0).abs() <= tolerance {
            return candidate;
        }
    }
    fs
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rates_snap_only_when_close_to_a_short_decimal() {
        assert_eq!(snap_rate(25_599.999_992), 25_600.0);
        assert_eq!(snap_rate(10_000.000_000_000_7), 10_000.0);
        assert_eq!(snap_rate(9_999.997_35), 9_999.997_35);
        assert_eq!(snap_rate(5_120.000_000_001), 5_120.0);
        let odd = 10_000.0 * (1.0 + 3e-8);
        assert_eq!(snap_rate(odd), odd);
    }

    #[test]
    fn the_fit_is_stable_for_long_logs() {
        let mut f = RateFit::default();
        for k in 0..2_000_000u64 {
            f.push(k + 10_000_000, 1_000.0 + k as f64 / 25_600.0);
        }
        let err = (f.rate().unwrap() / 25_600.0 - 1.0).abs();
        assert!(err < 1e-11, "{err:e}");
    }
}
