//! The figures of a drop as a user makes them: `simulate --plot
//! --relative-to-housing --plot-drop`, `plot drop` and `plot orbit
//! --relative-to-housing` of its log, and `plot vval`/`plot orbit` of a
//! monitor's capture, with the instants the data records marked.

mod common;
use common::{stderr, touchdown, DEFAULT_RIG};
use std::path::Path;

fn ok(args: &[&str]) {
    let o = touchdown(args);
    assert!(o.status.success(), "{args:?}: {}", stderr(&o));
}

fn svg(path: &Path) -> String {
    let s = std::fs::read_to_string(path).unwrap();
    assert!(s.trim_end().ends_with("</svg>"), "{}", path.display());
    s
}

fn png_size(path: &Path) -> (u32, u32) {
    image::open(path).unwrap().to_rgb8().dimensions()
}

/// The time of the first row of a CSV whose `amb_on` reads 0 after a 1.
fn first_off(csv: &str) -> f64 {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let amb = header.iter().position(|c| *c == "amb_on").unwrap();
    let mut prev = None;
    for l in lines {
        let f: Vec<&str> = l.split(',').collect();
        let on = f[amb] == "1";
        if prev == Some(true) && !on {
            return f[0].parse().unwrap();
        }
        prev = Some(on);
    }
    panic!("no delevitation in the log");
}

