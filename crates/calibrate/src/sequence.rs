//! Qualitative observations: the regime sequence an experiment showed at
//! one bearing ("short forward whirl, then bouncing, then rocking"), and a
//! graded distance of a simulated drop from it, so that an optimiser can
//! climb towards it rather than meet a pass/fail wall.
//!
//! The simulated drop is read as its regime timeline
//! ([`touchdown_severity::RegimeSummary::changes`]): segments of one
//! regime, `free` segments left out (the fall before the first contact, a
//! flight between bounces). The expected steps are laid over the timeline in
//! order, each over a contiguous run of segments (possibly none), the runs
//! covering it all; of all such alignments the closest counts:
//!
//! `distance = wrong / T + (1/m) sum_j (short_j / need_j + over_j / max_j)`
//!
//! * `wrong`: time in segments whose regime is not the step's they lie in,
//!   `T` the timeline's length (time in contact regimes);
//! * `short_j`: how much the step's time in its regime falls short of
//!   `need_j` (its `min_s`, or one classifier window when none is given: the
//!   step must show);
//! * `over_j`: how much it exceeds `max_s` when one is given (capped at
//!   `max_s`);
//! * `m`: the number of steps.
//!
//! 0 when the drop does what was seen; at most 3; lower is closer. An
//! ensemble scores the mean of its members' distances.

use serde::Serialize;
use touchdown_severity::Regime;

/// One expected step: a regime and how long it lasts.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Step {
    /// The regime (`None`: `any`, whatever the drop does, e.g. after a
    /// whirl whose end was not described).
    #[serde(serialize_with = "regime_name")]
    pub regime: Option<Regime>,
    /// At least this long, s (default: it must show, one window).
    pub min_s: Option<f64>,
    /// At most this long, s.
    pub max_s: Option<f64>,
}

fn regime_name<S: serde::Serializer>(r: &Option<Regime>, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(r.map_or(ANY, Regime::name))
}

/// The step that matches any regime.
pub const ANY: &str = "any";

/// A step's regime by its name: a regime's (`forward_whirl`, as in
/// `analyze --json`) or `any`.
pub(crate) fn step_regime(name: &str) -> Result<Option<Regime>, String> {
    if name == ANY {
        return Ok(None);
    }
    regime_named(name)
        .map(Some)
        .map_err(|e| format!("{e}, or {ANY}"))
}

/// A regime by its name (`forward_whirl`, as in `analyze --json`).
pub(crate) fn regime_named(name: &str) -> Result<Regime, String> {
    Regime::ALL
        .into_iter()
        .find(|r| r.name() == name)
        .ok_or_else(|| {
            format!(
                "unknown regime {name:?} (regimes: {})",
                Regime::ALL.map(Regime::name).join(", ")
            )
        })
}

/// The timeline of a drop: `(regime, duration_s)` per segment, `free` left
/// out and neighbours of one regime merged. `changes` are `(start_s,
/// regime)` from the event start, `end_s` the event's length.
pub fn timeline(changes: &[(f64, Regime)], end_s: f64) -> Vec<(Regime, f64)> {
    let mut out: Vec<(Regime, f64)> = Vec::new();
    for (i, &(t, r)) in changes.iter().enumerate() {
        let next = changes.get(i + 1).map_or(end_s, |c| c.0);
        let d = (next.min(end_s) - t).max(0.0);
        if r == Regime::Free || d == 0.0 {
            continue;
        }
        match out.last_mut() {
            Some((last, dur)) if *last == r => *dur += d,
            _ => out.push((r, d)),
        }
    }
    out
}

/// The graded distance of a timeline from the expected steps (see the
/// module). `window_s` is the classifier's window, the least time a step
/// without `min_s` must show.
pub fn distance(steps: &[Step], timeline: &[(Regime, f64)], window_s: f64) -> f64 {
    let m = steps.len();
    if m == 0 {
        return 0.0;
    }
    let n = timeline.len();
    let total: f64 = timeline.iter().map(|s| s.1).sum();
    let total = total.max(window_s);
    // cost of step j over segments a..b
    let block = |j: usize, a: usize, b: usize| -> f64 {
        let s = &steps[j];
        let (mut wrong, mut matched) = (0.0, 0.0);
        for &(r, d) in &timeline[a..b] {
            if s.regime.is_none_or(|g| g == r) {
                matched += d;
            } else {
                wrong += d;
            }
        }
        let need = match (s.regime, s.min_s) {
            (None, None) => 0.0,
            (_, m) => m.unwrap_or(window_s).max(window_s * 0.5),
        };
        let short = if need > 0.0 {
            (need - matched).max(0.0) / need
        } else {
            0.0
        };
        let over = s
            .max_s
            .map_or(0.0, |mx| ((matched - mx).max(0.0) / mx.max(1e-9)).min(1.0));
        wrong / total + (short + over) / m as f64
    };
    // best[b]: the least cost of steps 0..=j over segments 0..b
    let inf = f64::INFINITY;
    let mut best: Vec<f64> = (0..=n).map(|b| block(0, 0, b)).collect();
    for j in 1..m {
        let mut next = vec![inf; n + 1];
        for (b, slot) in next.iter_mut().enumerate() {
            for (a, prev) in best.iter().enumerate().take(b + 1) {
                let c = prev + block(j, a, b);
                if c < *slot {
                    *slot = c;
                }
            }
        }
        best = next;
    }
    best[n]
}

