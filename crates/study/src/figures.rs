//! Figures of a finished (or partial) study: heat maps of each metric over
//! the first two axes, a panel per value of the others (the published
//! stiffness x damping maps, one per drop speed); line plots over the axis
//! for one-axis or zipped studies. Replicates give the mean, and their
//! standard deviation as a band on line plots.

use crate::results::{read_results, Manifest, ResultsError, RunRecord, RunStatus};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use touchdown_plot::{
    heatmap_plot, line_plot_with_band, HeatmapAxes, HeatmapPanel, LineAxes, PlotError, StudyLine,
};
use touchdown_severity::{clip, list, quote};

/// Why a study cannot be plotted.
#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    /// The results folder cannot be read.
    #[error(transparent)]
    Results(#[from] ResultsError),
    /// A figure cannot be drawn or written.
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// The results do not make the figure asked for (no such metric, no run ok).
    #[error("{dir}: {message}")]
    Data {
        /// The results folder.
        dir: PathBuf,
        /// What is missing.
        message: String,
    },
}

/// Mean and standard deviation of one metric over the ok replicates of each
/// grid point, and their number, keyed by the point's axis values.
type PointStats = BTreeMap<Vec<OrdF64>, (f64, f64, usize)>;

/// An `f64` that sorts (axis values are finite).
#[derive(Debug, Clone, Copy, PartialEq)]
struct OrdF64(f64);
impl Eq for OrdF64 {}
impl PartialOrd for OrdF64 {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for OrdF64 {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&other.0)
    }
}

fn numeric_values(
    dir: &Path,
    m: &Manifest,
    records: &[RunRecord],
) -> Result<Vec<Vec<OrdF64>>, FigureError> {
    records
        .iter()
        .map(|r| {
            r.values
                .iter()
                .zip(&m.axes)
                .map(|(v, axis)| {
                    v.parse::<f64>().map(OrdF64).map_err(|_| FigureError::Data {
                        dir: dir.to_path_buf(),
                        message: format!(
                            "axis {} has the value {}, not a number: it cannot be plotted",
                            clip(axis),
                            quote(v)
                        ),
                    })
                })
                .collect()
        })
        .collect()
}

fn stats(records: &[RunRecord], values: &[Vec<OrdF64>], metric: usize) -> PointStats {
    let mut acc: BTreeMap<Vec<OrdF64>, Vec<f64>> = BTreeMap::new();
    for (r, v) in records.iter().zip(values) {
        let entry = acc.entry(v.clone()).or_default();
        let x = r.metrics.get(metric).copied().unwrap_or(f64::NAN);
        if r.status == RunStatus::Ok && x.is_finite() {
            entry.push(x);
        }
    }
    acc.into_iter()
        .map(|(k, xs)| {
            if xs.is_empty() {
                return (k, (f64::NAN, f64::NAN, 0));
            }
            let n = xs.len() as f64;
            let mean = xs.iter().sum::<f64>() / n;
            let var = if xs.len() > 1 {
                xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)
            } else {
                0.0
            };
            (k, (mean, var.sqrt(), xs.len()))
        })
        .collect()
}

fn unique(values: &[Vec<OrdF64>], axis: usize) -> Vec<f64> {
    let mut u: Vec<OrdF64> = values.iter().map(|v| v[axis]).collect();
    u.sort();
    u.dedup();
    u.into_iter().map(|v| v.0).collect()
}

/// A file name for one metric: `FIG-<metric>.ext`, or `FIG.ext` when only one
/// figure is drawn.
fn out_path(out: &Path, metric: &str, single: bool) -> PathBuf {
    if single {
        return out.to_path_buf();
    }
    let stem = out
        .file_stem()
        .map_or("study".into(), |s| s.to_string_lossy().to_string());
    let ext = out
        .extension()
        .map_or("png".into(), |s| s.to_string_lossy().to_string());
    let safe: String = metric
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect();
    out.with_file_name(format!("{stem}-{safe}.{ext}"))
}

