//! The block paths against the per-sample ones: `EventSeverity::push_run`
//! and `RegimeClassifier::push_run` give the very figures of `push` of each
//! sample in turn, bit for bit, on drops with every regime (free, bouncing,
//! rocking, whirl both ways, reversals, stalls), sequence gaps and feed
//! interruptions between runs, refused and non-finite samples at known
//! places, spins known, unknown and not finite, runs shorter and longer
//! than a block and windows that do not divide the event.

use proptest::prelude::*;
use std::f64::consts::TAU;
use touchdown_severity::{
    EventSeverity, Regime, RegimeClassifier, RegimeParams, RegimeSummary, SampleError,
};

const FS: f64 = 10_000.0;
/// Radial clearance, m.
const C: f64 = 250e-6;

/// A drop of `n` samples in pieces of `piece` samples: in each piece the
/// centre is free near the middle, bounces, rocks, or whirls forward or
/// backward (the kind from `kinds`), with noise of `noise` clearances.
fn drop(n: usize, piece: usize, kinds: &[u8], noise: f64, seed: u64) -> (Vec<f64>, Vec<f64>) {
    let mut state = seed | 1;
    let mut rand = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let (mut xs, mut ys) = (Vec::with_capacity(n), Vec::with_capacity(n));
    let mut angle = -1.5f64;
    for i in 0..n {
        let t = i as f64 / FS;
        let kind = kinds[(i / piece.max(1)) % kinds.len().max(1)];
        let (e, a) = match kind % 6 {
            0 => (0.05, 0.3),
            1 => (1.0 - 0.4 * (TAU * 40.0 * t).sin().abs(), -1.5),
            2 => (0.97, -1.57 + 0.8 * (TAU * 7.0 * t).sin()),
            3 => {
                angle += TAU * 35.0 / FS;
                (0.97, angle)
            }
            4 => {
                angle -= TAU * 60.0 / FS;
                (0.96, angle)
            }
            // At the contact radius: it crosses it on every other sample.
            _ => (0.95, angle),
        };
        xs.push(C * (e * a.cos() + noise * rand()));
        ys.push(C * (e * a.sin() + noise * rand()));
    }
    (xs, ys)
}

/// A fault at a sample of the drop.
#[derive(Debug, Clone, Copy)]
enum Fault {
    Nan(usize),
    Inf(usize),
    OutOfRange(usize),
}

fn params(window: u64) -> RegimeParams {
    RegimeParams {
        window,
        ..RegimeParams::at_rate(FS)
    }
}

/// Both engines of one bearing, fed the same samples per sample and by
/// runs: the same reports (the error too), bit for bit.
#[allow(clippy::too_many_arguments)]
fn check(
    xs: &[f64],
    ys: &[f64],
    spin: Option<&[f64]>,
    cuts: &[usize],
    gaps: &[u64],
    window: u64,
    regime_window: u64,
) -> RegimeSummary {
    let n = xs.len();
    let mut one = EventSeverity::new(C, window).unwrap();
    let mut run = EventSeverity::new(C, window).unwrap();
    let mut cls_one = RegimeClassifier::new(C, FS, params(regime_window));
    let mut cls_run = RegimeClassifier::new(C, FS, params(regime_window));
    // Runs from cut to cut; before each but the first a gap of missing
    // samples (0 for none).
    let mut bounds: Vec<usize> = cuts.iter().map(|&c| c.min(n)).collect();
    bounds.push(0);
    bounds.push(n);
    bounds.sort_unstable();
    bounds.dedup();
    let (mut seq, mut err_one, mut err_run): (u64, Option<SampleError>, Option<SampleError>) =
        (0, None, None);
    for (r, w) in bounds.windows(2).enumerate() {
        let (a, b) = (w[0], w[1]);
        let missing = if r == 0 {
            0
        } else {
            gaps[r % gaps.len().max(1)]
        };
        seq += missing;
        if missing > 0 {
            cls_one.gaps(missing);
            cls_run.gaps(missing);
        }
        for i in a..b {
            if err_one.is_none() {
                if let Err(e) = one.push(seq + (i - a) as u64, xs[i], ys[i]) {
                    err_one = Some(e);
                }
            }
            if let Some(s) = spin {
                cls_one.set_spin(Some(s[i]));
            }
            cls_one.push(xs[i], ys[i]);
        }
        if err_run.is_none() {
            err_run = run.push_run(seq, &xs[a..b], &ys[a..b]).err();
        }
        cls_run.push_run(&xs[a..b], &ys[a..b], spin.map(|s| &s[a..b]));
        seq += (b - a) as u64;
    }
    assert_eq!(format!("{err_one:?}"), format!("{err_run:?}"));
    let (fig_one, fig_run) = (one.finish(FS), run.finish(FS));
    assert_eq!(format!("{fig_one:?}"), format!("{fig_run:?}"));
    if let (Ok(a), Ok(b)) = (&fig_one, &fig_run) {
        assert_eq!(
            a.vval_sliding_max_per_s.to_bits(),
            b.vval_sliding_max_per_s.to_bits()
        );
        assert_eq!(a.distance_radii.to_bits(), b.distance_radii.to_bits());
    }
    let (reg_one, reg_run) = (cls_one.finish(), cls_run.finish());
    assert_eq!(format!("{reg_one:?}"), format!("{reg_run:?}"));
    reg_run
}

