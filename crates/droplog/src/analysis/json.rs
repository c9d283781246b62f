//! The report as one JSON object: what `touchdown analyze --json` prints
//! and the Python module returns.

use super::report::{AnalysisReport, FsSource, NoiseSource};
use serde_json::{json, Value};

impl AnalysisReport {
    /// Start time of tumbling window `j` of the event, s:
    /// `t_start + j * n / fs`.
    pub fn window_start_s(&self, window: u64, j: usize) -> f64 {
        self.event.start_s + (j as u64 * window) as f64 / self.fs_hz
    }

    /// The report as one JSON object: `file`, `fs_hz`, `fs_source`, `event`,
    /// `rows_read`, `bad_rows_skipped`, `warnings`, and per bearing `name`,
    /// `clearance_m`, `vval` (1/s), `window`, `windows`, `segments`,
    /// `vval_sliding_max` (1/s), `vvala` (1/s), `dval` (clearance radii per
    /// window), `noise_floor` (1/s, null without an estimate), `regimes`
    /// and the times the figures fall at.
    pub fn to_json(&self) -> Value {
        let r = self;
        let bearings: Vec<Value> = r
            .bearings
            .iter()
            .map(|b| {
                let s = &b.severity;
                json!({
                    "name": b.name,
                    "x_column": b.x_column,
                    "y_column": b.y_column,
                    "clearance_m": s.clearance_m,
                    "vval": s.vval_per_s,
                    "window": s.window,
                    "windows": s.dval.len(),
                    "segments": s.segments,
                    "vval_window_index": s.vval_window_index,
                    "vval_window_start_s": s.vval_window_index.map(|j| r.window_start_s(s.window, j)),
                    "vval_sliding_max": s.vval_sliding_max_per_s,
                    "vval_sliding_max_end_s": s.vval_sliding_max_segment
                        .map(|k| r.event.start_s + (k + 1) as f64 / r.fs_hz),
                    "vvala": s.vvala_per_s,
                    "distance_clearances": s.distance_radii,
                    "dval": s.dval,
                    "missing_samples": s.missing_slots,
                    "interruptions": s.interruptions,
                    "noise_floor": b.noise_floor_per_s,
                    "noise_sigma_m": b.noise_sigma_m,
                    "noise_source": b.noise_source.map(|n| match n {
                        NoiseSource::Given => "given".to_string(),
                        NoiseSource::Baseline { .. } => "lead-in".to_string(),
                    }),
                    "regimes": b.regimes.record(),
                })
            })
            .collect();
        json!({
            "file": r.path.display().to_string(),
            "fs_hz": r.fs_hz,
            "fs_source": match r.fs_source {
                FsSource::Given => "given",
                FsSource::TimeColumn { .. } => "time column",
            },
            "event": {
                "start_s": r.event.start_s,
                "end_s": r.event.end_s,
                "first_line": r.event.first_line,
                "last_line": r.event.last_line,
                "samples": r.event.samples,
                "segments": r.event.segments,
                "speed_rpm_start": r.event.speed_rpm_start,
                "speed_rpm_end": r.event.speed_rpm_end,
            },
            "rows_read": r.rows_read,
            "bad_rows_skipped": r.bad_rows_skipped,
            "warnings": r.warnings,
            "bearings": bearings,
        })
    }
}
