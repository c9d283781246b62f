//! Renders both plots to PNG and SVG and checks the files and the errors.

mod common;

use std::path::{Path, PathBuf};

use touchdown_plot::{
    orbit_canvas_size, orbit_plot, vval_canvas_size, vval_plot, OrbitTrace, OrbitUnits,
    OutputFormat, PlotError, TumblingWindow, VvalTrace,
};

const PNG_SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', b'\r', b'\n', 0x1a, b'\n'];

/// Checks `path` is a PNG of `size` with drawn content: enough non-white
/// pixels, many colours, and dark text pixels in the title band.
fn check_png(path: &Path, size: (u32, u32), min_colours: usize) {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(bytes[..8], PNG_SIGNATURE, "{}", path.display());
    let img = image::load_from_memory(&bytes).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), size, "{}", path.display());
    let non_white = img.pixels().filter(|p| p.0 != [255, 255, 255]).count();
    let total = (size.0 * size.1) as usize;
    assert!(
        non_white * 50 > total,
        "{} looks blank: {non_white} of {total}",
        path.display()
    );
    let colours: std::collections::HashSet<[u8; 3]> = img.pixels().map(|p| p.0).collect();
    assert!(
        colours.len() >= min_colours,
        "{}: only {} colours",
        path.display(),
        colours.len()
    );
    let title_ink = (0..size.0)
        .flat_map(|x| (0..50).map(move |y| (x, y)))
        .filter(|&(x, y)| img.get_pixel(x, y).0.iter().all(|c| *c < 100))
        .count();
    assert!(title_ink > 100, "{}: no title text drawn", path.display());
}

fn read_svg(path: &Path) -> String {
    let s = std::fs::read_to_string(path).unwrap();
    assert!(
        s.starts_with("<svg") || s.starts_with("<?xml"),
        "{}",
        path.display()
    );
    assert!(s.trim_end().ends_with("</svg>"));
    s
}

fn dir() -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix("touchdown-plot-")
        .tempdir()
        .unwrap()
}

fn vval_traces() -> Vec<VvalTrace> {
    common::two_bearings()
        .iter()
        .map(|o| common::vval_of(o, 1000, 10_000.0))
        .collect()
}

#[test]
fn orbit_png_and_svg() {
    let d = dir();
    let traces = common::two_bearings();
    let png = d.path().join("orbit.png");
    orbit_plot(&png, "Drop 17: orbits", &traces, OrbitUnits::Micrometres).unwrap();
    check_png(&png, orbit_canvas_size(2), 100);

    let svg = d.path().join("orbit.SVG");
    orbit_plot(&svg, "Drop 17: orbits", &traces, OrbitUnits::Micrometres).unwrap();
    let s = read_svg(&svg);
    for needle in [
        "x (µm)",
        "y (µm)",
        "DE",
        "NDE",
        "Drop 17: orbits",
        "clearance 250 µm",
        "clearance 200 µm",
        "start",
        "end",
        "clearance circle",
        "time (s)",
    ] {
        assert!(s.contains(needle), "SVG lacks {needle:?}");
    }
}

#[test]
fn orbit_in_clearance_units_and_grid() {
    let d = dir();
    let mut traces = common::two_bearings();
    traces.push(common::drop_orbit("Axial", 300e-6, 3000, 10_000.0, 30.0));
    let svg = d.path().join("grid.svg");
    orbit_plot(&svg, "three bearings", &traces, OrbitUnits::Clearance).unwrap();
    let s = read_svg(&svg);
    for needle in ["x / clearance", "y / clearance", "Axial", "NDE"] {
        assert!(s.contains(needle), "SVG lacks {needle:?}");
    }
    assert!(!s.contains("µm)"));
    let png = d.path().join("grid.PNG");
    orbit_plot(&png, "three bearings", &traces, OrbitUnits::Clearance).unwrap();
    assert_eq!(
        orbit_canvas_size(3),
        (2 * orbit_canvas_size(1).0, orbit_canvas_size(3).1)
    );
    check_png(&png, orbit_canvas_size(3), 100);
}

#[test]
fn orbit_single_sample() {
    let d = dir();
    let trace = OrbitTrace {
        bearing: "DE".into(),
        clearance_m: 1e-4,
        t_s: vec![0.0],
        x_m: vec![0.0],
        y_m: vec![0.0],
    };
    let png = d.path().join("one.png");
    orbit_plot(&png, "one sample", &[trace], OrbitUnits::Micrometres).unwrap();
    check_png(&png, orbit_canvas_size(1), 10);
}