/// Unit suffixes of the key names (SI unless the name says otherwise),
/// longest first, and how a report writes them.
const UNIT_SUFFIXES: [(&str, &str); 24] = [
    ("_n_s_m", "N s/m"),
    ("_a_m_s", "A/(m s)"),
    ("_a_s_m", "A s/m"),
    ("_kg_m2", "kg m^2"),
    ("_kg_m3", "kg/m^3"),
    ("_rad_s", "rad/s"),
    ("_kg_m", "kg m"),
    ("_m_s2", "m/s^2"),
    ("_n_m", "N/m"),
    ("_n_a", "N/A"),
    ("_a_m", "A/m"),
    ("_m_s", "m/s"),
    ("_rpm", "rpm"),
    ("_deg", "deg"),
    ("_hz", "Hz"),
    ("_pa", "Pa"),
    ("_kg", "kg"),
    ("_um", "um"),
    ("_n", "N"),
    ("_s", "s"),
    ("_m", "m"),
    ("_a", "A"),
    ("_j", "J"),
    ("_w", "W"),
];

/// The factor from a quantity's stored unit to the unit its figures show:
/// 1e6 for a penetration in metres (figures show micrometres, the CSV and
/// JSON keep metres), 1 otherwise.
pub fn figure_scale(key: &str) -> f64 {
    let last = key.rsplit('.').next().unwrap_or(key);
    if last.contains("penetration") && last.ends_with("_m") {
        1e6
    } else {
        1.0
    }
}

/// An axis label in words with its unit, for a study axis's key path or a
/// metric name: `backup_bearings[*].support_damping_n_s_m` is "support
/// damping (N s/m)", `scenario.speed_rpm` "speed (rpm)",
/// `bb_left.max_penetration_m` "bb_left: max penetration (µm)" (in the
/// unit of [`figure_scale`]), `bb_left.vval`
/// "bb_left: Vval (1/s)". A short last name (`kd_a_s_m`) keeps its section
/// ("controller kd (A s/m)"); a name without a unit is dimensionless.
pub fn quantity_label(key: &str) -> String {
    let segments: Vec<&str> = key.split('.').collect();
    let last = segments.last().copied().unwrap_or(key);
    let (words, unit) = match last {
        "vval" => ("Vval".to_string(), Some("1/s")),
        "vvala" => ("Vvala".to_string(), Some("1/s")),
        "vval_sliding_max" => ("sliding Vval max".to_string(), Some("1/s")),
        _ => match UNIT_SUFFIXES
            .iter()
            .find(|(suffix, _)| last.len() > suffix.len() && last.ends_with(suffix))
        {
            Some((suffix, unit)) => (
                last[..last.len() - suffix.len()].replace('_', " "),
                Some(*unit),
            ),
            None => (last.replace('_', " "), None),
        },
    };
    let before = segments.len().checked_sub(2).map(|i| segments[i]);
    // A plane named in the path (`disks[central_disk]`) names the quantity.
    let named = before
        .and_then(|b| b.split_once('['))
        .map(|(_, i)| i.trim_end_matches(']'))
        .filter(|i| *i != "*" && i.parse::<usize>().is_err());
    let words = match (named, before) {
        (Some(name), _) => format!("{name} {words}"),
        (None, before) => match before {
            // A bearing's metric: name the bearing.
            Some(b) if !b.contains('[') && segments.len() == 2 && !is_section(b) => {
                format!("{b}: {words}")
            }
            // A short name reads with its section (`controller kd`).
            Some(b) if words.len() <= 3 => {
                let section = b.split('[').next().unwrap_or(b).replace('_', " ");
                format!("{section} {words}")
            }
            _ => words,
        },
    };
    let unit = if figure_scale(key) == 1e6 {
        Some("\u{b5}m")
    } else {
        unit
    };
    match unit {
        Some(u) => format!("{words} ({u})"),
        None => words,
    }
}

/// A rig or scenario section name (not a bearing's).
fn is_section(name: &str) -> bool {
    matches!(
        name,
        "scenario"
            | "mesh"
            | "material_damping"
            | "drive"
            | "drag"
            | "controller"
            | "surface"
            | "contact"
            | "brake"
    )
}

