//! The scan of a log held in memory, column by column: the time column
//! places the rows (the event's first and last row, the missing slots),
//! then each bearing's x and y columns go through that bearing's severity
//! engine, regime classifier and noise estimate on their own, the bearings
//! in parallel.
//!
//! It gives the report the row scan ([`Scan::row`]) gives, bit for bit: the
//! same engines see the same samples in the same order, only not row by
//! row. It takes only logs whose rows up to the end of the event are all
//! usable; at the first value the row scan would refuse (a value that is
//! not a finite number, a timestamp that does not place its row, a
//! position out of range) it gives up, and the row scan, which says what is
//! wrong where (or skips the row), reads the log instead.

use super::{AnalysisReport, FarSample, Implausible, LogError, SampleObserver, Scan, PLAUSIBLE2};
use crate::memory::MemoryLog;
use crate::reader::ReadStats;
use touchdown_severity::{EventSeverity, NoiseEstimator, RegimeClassifier};

/// Rows per block of the event's scan (the engines work through a block in
/// blocks of their own; the buffers of a block stay in the core's cache).
const BLOCK: usize = 8192;

// Analyses this thread scored column by column (for the tests, which check
// that clean logs do not fall back to the rows).
#[cfg(test)]
thread_local! {
    static TAKEN: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
}

/// Where the rows of the log are, from the time column alone.
#[derive(Debug, Default)]
struct RowPlan {
    /// Rows the row scan would read (it stops after the event's last).
    read: usize,
    /// The event's first row (0-based), when the event starts.
    first: Option<usize>,
    /// The event's last accepted row (0-based).
    last: usize,
    /// Lead-in rows before which a gap in the slots restarts the noise
    /// differences.
    lead_gaps: Vec<usize>,
    /// Event rows after missing slots: (row, missing slots before it).
    gaps: Vec<(usize, u64)>,
}

/// One bearing's columns and engines, scored on their own.
struct Bearing<'c> {
    index: usize,
    x: &'c [f64],
    y: &'c [f64],
    /// Factors of the x and y columns to metres.
    scale: (f64, f64),
    /// Largest position taken, m ([`touchdown_severity::MAX_POSITION_RADII`]
    /// clearances).
    limit_m: f64,
    /// `1/r^2`, 1/m^2.
    inv_c2: f64,
    engine: EventSeverity,
    regime: RegimeClassifier,
    baseline: NoiseEstimator,
    implausible: Implausible,
    /// Whether every value was taken (else the row scan reads the log).
    clean: bool,
}

/// What every bearing reads besides its own columns.
struct Shared<'c> {
    rows: &'c RowPlan,
    /// The time column and its factor to seconds.
    t: Option<(&'c [f64], f64)>,
    /// `1/fs`, s: the time of rows placed by their order.
    dt: f64,
    /// The rotor-speed column, rpm.
    speed: Option<&'c [f64]>,
}

impl Shared<'_> {
    /// The time of row `i`, s, as [`Scan::row`] takes it.
    #[inline]
    fn t(&self, i: usize) -> f64 {
        match self.t {
            Some((c, scale)) => c[i] * scale,
            None => i as f64 * self.dt,
        }
    }

    /// The rotor speed at row `i`, rpm, when the log has it and it is a
    /// number.
    #[inline]
    fn speed(&self, i: usize) -> Option<f64> {
        self.speed.map(|c| c[i]).filter(|s| s.is_finite())
    }
}

