//! One pass over a log for [`analyze`](super::analyze): each row placed on
//! the time base, the lead-in feeding the noise estimate, the event's
//! samples feeding every bearing's severity engine and regime classifier,
//! and at the end the figures and the warnings.

use super::report::{
    AnalysisReport, BearingReport, EventInfo, FsSource, NoiseSource, SampleObserver,
};
use super::timebase::{snap_rate_within, TimeBase};
use super::{AnalyzeOptions, Layout};
use crate::error::{num, LogError, RowProblem, RowUnit, SettingError};
use crate::reader::{Flow, ReadStats, Row};
use std::path::Path;
use touchdown_severity::{
    noise_floor_per_s, EventSeverity, NoiseEstimator, SampleError, PLAUSIBLE_RANGE_CLEARANCES,
};
use touchdown_severity::{RegimeClassifier, RegimeParams};

mod columnar;

/// [`PLAUSIBLE_RANGE_CLEARANCES`] squared: positions are compared by their
/// squared distance in clearance radii (no root per sample).
const PLAUSIBLE2: f64 = PLAUSIBLE_RANGE_CLEARANCES * PLAUSIBLE_RANGE_CLEARANCES;

/// Where the scan is in the log.
#[derive(Debug, Clone, Copy)]
enum Phase {
    /// Before the event: the lead-in.
    LeadIn,
    /// In the event, which started at slot `first_slot`.
    Event { first_slot: u64 },
}

/// What the event is, once the sampling rate is known: its window and its
/// length.
#[derive(Debug, Clone, Copy)]
pub(super) struct EventPlan {
    /// The sampling rate as first estimated (or given), Hz.
    pub(super) fs_probe: f64,
    /// Whether the time column places the rows (else their order does).
    pub(super) t_agrees: bool,
    /// Tumbling (and sliding) window, segments.
    pub(super) window: u64,
    /// The event's length in segments, when its duration is given.
    pub(super) end_segments: Option<u64>,
}

/// Where the reader puts each figure of a row: values
/// `[t?, speed?, amb?, x0, y0, x1, y1, ...]`.
struct Columns {
    /// The log's columns to read, in that order.
    read: Vec<usize>,
    /// The columns read leniently (a field that does not parse is NaN).
    lenient: Vec<usize>,
    t_pos: Option<usize>,
    /// Factor of the time column to seconds.
    t_scale: f64,
    speed_pos: Option<usize>,
    amb_pos: Option<usize>,
    first_xy: usize,
    /// Factors of each bearing's x and y columns to metres.
    scales: Vec<(f64, f64)>,
}

impl Columns {
    fn of(lay: &Layout) -> Columns {
        let mut read = vec![];
        let mut take = |c: usize| {
            read.push(c);
            read.len() - 1
        };
        let t_pos = lay.t_col.map(|(c, _)| take(c));
        let speed_pos = lay.speed_col.map(&mut take);
        let amb_pos = lay.amb_col.map(&mut take);
        let first_xy = read.len();
        let scales: Vec<(f64, f64)> = lay
            .bearings
            .iter()
            .map(|b| {
                read.push(b.x);
                read.push(b.y);
                (b.x_unit.to_metres(), b.y_unit.to_metres())
            })
            .collect();
        Columns {
            read,
            // The speed and AMB state are context: a field that does not
            // parse is NaN, not a bad row.
            lenient: lay.speed_col.into_iter().chain(lay.amb_col).collect(),
            t_pos,
            t_scale: lay.t_col.map_or(1.0, |(_, s)| s),
            speed_pos,
            amb_pos,
            first_xy,
            scales,
        }
    }

    /// The rotor speed, rpm, when the log has it and it parses.
    fn speed(&self, v: &[f64]) -> Option<f64> {
        self.speed_pos.map(|k| v[k]).filter(|s| s.is_finite())
    }

    /// The AMB state (on: levitated), when the log has it and it parses.
    fn amb(&self, v: &[f64]) -> Option<bool> {
        self.amb_pos
            .map(|k| v[k])
            .filter(|a| a.is_finite())
            .map(|a| a != 0.0)
    }

