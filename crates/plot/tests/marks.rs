//! The instants of a drop on its figures, orbits relative to the housing,
//! the drop plot, the study colour bar's ticks and the line plots' band
//! entry: real PNG and SVG files, checked by their text and geometry.

mod common;

use std::path::{Path, PathBuf};

use touchdown_plot::{
    drop_canvas_size, drop_plot, heatmap_plot, line_plot_with_band, orbit_canvas_size,
    orbit_plot_with, vval_canvas_size, vval_plot_with, DropEvent, DropEventKind, DropTrace,
    HeatmapAxes, HeatmapPanel, LineAxes, OrbitOptions, OrbitUnits, StudyLine, VvalTrace,
};

/// A directory for the figures: kept in `$TOUCHDOWN_KEEP_PLOTS` when set.
struct Out {
    _tmp: Option<tempfile::TempDir>,
    dir: PathBuf,
}

fn out() -> Out {
    match std::env::var_os("TOUCHDOWN_KEEP_PLOTS") {
        Some(d) => {
            let dir = PathBuf::from(d);
            std::fs::create_dir_all(&dir).unwrap();
            Out { _tmp: None, dir }
        }
        None => {
            let tmp = tempfile::Builder::new()
                .prefix("touchdown-marks-")
                .tempdir()
                .unwrap();
            let dir = tmp.path().to_path_buf();
            Out {
                _tmp: Some(tmp),
                dir,
            }
        }
    }
}

fn png_size(path: &Path) -> (u32, u32) {
    let img = image::open(path).unwrap().to_rgb8();
    img.dimensions()
}

fn events() -> Vec<DropEvent> {
    vec![
        DropEvent {
            kind: DropEventKind::Delevitation,
            t_s: 0.05,
            detail: String::new(),
        },
        DropEvent {
            kind: DropEventKind::Trip,
            t_s: 0.3125,
            detail: "NDE, danger".into(),
        },
        DropEvent {
            kind: DropEventKind::Relevitation,
            t_s: 0.4,
            detail: String::new(),
        },
    ]
}

/// The `(x, text)` of every `<text>` element of an SVG.
fn texts(svg: &str) -> Vec<(f64, f64, String)> {
    let mut out = Vec::new();
    let mut rest = svg;
    while let Some(k) = rest.find("<text") {
        rest = &rest[k..];
        let end = rest.find("</text>").unwrap();
        let tag = &rest[..end];
        let close = tag.find('>').unwrap();
        let attr = |name: &str| -> f64 {
            let k = tag.find(&format!(" {name}=\"")).unwrap() + name.len() + 3;
            tag[k..k + tag[k..].find('"').unwrap()].parse().unwrap()
        };
        out.push((attr("x"), attr("y"), tag[close + 1..].trim().to_string()));
        rest = &rest[end..];
    }
    out
}

/// The points of every polyline of an SVG drawn in `colour` (`#RRGGBB`).
fn polylines(svg: &str, colour: &str) -> Vec<Vec<(f64, f64)>> {
    svg.split("<polyline")
        .skip(1)
        .filter(|p| p[..p.find("/>").unwrap()].contains(&format!("stroke=\"{colour}\"")))
        .map(|p| {
            let k = p.find("points=\"").unwrap() + 8;
            p[k..k + p[k..].find('"').unwrap()]
                .split_whitespace()
                .map(|xy| {
                    let (x, y) = xy.split_once(',').unwrap();
                    (x.parse().unwrap(), y.parse().unwrap())
                })
                .collect()
        })
        .collect()
}

/// The pixel x of time `t` on the time axis of the panel whose tick labels
/// sit lowest above `y_max`, from two of its tick labels.
fn x_of(svg: &str, t: f64, y_max: f64) -> f64 {
    let ticks: Vec<(f64, f64, f64)> = texts(svg)
        .into_iter()
        .filter(|(_, y, _)| *y < y_max)
        .filter_map(|(x, y, s)| s.parse::<f64>().ok().map(|v| (x, y, v)))
        .collect();
    let row = ticks.iter().map(|t| t.1).fold(f64::MIN, f64::max);
    let row: Vec<&(f64, f64, f64)> = ticks.iter().filter(|t| t.1 == row).collect();
    let (a, b) = (row[0], row[row.len() - 1]);
    a.0 + (t - a.2) * (b.0 - a.0) / (b.2 - a.2)
}

