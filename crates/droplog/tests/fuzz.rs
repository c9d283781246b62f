//! Property tests: whatever bytes a drop log holds, and whatever rows of
//! cells, reading and analysing it returns a report or a typed error with
//! a bounded message, never a panic.

use proptest::prelude::*;
use std::io::Write as _;
use touchdown_droplog::{analyze, AnalyzeOptions, Clearances, NoObserver};

/// The longest message an error may have, bytes: a path, a line number and
/// a few quoted pieces of input, each at most 80 characters.
const MESSAGE_MAX: usize = 1500;

fn options(
    skip_bad_rows: bool,
    delevitation: bool,
    window: u64,
    fs: Option<f64>,
) -> AnalyzeOptions {
    let mut clearances = Clearances::default();
    clearances.add_arg("250e-6").unwrap();
    AnalyzeOptions {
        clearances,
        skip_bad_rows,
        start_at_delevitation: delevitation,
        window,
        fs_hz: fs,
        threads: 2,
        ..AnalyzeOptions::default()
    }
}

fn check(bytes: &[u8], opts: &AnalyzeOptions) -> Result<(), TestCaseError> {
    let mut f = tempfile::NamedTempFile::new().unwrap();
    f.write_all(bytes).unwrap();
    f.flush().unwrap();
    if let Err(e) = analyze(f.path(), opts, &mut NoObserver) {
        let m = e.to_string();
        prop_assert!(m.len() < MESSAGE_MAX, "{} bytes: {}", m.len(), &m[..400]);
    }
    Ok(())
}

/// A cell: a number, or something a real log may hold instead.
fn cell() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => (-1e-3f64..1e-3).prop_map(|v| format!("{v:e}")),
        1 => any::<f64>().prop_map(|v| v.to_string()),
        1 => Just(String::new()),
        1 => prop::sample::select(vec!["nan", "inf", "-inf", "1e400", "\"1.5\"", " 2 ", "0x10", "1,5", "\u{b5}m"])
            .prop_map(str::to_string),
        1 => "[ -~]{0,12}",
        1 => (1usize..5000).prop_map(|n| "9".repeat(n)),
    ]
}

/// Column names from the ones drop logs use, and some they should not.
fn column() -> impl Strategy<Value = String> {
    prop::sample::select(vec![
        "t",
        "t_ms",
        "t_us",
        "a_x",
        "a_y",
        "a_x_um",
        "a_y_um",
        "b_x_mm",
        "b_y_mm",
        "amb_on",
        "speed_rpm",
        "A_X",
        "a_x",
        "",
        "x",
        "_x",
        "t ",
    ])
    .prop_map(str::to_string)
}

fn log_text() -> impl Strategy<Value = String> {
    (
        prop::collection::vec(column(), 1..7),
        0usize..60,
        any::<bool>(),
    )
        .prop_flat_map(|(cols, rows, times)| {
            let width = cols.len();
            prop::collection::vec(
                prop::collection::vec(cell(), width.saturating_sub(1)..width + 2),
                rows,
            )
            .prop_map(move |rows| {
                let mut s = cols.join(",");
                s.push('\n');
                for (i, r) in rows.iter().enumerate() {
                    // Mostly a regular time base in the first column.
                    if times && !r.is_empty() {
                        s += &format!("{}", i as f64 * 1e-4);
                        s += ",";
                        s += &r[1..].join(",");
                    } else {
                        s += &r.join(",");
                    }
                    s.push('\n');
                }
                s
            })
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..2000)) {
        check(&bytes, &options(false, false, 1000, None))?;
        check(&bytes, &options(true, false, 1, Some(1e4)))?;
    }

    #[test]
    fn random_rows_of_cells_never_panic(
        text in log_text(),
        skip in any::<bool>(),
        delevitation in any::<bool>(),
        window in prop_oneof![Just(1u64), Just(3), Just(1000), Just(u64::MAX)],
        fs in prop_oneof![Just(None), Just(Some(1e4)), Just(Some(-1.0)), Just(Some(f64::NAN)), Just(Some(1e300))],
    ) {
        check(text.as_bytes(), &options(skip, delevitation, window, fs))?;
    }
}

/// Regressions: what the property tests found.
#[test]
fn found_by_fuzzing() {
    // A column name ending in a multi-byte character: the search for the
    // `_x`/`_y` suffix split the name inside that character (a panic).
    for header in [
        "t,\u{7fc}Y,a_x,a_y",
        "t,\u{b5}_x,a_x,a_y",
        "t,x\u{e9},a_x,a_y",
    ] {
        let text = format!("{header}\n0,0,0,0\n0.0001,0,1e-6,0\n");
        check(text.as_bytes(), &options(false, false, 1, None)).unwrap();
    }
}