    /// Bearing `b`'s position, m.
    #[inline]
    fn xy(&self, v: &[f64], b: usize) -> (f64, f64) {
        let (sx, sy) = self.scales[b];
        (
            v[self.first_xy + 2 * b] * sx,
            v[self.first_xy + 2 * b + 1] * sy,
        )
    }
}

/// The state of one analysis pass: its settings, the engines it feeds, and
/// what it has counted so far.
pub(super) struct Scan<'a, O: SampleObserver> {
    path: &'a Path,
    opts: &'a AnalyzeOptions,
    unit: RowUnit,
    lay: Layout,
    names: Vec<String>,
    plan: EventPlan,
    cols: Columns,
    /// `1/fs_probe`: the time step of rows placed by their order, s.
    dt: f64,
    /// `1/r^2` per bearing, 1/m^2.
    inv_c2: Vec<f64>,
    observer: &'a mut O,
    warnings: Vec<String>,
    time: TimeBase,
    phase: Phase,
    engines: Vec<EventSeverity>,
    baseline: Vec<NoiseEstimator>,
    regimes: Vec<RegimeClassifier>,
    info: EventInfo,
    /// Bad rows turned into missing samples, the first line numbers (at
    /// most 10) and the first problem.
    skipped: u64,
    skipped_lines: Vec<u64>,
    first_problem: Option<String>,
    last_t: f64,
    /// Last sample slot of the event: the last accepted sample.
    last_good_seq: Option<u64>,
    /// Slots of unreadable rows after the last accepted sample: the event
    /// ends later when it ends on rows that could not be read.
    trailing_bad: u64,
    implausible: Implausible,
    prev_lead_in_slot: Option<u64>,
    amb_was_on: bool,
}