#[test]
fn orbit_long_trace() {
    let d = dir();
    let trace = common::drop_orbit("DE", 250e-6, 200_000, 10_000.0, 60.0);
    let png = d.path().join("long.png");
    let t0 = std::time::Instant::now();
    orbit_plot(
        &png,
        "20 s drop",
        std::slice::from_ref(&trace),
        OrbitUnits::Micrometres,
    )
    .unwrap();
    check_png(&png, orbit_canvas_size(1), 100);
    let svg = d.path().join("long.svg");
    orbit_plot(&svg, "20 s drop", &[trace], OrbitUnits::Micrometres).unwrap();
    let size = std::fs::metadata(&svg).unwrap().len();
    assert!(size < 8_000_000, "SVG of a long trace is {size} bytes");
    eprintln!("long orbit: {:?}", t0.elapsed());
}

#[test]
fn vval_png_and_svg() {
    let d = dir();
    let traces = vval_traces();
    let png = d.path().join("vval.png");
    vval_plot(&png, "Drop 17: Vval", &traces, Some(200.0)).unwrap();
    check_png(&png, vval_canvas_size(2), 20);

    let svg = d.path().join("vval.svg");
    vval_plot(&svg, "Drop 17: Vval", &traces, Some(200.0)).unwrap();
    let s = read_svg(&svg);
    for needle in [
        "Vval (1/s)",
        "time (s)",
        "setpoint",
        "DE",
        "NDE",
        "sliding Vval",
        "tumbling Vval",
        "Drop 17: Vval",
    ] {
        assert!(s.contains(needle), "SVG lacks {needle:?}");
    }
}

#[test]
fn vval_without_setpoint_or_sliding() {
    let d = dir();
    let mut traces = vval_traces();
    traces[1].t_s.clear();
    traces[1].sliding_per_s.clear();
    let svg = d.path().join("v.svg");
    vval_plot(&svg, "windows only", &traces, None).unwrap();
    let s = read_svg(&svg);
    assert!(!s.contains("setpoint"));
    assert!(s.contains("Vval (1/s)"));
}

#[test]
fn vval_long_trace() {
    let d = dir();
    let orbit = common::drop_orbit("DE", 250e-6, 200_000, 10_000.0, 60.0);
    let trace = common::vval_of(&orbit, 1000, 10_000.0);
    let svg = d.path().join("long.svg");
    vval_plot(
        &svg,
        "20 s drop at 10 kHz",
        std::slice::from_ref(&trace),
        Some(300.0),
    )
    .unwrap();
    let size = std::fs::metadata(&svg).unwrap().len();
    assert!(size < 1_000_000, "SVG of a long Vval trace is {size} bytes");
    let png = d.path().join("long.png");
    vval_plot(&png, "20 s drop at 10 kHz", &[trace], Some(300.0)).unwrap();
    check_png(&png, vval_canvas_size(1), 10);
}

#[test]
fn format_from_extension() {
    assert_eq!(
        OutputFormat::from_path(Path::new("a/b.png")).unwrap(),
        OutputFormat::Png
    );
    assert_eq!(
        OutputFormat::from_path(Path::new("b.PnG")).unwrap(),
        OutputFormat::Png
    );
    assert_eq!(
        OutputFormat::from_path(Path::new("b.Svg")).unwrap(),
        OutputFormat::Svg
    );
    for bad in ["b.jpg", "b", "png", "b.png.txt", ".svg"] {
        let e = OutputFormat::from_path(Path::new(bad)).unwrap_err();
        assert!(matches!(e, PlotError::UnknownFormat { .. }), "{bad}");
        assert!(e.to_string().contains(bad), "{e}");
    }
}

#[test]
fn bad_extension_is_an_error_and_writes_nothing() {
    let d = dir();
    let path = d.path().join("orbit.jpeg");
    let e = orbit_plot(&path, "t", &common::two_bearings(), OrbitUnits::Micrometres).unwrap_err();
    assert!(matches!(e, PlotError::UnknownFormat { .. }));
    assert!(e.to_string().contains("orbit.jpeg"), "{e}");
    let e = vval_plot(&path, "t", &vval_traces(), None).unwrap_err();
    assert!(matches!(e, PlotError::UnknownFormat { .. }));
    assert!(!path.exists());
}

fn out(d: &tempfile::TempDir) -> PathBuf {
    d.path().join("x.png")
}