impl<O: SampleObserver> Scan<'_, O> {
    /// The report of the log `log` scored column by column, or `None` when
    /// a row up to the end of the event is one the row scan refuses (or the
    /// log has no rows): then the row scan must read it.
    pub(in crate::analysis) fn columnar(
        mut self,
        log: &MemoryLog,
    ) -> Option<Result<AnalysisReport, LogError>> {
        let threads = touchdown_severity::resolve_threads(self.opts.threads).ok()?;
        if log.rows() == 0 {
            return None;
        }
        let t = self.lay.t_col.map(|(c, scale)| (log.column(c), scale));
        let plan = self.place_rows(log, t)?;
        let shared = Shared {
            rows: &plan,
            t,
            dt: self.dt,
            speed: self.lay.speed_col.map(|c| log.column(c)),
        };
        let mut bearings: Vec<Bearing<'_>> = std::mem::take(&mut self.engines)
            .into_iter()
            .zip(std::mem::take(&mut self.regimes))
            .zip(std::mem::take(&mut self.baseline))
            .enumerate()
            .map(|(b, ((engine, regime), baseline))| {
                let columns = &self.lay.bearings[b];
                let c = self.lay.clearances[b];
                Bearing {
                    index: b,
                    x: log.column(columns.x),
                    y: log.column(columns.y),
                    scale: self.cols.scales[b],
                    limit_m: touchdown_severity::MAX_POSITION_RADII * c,
                    inv_c2: self.inv_c2[b],
                    engine,
                    regime,
                    baseline,
                    implausible: Implausible::default(),
                    clean: false,
                }
            })
            .collect();
        let workers = threads.min(bearings.len()).max(1);
        let per = bearings.len().div_ceil(workers);
        std::thread::scope(|s| {
            let mut groups = bearings.chunks_mut(per);
            let own = groups.next();
            for group in groups {
                let shared = &shared;
                s.spawn(move || group.iter_mut().for_each(|b| b.score(shared)));
            }
            if let Some(group) = own {
                group.iter_mut().for_each(|b| b.score(&shared));
            }
        });
        if !bearings.iter().all(|b| b.clean) {
            return None;
        }
        for b in bearings {
            self.engines.push(b.engine);
            self.regimes.push(b.regime);
            self.baseline.push(b.baseline);
            self.implausible.merge(b.implausible);
        }
        if let Some(first) = plan.first {
            let last = plan.last;
            self.info.last_line = last as u64 + 1;
            self.info.end_s = shared.t(last);
            self.info.speed_rpm_end = (first..=last).rev().find_map(|i| shared.speed(i));
        }
        let stats = ReadStats {
            rows: plan.read as u64,
            bytes: (plan.read * 8 * self.cols.read.len()) as u64,
            reached_end: plan.read == log.rows(),
        };
        #[cfg(test)]
        TAKEN.with(|n| n.set(n.get() + 1));
        Some(self.finish(stats))
    }

    /// Places the rows on the time base as [`Scan::row`] does (the time
    /// base's fit and warnings included) and finds the event's rows, or
    /// `None` at a time value the row scan would refuse.
    fn place_rows(&mut self, log: &MemoryLog, t: Option<(&[f64], f64)>) -> Option<RowPlan> {
        let rows = log.rows();
        let amb = self.lay.amb_col.map(|c| log.column(c));
        let speed = self.lay.speed_col.map(|c| log.column(c));
        let dt = self.dt;
        let t_of = |i: usize| match t {
            Some((c, scale)) => c[i] * scale,
            None => i as f64 * dt,
        };
        let mut plan = RowPlan::default();
        // The lead-in, row by row, until the event starts.
        let mut i = 0;
        let first_slot = loop {
            if i == rows {
                plan.read = rows;
                return Some(plan);
            }
            let ti = t_of(i);
            if !ti.is_finite() {
                return None;
            }
            let slot = self.time.slot(i as u64, ti).ok()?;
            self.last_t = ti;
            let amb_on = amb
                .map(|c| c[i])
                .filter(|a| a.is_finite())
                .map(|a| a != 0.0);
            if self.event_starts(amb_on, ti) {
                let sp = speed.map(|c| c[i]).filter(|s| s.is_finite());
                self.start_event(slot, ti, i as u64 + 1, sp);
                break slot;
            }
            if self.lead_in_gap(slot) {
                plan.lead_gaps.push(i);
            }
            i += 1;
        };
        let first = i;
        plan.first = Some(first);
        let end = self.plan.end_segments;
        if !self.time.use_t {
            // Rows placed by their order: row `first + k` is slot `k` of
            // the event.
            let last = match end {
                Some(m) if (m as usize) < rows - first => first + m as usize,
                _ => rows - 1,
            };
            if let Some((c, scale)) = t {
                if !c[first..=last].iter().all(|v| (v * scale).is_finite()) {
                    return None;
                }
            }
            self.last_t = t_of(last);
            self.last_good_seq = Some((last - first) as u64);
            plan.last = last;
            plan.read = last + 1;
            return Some(plan);
        }
        // Rows placed by their timestamps: missing slots where t jumps.
        let mut last_seq: Option<u64> = None;
        let mut last = first;
        plan.read = rows;
        for i in first..rows {
            let ti = t_of(i);
            if !ti.is_finite() {
                return None;
            }
            let slot = if i == first {
                first_slot
            } else {
                self.time.slot(i as u64, ti).ok()?
            };
            self.last_t = ti;
            let seq = slot - first_slot;
            if let Some(m) = end {
                if seq > m {
                    // A gap in the log runs past the end of the event.
                    self.trailing_bad = m - last_seq.unwrap_or(0);
                    plan.read = i + 1;
                    break;
                }
            }
            let missing = match last_seq {
                Some(p) => seq - p - 1,
                None => seq,
            };
            if missing > 0 {
                plan.gaps.push((i, missing));
            }
            last_seq = Some(seq);
            last = i;
            if end == Some(seq) {
                plan.read = i + 1;
                break;
            }
        }
        self.last_good_seq = last_seq;
        plan.last = last;
        Some(plan)
    }
}

