//! The per-sample, per-tick and per-command paths of the alarm logic
//! allocate nothing (counted by a global allocator).

use std::alloc::{GlobalAlloc, Layout, System};
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};
use touchdown_feed::{command_kind, Sample, Status};
use touchdown_monitor::{AlarmLogic, MonitorConfig};

struct Counting;
static ALLOCS: AtomicU64 = AtomicU64::new(0);

thread_local! {
    /// Count only this thread's allocations (the test harness has others).
    static TRACK: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if TRACK.with(|t| t.get()) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
}

#[global_allocator]
static A: Counting = Counting;

#[test]
fn the_hot_path_allocates_nothing() {
    let text = "fs_hz = 10000\nwindow_samples = 100\n\
        [[bearing]]\nname = \"de\"\nplane = 0\nclearance_m = 1e-3\n\
        [[bearing]]\nname = \"nde\"\nplane = 1\nclearance_m = 1e-3\n\
        [setpoints.vval]\nalert_per_s = 20\ndanger_per_s = 40\n\
        [setpoints.vvala]\ndanger_per_s = 30\n\
        [alarm]\nlatching = false\nfault_action = \"relevitate\"\n\
        [channel]\nflatline_samples = 50\nwatchdog_ms = 1\n";
    let cfg = MonitorConfig::from_toml(text, Path::new("t.toml")).unwrap();
    let mut logic = AlarmLogic::new(&cfg).unwrap();
    let mut st = Status::zeroed();
    TRACK.with(|t| t.set(true));
    let before = ALLOCS.load(Ordering::Relaxed);
    let mut trips = 0;
    for i in 0..20_000u64 {
        let mut s = Sample::new(i, i as f64 * 1e-4, 5000.0, false, 2);
        let a = if (i / 1000) % 2 == 0 { 1e-6 } else { 5e-5 };
        let w = 0.3 * i as f64;
        s.xy_m[0] = [a * w.cos(), a * w.sin()];
        s.xy_m[1] = match i % 3000 {
            100 => [f64::NAN, 0.0],
            200 => [1.0, 0.0],
            300..=400 => [0.0, 0.0],
            _ => s.xy_m[0],
        };
        let seq_gap = if i % 5000 == 4999 { 7 } else { 0 };
        s.seq += seq_gap;
        trips += logic.on_sample(&s, i * 100_000).relevitate as u32;
        logic.on_tick(i * 100_000 + 50_000);
        if i % 1000 == 0 {
            logic.on_command(command_kind::RESET);
            logic.fill_status(&mut st);
        }
    }
    logic.on_tick(u64::MAX / 2);
    let after = ALLOCS.load(Ordering::Relaxed);
    TRACK.with(|t| t.set(false));
    assert!(trips > 0);
    assert_eq!(after - before, 0, "allocations on the hot path");
}