fn faulty(mut xs: Vec<f64>, mut ys: Vec<f64>, faults: &[Fault]) -> (Vec<f64>, Vec<f64>) {
    for &f in faults {
        match f {
            Fault::Nan(i) if i < xs.len() => xs[i] = f64::NAN,
            Fault::Inf(i) if i < ys.len() => ys[i] = f64::NEG_INFINITY,
            Fault::OutOfRange(i) if i < xs.len() => xs[i] = 2e6 * C,
            _ => {}
        }
    }
    (xs, ys)
}

#[test]
fn a_long_drop_in_runs_is_the_drop_sample_by_sample() {
    // Every kind, pieces that do not divide the blocks or the windows,
    // runs of every length from 1 to several blocks.
    let (xs, ys) = drop(23_457, 1_777, &[0, 1, 2, 3, 5, 4, 2, 3, 1], 0.004, 7);
    let spin: Vec<f64> = (0..xs.len()).map(|i| 600.0 - 0.01 * i as f64).collect();
    let cuts = [1, 2, 5, 1023, 1024, 1025, 2049, 4000, 9001, 9002, 17_000];
    for window in [1, 7, 1000, 1024, 3001] {
        let regimes = check(&xs, &ys, None, &cuts, &[0, 3], window, 500);
        // The drop has them all.
        for r in Regime::ALL {
            assert!(regimes.times.get(r) > 0.0, "{r:?}: {regimes:?}");
        }
        let regimes = check(&xs, &ys, Some(&spin), &cuts, &[2, 0, 1500], window, 333);
        assert!(regimes.whirls.iter().any(|w| w.spin_ratio.is_some()));
    }
    // No cuts at all: one run of the whole drop.
    check(&xs, &ys, None, &[], &[0], 1000, 500);
}

#[test]
fn faults_at_known_samples_give_the_same_errors_and_regimes() {
    let (xs, ys) = drop(6_000, 900, &[3, 2, 4, 1], 0.002, 11);
    for fault in [
        Fault::Nan(0),
        Fault::Nan(1),
        Fault::Inf(1023),
        Fault::Nan(1024),
        Fault::OutOfRange(2500),
        Fault::Inf(5999),
    ] {
        let (fx, fy) = faulty(xs.clone(), ys.clone(), &[fault]);
        let regimes = check(&fx, &fy, None, &[700, 3000], &[0, 4], 1000, 500);
        assert!(regimes.whirls.len() >= 2, "{regimes:?}");
    }
    // Spins that are not finite are unknown.
    let mut spin: Vec<f64> = vec![300.0; xs.len()];
    spin[10] = f64::NAN;
    spin[2000] = f64::INFINITY;
    spin[4096..4200].fill(f64::NAN);
    check(&xs, &ys, Some(&spin), &[], &[0], 500, 500);
}

#[test]
fn runs_shorter_than_a_block_and_than_a_window() {
    for n in [1usize, 2, 3, 17, 499, 1000, 1001, 1025] {
        let (xs, ys) = drop(n, 5, &[3, 5, 2], 0.003, n as u64);
        check(&xs, &ys, None, &[], &[0], 1000, 500);
        check(&xs, &ys, None, &[1, 3, 4, 700], &[1, 0, 2000], 3, 2);
    }
}

fn fault() -> impl Strategy<Value = Fault> {
    (0usize..3, 0usize..5000).prop_map(|(k, i)| match k {
        0 => Fault::Nan(i),
        1 => Fault::Inf(i),
        _ => Fault::OutOfRange(i),
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn any_drop_in_any_runs_is_the_drop_sample_by_sample(
        n in 1usize..5000,
        piece in 1usize..2000,
        kinds in proptest::collection::vec(0u8..6, 1..6),
        noise in 0.0f64..0.02,
        seed in any::<u64>(),
        cuts in proptest::collection::vec(0usize..5000, 0..6),
        gaps in proptest::collection::vec(0u64..1500, 1..4),
        faults in proptest::collection::vec(fault(), 0..3),
        window in 1u64..1500,
        regime_window in 2u64..800,
        with_spin in any::<bool>(),
    ) {
        let (xs, ys) = drop(n, piece, &kinds, noise, seed);
        let (xs, ys) = faulty(xs, ys, &faults);
        let spin: Vec<f64> = (0..n).map(|i| if i % 97 == 5 { f64::NAN } else { 400.0 + i as f64 }).collect();
        check(&xs, &ys, with_spin.then_some(&spin[..]), &cuts, &gaps, window, regime_window);
    }
}
