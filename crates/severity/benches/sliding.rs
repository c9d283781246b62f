//! Sliding-window update cost per sample: the O(1) engine for 1, 2 and 4
//! bearings, against re-summing the n = 1000 window after every sample.
//!
//! `cargo bench -p touchdown-severity --bench sliding`

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use std::hint::black_box;
use touchdown_severity::LiveSeverity;

const N: u64 = 1000;
const FS: f64 = 10_000.0;
const R: f64 = 0.25e-3;
const SAMPLES: usize = 100_000;

/// A whirling orbit with a little noise, per bearing.
fn orbit(bearings: usize) -> Vec<[(f64, f64); 4]> {
    let mut state = 0x1234_5678_9abc_def0u64;
    (0..SAMPLES)
        .map(|i| {
            let mut row = [(0.0, 0.0); 4];
            for (b, p) in row.iter_mut().enumerate().take(bearings) {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let noise = ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 1e-6;
                let ph = i as f64 * 0.05 + b as f64;
                *p = (0.9 * R * ph.cos() + noise, 0.9 * R * ph.sin() - noise);
            }
            row
        })
        .collect()
}

fn sliding(c: &mut Criterion) {
    let mut group = c.benchmark_group("sliding_update");
    for bearings in [1usize, 2, 4] {
        let data = orbit(bearings);
        group.throughput(Throughput::Elements((SAMPLES * bearings) as u64));
        group.bench_with_input(
            BenchmarkId::new("o1_fixed_point", bearings),
            &data,
            |b, data| {
                b.iter(|| {
                    let mut eng: Vec<LiveSeverity> = (0..bearings)
                        .map(|_| LiveSeverity::new(R, N, FS).expect("valid"))
                        .collect();
                    // As the monitor uses it: a setpoint test every sample.
                    let thr: Vec<_> = eng
                        .iter()
                        .map(|e| e.vval_threshold(black_box(150.0)))
                        .collect();
                    let mut above = 0u64;
                    for (seq, row) in data.iter().enumerate() {
                        for ((e, t), &(x, y)) in eng.iter_mut().zip(&thr).zip(row.iter()) {
                            let u = e.push(seq as u64, x, y).expect("finite");
                            above += (u.dval >= *t) as u64;
                        }
                    }
                    black_box(above)
                })
            },
        );
        // The engine alone: one bearing's samples in contiguous arrays (no
        // per-sample loop over bearings around it).
        if bearings == 1 {
            let xs: Vec<f64> = data.iter().map(|r| r[0].0).collect();
            let ys: Vec<f64> = data.iter().map(|r| r[0].1).collect();
            group.bench_function(BenchmarkId::new("o1_engine_only", 1), |b| {
                b.iter(|| {
                    let mut e = LiveSeverity::new(R, N, FS).expect("valid");
                    let t = e.vval_threshold(black_box(150.0));
                    let mut above = 0u64;
                    for (seq, (&x, &y)) in xs.iter().zip(&ys).enumerate() {
                        above += (e.push(seq as u64, x, y).expect("finite").dval >= t) as u64;
                    }
                    black_box(above)
                })
            });
        }
        // The textbook alternative: keep the last n segment lengths, sum them
        // again after every sample (O(n)).
        group.bench_with_input(
            BenchmarkId::new("resum_window", bearings),
            &data,
            |b, data| {
                b.iter(|| {
                    let mut rings = vec![vec![0.0f64; N as usize]; bearings];
                    let mut prev = vec![(0.0f64, 0.0f64); bearings];
                    let mut above = 0u64;
                    for (seq, row) in data.iter().enumerate() {
                        for ((ring, p), &(x, y)) in rings.iter_mut().zip(prev.iter_mut()).zip(row) {
                            let s = if seq == 0 {
                                0.0
                            } else {
                                ((x - p.0).powi(2) + (y - p.1).powi(2)).sqrt() / R
                            };
                            *p = (x, y);
                            ring[seq % N as usize] = s;
                            above += (ring.iter().sum::<f64>() * FS / N as f64 >= 150.0) as u64;
                        }
                    }
                    black_box(above)
                })
            },
        );
    }
    group.finish();
}

fn config() -> Criterion {
    Criterion::default()
        .sample_size(20)
        .warm_up_time(std::time::Duration::from_millis(500))
        .measurement_time(std::time::Duration::from_secs(3))
}

criterion_group! { name = benches; config = config(); targets = sliding }
criterion_main!(benches);