impl Bearing<'_> {
    /// Feeds this bearing's samples to its engines; `clean` tells whether
    /// every value was taken.
    fn score(&mut self, shared: &Shared<'_>) {
        self.clean = self.try_score(shared).is_some();
    }

    fn try_score(&mut self, shared: &Shared<'_>) -> Option<()> {
        let rows = shared.rows;
        let (sx, sy) = self.scale;
        let lead_end = rows.first.unwrap_or(rows.read);
        // The lead-in: the noise estimate.
        let mut gaps = rows.lead_gaps.iter().copied().peekable();
        for i in 0..lead_end {
            let (x, y) = (self.x[i], self.y[i]);
            if !(x.is_finite() && y.is_finite()) {
                return None;
            }
            if gaps.next_if_eq(&i).is_some() {
                self.baseline.gap();
            }
            self.baseline.push(x * sx, y * sy);
        }
        let Some(first) = rows.first else {
            return Some(());
        };
        // The event: severity, regimes, implausible positions, a block of
        // rows at a time (no missing slot inside a block but before its
        // first row).
        let mut gaps = rows.gaps.iter().copied().peekable();
        let mut xs = [0.0f64; BLOCK];
        let mut ys = [0.0f64; BLOCK];
        let mut spin = [0.0f64; BLOCK];
        let mut seq = 0u64;
        let mut i = first;
        while i <= rows.last {
            let missing = gaps.next_if(|&(r, _)| r == i).map_or(0, |(_, m)| m);
            let next_gap = gaps.peek().map_or(rows.last + 1, |&(r, _)| r);
            let end = next_gap.min(i + BLOCK).min(rows.last + 1);
            let m = end - i;
            seq += missing;
            let (xs, ys) = (&mut xs[..m], &mut ys[..m]);
            // Scaled to metres, checked against the range and the
            // plausible range, in one pass.
            let (limit, inv_c2) = (self.limit_m, self.inv_c2);
            let e2 = |x: f64, y: f64| (x * x + y * y) * inv_c2;
            let (mut in_range, mut far) = (true, false);
            for ((o, &v), (p, &w)) in xs
                .iter_mut()
                .zip(&self.x[i..end])
                .zip(ys.iter_mut().zip(&self.y[i..end]))
            {
                let (x, y) = (v * sx, w * sy);
                in_range &= (x.abs() <= limit) & (y.abs() <= limit);
                far |= e2(x, y) > PLAUSIBLE2;
                *o = x;
                *p = y;
            }
            if !in_range {
                return None;
            }
            self.engine.push_run(seq, xs, ys).ok()?;
            if missing > 0 {
                self.regime.gaps(missing);
            }
            // Without a speed column the spin stays unknown, as it starts.
            let spin = shared.speed.map(|c| {
                let spin = &mut spin[..m];
                for (o, &rpm) in spin.iter_mut().zip(&c[i..end]) {
                    *o = if rpm.is_finite() {
                        rpm * std::f64::consts::PI / 30.0
                    } else {
                        f64::NAN
                    };
                }
                &*spin
            });
            self.regime.push_run(xs, ys, spin);
            if far {
                for (k, (&x, &y)) in xs.iter().zip(ys.iter()).enumerate() {
                    let e2 = e2(x, y);
                    if e2 > PLAUSIBLE2 {
                        let row = i + k;
                        self.implausible
                            .add(e2, self.index, row as u64 + 1, shared.t(row));
                    }
                }
            }
            seq += m as u64;
            i = end;
        }
        // Rows read after the event's last (a gap past its end): usable.
        for i in rows.last + 1..rows.read {
            if !(self.x[i].is_finite() && self.y[i].is_finite()) {
                return None;
            }
        }
        Some(())
    }
}

