//! The soak's plan: what the feed publishes in every sample slot (a pure
//! function of the slot, so a restarted feed publishes the same samples and
//! the supervisor can recompute any of them), and when the supervisor
//! injects its faults.
//!
//! A **slot** is one sampling instant of the run: slot `k` is due at
//! `t0 + k / fs` on CLOCK_MONOTONIC, whichever feed process sends it. The
//! sequence number a feed puts on it is `k - offset`, with `offset` 0 for a
//! feed whose sequence continues across restarts and its first slot for one
//! that restarts at 0.

use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};
use touchdown_droplog::SyntheticDrop;
use touchdown_feed::{Sample, MAX_PLANES};
use touchdown_severity::LiveSeverity;
use touchdown_sim::SensorNoise;

use crate::error::bail;
use crate::Result;

/// Levitated rotor speed, rpm (the shipped synthetic drop's).
pub const SPEED_RPM: f64 = 5000.0;
/// Sensor noise, standard deviation per axis, m (the shipped synthetic
/// drop's: a Vval floor of about 35 /s with a 250 um clearance).
pub const NOISE_SIGMA_M: f64 = 0.5e-6;
/// Length of a drop, s: the shipped synthetic drop's path from the
/// switch-off on (fall, bounces, whirl building up); then the rotor is
/// levitated again.
pub const DROP_S: f64 = 1.0;
/// A glitched position out of range, clearances from the centre.
pub const GLITCH_CLEARANCES: f64 = 4.0;

/// One bearing of the monitor's config, as the feed fills it.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct Bearing {
    pub plane: usize,
    pub clearance_m: f64,
}

/// What a glitched sample carries on its planes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GlitchValue {
    /// `GLITCH_CLEARANCES` clearances off centre.
    OutOfRange,
    /// NaN in x and y.
    Nan,
}

/// A burst of glitched samples: slots `start + i * every` for `i * every <
/// len` (every 1: a run; 8: one in eight).
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct Glitch {
    pub start: u64,
    pub len: u64,
    pub every: u64,
    pub value: GlitchValue,
    /// Bit `b`: bearing `b` of [`Plan::bearings`] is glitched.
    pub bearings: u32,
    /// Placed on a drop's danger crossing.
    pub during_drop: bool,
}

impl Glitch {
    pub fn end(&self) -> u64 {
        self.start + self.len
    }
    /// Samples it glitches.
    pub fn samples(&self) -> u64 {
        self.len.div_ceil(self.every)
    }
}

/// Everything the feed process needs (written as JSON for it).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Plan {
    pub prefix: String,
    pub fs_hz: f64,
    /// CLOCK_MONOTONIC of slot 0, ns; 0: the feed that reads it starts
    /// the clock (the run's first).
    pub t0_ns: u64,
    pub seed: u64,
    pub bearings: Vec<Bearing>,
    /// A send later than this after its due time is reported (half the
    /// monitor's watchdog time), ns.
    pub late_ns: u64,
    /// Slots of a drop.
    pub drop_samples: u64,
    /// First slot of each drop, increasing.
    pub drops: Vec<u64>,
    /// Increasing, not overlapping.
    pub glitches: Vec<Glitch>,
}

/// The clean sample of any slot: the levitated baseline or a drop, plus the
/// sensor noise of that slot.
pub struct Content<'a> {
    plan: &'a Plan,
    noise: SensorNoise,
    levitated: SyntheticDrop,
    dropping: SyntheticDrop,
    planes: u32,
}

impl<'a> Content<'a> {
    pub fn new(plan: &'a Plan) -> Self {
        let path = |lead_in_s| SyntheticDrop {
            fs_hz: plan.fs_hz,
            lead_in_s,
            speed_rpm: SPEED_RPM,
            bearings: vec![],
            noise_sigma_m: 0.0,
            ..SyntheticDrop::default()
        };
        Content {
            plan,
            noise: SensorNoise::new(plan.seed, NOISE_SIGMA_M),
            // Before its lead-in ends the synthetic path is the levitated
            // unbalance orbit (2 % of the clearance); from 0 on, the drop.
            levitated: path(f64::INFINITY),
            dropping: path(0.0),
            planes: plan
                .bearings
                .iter()
                .map(|b| b.plane as u32 + 1)
                .max()
                .unwrap_or(0),
        }
    }

    /// The drop slot `slot` is in: (index, slots since its start).
    pub fn drop_at(&self, slot: u64) -> Option<(usize, u64)> {
        let i = self.plan.drops.partition_point(|&d| d <= slot);
        let i = i.checked_sub(1)?;
        let k = slot - self.plan.drops[i];
        (k < self.plan.drop_samples).then_some((i, k))
    }