impl<'a, O: SampleObserver> Scan<'a, O> {
    /// A scan of the log at `path` with layout `lay` (its column names
    /// `names`), or why its engines cannot be set up; [`Scan::begin`] then
    /// tells `observer` the rate and the bearings.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn new(
        path: &'a Path,
        opts: &'a AnalyzeOptions,
        unit: RowUnit,
        lay: Layout,
        names: Vec<String>,
        plan: EventPlan,
        warnings: Vec<String>,
        observer: &'a mut O,
    ) -> Result<Self, LogError> {
        let fs_probe = plan.fs_probe;
        let engines = lay
            .clearances
            .iter()
            .map(|&c| EventSeverity::new(c, plan.window))
            .collect::<Result<Vec<_>, _>>()
            .map_err(SettingError::from)?;
        let baseline: Vec<NoiseEstimator> = vec![NoiseEstimator::new(); lay.bearings.len()];
        if !(opts.regime_window_s.is_finite() && (opts.regime_window_s * fs_probe).round() >= 2.0) {
            return Err(SettingError::RegimeWindow {
                window_s: opts.regime_window_s,
                fs_hz: fs_probe,
            }
            .into());
        }
        let regime_params = RegimeParams {
            spin_sign: opts.spin_sign,
            whirl_turns: opts.whirl_turns,
            ..RegimeParams::with_window_s(fs_probe, opts.regime_window_s)
        };
        regime_params.check().map_err(SettingError::Regime)?;
        let regimes: Vec<RegimeClassifier> = lay
            .clearances
            .iter()
            .map(|&c| RegimeClassifier::new(c, fs_probe, regime_params))
            .collect();
        let cols = Columns::of(&lay);
        if !(1e-3..=1e9).contains(&fs_probe) {
            return Err(SettingError::RateOutOfRange {
                path: path.to_path_buf(),
                fs_hz: fs_probe,
            }
            .into());
        }
        // A jump in t of more than max(4 windows, 1 s) needs the next row's
        // confirmation before it counts as a gap.
        let max_jump = (4 * plan.window).max(fs_probe.ceil() as u64);
        let time = TimeBase::new(fs_probe, cols.t_pos.is_some() && plan.t_agrees, max_jump);
        let inv_c2 = lay.clearances.iter().map(|c| 1.0 / (c * c)).collect();
        Ok(Scan {
            path,
            opts,
            unit,
            names,
            plan,
            cols,
            dt: 1.0 / fs_probe,
            inv_c2,
            observer,
            warnings,
            time,
            phase: Phase::LeadIn,
            engines,
            baseline,
            regimes,
            info: EventInfo {
                start_s: 0.0,
                end_s: 0.0,
                first_line: 0,
                last_line: 0,
                samples: 0,
                segments: 0,
                speed_rpm_start: None,
                speed_rpm_end: None,
            },
            skipped: 0,
            skipped_lines: vec![],
            first_problem: None,
            last_t: f64::NAN,
            last_good_seq: None,
            trailing_bad: 0,
            implausible: Implausible::default(),
            prev_lead_in_slot: None,
            amb_was_on: false,
            lay,
        })
    }

    /// Tells the observer the rate and the bearings, before the first row.
    pub(super) fn begin(&mut self) {
        let bearing_names: Vec<&str> = self.lay.bearings.iter().map(|b| b.name.as_str()).collect();
        self.observer.begin(self.plan.fs_probe, &bearing_names);
    }

    /// The log's columns to read, and those read leniently.
    pub(super) fn columns(&self) -> (&[usize], &[usize]) {
        (&self.cols.read, &self.cols.lenient)
    }

    /// Takes one row: places it on the time base, then feeds the lead-in
    /// or the event. Stops at the end of the event.
    pub(super) fn row(&mut self, row: Row<'_>) -> Result<Flow, LogError> {
        // A row is usable when its fields parse and its timestamp places it.
        let (cols, time, dt) = (&self.cols, &mut self.time, self.dt);
        let usable = row.values.map_err(RowProblem::clone).and_then(|v| {
            let t = match cols.t_pos {
                Some(k) => v[k] * cols.t_scale,
                None => row.index as f64 * dt,
            };
            time.slot(row.index, t).map(|slot| (v, t, slot))
        });
        let (v, t, slot) = match usable {
            Ok(u) => u,
            Err(p) => return self.unusable(&row, p),
        };
        self.last_t = t;
        if let Phase::LeadIn = self.phase {
            if !self.lead_in(v, t, slot, row.line) {
                return Ok(Flow::Continue);
            }
        }
        let Phase::Event { first_slot } = self.phase else {
            unreachable!("lead-in handled above")
        };
        let seq = slot - first_slot;
        let end = self.plan.end_segments;
        if let Some(m) = end {
            if seq > m {
                // A gap in the log runs past the end of the event.
                self.trailing_bad = m - self.last_good_seq.map_or(0, |s| s);
                return Ok(Flow::Stop);
            }
        }
        // Check the whole row first, so a refused row changes no bearing.
        if let Some(problem) = self.out_of_range(v) {
            self.refuse(row.line, problem, true)?;
            self.trailing_bad = seq - self.last_good_seq.map_or(0, |s| s);
            return Ok(if end == Some(seq) {
                Flow::Stop
            } else {
                Flow::Continue
            });
        }
        self.sample(row.line, v, t, seq)?;
        Ok(if end == Some(seq) {
            Flow::Stop
        } else {
            Flow::Continue
        })
    }

    /// A row that cannot be used: an error, or with `skip_bad_rows` a
    /// missing sample.
    fn refuse(&mut self, line: u64, problem: RowProblem, in_event: bool) -> Result<(), LogError> {
        let unit = self.unit;
        if !self.opts.skip_bad_rows {
            return Err(LogError::BadRow {
                path: self.path.to_path_buf(),
                line,
                unit,
                problem,
            });
        }
        self.skipped += 1;
        if self.skipped_lines.len() < 10 {
            self.skipped_lines.push(line);
        }
        self.first_problem
            .get_or_insert_with(|| format!("{unit} {line}: {problem}"));
        if !in_event {
            self.baseline.iter_mut().for_each(NoiseEstimator::gap);
        }
        Ok(())
    }

    /// A row whose fields do not parse or whose timestamp does not place it.
    fn unusable(&mut self, row: &Row<'_>, problem: RowProblem) -> Result<Flow, LogError> {
        let in_event = matches!(self.phase, Phase::Event { .. });
        self.refuse(row.line, problem, in_event)?;
        if let Phase::Event { first_slot } = self.phase {
            // Without a time column the row's slot is its index; with one,
            // the next readable row's time places the gap, and bad rows
            // after the last readable one extend the event a slot each.
            let last = self.last_good_seq.unwrap_or(0);
            self.trailing_bad = if self.time.use_t {
                self.trailing_bad + 1
            } else {
                row.index - first_slot - last
            };
            if self
                .plan
                .end_segments
                .is_some_and(|m| last + self.trailing_bad >= m)
            {
                return Ok(Flow::Stop);
            }
        }
        Ok(Flow::Continue)
    }

    /// A usable row before the event: whether the event starts on it; if
    /// not, its positions go to the noise estimate.
    fn lead_in(&mut self, v: &[f64], t: f64, slot: u64, line: u64) -> bool {
        if self.event_starts(self.cols.amb(v), t) {
            self.start_event(slot, t, line, self.cols.speed(v));
            return true;
        }
        if self.lead_in_gap(slot) {
            self.baseline.iter_mut().for_each(NoiseEstimator::gap);
        }
        for (b, est) in self.baseline.iter_mut().enumerate() {
            let (x, y) = self.cols.xy(v, b);
            est.push(x, y);
        }
        false
    }

    /// Whether the event starts on a usable lead-in row at `t` whose AMB
    /// state reads `amb`: at the first sample with the AMBs off after one
    /// with them on (or the log's first if it starts with them off), or at
    /// the first sample at or after the start time.
    fn event_starts(&mut self, amb: Option<bool>, t: f64) -> bool {
        if self.opts.start_at_delevitation {
            let off = amb == Some(false);
            let edge = off && (self.amb_was_on || self.prev_lead_in_slot.is_none());
            self.amb_was_on |= amb == Some(true);
            edge
        } else {
            self.opts.start_s.is_none_or(|s| t >= s)
        }
    }

    /// Starts the event at sample slot `slot` (time `t`, line `line`, rotor
    /// speed `speed` rpm when known).
    fn start_event(&mut self, slot: u64, t: f64, line: u64, speed: Option<f64>) {
        self.phase = Phase::Event { first_slot: slot };
        self.info.start_s = t;
        self.info.first_line = line;
        self.info.speed_rpm_start = speed;
    }

    /// Places a lead-in row that does not start the event in slot `slot`;
    /// whether a gap before it restarts the noise differences.
    fn lead_in_gap(&mut self, slot: u64) -> bool {
        let gap = self.prev_lead_in_slot.is_some_and(|p| slot != p + 1);
        self.prev_lead_in_slot = Some(slot);
        gap
    }

    /// The first position of the row too far from its bearing to be read
    /// as the rotor ([`touchdown_severity::MAX_POSITION_RADII`]).
    fn out_of_range(&self, v: &[f64]) -> Option<RowProblem> {
        for b in 0..self.cols.scales.len() {
            let (x, y) = self.cols.xy(v, b);
            let limit = touchdown_severity::MAX_POSITION_RADII * self.lay.clearances[b];
            for (val, col) in [(x, self.lay.bearings[b].x), (y, self.lay.bearings[b].y)] {
                if val.abs() > limit {
                    return Some(RowProblem::OutOfRange {
                        column: col + 1,
                        name: self.names[col].clone(),
                        value_m: val,
                        limit_m: limit,
                    });
                }
            }
        }
        None
    }

    /// An accepted sample of the event, slot `seq`: to every bearing's
    /// engine and regime classifier, and to the observer.
    fn sample(&mut self, line: u64, v: &[f64], t: f64, seq: u64) -> Result<(), LogError> {
        let missing = match self.last_good_seq {
            Some(p) => seq - p - 1,
            None => seq,
        };
        let speed = self.cols.speed(v);
        for (b, engine) in self.engines.iter_mut().enumerate() {
            let (x, y) = self.cols.xy(v, b);
            let update = engine
                .push(seq, x, y)
                .map_err(|e: SampleError| LogError::Event {
                    path: self.path.to_path_buf(),
                    message: format!("{} {line}: {e}", self.unit),
                })?;
            let regime = &mut self.regimes[b];
            if missing > 0 {
                regime.gaps(missing);
            }
            regime.set_spin(speed.map(|rpm| rpm * std::f64::consts::PI / 30.0));
            regime.push(x, y);
            let e2 = (x * x + y * y) * self.inv_c2[b];
            if e2 > PLAUSIBLE2 {
                self.implausible.add(e2, b, line, t);
            }
            self.observer.sample(
                t,
                b,
                x,
                y,
                update.window_full.then_some(update.sliding_dval),
            );
        }
        self.last_good_seq = Some(seq);
        self.trailing_bad = 0;
        self.observer.row(seq, t, speed, self.cols.amb(v));
        self.info.last_line = line;
        self.info.end_s = t;
        self.info.speed_rpm_end = speed.or(self.info.speed_rpm_end);
        Ok(())
    }

    /// The report after the last row (`stats` of the read), or why there is
    /// no event to report.
    pub(super) fn finish(mut self, stats: ReadStats) -> Result<AnalysisReport, LogError> {
        let path = self.path;
        let opts = self.opts;
        let unit = self.unit;
        let event_err = |message: String| LogError::Event {
            path: path.to_path_buf(),
            message,
        };
        if stats.rows == 0 {
            return Err(LogError::NoData {
                path: path.to_path_buf(),
            });
        }
        let Phase::Event { .. } = self.phase else {
            if opts.start_at_delevitation {
                return Err(event_err(
                    "no delevitation in the log: the AMB-state column never goes from on to off"
                        .into(),
                ));
            }
            return Err(event_err(match opts.start_s {
                Some(s) if self.last_t.is_finite() => {
                    format!(
                        "no sample with t >= {} s (the event start); the log ends at t = {} s",
                        num(s),
                        num(self.last_t)
                    )
                }
                Some(s) => format!(
                    "no readable sample with t >= {} s (the event start)",
                    num(s)
                ),
                None => "no readable sample".into(),
            }));
        };
        let (fs, fs_source) = self.rate();
        let window = self.plan.window;
        let segments = self.last_good_seq.map_or(0, |s| s) + self.trailing_bad;
        self.info.segments = segments;
        self.info.samples = segments + 1;
        if let Some(m) = self.plan.end_segments {
            if segments < m {
                return Err(event_err(format!(
                    "the log ends {:.6} s into the event ({unit} {}), before its duration of {} s ({m} segments)",
                    segments as f64 / fs,
                    self.info.last_line,
                    num(opts.duration_s.unwrap_or(0.0))
                )));
            }
        }
        if segments < window {
            return Err(event_err(format!(
                "the window of {} segments is longer than the event ({segments} segments, {:.6} s at {} Hz)",
                window,
                segments as f64 / fs,
                num(fs)
            )));
        }
        self.warn_time_base(fs);
        self.warn_skipped_and_implausible();
        let mut bearings = vec![];
        let trailing_bad = self.trailing_bad;
        for (((b, engine), est), mut regime) in self
            .lay
            .bearings
            .iter()
            .zip(self.engines)
            .zip(&self.baseline)
            .zip(self.regimes)
        {
            regime.gaps(trailing_bad);
            let severity = engine.finish_at(segments, fs).map_err(SettingError::from)?;
            let (sigma, source) = match opts.noise_sigma_m {
                Some(s) => (Some(s), Some(NoiseSource::Given)),
                None => match est.sigma_m() {
                    Some(s) => (
                        Some(s),
                        Some(NoiseSource::Baseline {
                            samples: est.samples(),
                        }),
                    ),
                    None => (None, None),
                },
            };
            if severity.interruptions > 0 {
                self.warnings.push(format!(
                    "bearing {}: {} gaps longer than the window (feed interruptions)",
                    b.name, severity.interruptions
                ));
            }
            bearings.push(BearingReport {
                name: b.name.clone(),
                x_column: self.names[b.x].clone(),
                y_column: self.names[b.y].clone(),
                noise_floor_per_s: sigma.map(|s| noise_floor_per_s(s, fs, severity.clearance_m)),
                noise_sigma_m: sigma,
                noise_source: source,
                regimes: regime.finish(),
                severity,
            });
        }
        Ok(AnalysisReport {
            path: path.to_path_buf(),
            row_unit: unit,
            fs_hz: fs,
            fs_source,
            event: self.info,
            bearings,
            rows_read: stats.rows,
            bad_rows_skipped: self.skipped,
            bad_row_lines: self.skipped_lines,
            warnings: self.warnings,
        })
    }

    /// The rate: given (with a warning when the time column fits another),
    /// or the least-squares fit over every sample read.
    fn rate(&mut self) -> (f64, FsSource) {
        let fit = &self.time.fit;
        match self.opts.fs_hz {
            Some(fs) => {
                if let Some(f) = fit.rate() {
                    if fit.samples() > 100 && (f / fs - 1.0).abs() > 1e-3 {
                        self.warnings.push(format!(
                            "the time column fits {} Hz, not the given sampling rate {} Hz",
                            num(f),
                            num(fs)
                        ));
                    }
                }
                (fs, FsSource::Given)
            }
            None => (
                snap_rate_within(
                    fit.rate().unwrap_or(self.plan.fs_probe),
                    (5.0 * self.time.rate_rel_error()).clamp(2e-9, 1e-6),
                ),
                FsSource::TimeColumn {
                    intervals: fit.samples().saturating_sub(1),
                },
            ),
        }
    }

    /// Warnings on the time column: jitter, samples missing from the log.
    fn warn_time_base(&mut self, fs: f64) {
        let time = &self.time;
        if time.jitter_count > 0 {
            let rounding = if time.jitter_max_abs_s <= 1.0e-6 * (1.0 + 1e-9) {
                "; all within 1 us: the timestamps look rounded"
            } else {
                ""
            };
            self.warnings.push(format!(
                "time column spacing jitters: {} intervals differ from 1/fs ({} Hz) by more than 1 % (worst {:.1} %){rounding}",
                time.jitter_count,
                num(fs),
                time.jitter_max * 100.0
            ));
        }
        if time.missing_from_log > 0 {
            self.warnings.push(format!(
                "{} samples are missing from the log (gaps in t; the largest, {} samples, before data row {}): \
                 counted as missing samples, the time base kept",
                time.missing_from_log, time.largest_gap.0, time.largest_gap.1
            ));
        }
    }

    /// Warnings on the samples: bad rows skipped, positions beyond the
    /// plausible range.
    fn warn_skipped_and_implausible(&mut self) {
        let unit = self.unit;
        if self.skipped > 0 {
            self.warnings.push(format!(
                "{} bad rows skipped as missing samples ({unit}s {}{}); the first: {}",
                self.skipped,
                self.skipped_lines
                    .iter()
                    .map(u64::to_string)
                    .collect::<Vec<_>>()
                    .join(", "),
                if self.skipped > 10 { ", ..." } else { "" },
                self.first_problem.clone().unwrap_or_default()
            ));
        }
        if let (Some(first), Some(far)) = (self.implausible.first, self.implausible.farthest) {
            let name = |b: usize| self.lay.bearings[b].name.as_str();
            self.warnings.push(format!(
                "{} samples put the rotor centre more than {} clearances from the bearing centre, \
                 where no rotor in its backup bearing can be (the monitor refuses such positions as a \
                 sensor fault): the first at {} ({unit} {}, t = {} s), the farthest {} clearances at {} \
                 ({unit} {}, t = {} s); check the length unit (of unsuffixed columns, column suffixes) and the \
                 clearances",
                self.implausible.count,
                num(PLAUSIBLE_RANGE_CLEARANCES),
                name(first.bearing),
                first.line,
                num(first.t_s),
                num(far.e2.sqrt()),
                name(far.bearing),
                far.line,
                num(far.t_s),
            ));
        }
    }
}

/// One sample beyond [`PLAUSIBLE_RANGE_CLEARANCES`].
#[derive(Debug, Clone, Copy)]
struct FarSample {
    /// Squared distance from the bearing centre, clearances^2.
    e2: f64,
    bearing: usize,
    line: u64,
    t_s: f64,
}

/// The samples of an event beyond [`PLAUSIBLE_RANGE_CLEARANCES`], for the
/// warning: how many, the first and the farthest.
#[derive(Debug, Default)]
struct Implausible {
    count: u64,
    first: Option<FarSample>,
    farthest: Option<FarSample>,
}

impl Implausible {
    fn add(&mut self, e2: f64, bearing: usize, line: u64, t_s: f64) {
        let s = FarSample {
            e2,
            bearing,
            line,
            t_s,
        };
        self.count += 1;
        self.first.get_or_insert(s);
        if self.farthest.is_none_or(|f| e2 > f.e2) {
            self.farthest = Some(s);
        }
    }
}