/// A timeline as text: `forward_whirl 0.15 s, bouncing 0.30 s`.
pub fn timeline_text(timeline: &[(Regime, f64)]) -> String {
    if timeline.is_empty() {
        return "no contact".into();
    }
    timeline
        .iter()
        .map(|(r, d)| format!("{} {d:.2} s", r.name()))
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;
    use Regime::*;

    fn step(regime: Regime, min_s: Option<f64>) -> Step {
        Step {
            regime: Some(regime),
            min_s,
            max_s: None,
        }
    }

    const W: f64 = 0.05;

    #[test]
    fn the_timeline_drops_free_and_merges() {
        let changes = [
            (0.0, Free),
            (0.05, Bouncing),
            (0.2, Free),
            (0.25, Bouncing),
            (0.4, Rocking),
        ];
        let t = timeline(&changes, 1.0);
        assert_eq!(t.len(), 2);
        assert_eq!(t[0].0, Bouncing);
        assert!((t[0].1 - 0.3).abs() < 1e-12);
        assert!((t[1].1 - 0.6).abs() < 1e-12);
    }

    #[test]
    fn what_was_seen_scores_zero_and_closer_scores_lower() {
        let steps = [
            step(ForwardWhirl, Some(0.1)),
            step(Bouncing, None),
            step(Rocking, None),
        ];
        let seen = [(ForwardWhirl, 0.2), (Bouncing, 0.3), (Rocking, 1.5)];
        assert_eq!(distance(&steps, &seen, W), 0.0);
        // Too short a whirl: graded by how short.
        let short = [(ForwardWhirl, 0.05), (Bouncing, 0.3), (Rocking, 1.5)];
        let shorter = [(ForwardWhirl, 0.0001), (Bouncing, 0.3), (Rocking, 1.5)];
        let none = [(Bouncing, 0.3), (Rocking, 1.5)];
        let d1 = distance(&steps, &short, W);
        let d2 = distance(&steps, &shorter, W);
        let d3 = distance(&steps, &none, W);
        assert!(0.0 < d1 && d1 < d2 && d2 <= d3, "{d1} {d2} {d3}");
        assert!((d1 - 0.5 / 3.0).abs() < 1e-9, "{d1}");
        // Wrong order: worse than a missing step.
        let swapped = [(Rocking, 1.5), (Bouncing, 0.3), (ForwardWhirl, 0.2)];
        let d4 = distance(&steps, &swapped, W);
        assert!(d4 > d3, "{d4} {d3}");
        // Nothing but rocking: every step but the last missing.
        let rocking = [(Rocking, 2.0)];
        let d5 = distance(&steps, &rocking, W);
        assert!((d5 - 2.0 / 3.0).abs() < 1e-9, "{d5}");
        // An extra regime in the middle costs its share of the time.
        let extra = [
            (ForwardWhirl, 0.2),
            (BackwardWhirl, 0.2),
            (Bouncing, 0.3),
            (Rocking, 1.3),
        ];
        let d6 = distance(&steps, &extra, W);
        assert!((d6 - 0.1).abs() < 1e-9, "{d6}");
    }

    #[test]
    fn a_maximum_duration_counts_the_excess() {
        let steps = [
            Step {
                regime: Some(ForwardWhirl),
                min_s: None,
                max_s: Some(0.2),
            },
            step(Rocking, None),
        ];
        let ok = [(ForwardWhirl, 0.15), (Rocking, 1.0)];
        let long = [(ForwardWhirl, 0.3), (Rocking, 1.0)];
        assert_eq!(distance(&steps, &ok, W), 0.0);
        assert!((distance(&steps, &long, W) - 0.25).abs() < 1e-9);
    }

    #[test]
    fn any_matches_whatever_follows() {
        let steps = [
            step(ForwardWhirl, Some(0.5)),
            Step {
                regime: None,
                min_s: None,
                max_s: None,
            },
        ];
        let long = [(ForwardWhirl, 0.8), (Bouncing, 0.3), (Rocking, 0.9)];
        assert_eq!(distance(&steps, &long, W), 0.0);
        let whirl_only = [(ForwardWhirl, 2.0)];
        assert_eq!(distance(&steps, &whirl_only, W), 0.0);
        let short = [(ForwardWhirl, 0.25), (Rocking, 1.75)];
        assert!((distance(&steps, &short, W) - 0.25).abs() < 1e-9);
        assert_eq!(step_regime("any").unwrap(), None);
        assert!(step_regime("anything").unwrap_err().contains("or any"));
    }

    #[test]
    fn regime_names_are_the_classifiers() {
        assert_eq!(regime_named("forward_whirl").unwrap(), ForwardWhirl);
        let e = regime_named("whirl").unwrap_err();
        assert!(
            e.contains("backward_whirl") && e.contains("\"whirl\""),
            "{e}"
        );
    }
}