    /// The clean sample of `slot` (sequence number `slot`, time `slot / fs`;
    /// the feed renumbers it).
    pub fn clean(&self, slot: u64) -> Sample {
        let fs = self.plan.fs_hz;
        let dropped = self.drop_at(slot);
        let mut s = Sample::new(
            slot,
            slot as f64 / fs,
            SPEED_RPM,
            dropped.is_none(),
            self.planes,
        );
        let mut noise = [0.0; 2 * MAX_PLANES];
        self.noise.draw(slot, &mut noise);
        for (b, bearing) in self.plan.bearings.iter().enumerate() {
            let c = bearing.clearance_m;
            let (x, y) = match dropped {
                Some((_, k)) => self.dropping.position(b, c, k as f64 / fs),
                None => self.levitated.position(b, c, slot as f64 / fs),
            };
            s.xy_m[bearing.plane] = [x + noise[2 * b], y + noise[2 * b + 1]];
        }
        s
    }

    /// Applies the glitch of `slot`, if any; returns whether there was one.
    pub fn glitch(&self, slot: u64, s: &mut Sample) -> bool {
        let g = self.plan.glitches.partition_point(|g| g.start <= slot);
        let Some(g) = g.checked_sub(1).map(|i| &self.plan.glitches[i]) else {
            return false;
        };
        if slot >= g.end() || (slot - g.start) % g.every != 0 {
            return false;
        }
        for (b, bearing) in self.plan.bearings.iter().enumerate() {
            if g.bearings & (1 << b) != 0 {
                s.xy_m[bearing.plane] = match g.value {
                    GlitchValue::OutOfRange => [GLITCH_CLEARANCES * bearing.clearance_m, 0.0],
                    GlitchValue::Nan => [f64::NAN, f64::NAN],
                };
            }
        }
        true
    }

    /// The sample the feed publishes in `slot`.
    pub fn sample(&self, slot: u64) -> Sample {
        let mut s = self.clean(slot);
        self.glitch(slot, &mut s);
        s
    }
}

/// The monitor's trip rule, as far as the soak scores it.
#[derive(Debug, Clone, Copy)]
pub struct TripRule {
    pub window: u64,
    pub danger_per_s: f64,
    /// Consecutive samples above the setpoint before it counts.
    pub delay_samples: u32,
    /// Bearings in danger for the trip.
    pub votes: usize,
    /// Armed on the drop (AMB off): the window starts at the drop's first
    /// sample.
    pub arm_on_drop: bool,
}

/// The slot on which a monitor that saw drop `i`'s clean samples trips:
/// LiveSeverity per bearing on the clean samples, its exact window sum
/// against the danger setpoint's threshold, the delay and the vote, as the
/// monitor's alarm logic does. None: the drop never reaches the setpoint.
/// Errs if the levitated baseline before the drop already does.
pub fn expected_trip(plan: &Plan, rule: &TripRule, i: usize) -> Result<Option<u64>> {
    let content = Content::new(plan);
    let start = plan.drops[i];
    let from = if rule.arm_on_drop {
        start
    } else {
        start.saturating_sub(rule.window + 10)
    };
    let mut engines = plan
        .bearings
        .iter()
        .map(|b| LiveSeverity::new(b.clearance_m, rule.window, plan.fs_hz))
        .collect::<Result<Vec<_>, _>>()?;
    let thresholds: Vec<_> = engines
        .iter()
        .map(|e| e.vval_threshold(rule.danger_per_s))
        .collect();
    let mut runs = vec![0u32; engines.len()];
    let mut raised = vec![false; engines.len()];
    for slot in from..start + plan.drop_samples {
        let s = content.clean(slot);
        for (b, bearing) in plan.bearings.iter().enumerate() {
            let [x, y] = s.xy_m[bearing.plane];
            let u = engines[b].push(slot, x, y)?;
            runs[b] = if u.dval >= thresholds[b] {
                runs[b].saturating_add(1)
            } else {
                0
            };
            raised[b] |= runs[b] > rule.delay_samples;
        }
        if raised.iter().filter(|&&r| r).count() >= rule.votes {
            if slot < start {
                bail!(
                    "the levitated baseline reaches the danger setpoint ({} /s) at slot {slot}: \
                     the soak needs a setpoint above it",
                    rule.danger_per_s
                );
            }
            return Ok(Some(slot));
        }
    }
    Ok(None)
}

