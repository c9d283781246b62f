//! Re-levitation: the AMBs switched back on while the rotor is on its
//! backup bearings catch it and bring it back to the centre.

mod common;

use common::default_rig_text;
use touchdown_sim::{Machine, MachineOptions, Rig, Scenario, SimError, Simulation, Start};

const DROP_S: f64 = 0.05;
const RELEVITATE_S: f64 = DROP_S + 0.2;

fn drop_at_3000_rpm(duration_s: f64) -> (Rig, Simulation) {
    drop_from(duration_s, 0.0)
}

/// The drop from a delevitation offset (a fraction of the clearance, at
/// 0 deg).
fn drop_from(duration_s: f64, offset: f64) -> (Rig, Simulation) {
    let rig = Rig::from_toml_str(&default_rig_text()).unwrap();
    let machine = Machine::from_rig(&rig, &MachineOptions::default()).unwrap();
    let scenario = Scenario {
        amb_off_s: Some(DROP_S),
        drive_off_s: Some(DROP_S),
        start: Start::Equilibrium,
        delevitation_offset: offset,
        ..Scenario::levitated(3000.0, duration_s)
    };
    (rig, Simulation::new(machine, &scenario).unwrap())
}

/// Drop the default rig at 3000 rpm, switch the AMBs back on 0.2 s later:
/// while off, the rotor falls into and bounces on its backup bearings
/// (contact forces); once on, it lifts off (the contacts end for good
/// within a fraction of a second) and returns to levitation about the
/// centre: the controllers' integral action puts the sensors back at their
/// set-points (the bearing centres), so over whole revolutions in the last
/// 0.2 s of a 1.2 s run the mean rotor position at each backup-bearing
/// plane is within 3 % of the clearance of the centre (and within 0.5 %
/// of where the levitated rotor sits before the drop), no contact force
/// acts, and what remains is the steady unbalance orbit, whose largest
/// radius matches the frequency-domain response of the levitated machine
/// ([`Machine::harmonic_unbalance`]) at the coasting speed within 10 %.
#[test]
fn relevitation_lifts_the_rotor_off_its_backup_bearings_back_to_the_centre() {
    caught_and_back_at_the_centre(0.0);
}

/// The same after a drop from half the clearance off centre (the AMB
/// set-points held the rotor there): the re-levitated rotor returns to the
/// rig's own set-points, the centre, not to the offset.
#[test]
fn relevitation_after_an_offset_drop_returns_to_the_centre() {
    caught_and_back_at_the_centre(0.5);
}

fn caught_and_back_at_the_centre(offset: f64) {
    let duration = RELEVITATE_S + 1.2;
    let (rig, mut sim) = drop_from(duration, offset);
    sim.relevitate_at(RELEVITATE_S).unwrap();
    let nb = rig.backup_bearings.len();
    let fs = rig.fs_hz;
    let k_relev = (RELEVITATE_S * fs).round() as u64;
    let mut max_force_off = vec![0.0f64; nb];
    let mut last_contact = vec![0.0f64; nb];
    let mut max_force_late = 0.0f64;
    let mut late = Vec::new();
    for s in sim.by_ref() {
        let s = s.unwrap();
        // The AMB flag switches exactly at the re-levitation sample.
        let expect_on = s.t_s < DROP_S || s.index >= k_relev;
        assert_eq!(s.amb_on, expect_on, "sample {} at {} s", s.index, s.t_s);
        for b in 0..nb {
            if s.normal_force_n[b] > 0.0 {
                last_contact[b] = s.t_s;
                if !s.amb_on {
                    max_force_off[b] = max_force_off[b].max(s.normal_force_n[b]);
                }
            }
        }
        if s.t_s >= RELEVITATE_S + 1.0 {
            max_force_late = s
                .normal_force_n
                .iter()
                .fold(max_force_late, |a, f| a.max(*f));
            late.push(s);
        }
    }
    assert_eq!(sim.relevitated_at_s(), Some(RELEVITATE_S));
    // The machine with the set-points the run ended with (the rig's).
    let machine = sim.machine().clone();
    let speed = late.last().unwrap().speed_rad_s;
    // Whole revolutions at the (slowly coasting) final speed.
    let per_rev = fs * 2.0 * std::f64::consts::PI / speed;
    let revs = (late.len() as f64 / per_rev).floor();
    let n = (revs * per_rev).round() as usize;
    let window = &late[late.len() - n..];
    let harmonic = machine.harmonic_unbalance(speed).unwrap();
    // Where the levitated rotor sits without unbalance (the shaft's sag
    // between sensor planes held at their set-points).
    let equilibrium = machine.equilibrium(speed).unwrap();
    for (b, bb) in rig.backup_bearings.iter().enumerate() {
        let c = bb.radial_clearance_m;
        let mean = window.iter().fold([0.0, 0.0], |a, s| {
            [
                a[0] + s.backup_bearings[b][0],
                a[1] + s.backup_bearings[b][1],
            ]
        });
        let mean = [mean[0] / n as f64, mean[1] / n as f64];
        let peak = window.iter().fold(0.0f64, |a, s| {
            a.max((s.backup_bearings[b][0] - mean[0]).hypot(s.backup_bearings[b][1] - mean[1]))
        });
        // Bearing planes are the machine's first points.
        let o = &harmonic[b];
        let eq = machine.point_displacement(b, &equilibrium);
        let major = o.forward_radius_m() + o.backward_radius_m();
        println!(
            "{}: peak normal force while dropped {:.0} N, last contact {:.4} s after re-levitation; over {revs} revolutions at the end: centre ({:.2}, {:.2}) um = {:.4} c (levitated equilibrium ({:.2}, {:.2}) um), orbit radius {:.2} um vs harmonic {:.2} um ({:+.2} %)",
            bb.name,
            max_force_off[b],
            last_contact[b] - RELEVITATE_S,
            mean[0] * 1e6,
            mean[1] * 1e6,
            mean[0].hypot(mean[1]) / c,
            eq[0] * 1e6,
            eq[1] * 1e6,
            peak * 1e6,
            major * 1e6,
            (peak / major - 1.0) * 100.0
        );
        // It did drop: the bearing carried (at least) its share of the weight.
        assert!(max_force_off[b] > 40.0, "{}", max_force_off[b]);
        assert!(last_contact[b] > DROP_S);
        assert!(last_contact[b] < RELEVITATE_S + 0.5, "{}", last_contact[b]);
        assert!(mean[0].hypot(mean[1]) < 0.03 * c, "{}: {mean:?}", bb.name);
        assert!((mean[0] - eq[0]).hypot(mean[1] - eq[1]) < 0.005 * c);
        assert!(
            (peak / major - 1.0).abs() < 0.1,
            "{}: {peak} vs {major}",
            bb.name
        );
    }
    assert_eq!(max_force_late, 0.0);
    println!(
        "speed {:.1} rpm at the end, {:?}",
        speed * 30.0 / std::f64::consts::PI,
        sim.stats()
    );
}