#[test]
fn simulated_drop_figures_mark_the_delevitation() {
    let dir = tempfile::tempdir().unwrap();
    let d = |f: &str| dir.path().join(f);
    let log = d("drop.csv");
    let args = |orbit: &Path, drop: &Path| {
        vec![
            "simulate".to_string(),
            "--rig".into(),
            DEFAULT_RIG.into(),
            "--speed-rpm".into(),
            "3000".into(),
            "--delevitation-s".into(),
            "0.1".into(),
            "--duration".into(),
            "0.2".into(),
            "--out".into(),
            log.to_str().unwrap().into(),
            "--plot".into(),
            orbit.to_str().unwrap().into(),
            "--relative-to-housing".into(),
            "--plot-drop".into(),
            drop.to_str().unwrap().into(),
        ]
    };
    for ext in ["svg", "png"] {
        let a = args(&d(&format!("orbit.{ext}")), &d(&format!("drop.{ext}")));
        ok(&a.iter().map(String::as_str).collect::<Vec<_>>());
    }
    assert_eq!(
        png_size(&d("orbit.png")),
        touchdown_plot::orbit_canvas_size(2)
    );
    assert_eq!(
        png_size(&d("drop.png")),
        touchdown_plot::drop_canvas_size(2)
    );
    let orbit = svg(&d("orbit.svg"));
    for needle in [
        "orbit from delevitation, relative to the housings",
        "bb_left relative to its housing",
        "x \u{2212} housing x (µm)",
        "clearance circle of the housing",
        "delevitation (AMBs off)",
        "t = 0.1000 s",
    ] {
        assert!(orbit.contains(needle), "orbit SVG lacks {needle:?}");
    }
    let drop = svg(&d("drop.svg"));
    for needle in [
        "contact force (N)",
        "speed (rpm)",
        "time (s)",
        "inner-race speed",
        "rotor speed",
        "bb_right \u{2014} contact force and speeds",
        "delevitation (AMBs off), t = 0.1000 s",
    ] {
        assert!(drop.contains(needle), "drop SVG lacks {needle:?}");
    }

    // plot drop of the log: the delevitation where amb_on goes 1 to 0.
    let csv = std::fs::read_to_string(&log).unwrap();
    let off = first_off(&csv);
    let out = d("log-drop.svg");
    ok(&[
        "plot",
        "drop",
        log.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let s = svg(&out);
    assert!(
        s.contains(&format!("delevitation (AMBs off), t = {off:.4} s")),
        "{off}"
    );
    assert!(s.contains("drop.csv: contact force and speeds"));

    // plot orbit of the log relative to the housings, from delevitation
    // and with simulate's title: simulate's figure, pixel for pixel.
    let rel = d("log-orbit.png");
    ok(&[
        "plot",
        "orbit",
        log.to_str().unwrap(),
        "--rig",
        DEFAULT_RIG,
        "--start",
        "delevitation",
        "--relative-to-housing",
        "--title",
        "default: drop at 3000 rpm, orbit from delevitation, relative to the housings",
        "--out",
        rel.to_str().unwrap(),
    ]);
    assert!(
        std::fs::read(&rel).unwrap() == std::fs::read(d("orbit.png")).unwrap(),
        "plot orbit --relative-to-housing of the log differs from simulate's orbit"
    );

    // A log without the force columns: plot drop names what it needs.
    let plain = d("plain.csv");
    let cut: String = csv
        .lines()
        .map(|l| l.split(',').take(6).collect::<Vec<_>>().join(",") + "\n")
        .collect();
    std::fs::write(&plain, cut).unwrap();
    let o = touchdown(&[
        "plot",
        "drop",
        plain.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("bb_left_normal_force_n"),
        "{}",
        stderr(&o)
    );
    // ... and plot orbit --relative-to-housing the housing's columns.
    let o = touchdown(&[
        "plot",
        "orbit",
        plain.to_str().unwrap(),
        "--rig",
        DEFAULT_RIG,
        "--relative-to-housing",
        "--out",
        d("plain-orbit.png").to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains(
            "the columns bb_left_housing_x_m, bb_left_housing_y_m, bb_right_housing_x_m, bb_right_housing_y_m"
        ),
        "{}",
        stderr(&o)
    );
}

/// A capture as the monitor writes it (name `drop-seq<N>-<bearing>-<level>`,
/// columns `seq` and `amb_on`): its trip, delevitation and re-levitation
/// are marked on plot vval and plot orbit.
#[test]
fn capture_figures_mark_trip_and_relevitation() {
    let dir = tempfile::tempdir().unwrap();
    let sim = dir.path().join("sim.csv");
    ok(&[
        "simulate",
        "--rig",
        DEFAULT_RIG,
        "--speed-rpm",
        "3000",
        "--delevitation-s",
        "0.2",
        "--duration",
        "0.25",
        "--out",
        sim.to_str().unwrap(),
    ]);
    // The capture: t, speed, positions, seq, amb_on back to 1 from 0.4 s.
    let csv = std::fs::read_to_string(&sim).unwrap();
    let mut capture =
        String::from("t,speed_rpm,bb_left_x,bb_left_y,bb_right_x,bb_right_y,seq,amb_on\n");
    let amb_col = csv
        .lines()
        .next()
        .unwrap()
        .split(',')
        .position(|c| c == "amb_on")
        .unwrap();
    for (k, l) in csv.lines().skip(1).enumerate() {
        let f: Vec<&str> = l.split(',').collect();
        let t: f64 = f[0].parse().unwrap();
        let amb = if t >= 0.4 { "1" } else { f[amb_col] };
        capture += &format!("{},{},{amb}\n", f[..6].join(","), 1000 + k);
    }
    let cap = dir.path().join("drop-seq4000-bb_right-danger.csv");
    std::fs::write(&cap, capture).unwrap();
    for kind in ["vval", "orbit"] {
        let out = dir.path().join(format!("{kind}.svg"));
        ok(&[
            "plot",
            kind,
            cap.to_str().unwrap(),
            "--rig",
            DEFAULT_RIG,
            "--out",
            out.to_str().unwrap(),
        ]);
        let s = svg(&out);
        // Sample 4000 is row 3000: t = 0.3 s.
        let needles: &[&str] = if kind == "vval" {
            &[
                "delevitation (AMBs off), t = 0.2000 s",
                "monitor trip (bb_right, danger), t = 0.3000 s",
                "re-levitation (AMBs on), t = 0.4000 s",
            ]
        } else {
            &[
                "delevitation (AMBs off)",
                "t = 0.2000 s",
                "monitor trip",
                "bb_right, danger, t = 0.3000 s",
                "re-levitation (AMBs on)",
                "t = 0.4000 s",
            ]
        };
        for n in needles {
            assert!(s.contains(n), "{kind} SVG lacks {n:?}");
        }
    }
}