/// What the supervisor does to the processes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaultKind {
    /// SIGKILL the feed, start a new one `down_ms` later; its sequence
    /// restarts at 0 or continues.
    PublisherKill { down_ms: u64, restart_seq: bool },
    /// SIGKILL the monitor (restarted 200 ms after it is seen dead).
    MonitorKill,
    /// SIGSTOP the feed for `ms` (longer than the watchdog), then SIGCONT:
    /// it catches up on the slots it missed.
    Stall { ms: u64 },
}

/// A fault due at wall-clock slot `at_slot`.
#[derive(Debug, Clone, Copy)]
pub struct Fault {
    pub at_slot: u64,
    pub kind: FaultKind,
}

/// A kind of process fault the soak injects (`--faults publisher-kill,
/// monitor-kill,stall`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaultChoice {
    /// SIGKILL the feed process and start a new one 100-300 ms later, its
    /// sequence continuing or restarting at 0.
    PublisherKill,
    /// SIGKILL the monitor, restarted 200 ms after it is seen dead.
    MonitorKill,
    /// SIGSTOP the feed for longer than the watchdog, then SIGCONT.
    Stall,
}

/// How often things happen, s (each interval uniform in 0.5-1.5 times it).
#[derive(Debug, Clone)]
pub struct Rates {
    /// The process faults to inject, in turns of a random order.
    pub faults: Vec<FaultChoice>,
    pub drop_every_s: f64,
    pub glitch_every_s: f64,
    pub fault_every_s: f64,
    /// Fraction of drops with a glitch burst on their danger crossing.
    pub glitch_drop_fraction: f64,
    pub watchdog_ms: f64,
}