impl Implausible {
    /// Joins the far samples of another bearing (of a higher index), as if
    /// both had been counted row by row.
    fn merge(&mut self, other: Implausible) {
        let earlier = |a: &FarSample, b: &FarSample| (a.line, a.bearing) < (b.line, b.bearing);
        self.count += other.count;
        if let Some(o) = other.first {
            if self.first.is_none_or(|f| earlier(&o, &f)) {
                self.first = Some(o);
            }
        }
        if let Some(o) = other.farthest {
            if self
                .farthest
                .is_none_or(|f| o.e2 > f.e2 || (o.e2 == f.e2 && earlier(&o, &f)))
            {
                self.farthest = Some(o);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{BLOCK, TAKEN};
    use crate::{
        analyze_memory, AnalysisReport, AnalyzeOptions, Clearances, LogError, MemoryColumn,
        MemoryLog, NoObserver, SampleObserver,
    };
    use proptest::prelude::*;
    use std::sync::Arc;

    const FS: f64 = 10_000.0;
    const R: f64 = 250e-6;

    /// Wants the samples, so the analysis goes through the rows.
    struct RowByRow;

    impl SampleObserver for RowByRow {
        fn sample(&mut self, _: f64, _: usize, _: f64, _: f64, _: Option<f64>) {}
    }

    /// A fault put into the synthetic log at a row.
    #[derive(Debug, Clone, Copy)]
    enum Fault {
        NanX(usize),
        InfY(usize),
        NanT(usize),
        TimeBack(usize),
        /// Beyond the engine's range (a sensor fault, a refused row).
        OutOfRange(usize),
        /// Beyond the plausible range but taken (a warning), both bearings.
        Implausible(usize),
        /// A speed that is not a number (read leniently).
        NanSpeed(usize),
    }

    /// A drop of two bearings: levitated with noise for `lead` rows (AMBs
    /// on), then down in the clearance, bouncing, then whirling; `de` in
    /// micrometres, `nde` in metres. Rows in `drop_rows` are left out (gaps
    /// in t); `with_t`: the time column is there.
    fn drop_log(
        rows: usize,
        lead: usize,
        drop_rows: &[usize],
        faults: &[Fault],
        with_t: bool,
    ) -> MemoryLog {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut noise = move || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 1e-6
        };
        let mut cols: Vec<Vec<f64>> = vec![vec![]; 7];
        for i in 0..rows {
            let t = i as f64 / FS;
            let k = i.saturating_sub(lead) as f64 / FS;
            let (e, phase) = if i < lead {
                (0.02, 0.0)
            } else if k < 0.02 {
                (
                    0.97 * (1.0 - 0.3 * (std::f64::consts::TAU * 60.0 * k).sin().abs()),
                    -1.5,
                )
            } else {
                (0.97, std::f64::consts::TAU * 35.0 * k)
            };
            let (x, y) = (R * e * phase.cos() + noise(), R * e * phase.sin() + noise());
            let (x2, y2) = (0.9 * x + noise(), 0.9 * y + noise());
            let row = [
                t,
                6000.0 - 1000.0 * t,
                if i < lead { 1.0 } else { 0.0 },
                x * 1e6,
                y * 1e6,
                x2,
                y2,
            ];
            for (c, v) in cols.iter_mut().zip(row) {
                c.push(v);
            }
        }
        for &f in faults {
            match f {
                Fault::NanX(r) => cols[3][r] = f64::NAN,
                Fault::InfY(r) => cols[6][r] = f64::INFINITY,
                Fault::NanT(r) => cols[0][r] = f64::NAN,
                Fault::TimeBack(r) => cols[0][r] = cols[0][r.saturating_sub(2)] - 0.3 / FS,
                Fault::OutOfRange(r) => cols[5][r] = 2e6 * R,
                Fault::Implausible(r) => {
                    cols[3][r] = 5.0 * R * 1e6;
                    cols[6][r] = -5.0 * R;
                }
                Fault::NanSpeed(r) => cols[1][r] = f64::NAN,
            }
        }
        let names = [
            "t",
            "speed_rpm",
            "amb_on",
            "de_x_um",
            "de_y_um",
            "nde_x",
            "nde_y",
        ];
        let columns = names
            .iter()
            .zip(cols)
            .filter(|(n, _)| with_t || **n != "t")
            .map(|(n, c)| {
                let kept: Vec<f64> = c
                    .into_iter()
                    .enumerate()
                    .filter(|(i, _)| !drop_rows.contains(i))
                    .map(|(_, v)| v)
                    .collect();
                (n.to_string(), Arc::new(kept) as MemoryColumn)
            })
            .collect();
        MemoryLog::new("<dict>", columns).unwrap()
    }

    fn options() -> AnalyzeOptions {
        let mut clearances = Clearances::default();
        clearances.add_arg(&R.to_string()).unwrap();
        AnalyzeOptions {
            clearances,
            window: 200,
            regime_window_s: 0.02,
            ..AnalyzeOptions::default()
        }
    }

    fn show(r: &Result<AnalysisReport, LogError>) -> String {
        match r {
            Ok(report) => format!("{report:?}"),
            Err(e) => format!("error: {e}"),
        }
    }

    /// The analysis column by column and row by row: the same report or the
    /// same error; and whether the columns were scored on their own.
    fn both(log: &MemoryLog, opts: &AnalyzeOptions) -> (String, bool) {
        let before = TAKEN.with(|n| n.get());
        let columnar = show(&analyze_memory(log, opts, &mut NoObserver));
        let taken = TAKEN.with(|n| n.get()) > before;
        let rows = show(&analyze_memory(log, opts, &mut RowByRow));
        assert_eq!(columnar, rows);
        (columnar, taken)
    }

    #[test]
    fn clean_logs_are_scored_by_column_as_by_row() {
        let log = drop_log(3000, 800, &[], &[], true);
        let mut opts = options();
        let (report, taken) = both(&log, &opts);
        assert!(taken && report.contains("vval_per_s: Some("), "{report}");
        opts.start_s = Some(0.08);
        let (report, taken) = both(&log, &opts);
        assert!(taken && report.contains("Baseline"), "{report}");
        opts.duration_s = Some(0.15);
        assert!(both(&log, &opts).1);
        opts.start_s = None;
        opts.start_at_delevitation = true;
        assert!(both(&log, &opts).1);
        opts.fs_hz = Some(FS);
        assert!(both(&log, &opts).1);
        // The rate given and no time column: rows placed by their order.
        let log = drop_log(3000, 800, &[], &[], false);
        assert!(both(&log, &opts).1);
        opts.duration_s = None;
        opts.threads = 1;
        assert!(both(&log, &opts).1);
    }

    #[test]
    fn gaps_in_t_are_missing_samples_by_column_as_by_row() {
        let log = drop_log(3000, 800, &[900, 1500, 1501, 1502, 2990], &[], true);
        let mut opts = options();
        opts.start_s = Some(0.05);
        let (report, taken) = both(&log, &opts);
        assert!(
            taken && report.contains("samples are missing from the log"),
            "{report}"
        );
        // A gap that runs past the end of the event.
        opts.start_s = Some(0.1);
        opts.duration_s = Some(0.05);
        assert!(both(&log, &opts).1);
        // A gap longer than the window: a feed interruption.
        let long: Vec<usize> = (1200..1500).collect();
        let log = drop_log(3000, 800, &long, &[], true);
        let (report, taken) = both(&log, &opts);
        assert!(taken, "{report}");
    }

    #[test]
    fn faults_at_known_rows_give_the_row_scans_errors_and_warnings() {
        let faults = [
            (
                Fault::NanX(1234),
                "row 1235: column 4 (de_x_um): \"NaN\" is not a finite number",
            ),
            (
                Fault::InfY(300),
                "row 301: column 7 (nde_y): \"inf\" is not a finite number",
            ),
            (Fault::NanT(2000), "row 2001: column 1 (t)"),
            (Fault::TimeBack(1700), "row 1701"),
            (Fault::OutOfRange(2500), "row 2501"),
        ];
        for (fault, says) in faults {
            let log = drop_log(3000, 800, &[], &[fault], true);
            let mut opts = options();
            opts.start_s = Some(0.05);
            let (report, taken) = both(&log, &opts);
            assert!(!taken && report.contains(says), "{fault:?}: {report}");
            opts.skip_bad_rows = true;
            let (report, _) = both(&log, &opts);
            assert!(report.contains("bad rows skipped"), "{fault:?}: {report}");
        }
        // Taken, and said the same way: implausible positions, a speed that
        // is not a number, a bad row after the end of the event.
        let log = drop_log(
            3000,
            800,
            &[],
            &[
                Fault::Implausible(1000),
                Fault::Implausible(2000),
                Fault::NanSpeed(1500),
                Fault::NanX(2900),
            ],
            true,
        );
        let mut opts = options();
        opts.start_s = Some(0.05);
        opts.duration_s = Some(0.2);
        let (report, taken) = both(&log, &opts);
        assert!(
            taken && report.contains("more than 3 clearances"),
            "{report}"
        );
    }

    #[test]
    fn blocks_of_rows_and_of_samples_give_the_row_scans_report() {
        // Longer than a block of rows (gaps and faults at its edges), a
        // window that divides neither the event nor a block.
        let mut opts = options();
        opts.window = 333;
        opts.start_s = Some(0.05);
        let edges = [BLOCK - 1, BLOCK, BLOCK + 1, 2 * BLOCK + 17];
        let log = drop_log(3 * BLOCK + 5, 800, &edges, &[], true);
        let (report, taken) = both(&log, &opts);
        assert!(taken && report.contains("vval_per_s: Some("), "{report}");
        let log = drop_log(3 * BLOCK + 5, 800, &[], &[Fault::Implausible(BLOCK)], false);
        opts.fs_hz = Some(FS);
        assert!(both(&log, &opts).1);
        for fault in [
            Fault::NanX(BLOCK - 1),
            Fault::OutOfRange(BLOCK),
            Fault::InfY(2 * BLOCK + 1),
        ] {
            let log = drop_log(3 * BLOCK + 5, 800, &[], &[fault], true);
            let (report, taken) = both(&log, &opts);
            assert!(!taken && report.contains("row"), "{fault:?}: {report}");
        }
        // Events shorter than a block of samples of the engines (1024).
        opts.start_s = None;
        opts.fs_hz = None;
        opts.window = 200;
        for rows in [201, 450, 1023, 1025] {
            let log = drop_log(rows, 0, &[100], &[], true);
            assert!(both(&log, &opts).1, "{rows}");
        }
    }

    fn fault() -> impl Strategy<Value = Fault> {
        (0usize..7, 0usize..2500).prop_map(|(k, r)| match k {
            0 => Fault::NanX(r),
            1 => Fault::InfY(r),
            2 => Fault::NanT(r),
            3 => Fault::TimeBack(r),
            4 => Fault::OutOfRange(r),
            5 => Fault::Implausible(r),
            _ => Fault::NanSpeed(r),
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]
        #[test]
        fn any_faults_give_the_same_report_by_column_as_by_row(
            faults in proptest::collection::vec(fault(), 0..3),
            gaps in proptest::collection::vec(0usize..2500, 0..4),
            start in 0u8..3,
            duration in proptest::option::of(0.05f64..0.2),
            skip in any::<bool>(),
            fs_given in any::<bool>(),
            with_t in any::<bool>(),
        ) {
            let with_t = with_t || !fs_given;
            let log = drop_log(2500, 700, if with_t { &gaps } else { &[] }, &faults, with_t);
            let mut opts = options();
            match start {
                0 => {}
                1 => opts.start_s = Some(0.06),
                _ => opts.start_at_delevitation = true,
            }
            opts.duration_s = duration;
            opts.skip_bad_rows = skip;
            opts.fs_hz = fs_given.then_some(FS);
            let (_, taken) = both(&log, &opts);
            if faults.is_empty() {
                prop_assert!(taken);
            }
        }
    }
}
