//! Whirl regimes of drops on the default rig, as an engineer reads them
//! from the orbit: a slow drop rocks at the bottom of the clearance; a fast
//! drop with low friction and a heavy unbalance whirls forward round it.
//! The classification ([`touchdown_severity::RegimeClassifier`]) must say so, and the
//! orbit itself must show it (where the centre sits, which way and how
//! fast it goes round).

mod common;

use common::default_rig_with;
use touchdown_severity::Regime;
use touchdown_sim::Rig;
use touchdown_sim::{run_drop, DropSpec, DropSummary};

/// Runs a drop and keeps the backup-plane orbits of its last `tail_s`.
fn drop_with_tail(rig: &Rig, spec: &DropSpec, tail_s: f64) -> (DropSummary, Vec<Vec<[f64; 2]>>) {
    let end = spec.delevitation_s + spec.duration_s;
    let mut tail = vec![Vec::new(); rig.backup_bearings.len()];
    let summary = run_drop(rig, spec, |s| {
        if s.t_s > end - tail_s {
            for (t, p) in tail.iter_mut().zip(&s.backup_bearings) {
                t.push(*p);
            }
        }
    })
    .unwrap();
    (summary, tail)
}

/// Net revolutions of the centre round the bearing centre (counter-
/// clockwise positive) along an orbit.
fn revolutions(orbit: &[[f64; 2]]) -> f64 {
    let mut total = 0.0;
    for w in orbit.windows(2) {
        let a0 = w[0][1].atan2(w[0][0]);
        let a1 = w[1][1].atan2(w[1][0]);
        let mut d = a1 - a0;
        if d > std::f64::consts::PI {
            d -= std::f64::consts::TAU;
        } else if d < -std::f64::consts::PI {
            d += std::f64::consts::TAU;
        }
        total += d;
    }
    total / std::f64::consts::TAU
}

#[test]
fn a_slow_drop_settles_into_rocking_at_the_bottom() {
    let rig = default_rig_with(&[]);
    let mut spec = DropSpec::at_speed(1000.0);
    spec.delevitation_s = 0.3;
    spec.duration_s = 1.5;
    let (s, tail) = drop_with_tail(&rig, &spec, 0.5);
    for (b, orbit) in s.bearings.iter().zip(&tail) {
        assert_eq!(
            b.regimes.dominant(),
            Some(Regime::Rocking),
            "{}: {:?}",
            b.name,
            b.regimes
        );
        assert!(
            b.regimes.times.forward_whirl_s + b.regimes.times.backward_whirl_s
                < 0.1 * spec.duration_s
        );
        // In contact at the bottom: eccentricity about the clearance, angle
        // near -90 deg, never going round.
        let c = b.clearance_m;
        for p in orbit {
            let e = p[0].hypot(p[1]);
            let angle = p[1].atan2(p[0]).to_degrees();
            assert!(
                e > 0.85 * c,
                "{}: eccentricity {} of clearance",
                b.name,
                e / c
            );
            assert!((angle + 90.0).abs() < 45.0, "{}: at {angle} deg", b.name);
        }
    }
}

#[test]
fn a_fast_drop_with_low_friction_whirls_forward() {
    // Low friction (0.05) and five times the default disk unbalance: at
    // 8000 rpm the unbalance force (5e-4 kg*m * 838^2 = 350 N) is nearly
    // four times the weight (91 N), so the rotor is thrown round the
    // clearance with the spin instead of sitting at the bottom. (At three
    // times the default it still bounces about half of the time.) With the
    // older, small race drag (1 mN*m): under Palmgren's moment (about 70
    // mN*m per race at 8000 rpm) the same drop bounces for 1.4 of its 1.5 s.
    let rig = default_rig_with(&[
        ("backup_bearings[*].friction_coefficient", "0.05"),
        ("unbalance[0].magnitude_kg_m", "5e-4"),
        (
            "backup_bearings[*].drag",
            "{model = \"viscous_coulomb\", viscous_n_m_s = 1e-6, constant_n_m = 1e-3}",
        ),
    ]);
    let mut spec = DropSpec::at_speed(8000.0);
    spec.delevitation_s = 0.3;
    spec.duration_s = 1.5;
    let (s, tail) = drop_with_tail(&rig, &spec, 0.5);
    let spin_revs = 8000.0 / 60.0 * 0.5;
    for (b, orbit) in s.bearings.iter().zip(&tail) {
        assert_eq!(
            b.regimes.dominant(),
            Some(Regime::ForwardWhirl),
            "{}: {:?}",
            b.name,
            b.regimes
        );
        // The orbit goes round counter-clockwise, with the spin, many times
        // (not a back-and-forth), at most at the spin frequency, at the
        // clearance. (It is sub-synchronous: about 0.4 times the spin.)
        let revs = revolutions(orbit);
        assert!(
            revs > 0.2 * spin_revs && revs < 1.05 * spin_revs,
            "{}: {revs} revolutions in 0.5 s, spin {spin_revs}",
            b.name
        );
        let mean_e = orbit.iter().map(|p| p[0].hypot(p[1])).sum::<f64>() / orbit.len() as f64;
        assert!(mean_e > 0.9 * b.clearance_m, "{}: {mean_e}", b.name);
    }
}
