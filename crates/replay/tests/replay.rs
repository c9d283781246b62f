//! The log source and the pacer, on the real recorded drop log and a real
//! iceoryx2 service (no subscriber: sends reach nobody, which is counted).

use std::path::Path;
use std::time::Duration;
use touchdown_droplog::{AnalyzeOptions, Clearances, LengthUnit};
use touchdown_feed::ServiceNames;
use touchdown_replay::{replay, LogFileSource, ReplayOptions, Source};

const LOG: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../configs/logs/synthetic-drop.csv"
);

fn opts() -> AnalyzeOptions {
    let mut clearances = Clearances::default();
    clearances.add_arg("250e-6").unwrap();
    AnalyzeOptions {
        clearances,
        length_unit: LengthUnit::Metre,
        threads: 1,
        ..AnalyzeOptions::default()
    }
}

#[test]
fn the_log_source_yields_every_row_in_order_and_rewinds() {
    let mut src = LogFileSource::open(Path::new(LOG), &opts()).unwrap();
    assert_eq!(src.fs_hz().round(), 10_000.0);
    assert_eq!(src.bearings(), ["bb_left", "bb_right"]);
    let mut n = 0u64;
    let mut first = None;
    let mut amb_off = 0u64;
    while let Some(s) = src.next_sample().unwrap() {
        // The log's amb_on column becomes the sample's AMB flag.
        if s.flags & touchdown_feed::sample_flags::AMB_ON == 0 {
            amb_off += 1;
        }
        assert_eq!(s.seq, n);
        assert_eq!(s.planes, 2);
        assert!(s.xy_m[0][0].abs() < 250e-6 * 3.0);
        assert!(s.speed_rpm > 4000.0);
        first.get_or_insert(s);
        n += 1;
    }
    assert_eq!(n, 30_001);
    assert_eq!(amb_off, 20_001, "AMBs off from t = 1 s");
    let report = src.report().expect("the offline analysis");
    assert_eq!(report.event.samples, 30_001);
    src.rewind().unwrap();
    let again = src.next_sample().unwrap().unwrap();
    assert_eq!(Some(again), first);
}

#[test]
fn a_bad_log_is_refused_as_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.csv");
    std::fs::write(&p, "t,speed_rpm,temp\n0,1,2\n").unwrap();
    let err = LogFileSource::open(&p, &opts()).err().expect("refused");
    assert!(err.is_bad_input(), "{err}");
}

#[test]
fn pacing_keeps_the_rate_without_drift() {
    let mut src = LogFileSource::open(Path::new(LOG), &opts()).unwrap();
    let o = ReplayOptions {
        names: ServiceNames::with_prefix(&format!("tdtest-pace-{}", std::process::id())),
        rate: 1.0,
        paced: true,
        looped: false,
        wait_for: 0,
        wait_timeout: Duration::ZERO,
        max_samples: Some(3000),
        amb_off_at_s: None,
    };
    let r = replay(&mut src, &o).unwrap();
    assert_eq!(r.sent, 3000);
    assert_eq!(r.undelivered, 3000, "no subscriber");
    // Absolute deadlines: the first send is at its deadline or late by at
    // most the worst lateness, the last too, so the span is 2999 periods of
    // 100 us give or take the worst lateness, however many sends were late
    // in between (no drift accumulates).
    let slack = r.lateness_max_us * 1e-6 + 1e-4;
    assert!(
        (r.duration_s - 0.2999).abs() <= slack,
        "{} (max lateness {} us)",
        r.duration_s,
        r.lateness_max_us
    );
    assert!(r.lateness_p50_us.is_finite());
}

#[test]
fn looping_runs_whole_passes_and_a_bad_rate_is_refused() {
    let mut src = LogFileSource::open(Path::new(LOG), &opts()).unwrap();
    let mut o = ReplayOptions {
        names: ServiceNames::with_prefix(&format!("tdtest-loop-{}", std::process::id())),
        rate: 1.0,
        paced: false,
        looped: true,
        wait_for: 0,
        wait_timeout: Duration::ZERO,
        max_samples: Some(70_000),
        amb_off_at_s: Some(1.0),
    };
    let r = replay(&mut src, &o).unwrap();
    assert_eq!(r.sent, 70_000);
    assert_eq!(r.loops, 2, "two whole passes, stopped in the third");
    assert!(r.lateness_p50_us.is_nan(), "unpaced: no deadlines");
    o.rate = 0.0;
    assert!(replay(&mut src, &o).is_err());
}