/// Re-levitating from a copy taken before the instant gives the run that
/// had it scheduled from the start, sample for sample (the step-size
/// control does not look ahead to a breakpoint, so the steps are the same
/// ones; allowed: the stated accuracy); and an instant already produced
/// is refused.
#[test]
fn relevitation_from_a_copy_matches_a_scheduled_one_and_the_past_is_refused() {
    let t_end = RELEVITATE_S + 0.1;
    let (_, mut scheduled) = drop_at_3000_rpm(t_end);
    scheduled.relevitate_at(RELEVITATE_S).unwrap();
    let reference: Vec<_> = scheduled.by_ref().map(|s| s.unwrap()).collect();

    let (_, mut sim) = drop_at_3000_rpm(t_end);
    // Run to well inside the drop, keep a copy, run on past the instant.
    let fs = 10_000.0;
    let k_relev = (RELEVITATE_S * fs).round() as u64;
    let mut copy = None;
    while let Some(s) = sim.next() {
        let s = s.unwrap();
        if copy.is_none() && sim.integrated_to_s() > RELEVITATE_S - 0.01 {
            copy = Some(sim.clone());
        }
        if s.index > k_relev + 5 {
            break;
        }
    }
    match sim.relevitate_at(RELEVITATE_S) {
        Err(SimError::Scenario { key, reason }) => {
            assert_eq!(key, "relevitate_s");
            assert!(reason.contains("in the past"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
    let mut copy = copy.unwrap();
    assert!(copy.integrated_to_s() <= RELEVITATE_S);
    copy.relevitate_at(RELEVITATE_S).unwrap();
    let mut worst = 0.0f64;
    let mut compared = 0;
    for s in copy {
        let s = s.unwrap();
        let r = &reference[s.index as usize];
        assert_eq!(s.amb_on, r.amb_on, "sample {}", s.index);
        for b in 0..2 {
            for axis in 0..2 {
                worst = worst.max((s.backup_bearings[b][axis] - r.backup_bearings[b][axis]).abs());
            }
        }
        compared += 1;
    }
    println!("{compared} samples from the copy, worst difference {worst:.3e} m");
    assert!(compared > 1000);
    // The stated accuracy (SimTolerances::default) is 1e-10 m + 1e-6 of the
    // largest displacement (the 0.25 mm clearance): 3.5e-10 m; contacts
    // amplify differences, so allow ten times that.
    assert!(worst < 3.5e-9, "{worst:e}");
}

/// Without a drop there is nothing to re-levitate from.
#[test]
fn relevitation_needs_a_drop_before_it() {
    let (_, mut sim) = drop_at_3000_rpm(0.1);
    for t in [DROP_S, DROP_S - 0.01, f64::NAN] {
        match sim.relevitate_at(t) {
            Err(SimError::Scenario { key, .. }) => assert_eq!(key, "relevitate_s"),
            other => panic!("{t}: {other:?}"),
        }
    }
}
