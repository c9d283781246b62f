//! The regime classifier on synthetic orbits with known answers: whirl at
//! any whirl rate (forward and backward, 3 to 50 Hz), rocking through arcs
//! of 30 to 150 degrees at 5 to 30 Hz, bouncing, transitions at known
//! instants, with and without Gaussian sensor noise, and the spin sign.

use std::f64::consts::{PI, TAU};
use touchdown_severity::{Regime, RegimeClassifier, RegimeParams, RegimeSummary};

const FS: f64 = 10_000.0;
/// Radial clearance, m.
const C: f64 = 250e-6;
/// Where the centre runs in contact, clearances.
const E: f64 = 0.98;
const DEG: f64 = PI / 180.0;

/// Seeded Gaussian deviates (splitmix64, Box-Muller).
struct Noise(u64);
impl Noise {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        ((z >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        (-2.0 * self.uniform().ln()).sqrt() * (TAU * self.uniform()).cos()
    }
}

/// Classifies `seconds` of an orbit given as (eccentricity in clearances,
/// angle in rad) of time, with Gaussian noise of `sigma` clearances per
/// axis.
fn classify(
    orbit: impl Fn(f64) -> (f64, f64),
    seconds: f64,
    sigma: f64,
    params: RegimeParams,
) -> RegimeSummary {
    let mut noise = Noise(42);
    let mut c = RegimeClassifier::new(C, FS, params);
    for i in 0..=(seconds * FS).round() as u64 {
        let (e, a) = orbit(i as f64 / FS);
        let x = C * (e * a.cos() + sigma * noise.normal());
        let y = C * (e * a.sin() + sigma * noise.normal());
        c.push(x, y);
    }
    c.finish()
}

fn defaults() -> RegimeParams {
    RegimeParams::at_rate(FS)
}

/// The whole event in regime `r`.
fn only(s: &RegimeSummary, r: Regime, seconds: f64, what: &str) {
    assert_eq!(
        s.changes,
        vec![(0.0, r)],
        "{what}: changes {:?}, times {:?}",
        s.changes,
        s.times
    );
    assert!(
        (s.times.get(r) - seconds).abs() < 1e-9,
        "{what}: {:?}",
        s.times
    );
}

const NOISE: [f64; 3] = [0.0, 0.01, 0.02];

#[test]
fn whirl_at_3_10_and_50_hz_both_ways() {
    for f in [3.0, 10.0, 50.0] {
        for (dir, regime) in [(1.0, Regime::ForwardWhirl), (-1.0, Regime::BackwardWhirl)] {
            for sigma in NOISE {
                let s = classify(
                    |t| (E, -PI / 2.0 + dir * TAU * f * t),
                    1.0,
                    sigma,
                    defaults(),
                );
                only(
                    &s,
                    regime,
                    1.0,
                    &format!("{f} Hz, dir {dir}, noise {sigma}"),
                );
            }
        }
    }
}

#[test]
fn rocking_through_30_90_and_150_degrees_at_5_to_30_hz() {
    for arc_deg in [30.0, 90.0, 150.0] {
        for f in [5.0, 10.0, 20.0, 30.0] {
            for sigma in NOISE {
                let s = classify(
                    |t| (E, -PI / 2.0 + 0.5 * arc_deg * DEG * (TAU * f * t).sin()),
                    1.0,
                    sigma,
                    defaults(),
                );
                only(
                    &s,
                    Regime::Rocking,
                    1.0,
                    &format!("{arc_deg} deg at {f} Hz, noise {sigma}"),
                );
            }
        }
    }
}

#[test]
fn a_swing_short_of_the_turn_count_is_rocking_and_past_it_whirl() {
    // Out and back through `arc` at 1.25 Hz: two runs of `arc` a period.
    let swing =
        |arc: f64| move |t: f64| (E, -PI / 2.0 + 0.5 * arc * (1.0 - (TAU * 1.25 * t).cos()));
    // 270 degrees out and back: rocking, however slow.
    let s = classify(swing(270.0 * DEG), 1.6, 0.01, defaults());
    only(&s, Regime::Rocking, 1.6, "270 deg");
    // 1.5 turns out and back: forward whirl out, backward whirl back.
    let s = classify(swing(1.5 * TAU), 0.8, 0.01, defaults());
    let regimes: Vec<Regime> = s.changes.iter().map(|c| c.1).collect();
    assert_eq!(
        regimes,
        [Regime::ForwardWhirl, Regime::BackwardWhirl],
        "{:?}",
        s.changes
    );
    assert!(
        (s.changes[1].0 - 0.4).abs() <= s.window_s,
        "{:?}",
        s.changes
    );
    // With two turns asked for, 1.5 turns is rocking.
    let mut p = defaults();
    p.whirl_turns = 2.0;
    let s = classify(swing(1.5 * TAU), 0.8, 0.01, p);
    only(&s, Regime::Rocking, 0.8, "1.5 turns, whirl_turns 2");
}

#[test]
fn bouncing_with_flights_even_when_it_goes_round() {
    for sigma in NOISE {
        // Impacts at 30 Hz at the bottom, flights up to 40 % of the
        // clearance.
        let s = classify(
            |t| (1.0 - 0.4 * (PI * 30.0 * t).sin().abs(), -PI / 2.0),
            1.0,
            sigma,
            defaults(),
        );
        only(&s, Regime::Bouncing, 1.0, &format!("noise {sigma}"));
        // The same while the impact point goes round twice a second: the
        // flights break the contact, so it is bouncing, not whirl.
        let s = classify(
            |t| {
                (
                    1.0 - 0.4 * (PI * 30.0 * t).sin().abs(),
                    -PI / 2.0 + TAU * 2.0 * t,
                )
            },
            1.0,
            sigma,
            defaults(),
        );
        only(
            &s,
            Regime::Bouncing,
            1.0,
            &format!("going round, noise {sigma}"),
        );
    }
}

/// Free at the centre to 0.10 s; bouncing at the bottom (30 impacts a second) to 0.35 s; rocking
/// through 90 degrees at 10 Hz to 0.75 s; forward whirl at 5 Hz (3 turns) to
/// 1.35 s; backward whirl at 10 Hz (3 turns) to 1.65 s; rocking through 60
/// degrees at 12 Hz to 1.85 s; free (lifted to the centre) to 2 s.
fn story(t: f64) -> (f64, f64) {
    let bottom = -PI / 2.0;
    let after_forward = bottom + 3.0 * TAU;
    let after_backward = after_forward - 3.0 * TAU;
    match t {
        t if t < 0.10 => (0.0, 0.0),
        t if t < 0.35 => (1.0 - 0.4 * (PI * 30.0 * (t - 0.10)).sin().abs(), bottom),
        t if t < 0.75 => (E, bottom + 45.0 * DEG * (TAU * 10.0 * (t - 0.35)).sin()),
        t if t < 1.35 => (E, bottom + TAU * 5.0 * (t - 0.75)),
        t if t < 1.65 => (E, after_forward - TAU * 10.0 * (t - 1.35)),
        t if t < 1.85 => (
            E,
            after_backward - 30.0 * DEG * (TAU * 12.0 * (t - 1.65)).sin(),
        ),
        _ => (0.0, 0.0),
    }
}

const STORY: [(f64, Regime); 7] = [
    (0.0, Regime::Free),
    (0.10, Regime::Bouncing),
    (0.35, Regime::Rocking),
    (0.75, Regime::ForwardWhirl),
    (1.35, Regime::BackwardWhirl),
    (1.65, Regime::Rocking),
    (1.85, Regime::Free),
];

/// The regimes of `s` are `expected`, each change within one window of its
/// instant.
fn assert_story(s: &RegimeSummary, expected: &[(f64, Regime)], what: &str) {
    let got: Vec<Regime> = s.changes.iter().map(|c| c.1).collect();
    let want: Vec<Regime> = expected.iter().map(|c| c.1).collect();
    assert_eq!(got, want, "{what}: {:?}", s.changes);
    for (&(t, r), &(t0, _)) in s.changes.iter().zip(expected) {
        assert!(
            (t - t0).abs() <= s.window_s + 1e-9,
            "{what}: {r:?} at {t} s, expected {t0} s within {} s",
            s.window_s
        );
    }
    // The times are the spans between the changes and sum to the event.
    let total: f64 = Regime::ALL.iter().map(|&r| s.times.get(r)).sum();
    assert!((total - 2.0).abs() < 1e-9, "{what}: {:?}", s.times);
}

#[test]
fn transitions_at_known_instants() {
    for sigma in NOISE {
        let s = classify(story, 2.0, sigma, defaults());
        assert_story(&s, &STORY, &format!("noise {sigma}"));
    }
    // A longer window: coarser, the same story, changes on its boundaries.
    let s = classify(story, 2.0, 0.02, RegimeParams::with_window_s(FS, 0.1));
    assert!((s.window_s - 0.1).abs() < 1e-12);
    assert_story(&s, &STORY, "0.1 s windows");
    for (t, _) in &s.changes {
        assert!(((t / 0.1).round() * 0.1 - t).abs() < 1e-9, "{t}");
    }
}

#[test]
fn the_spin_sign_says_which_whirl_is_forward() {
    let swapped: Vec<(f64, Regime)> = STORY
        .iter()
        .map(|&(t, r)| {
            let r = match r {
                Regime::ForwardWhirl => Regime::BackwardWhirl,
                Regime::BackwardWhirl => Regime::ForwardWhirl,
                r => r,
            };
            (t, r)
        })
        .collect();
    let mut cw = defaults();
    cw.spin_sign = -1.0;
    // The same orbit with clockwise spin: the whirls swap.
    let s = classify(story, 2.0, 0.01, cw);
    assert_story(&s, &swapped, "clockwise spin");
    // The mirrored orbit (y -> -y) with clockwise spin is the story again.
    let mirrored = |t: f64| {
        let (e, a) = story(t);
        (e, -a)
    };
    let s = classify(mirrored, 2.0, 0.01, cw);
    assert_story(&s, &STORY, "mirrored, clockwise spin");
}

#[test]
fn a_whirl_that_stops_ends_where_it_stopped() {
    // Forward whirl at 5 Hz for 0.6 s (3 turns), then the rotor sits where
    // it got to, with 1 % noise; then 0.4 s of whirl again from there.
    let orbit = |t: f64| {
        let a = match t {
            t if t < 0.6 => TAU * 5.0 * t,
            t if t < 1.2 => TAU * 3.0,
            t => TAU * 3.0 + TAU * 5.0 * (t - 1.2),
        };
        (E, -PI / 2.0 + a)
    };
    let s = classify(orbit, 1.6, 0.01, defaults());
    assert_eq!(
        s.changes,
        vec![
            (0.0, Regime::ForwardWhirl),
            (0.6, Regime::Rocking),
            (1.2, Regime::ForwardWhirl)
        ],
        "{:?}",
        s.times
    );
}

/// Classifies an orbit as [`classify`] does, with the spin speed (rad/s)
/// of `spin` at each sample (`None`: unknown there).
fn classify_spinning(
    orbit: impl Fn(f64) -> (f64, f64),
    spin: impl Fn(f64) -> Option<f64>,
    seconds: f64,
    sigma: f64,
) -> RegimeSummary {
    let mut noise = Noise(7);
    let mut c = RegimeClassifier::new(C, FS, defaults());
    for i in 0..=(seconds * FS).round() as u64 {
        let t = i as f64 / FS;
        let (e, a) = orbit(t);
        c.set_spin(spin(t));
        c.push(
            C * (e * a.cos() + sigma * noise.normal()),
            C * (e * a.sin() + sigma * noise.normal()),
        );
    }
    c.finish()
}

#[test]
fn each_whirl_run_has_its_frequency_and_its_ratio_to_the_spin() {
    // A steady whirl at f_w Hz under a steady spin of f_s Hz: one run over
    // the event, f_w Hz, ratio f_w / f_s; either direction, clockwise or
    // counter-clockwise spin speed alike (the ratio is of magnitudes).
    for (f_w, f_s, dir) in [
        (92.0, 92.0, 1.0),  // synchronous forward whirl
        (55.0, 98.0, 1.0),  // at a natural frequency below the spin
        (3.0, 20.0, 1.0),   // slow travel round the clearance
        (50.0, 98.0, -1.0), // backward
    ] {
        for sigma in NOISE {
            for sign in [1.0, -1.0] {
                let s = classify_spinning(
                    |t| (E, -PI / 2.0 + dir * TAU * f_w * t),
                    |_| Some(sign * TAU * f_s),
                    1.0,
                    sigma,
                );
                let what = format!("{f_w} Hz whirl, {f_s} Hz spin, dir {dir}, noise {sigma}");
                assert_eq!(s.whirls.len(), 1, "{what}: {:?}", s.whirls);
                let w = s.whirls[0];
                let want = if dir > 0.0 {
                    Regime::ForwardWhirl
                } else {
                    Regime::BackwardWhirl
                };
                assert_eq!(w.regime, want, "{what}");
                assert!(w.since_event_start_s < 0.01, "{what}: {w:?}");
                assert!((w.duration_s - 1.0).abs() < 0.01, "{what}: {w:?}");
                assert!((w.turns / f_w - 1.0).abs() < 0.01, "{what}: {w:?}");
                assert!((w.whirl_hz / f_w - 1.0).abs() < 0.005, "{what}: {w:?}");
                let ratio = w.spin_ratio.expect("spin known");
                assert!((ratio / (f_w / f_s) - 1.0).abs() < 0.005, "{what}: {w:?}");
            }
        }
    }
}

#[test]
fn the_ratio_is_over_the_spin_of_the_run_itself() {
    // The spin falls linearly from 100 Hz at 0 to 60 Hz at 1 s. A forward
    // whirl at 60 Hz to 0.4 s; rocking back through 30 degrees and up again
    // at 10 Hz to 0.7 s (lowest at 0.45, 0.55, 0.65 s); a forward whirl at
    // 20 Hz from 0.7 s to 1 s. A run counts from the start of its travel,
    // so the second one starts at the rocking's last low point, 0.65 s, and
    // travels 6 turns and 30 degrees in 0.35 s (17.38 Hz). Each ratio is
    // over the mean spin of its own run: 60 / 92 and 17.38 / 67.
    let spin_hz = |t: f64| 100.0 - 40.0 * t;
    let at_04 = -PI / 2.0 + TAU * 60.0 * 0.4;
    let orbit = |t: f64| {
        let a = match t {
            t if t < 0.4 => -PI / 2.0 + TAU * 60.0 * t,
            t if t < 0.7 => at_04 - 15.0 * DEG * (1.0 - (TAU * 10.0 * (t - 0.4)).cos()),
            t => at_04 + TAU * 20.0 * (t - 0.7),
        };
        (E, a)
    };
    let second_hz = (6.0 + 30.0 / 360.0) / 0.35;
    let expected = [
        (0.0, 0.4, 60.0, 60.0 / 92.0),
        (0.65, 1.0, second_hz, second_hz / 67.0),
    ];
    for sigma in NOISE {
        let s = classify_spinning(orbit, |t| Some(TAU * spin_hz(t)), 1.0, sigma);
        let what = format!("noise {sigma}");
        assert_eq!(
            s.changes.iter().map(|c| c.1).collect::<Vec<_>>(),
            [Regime::ForwardWhirl, Regime::Rocking, Regime::ForwardWhirl],
            "{what}: {:?}",
            s.changes
        );
        assert_eq!(s.whirls.len(), 2, "{what}: {:?}", s.whirls);
        for (w, (t0, t1, f_w, ratio)) in s.whirls.iter().zip(expected) {
            assert!((w.since_event_start_s - t0).abs() < 0.005, "{what}: {w:?}");
            assert!(
                (w.since_event_start_s + w.duration_s - t1).abs() < 0.005,
                "{what}: {w:?}"
            );
            assert!((w.whirl_hz / f_w - 1.0).abs() < 0.01, "{what}: {w:?}");
            let got = w.spin_ratio.expect("spin known");
            assert!(
                (got / ratio - 1.0).abs() < 0.01,
                "{what}: {w:?}, want {ratio}"
            );
        }
    }
}

#[test]
fn without_the_spin_a_run_has_its_frequency_but_no_ratio() {
    let orbit = |t: f64| (E, -PI / 2.0 + TAU * 30.0 * t);
    // Never told the spin.
    let s = classify(orbit, 0.5, 0.01, defaults());
    assert_eq!(s.whirls.len(), 1, "{:?}", s.whirls);
    assert!((s.whirls[0].whirl_hz / 30.0 - 1.0).abs() < 0.005);
    assert_eq!(s.whirls[0].spin_ratio, None);
    // Told, except for 1 ms in the middle of the run (a speed the log
    // could not read): no ratio rather than a wrong one.
    let s = classify_spinning(
        orbit,
        |t| (!(0.25..0.251).contains(&t)).then_some(TAU * 60.0),
        0.5,
        0.01,
    );
    assert_eq!(s.whirls.len(), 1, "{:?}", s.whirls);
    assert_eq!(s.whirls[0].spin_ratio, None);
    // A non-finite speed is unknown too.
    let s = classify_spinning(
        orbit,
        |t| Some(if t < 0.1 { f64::NAN } else { TAU * 60.0 }),
        0.5,
        0.0,
    );
    assert_eq!(s.whirls[0].spin_ratio, None);
}