#[test]
fn vval_marks_the_instants_at_their_time() {
    let o = out();
    let traces: Vec<VvalTrace> = common::two_bearings()
        .iter()
        .map(|t| common::vval_of(t, 1000, 10_000.0))
        .collect();
    let ev = events();
    let png = o.dir.join("marks-vval.png");
    vval_plot_with(&png, "Drop 17: Vval", &traces, Some(150.0), &ev).unwrap();
    assert_eq!(png_size(&png), vval_canvas_size(2));
    let svg_path = o.dir.join("marks-vval.svg");
    vval_plot_with(&svg_path, "Drop 17: Vval", &traces, Some(150.0), &ev).unwrap();
    let svg = std::fs::read_to_string(&svg_path).unwrap();
    for needle in [
        "delevitation (AMBs off), t = 0.0500 s",
        "monitor trip (NDE, danger), t = 0.3125 s",
        "re-levitation (AMBs on), t = 0.4000 s",
    ] {
        assert!(svg.contains(needle), "SVG lacks {needle:?}");
    }
    // One vertical line per panel at the trip, where the axis puts 0.3125 s.
    let lines = polylines(&svg, "#C51B7D");
    let vertical: Vec<&Vec<(f64, f64)>> = lines
        .iter()
        .filter(|l| l.len() == 2 && l[0].0 == l[1].0 && (l[0].1 - l[1].1).abs() > 30.0)
        .collect();
    assert_eq!(vertical.len(), 2, "{lines:?}");
    let (_, h) = vval_canvas_size(2);
    let first_panel_bottom = h as f64 / 2.0 + 40.0;
    let x = x_of(&svg, 0.3125, first_panel_bottom);
    assert!(
        (vertical[0][0].0 - x).abs() <= 1.5,
        "{} vs {x}",
        vertical[0][0].0
    );
}

#[test]
fn orbit_marks_the_instants_and_draws_relative_to_the_housing() {
    let o = out();
    let traces = common::two_bearings();
    let ev = events();
    let options = OrbitOptions {
        units: OrbitUnits::Micrometres,
        events: ev.clone(),
        relative_to_housing: true,
    };
    let png = o.dir.join("marks-orbit.png");
    orbit_plot_with(&png, "Drop 17: orbits", &traces, &options).unwrap();
    assert_eq!(png_size(&png), orbit_canvas_size(2));
    let svg_path = o.dir.join("marks-orbit.svg");
    orbit_plot_with(&svg_path, "Drop 17: orbits", &traces, &options).unwrap();
    let svg = std::fs::read_to_string(&svg_path).unwrap();
    for needle in [
        "DE relative to its housing",
        "x \u{2212} housing x (µm)",
        "y \u{2212} housing y (µm)",
        "clearance circle of the housing",
        "delevitation (AMBs off)",
        "t = 0.0500 s",
        "monitor trip",
        "NDE, danger, t = 0.3125 s",
        "re-levitation (AMBs on)",
        "t = 0.4000 s",
    ] {
        assert!(svg.contains(needle), "SVG lacks {needle:?}");
    }
    // A trip square per panel, in the trip's colour.
    let squares = svg
        .split("<polygon")
        .skip(1)
        .filter(|p| p[..p.find("/>").unwrap()].contains("fill=\"#C51B7D\""))
        .count();
    assert_eq!(squares, 2 + 2, "two orbit markers and two legend swatches");
}

