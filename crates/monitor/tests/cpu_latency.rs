//! `runtime.cpu_dma_latency_us`: the daemon holds a PM QoS request on
//! `/dev/cpu_dma_latency` while it runs and lets go when it stops; where the
//! device cannot be written it refuses to start, naming the key.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use touchdown_monitor::{DaemonError, MonitorConfig};

fn holds_cpu_latency() -> bool {
    std::fs::read_dir("/proc/self/fd").unwrap().any(|e| {
        std::fs::read_link(e.unwrap().path()).is_ok_and(|p| p == Path::new("/dev/cpu_dma_latency"))
    })
}

#[test]
fn the_daemon_holds_the_cpu_latency_request_while_it_runs() {
    let prefix = format!("touchdown-pmqos-{}", std::process::id());
    let dir = tempfile::tempdir().unwrap();
    // 2000 us allows every idle state of any machine: the request is real,
    // its effect nil, so the test does not change the machine it runs on.
    let text = format!(
        "fs_hz = 10000\n[services]\nprefix = \"{prefix}\"\n\
         [[bearing]]\nname = \"de\"\nplane = 0\nclearance_m = 1e-3\n\
         [setpoints.vval]\ndanger_per_s = 40\n[runtime]\ncpu_dma_latency_us = 2000\nunconfined = \"warn\"\n\
         [commands]\nsocket = {:?}\n",
        dir.path().join("monitor.sock")
    );
    let cfg = MonitorConfig::from_toml(&text, Path::new("t.toml")).unwrap();
    assert_eq!(cfg.runtime.cpu_dma_latency_us, Some(2000));
    assert!(!holds_cpu_latency());
    let writable = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/cpu_dma_latency")
        .is_ok();
    let stop = Arc::new(AtomicBool::new(false));
    let daemon = {
        let stop = stop.clone();
        std::thread::spawn(move || touchdown_monitor::run(&cfg, Some(stop)))
    };
    if !writable {
        let e = daemon.join().unwrap().expect_err("must refuse to start");
        assert!(matches!(e, DaemonError::CpuLatency { us: 2000, .. }), "{e}");
        assert!(e.to_string().contains("runtime.cpu_dma_latency_us"), "{e}");
        return;
    }
    let start = Instant::now();
    while !holds_cpu_latency() {
        assert!(
            !daemon.is_finished(),
            "the daemon stopped: {:?}",
            daemon.join()
        );
        assert!(start.elapsed() < Duration::from_secs(10), "no request held");
        std::thread::sleep(Duration::from_millis(10));
    }
    stop.store(true, Ordering::Relaxed);
    daemon.join().unwrap().unwrap();
    assert!(!holds_cpu_latency(), "the request outlived the daemon");
}