/// Draws the run's drops, glitch bursts and faults from `seed`, for `slots`
/// slots; the drops' expected trips come with them.
pub fn draw(
    mut plan: Plan,
    rule: &TripRule,
    rates: &Rates,
    slots: u64,
) -> Result<(Plan, Vec<Option<u64>>, Vec<Fault>)> {
    let fs = plan.fs_hz;
    let mut rng = ChaCha8Rng::seed_from_u64(plan.seed);
    let s = |sec: f64| (sec * fs).round() as u64;
    let jitter = |rng: &mut ChaCha8Rng, mean_s: f64| s(mean_s * rng.random_range(0.5..1.5));
    plan.drop_samples = s(DROP_S);
    // Drops: the first after 1.5 s of levitation (the monitor's noise
    // estimate and window settle); each at least 1.5 s after the last one
    // ended, so its trip can be reset before the next.
    let mut at = s(1.5) + jitter(&mut rng, 0.5);
    while at + plan.drop_samples < slots {
        plan.drops.push(at);
        at += (plan.drop_samples + s(1.5)).max(jitter(&mut rng, rates.drop_every_s));
    }
    let mut trips = vec![];
    for i in 0..plan.drops.len() {
        trips.push(expected_trip(&plan, rule, i)?);
    }
    // Glitch bursts: on some drops' crossings first, then at random.
    let mut glitches: Vec<Glitch> = vec![];
    let burst = |rng: &mut ChaCha8Rng, start: u64, during_drop: bool| {
        let sparse = rng.random_bool(0.5);
        Glitch {
            start,
            len: if sparse {
                rng.random_range(80..800)
            } else {
                rng.random_range(3..40)
            },
            every: if sparse { 8 } else { 1 },
            value: if rng.random_bool(0.5) {
                GlitchValue::OutOfRange
            } else {
                GlitchValue::Nan
            },
            bearings: rng.random_range(1..(1u32 << plan.bearings.len().min(31))),
            during_drop,
        }
    };
    for t in trips.iter().flatten() {
        if rng.random_bool(rates.glitch_drop_fraction) {
            let start = t.saturating_sub(rng.random_range(0..200));
            glitches.push(burst(&mut rng, start, true));
        }
    }
    let mut at = s(1.0) + jitter(&mut rng, rates.glitch_every_s);
    while at < slots {
        let g = burst(&mut rng, at, false);
        if !glitches
            .iter()
            .any(|o| g.start < o.end() + 1 && o.start < g.end() + 1)
        {
            glitches.push(g);
        }
        at += jitter(&mut rng, rates.glitch_every_s).max(1);
    }
    glitches.sort_by_key(|g| g.start);
    plan.glitches = glitches;
    // Faults: kinds in a fresh random order every three, so a short run
    // meets each of them.
    let mut faults = vec![];
    let mut kinds = vec![];
    let mut at = s(1.0) + jitter(&mut rng, rates.fault_every_s);
    let stall_ms = (2.0 * rates.watchdog_ms).max(100.0) as u64;
    while at < slots && !rates.faults.is_empty() {
        if kinds.is_empty() {
            kinds = rates.faults.clone();
            for i in (1..kinds.len()).rev() {
                kinds.swap(i, rng.random_range(0..=i));
            }
        }
        let kind = match kinds.pop() {
            Some(FaultChoice::PublisherKill) => FaultKind::PublisherKill {
                down_ms: rng.random_range(100..300),
                restart_seq: rng.random_bool(0.5),
            },
            Some(FaultChoice::MonitorKill) => FaultKind::MonitorKill,
            Some(FaultChoice::Stall) | None => FaultKind::Stall {
                // At most 0.5 s: the catch-up must fit the monitor's buffer.
                ms: rng.random_range(stall_ms..(2 * stall_ms).clamp(stall_ms + 1, 500)),
            },
        };
        faults.push(Fault { at_slot: at, kind });
        at += jitter(&mut rng, rates.fault_every_s).max(1);
    }
    Ok((plan, trips, faults))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan() -> Plan {
        Plan {
            prefix: "t".into(),
            fs_hz: 10_000.0,
            t0_ns: 0,
            seed: 3,
            bearings: vec![
                Bearing {
                    plane: 0,
                    clearance_m: 250e-6,
                },
                Bearing {
                    plane: 1,
                    clearance_m: 250e-6,
                },
            ],
            late_ns: 25_000_000,
            drop_samples: 0,
            drops: vec![],
            glitches: vec![],
        }
    }

    const RULE: TripRule = TripRule {
        window: 1000,
        danger_per_s: 120.0,
        delay_samples: 0,
        votes: 1,
        arm_on_drop: false,
    };

    /// Every drop crosses the setpoint, inside the drop; the content of a
    /// slot is the same whoever asks; glitches land where planned.
    #[test]
    fn drops_cross_and_samples_are_a_function_of_the_slot() {
        let rates = Rates {
            faults: vec![
                FaultChoice::PublisherKill,
                FaultChoice::MonitorKill,
                FaultChoice::Stall,
            ],
            drop_every_s: 3.0,
            glitch_every_s: 0.5,
            fault_every_s: 2.0,
            glitch_drop_fraction: 0.5,
            watchdog_ms: 50.0,
        };
        let (p, trips, faults) = draw(plan(), &RULE, &rates, 150_000).unwrap();
        assert!(p.drops.len() >= 3, "{:?}", p.drops);
        for (d, t) in p.drops.iter().zip(&trips) {
            let t = t.expect("crosses");
            assert!(t > *d && t < d + p.drop_samples, "{d} {t}");
        }
        let kinds = |f: fn(&FaultKind) -> bool| faults.iter().filter(|x| f(&x.kind)).count();
        assert!(kinds(|k| matches!(k, FaultKind::MonitorKill)) > 0);
        assert!(kinds(|k| matches!(k, FaultKind::Stall { .. })) > 0);
        assert!(kinds(|k| matches!(k, FaultKind::PublisherKill { .. })) > 0);
        let (a, b) = (Content::new(&p), Content::new(&p));
        let g = p.glitches[0];
        assert_eq!(a.clean(12_345), b.clean(12_345));
        assert!(a.clean(g.start).xy_m[0][0].is_finite());
        let s = a.sample(g.start);
        let hit = (0..2).find(|b| g.bearings & (1 << b) != 0).unwrap();
        assert!(!s.xy_m[hit][0].is_finite() || s.xy_m[hit][0] > 3.0 * 250e-6);
        assert!(p.glitches.windows(2).all(|w| w[0].end() <= w[1].start));
    }

    /// The levitated baseline sits well below the shipped setpoints (alert
    /// 80 /s, danger 120 /s): its sliding Vval is the orbit's 10.5 /s and
    /// the noise's floor together.
    #[test]
    fn the_baseline_is_well_below_the_setpoints() {
        let p = plan();
        let c = Content::new(&p);
        let mut e = LiveSeverity::new(250e-6, 1000, 10_000.0).unwrap();
        let mut max: f64 = 0.0;
        for slot in 0..20_000 {
            let [x, y] = c.clean(slot).xy_m[0];
            e.push(slot, x, y).unwrap();
            if slot >= 1000 {
                max = max.max(e.vval_per_s());
            }
        }
        assert!((30.0..60.0).contains(&max), "{max}");
    }

    #[test]
    fn a_setpoint_below_the_baseline_is_refused() {
        let mut p = plan();
        p.drop_samples = 10_000;
        p.drops = vec![5_000];
        let rule = TripRule {
            danger_per_s: 5.0,
            ..RULE
        };
        let e = expected_trip(&p, &rule, 0).unwrap_err().to_string();
        assert!(e.contains("baseline"), "{e}");
    }
}
