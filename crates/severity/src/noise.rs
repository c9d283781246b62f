//! Sensor-noise floor of Vval.
//!
//! Vval differentiates position, so white sensor noise of standard deviation
//! `sigma` per axis adds a floor: a segment between two noisy samples has a
//! Rayleigh-distributed length of mean `sigma*sqrt(pi)`, so the floor is
//! `fs * sigma * sqrt(pi) / r` (DESIGN section 2).
//!
//! `sigma` is estimated from a levitated baseline by second differences:
//! `d_i = x_{i+1} - 2 x_i + x_{i-1}` has variance `6 sigma^2` for white noise,
//! while a smooth orbit at frequency `f` contributes only
//! `(2 pi f / fs)^2` of its amplitude, negligible at usual sampling rates.

/// `fs * sigma * sqrt(pi) / r`: the expected Vval of white noise alone (1/s).
pub fn noise_floor_per_s(sigma_m: f64, fs_hz: f64, clearance_m: f64) -> f64 {
    fs_hz * sigma_m * std::f64::consts::PI.sqrt() / clearance_m
}

/// Streaming estimate of the per-axis noise standard deviation from second
/// differences of a baseline. O(1) memory.
#[derive(Debug, Clone, Default)]
pub struct NoiseEstimator {
    prev: [Option<(f64, f64)>; 2],
    sum_sq: f64,
    count: u64,
}

impl NoiseEstimator {
    /// Fewest second differences for an estimate.
    pub const MIN_SAMPLES: u64 = 32;

    pub fn new() -> Self {
        Self::default()
    }

    /// Adds the next consecutive baseline sample (non-finite ones restart the
    /// difference chain).
    pub fn push(&mut self, x: f64, y: f64) {
        if !(x.is_finite() && y.is_finite()) {
            self.gap();
            return;
        }
        if let [Some((x2, y2)), Some((x1, y1))] = self.prev {
            let dx = x - 2.0 * x1 + x2;
            let dy = y - 2.0 * y1 + y2;
            self.sum_sq += dx * dx + dy * dy;
            self.count += 1;
        }
        self.prev = [self.prev[1], Some((x, y))];
    }

    /// A missing sample: the next difference starts afresh.
    pub fn gap(&mut self) {
        self.prev = [None, None];
    }

    /// Estimated `sigma` per axis (metres), the RMS of both axes, once
    /// [`Self::MIN_SAMPLES`] differences were seen.
    pub fn sigma_m(&self) -> Option<f64> {
        (self.count >= Self::MIN_SAMPLES).then(|| (self.sum_sq / (12.0 * self.count as f64)).sqrt())
    }

    /// Second differences seen.
    pub fn count(&self) -> u64 {
        self.count
    }
}