#[test]
fn empty_inputs_are_errors() {
    let d = dir();
    let p = out(&d);
    let e = orbit_plot(&p, "t", &[], OrbitUnits::Micrometres).unwrap_err();
    assert!(matches!(e, PlotError::NoTraces { .. }), "{e}");
    assert!(e.to_string().contains("x.png"));
    let e = vval_plot(&p, "t", &[], None).unwrap_err();
    assert!(matches!(e, PlotError::NoTraces { .. }), "{e}");

    let empty = OrbitTrace {
        bearing: "DE".into(),
        clearance_m: 1e-4,
        ..Default::default()
    };
    let e = orbit_plot(&p, "t", &[empty], OrbitUnits::Micrometres).unwrap_err();
    assert!(
        matches!(e, PlotError::EmptyTrace { ref bearing, .. } if bearing == "DE"),
        "{e}"
    );

    let empty = VvalTrace {
        bearing: "NDE".into(),
        ..Default::default()
    };
    let e = vval_plot(&p, "t", &[empty], Some(1.0)).unwrap_err();
    assert!(
        matches!(e, PlotError::EmptyTrace { ref bearing, .. } if bearing == "NDE"),
        "{e}"
    );
    assert!(!p.exists());
}

#[test]
fn mismatched_lengths_are_errors() {
    let d = dir();
    let p = out(&d);
    let mut traces = common::two_bearings();
    traces[1].y_m.pop();
    let e = orbit_plot(&p, "t", &traces, OrbitUnits::Micrometres).unwrap_err();
    match &e {
        PlotError::LengthMismatch {
            bearing,
            field,
            len,
            other_len,
            ..
        } => {
            assert_eq!(bearing, "NDE");
            assert_eq!(*field, "y_m");
            assert_eq!(*len + 1, *other_len);
        }
        other => panic!("unexpected {other}"),
    }
    assert!(
        e.to_string().contains("NDE") && e.to_string().contains("y_m"),
        "{e}"
    );

    let mut v = vval_traces();
    v[0].sliding_per_s.push(1.0);
    let e = vval_plot(&p, "t", &v, None).unwrap_err();
    assert!(
        matches!(
            e,
            PlotError::LengthMismatch {
                field: "sliding_per_s",
                ..
            }
        ),
        "{e}"
    );
    assert!(!p.exists());
}

#[test]
fn bad_values_are_errors() {
    let d = dir();
    let p = out(&d);
    for c in [0.0, -1e-4, f64::NAN, f64::INFINITY] {
        let mut traces = common::two_bearings();
        traces[0].clearance_m = c;
        let e = orbit_plot(&p, "t", &traces, OrbitUnits::Clearance).unwrap_err();
        assert!(matches!(e, PlotError::BadClearance { .. }), "{e}");
    }
    let mut traces = common::two_bearings();
    traces[0].x_m[10] = f64::NAN;
    let e = orbit_plot(&p, "t", &traces, OrbitUnits::Micrometres).unwrap_err();
    assert!(
        matches!(
            e,
            PlotError::NonFinite {
                field: "x_m",
                index: 10,
                ..
            }
        ),
        "{e}"
    );

    let mut v = vval_traces();
    v[0].windows.push(TumblingWindow {
        t_start_s: 1.0,
        t_end_s: 0.5,
        vval_per_s: 3.0,
    });
    let e = vval_plot(&p, "t", &v, None).unwrap_err();
    assert!(matches!(e, PlotError::BadWindow { .. }), "{e}");
    let e = vval_plot(&p, "t", &vval_traces(), Some(f64::NAN)).unwrap_err();
    assert!(matches!(e, PlotError::BadSetpoint { .. }), "{e}");
    let mut v = vval_traces();
    v[1].sliding_per_s[3] = f64::INFINITY;
    let e = vval_plot(&p, "t", &v, None).unwrap_err();
    assert!(
        matches!(
            e,
            PlotError::NonFinite {
                field: "sliding_per_s",
                index: 3,
                ..
            }
        ),
        "{e}"
    );
    assert!(!p.exists());
}

#[test]
fn unwritable_path_is_a_draw_error() {
    let d = dir();
    for name in ["missing/orbit.png", "missing/orbit.svg"] {
        let p = d.path().join(name);
        let e = orbit_plot(&p, "t", &common::two_bearings(), OrbitUnits::Micrometres).unwrap_err();
        assert!(matches!(e, PlotError::Draw { .. }), "{e}");
        assert!(e.to_string().contains(name), "{e}");
    }
}