#[test]
fn drop_plot_has_force_and_speeds_in_words() {
    let o = out();
    let n = 4000;
    let trace = |name: &str, f: f64| DropTrace {
        bearing: name.into(),
        t_s: (0..n).map(|i| i as f64 * 1e-4).collect(),
        normal_force_n: (0..n)
            .map(|i| f * ((i as f64 * 0.01).sin().max(0.0)))
            .collect(),
        race_speed_rpm: (0..n)
            .map(|i| 3000.0 * (1.0 - (-(i as f64) * 1e-3).exp()))
            .collect(),
        rotor_speed_rpm: (0..n).map(|i| 5000.0 - 0.2 * i as f64).collect(),
    };
    let traces = [trace("bb_left", 800.0), trace("bb_right", 500.0)];
    let ev = [DropEvent {
        kind: DropEventKind::Delevitation,
        t_s: 0.1,
        detail: String::new(),
    }];
    let png = o.dir.join("marks-drop.png");
    drop_plot(&png, "drop at 5000 rpm", &traces, &ev).unwrap();
    assert_eq!(png_size(&png), drop_canvas_size(2));
    let svg_path = o.dir.join("marks-drop.svg");
    drop_plot(&svg_path, "drop at 5000 rpm", &traces, &ev).unwrap();
    let svg = std::fs::read_to_string(&svg_path).unwrap();
    for needle in [
        "contact force (N)",
        "speed (rpm)",
        "time (s)",
        "contact force",
        "rotor speed",
        "inner-race speed",
        "bb_left \u{2014} contact force and speeds (max force 800 N)",
        "delevitation (AMBs off), t = 0.1000 s",
    ] {
        assert!(svg.contains(needle), "SVG lacks {needle:?}");
    }
    // The delevitation line is drawn in each of the four charts.
    let lines = polylines(&svg, "#9467BD");
    let vertical = lines
        .iter()
        .filter(|l| l.len() == 2 && l[0].0 == l[1].0 && (l[0].1 - l[1].1).abs() > 30.0)
        .count();
    assert_eq!(vertical, 4);
}

#[test]
fn colour_bar_has_round_ticks_linear_and_log() {
    let o = out();
    let axes = |log: bool| HeatmapAxes {
        x_label: "support stiffness (N/m)".into(),
        x_values: vec![1e6, 1e7, 1e8],
        x_log: true,
        y_label: "speed (rpm)".into(),
        y_values: vec![2000.0, 4000.0],
        y_log: false,
        z_label: "bb_left: max normal force (N)".into(),
        z_log: log,
    };
    let panel = HeatmapPanel {
        title: "p".into(),
        z: vec![vec![3.0, 40.0, 120.0], vec![7.0, 900.0, 2500.0]],
    };
    for (log, ticks) in [
        (false, &["500", "1000", "1500", "2000", "2500"][..]),
        (true, &["10", "100", "1000"][..]),
    ] {
        let svg_path = o.dir.join(format!("marks-heat-{log}.svg"));
        heatmap_plot(&svg_path, "t", &axes(log), std::slice::from_ref(&panel)).unwrap();
        let png_path = o.dir.join(format!("marks-heat-{log}.png"));
        heatmap_plot(&png_path, "t", &axes(log), std::slice::from_ref(&panel)).unwrap();
        let svg = std::fs::read_to_string(&svg_path).unwrap();
        let labels: Vec<String> = texts(&svg).into_iter().map(|t| t.2).collect();
        for t in ticks {
            assert!(
                labels.iter().any(|l| l == t),
                "log {log}: no tick {t}: {labels:?}"
            );
        }
        assert!(svg.contains("bb_left: max normal force (N)"));
    }
    // A value that is not positive cannot be on a log colour scale.
    let zero = HeatmapPanel {
        title: "p".into(),
        z: vec![vec![0.0, 40.0, 120.0], vec![7.0, 900.0, 2500.0]],
    };
    let err = heatmap_plot(&o.dir.join("bad.svg"), "t", &axes(true), &[zero]).unwrap_err();
    assert!(err.to_string().contains("log colour scale"), "{err}");
}

#[test]
fn line_plot_legend_names_the_band() {
    let o = out();
    let xs = [1.0, 2.0, 3.0];
    let series = [StudyLine {
        label: "bb_left".into(),
        y: vec![1.0, 2.0, 1.5],
        spread: Some(vec![0.1, 0.2, 0.1]),
    }];
    let axes = LineAxes {
        x_label: "friction coefficient",
        x_values: &xs,
        x_log: false,
        y_label: "Vval (1/s)",
    };
    let band = "shaded: mean \u{b1} 1 std over 4 replicates";
    let svg_path = o.dir.join("marks-lines.svg");
    line_plot_with_band(&svg_path, "t", &axes, &series, band).unwrap();
    let png_path = o.dir.join("marks-lines.png");
    line_plot_with_band(&png_path, "t", &axes, &series, band).unwrap();
    assert_eq!(png_size(&png_path), (1000, 620));
    let svg = std::fs::read_to_string(&svg_path).unwrap();
    assert!(svg.contains(band));
    // Without a spread there is no band and no entry.
    let plain = [StudyLine {
        spread: None,
        ..series[0].clone()
    }];
    line_plot_with_band(&svg_path, "t", &axes, &plain, band).unwrap();
    assert!(!std::fs::read_to_string(&svg_path).unwrap().contains(band));
}
