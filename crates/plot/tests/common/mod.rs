//! Synthetic rotor-drop data shared by the render tests and the samples
//! example.
#![allow(dead_code)]

use std::f64::consts::{PI, TAU};

use touchdown_plot::{OrbitTrace, TumblingWindow, VvalTrace};

/// A made-up drop: the rotor falls from the bearing centre to the bottom,
/// bounces, and goes into a backward whirl at the clearance that speeds up
/// to `whirl_hz`. `n` samples at `fs` Hz.
pub fn drop_orbit(bearing: &str, clearance_m: f64, n: usize, fs: f64, whirl_hz: f64) -> OrbitTrace {
    let duration = n as f64 / fs;
    let mut t_s = Vec::with_capacity(n);
    let mut x_m = Vec::with_capacity(n);
    let mut y_m = Vec::with_capacity(n);
    for i in 0..n {
        let t = i as f64 / fs;
        let settle = 1.0 - (-t / 0.01).exp();
        let bounce = 1.0 - 0.35 * (-t / 0.06).exp() * (TAU * 35.0 * t).cos().abs();
        let r = clearance_m * settle * bounce * (1.0 + 0.01 * (TAU * 900.0 * t).sin());
        let ramp = (t / (0.6 * duration)).min(1.0);
        // Phase of a whirl whose frequency ramps linearly to whirl_hz.
        let phase = TAU
            * whirl_hz
            * if ramp < 1.0 {
                t * ramp / 2.0
            } else {
                t - 0.3 * duration
            };
        let theta = -PI / 2.0 - phase;
        t_s.push(t);
        x_m.push(r * theta.cos());
        y_m.push(r * theta.sin());
    }
    OrbitTrace {
        bearing: bearing.to_string(),
        clearance_m,
        t_s,
        x_m,
        y_m,
    }
}

/// Sliding (every sample once the window is full) and tumbling Vval of
/// `orbit` with windows of `n` segments at `fs` Hz.
pub fn vval_of(orbit: &OrbitTrace, n: usize, fs: f64) -> VvalTrace {
    let seg: Vec<f64> = orbit
        .x_m
        .windows(2)
        .zip(orbit.y_m.windows(2))
        .map(|(x, y)| ((x[1] - x[0]).powi(2) + (y[1] - y[0]).powi(2)).sqrt())
        .collect();
    let k = fs / (n as f64 * orbit.clearance_m);
    let mut t_s = Vec::new();
    let mut sliding_per_s = Vec::new();
    let mut sum = 0.0;
    for (i, s) in seg.iter().enumerate() {
        sum += s;
        if i >= n {
            sum -= seg[i - n];
        }
        if i + 1 >= n {
            t_s.push(orbit.t_s[i + 1]);
            sliding_per_s.push(sum * k);
        }
    }
    let windows = seg
        .chunks_exact(n)
        .enumerate()
        .map(|(j, c)| TumblingWindow {
            t_start_s: orbit.t_s[j * n],
            t_end_s: orbit.t_s[(j + 1) * n],
            vval_per_s: c.iter().sum::<f64>() * k,
        })
        .collect();
    VvalTrace {
        bearing: orbit.bearing.clone(),
        t_s,
        sliding_per_s,
        windows,
    }
}

/// Two bearings of a 0.6 s drop at 10 kHz.
pub fn two_bearings() -> Vec<OrbitTrace> {
    vec![
        drop_orbit("DE", 250e-6, 6000, 10_000.0, 60.0),
        drop_orbit("NDE", 200e-6, 6000, 10_000.0, 45.0),
    ]
}