/// The label of a metric's axis, in words with its unit (see
/// `quantity_label`).
pub fn metric_label(name: &str) -> String {
    quantity_label(name)
}

/// Draws the study in `dir` for the metrics in `metrics` (all when empty):
/// for two or more axes a heat map per metric; for one axis or zipped axes
/// a line plot per figure with a line per bearing (`bb_left.vval` and
/// `bb_right.vval` in `FIG-vval`). Returns the files written. When all
/// metrics are drawn, one that no run has a value of (NaN in every run: a
/// race that never matched the rotor, a bearing never touched) is left out
/// instead of failing the rest; asked for by name, it is an error.
pub fn plot_study(dir: &Path, out: &Path, metrics: &[String]) -> Result<Vec<PathBuf>, FigureError> {
    touchdown_plot::OutputFormat::from_path(out)?;
    let (m, records) = read_results(dir)?;
    if records.is_empty() {
        return Err(FigureError::Data {
            dir: dir.to_path_buf(),
            message: "no runs in the results table yet".into(),
        });
    }
    let chosen: Vec<usize> = if metrics.is_empty() {
        (0..m.metrics.len()).collect()
    } else {
        metrics
            .iter()
            .map(|name| {
                m.metrics
                    .iter()
                    .position(|x| x == name)
                    .ok_or_else(|| FigureError::Data {
                        dir: dir.to_path_buf(),
                        message: format!(
                            "no metric {} (metrics: {})",
                            quote(name),
                            list(m.metrics.iter().map(String::as_str))
                        ),
                    })
            })
            .collect::<Result<_, _>>()?
    };
    let values = numeric_values(dir, &m, &records)?;
    let chosen: Vec<usize> = if metrics.is_empty() {
        chosen
            .into_iter()
            .filter(|&k| {
                stats(&records, &values, k)
                    .values()
                    .any(|(mean, _, _)| mean.is_finite())
            })
            .collect()
    } else {
        chosen
    };
    let log = |a: usize| m.log_axes.get(a).copied().unwrap_or(false);
    let mut written = vec![];
    let line_mode = m.axes.len() == 1 || m.combine == "zip";
    if line_mode {
        // One figure per figure name, a line per bearing: `bb_left.vval`
        // and `bb_right.vval` together in FIG-vval.
        let mut groups: Vec<(String, Vec<usize>)> = Vec::new();
        for &k in &chosen {
            let name = &m.metrics[k];
            let figure = name.split_once('.').map_or(name.as_str(), |(_, f)| f);
            match groups.iter_mut().find(|(g, _)| g == figure) {
                Some((_, ks)) => ks.push(k),
                None => groups.push((figure.to_string(), vec![k])),
            }
        }
        let single = groups.len() == 1;
        let xs = unique(&values, 0);
        for (figure, ks) in &groups {
            let scale = figure_scale(figure);
            let mut replicates = (usize::MAX, 0);
            let series: Vec<StudyLine> = ks
                .iter()
                .map(|&k| {
                    let st = stats(&records, &values, k);
                    let mut y = vec![f64::NAN; xs.len()];
                    let mut e = vec![0.0; xs.len()];
                    for (key, (mean, sd, n)) in &st {
                        if let Some(i) = xs.iter().position(|&x| x == key[0].0) {
                            y[i] = *mean * scale;
                            e[i] = if sd.is_finite() { *sd * scale } else { 0.0 };
                            if *n > 0 {
                                replicates = (replicates.0.min(*n), replicates.1.max(*n));
                            }
                        }
                    }
                    let name = &m.metrics[k];
                    StudyLine {
                        label: name
                            .split_once('.')
                            .map_or(name.clone(), |(bearing, _)| bearing.to_string()),
                        y,
                        spread: e.iter().any(|&s| s > 0.0).then_some(e),
                    }
                })
                .collect();
            let path = out_path(out, figure, single);
            let band = match replicates {
                (lo, hi) if lo == hi => {
                    format!("shaded: mean \u{b1} 1 std over {hi} replicates")
                }
                (lo, hi) => format!("shaded: mean \u{b1} 1 std over {lo}-{hi} replicates"),
            };
            line_plot_with_band(
                &path,
                &format!("{}: {figure}", m.study),
                &LineAxes {
                    x_label: &quantity_label(&m.axes[0]),
                    x_values: &xs,
                    x_log: log(0),
                    y_label: &metric_label(figure),
                },
                &series,
                &band,
            )?;
            written.push(path);
        }
        return Ok(written);
    }
    let single = chosen.len() == 1;
    for &k in &chosen {
        let name = &m.metrics[k];
        let st = stats(&records, &values, k);
        let path = out_path(out, name, single);
        let title = format!("{}: {name}", m.study);
        let xs = unique(&values, 0);
        let ys = unique(&values, 1);
        // Panels: every combination of the remaining axes' values.
        let scale = figure_scale(name);
        let mut panels: BTreeMap<Vec<OrdF64>, Vec<Vec<f64>>> = BTreeMap::new();
        for (key, (mean, _, _)) in &st {
            let z = panels
                .entry(key[2..].to_vec())
                .or_insert_with(|| vec![vec![f64::NAN; xs.len()]; ys.len()]);
            let ix = xs.iter().position(|&x| x == key[0].0);
            let iy = ys.iter().position(|&y| y == key[1].0);
            if let (Some(ix), Some(iy)) = (ix, iy) {
                z[iy][ix] = *mean * scale;
            }
        }
        let panels: Vec<HeatmapPanel> = panels
            .into_iter()
            .map(|(rest, z)| HeatmapPanel {
                title: if rest.is_empty() {
                    name.clone()
                } else {
                    rest.iter()
                        .zip(&m.axes[2..])
                        .map(|(v, a)| format!("{a} = {}", v.0))
                        .collect::<Vec<_>>()
                        .join(", ")
                },
                z,
            })
            .collect();
        // A metric over two decades or more, all positive, is coloured on
        // a log scale (peak forces, times to a speed match).
        let (lo, hi) = panels
            .iter()
            .flat_map(|p| p.z.iter().flatten())
            .filter(|z| z.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &z| {
                (a.min(z), b.max(z))
            });
        let z_log = lo > 0.0 && hi >= 100.0 * lo;
        let axes = HeatmapAxes {
            x_label: quantity_label(&m.axes[0]),
            x_values: xs,
            x_log: log(0),
            y_label: quantity_label(&m.axes[1]),
            y_values: ys,
            y_log: log(1),
            z_label: metric_label(name),
            z_log,
        };
        heatmap_plot(&path, &title, &axes, &panels)?;
        written.push(path);
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_are_words_with_units() {
        for (key, label) in [
            (
                "backup_bearings[*].support_damping_n_s_m",
                "support damping (N s/m)",
            ),
            (
                "backup_bearings[*].support_stiffness_n_m",
                "support stiffness (N/m)",
            ),
            (
                "backup_bearings[*].friction_coefficient",
                "friction coefficient",
            ),
            (
                "backup_bearings[*].inner_race_inertia_kg_m2",
                "inner race inertia (kg m^2)",
            ),
            ("scenario.speed_rpm", "speed (rpm)"),
            ("scenario.angle_deg", "angle (deg)"),
            ("ambs[*].controller.kd_a_s_m", "controller kd (A s/m)"),
            ("unbalance[0].magnitude_kg_m", "magnitude (kg m)"),
            ("vval", "Vval (1/s)"),
            ("bb_left.vval", "bb_left: Vval (1/s)"),
            (
                "bb_right.vval_sliding_max",
                "bb_right: sliding Vval max (1/s)",
            ),
            (
                "bb_left.max_penetration_m",
                "bb_left: max penetration (\u{b5}m)",
            ),
            ("final_speed_rpm", "final speed (rpm)"),
            ("disks[central_disk].mass_kg", "central_disk mass (kg)"),
            (
                "backup_bearings[*].radial_clearance_m",
                "radial clearance (m)",
            ),
        ] {
            assert_eq!(quantity_label(key), label, "{key}");
        }
    }
}
