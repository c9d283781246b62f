//! The simulator as a replay source: what the paced thread gets is the
//! simulation's own samples, and a re-levitation requested while the
//! simulator thread runs far ahead gives exactly the run that had it
//! scheduled at that sample from the start.

use std::time::Duration;
use touchdown_replay::{SimSource, SimSourceOptions, Source};
use touchdown_sim::{Machine, MachineOptions, Rig, Scenario, Simulation, Start};

const RIG: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../configs/rigs/default.toml"
);

fn drop_sim() -> (Rig, Simulation) {
    let rig = Rig::from_file(std::path::Path::new(RIG)).unwrap();
    let machine = Machine::from_rig(&rig, &MachineOptions::default()).unwrap();
    let scenario = Scenario {
        amb_off_s: Some(0.05),
        drive_off_s: Some(0.05),
        start: Start::Equilibrium,
        ..Scenario::levitated(3000.0, 0.4)
    };
    (rig, Simulation::new(machine, &scenario).unwrap())
}

#[test]
fn relevitating_a_source_that_runs_ahead_equals_the_scheduled_run() {
    let k_relev = 1500u64; // t = 0.15 s, 0.1 s into the drop
    let (rig, mut reference) = drop_sim();
    reference
        .relevitate_at(reference.sample_time_s(k_relev))
        .unwrap();
    let reference: Vec<_> = reference.map(|s| s.unwrap()).collect();

    let (_, sim) = drop_sim();
    let mut src = SimSource::start(
        sim,
        &rig,
        SimSourceOptions {
            // The whole run fits: the simulator thread is at the end when
            // the request comes.
            lookahead: 5000,
            relevitate: true,
            checkpoint_every: 10,
        },
    )
    .unwrap();
    assert_eq!(src.fs_hz(), rig.fs_hz);
    assert_eq!(src.bearings(), ["bb_left", "bb_right"]);
    let queued = src.prefill(Duration::from_secs(60));
    assert_eq!(queued, reference.len());
    let mut got = vec![];
    while let Some(s) = src.next_sample().unwrap() {
        got.push(s);
        if s.seq + 1 == k_relev {
            src.relevitate().unwrap();
        }
    }
    let report = src.report();
    assert_eq!(
        report.relevitated,
        Some((k_relev, reference[k_relev as usize].t_s))
    );
    assert_eq!(report.relevitation_refused, None);
    assert_eq!(got.len(), reference.len());
    let mut worst = 0.0f64;
    for (g, r) in got.iter().zip(&reference) {
        assert_eq!(g.seq, r.index);
        assert_eq!(g.t_s, r.t_s);
        assert_eq!(g.amb_on(), r.amb_on, "sample {}", g.seq);
        assert_eq!(g.planes, 2);
        for b in 0..2 {
            for axis in 0..2 {
                worst = worst.max((g.xy_m[b][axis] - r.measured_backup_bearings[b][axis]).abs());
            }
        }
    }
    println!(
        "{} samples, re-levitated at {k_relev}; worst difference from the scheduled run {worst:e} m; {report:?}",
        got.len()
    );
    // The samples before the instant come from the first run, those after
    // from a re-run of a copy: the same steps, so the same numbers.
    assert!(worst <= 1e-12, "{worst:e}");
    // It was caught: levitated at the end, no contact.
    assert_eq!(report.final_amb_on, Some(true));
    assert!(report.tail_max_normal_force_n.iter().all(|f| *f == 0.0));
}

#[test]
fn a_second_request_is_counted_and_ignored_and_rigs_without_planes_are_refused() {
    let (rig, sim) = drop_sim();
    let mut src = SimSource::start(
        sim,
        &rig,
        SimSourceOptions {
            lookahead: 100,
            relevitate: true,
            checkpoint_every: 10,
        },
    )
    .unwrap();
    for _ in 0..1000 {
        src.next_sample().unwrap().unwrap();
    }
    src.relevitate().unwrap();
    src.relevitate().unwrap();
    let s = src.next_sample().unwrap().unwrap();
    assert_eq!(s.seq, 1000);
    let r = src.report();
    assert_eq!(r.relevitated, Some((1000, 0.1)));
    assert_eq!(r.extra_requests, 1);

    let (mut rig, sim) = drop_sim();
    rig.backup_bearings.clear();
    assert!(SimSource::start(sim, &rig, SimSourceOptions::default()).is_err());
}

/// `--loop`: the next pass starts once this pass's simulator is done and
/// fills its queue while this one drains, so the seam has samples ready;
/// every pass is the same simulation.
#[test]
fn a_looping_source_runs_the_next_pass_ahead_while_the_last_one_drains() {
    let (rig, sim) = drop_sim();
    let reference: Vec<_> = drop_sim().1.map(|s| s.unwrap()).collect();
    let lookahead = 1000;
    let mut src = SimSource::start(
        sim,
        &rig,
        SimSourceOptions {
            lookahead,
            relevitate: false,
            checkpoint_every: 10,
        },
    )
    .unwrap();
    src.prepare_rewind();
    src.prefill(Duration::from_secs(60));
    let mut dry_at_seam = None;
    for pass in 0..2 {
        let mut got = vec![];
        let mut waited_for_next = false;
        while let Some(s) = src.next_sample().unwrap() {
            got.push(s);
            if got.len() == lookahead / 2 {
                if let Some(dry) = dry_at_seam {
                    // The first samples after the seam were all waiting.
                    assert_eq!(src.report().ran_dry, dry, "pass {pass}");
                }
            }
            if !waited_for_next && got.len() + lookahead / 2 >= reference.len() {
                // Once this pass's simulator is done (the rest of the pass
                // and its end are queued), the next sample taken starts the
                // next pass, which fills its whole queue meanwhile.
                let start = std::time::Instant::now();
                while src.queued() + got.len() <= reference.len() {
                    assert!(start.elapsed() < Duration::from_secs(60), "pass {pass}");
                    std::thread::sleep(Duration::from_millis(2));
                }
                assert_eq!(src.next_pass_queued(), None, "not before a sample is taken");
                got.push(src.next_sample().unwrap().unwrap());
                while src.next_pass_queued() != Some(lookahead) {
                    assert!(
                        start.elapsed() < Duration::from_secs(60),
                        "pass {pass}: next pass {:?}",
                        src.next_pass_queued()
                    );
                    std::thread::sleep(Duration::from_millis(2));
                }
                waited_for_next = true;
            }
        }
        assert!(waited_for_next);
        assert_eq!(got.len(), reference.len(), "pass {pass}");
        for (g, r) in got.iter().zip(&reference) {
            assert_eq!(g.seq, r.index);
            for b in 0..2 {
                assert_eq!(g.xy_m[b], r.measured_backup_bearings[b], "pass {pass}");
            }
        }
        src.rewind().unwrap();
        // The seam: the next pass's samples are there at once.
        assert_eq!(src.queued(), lookahead, "pass {pass}");
        dry_at_seam = Some(src.report().ran_dry);
    }
}
