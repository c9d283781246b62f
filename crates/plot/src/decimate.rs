//! Bounded-memory decimators for streams of unknown length.
//!
//! Both keep at most `capacity` items however many are pushed, so a caller
//! can stream a drop log of any length and plot what is kept:
//!
//! * [`StrideDecimator`] keeps every k-th item (uniform spacing), for orbit
//!   samples;
//! * [`PeakDecimator`] keeps the maximum of every bucket of k consecutive
//!   `(t, value)` points, so peaks survive, for Vval series.
//!
//! Both start exact (k = 1) and double k when the buffer is full.

/// The smallest capacity the decimators accept; smaller requests are raised
/// to it.
pub(crate) const MIN_CAPACITY: usize = 2;

/// Keeps every k-th pushed item in a buffer of at most `capacity` items.
///
/// k starts at 1 (every item is kept). When an item is due but the buffer is
/// full, every other kept item is dropped and k doubles; the kept items are
/// therefore always the pushed items with index `0, k, 2k, ...`, uniformly
/// spaced. While at most `capacity` items have been pushed, all are kept.
#[derive(Debug, Clone)]
pub struct StrideDecimator<T: Copy> {
    capacity: usize,
    stride: u64,
    pushed: u64,
    kept: Vec<T>,
    last: Option<T>,
}

impl<T: Copy> StrideDecimator<T> {
    /// A decimator holding at most `capacity` items (at least 2).
    pub fn new(capacity: usize) -> Self {
        let capacity = capacity.max(MIN_CAPACITY);
        Self {
            capacity,
            stride: 1,
            pushed: 0,
            kept: Vec::with_capacity(capacity),
            last: None,
        }
    }

    /// Offers the next item of the stream.
    pub fn push(&mut self, item: T) {
        let index = self.pushed;
        self.pushed += 1;
        self.last = Some(item);
        if index % self.stride != 0 {
            return;
        }
        if self.kept.len() == self.capacity {
            let mut i = 0;
            self.kept.retain(|_| {
                let keep = i % 2 == 0;
                i += 1;
                keep
            });
            self.stride *= 2;
            if index % self.stride != 0 {
                return;
            }
        }
        self.kept.push(item);
    }

    /// The current stride k: one kept item per k pushed.
    pub fn stride(&self) -> u64 {
        self.stride
    }

    /// How many items have been pushed in all.
    pub fn pushed(&self) -> u64 {
        self.pushed
    }

    /// How many items are kept.
    pub fn len(&self) -> usize {
        self.kept.len()
    }

    /// Whether nothing is kept (nothing was pushed).
    pub fn is_empty(&self) -> bool {
        self.kept.is_empty()
    }

    /// The capacity (the most items ever kept).
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// The kept items, in push order.
    pub fn as_slice(&self) -> &[T] {
        &self.kept
    }

    /// The most recently pushed item, kept or not (e.g. to mark the end of
    /// an orbit exactly).
    pub fn last_pushed(&self) -> Option<T> {
        self.last
    }

    /// The kept items, in push order.
    pub fn into_vec(self) -> Vec<T> {
        self.kept
    }
}

/// Keeps, for each bucket of k consecutive `(t, value)` points, the point of
/// largest value, in a buffer of at most `capacity` points.
///
/// k starts at 1 (every point is kept). When a bucket completes and the
/// buffer is full, adjacent pairs of buckets are merged (keeping the larger
/// point) and k doubles, so the largest value pushed is always kept. While at
/// most `capacity` points have been pushed, all are kept. NaN values never
/// win against a number.
#[derive(Debug, Clone)]
pub struct PeakDecimator {
    capacity: usize,
    bucket: u64,
    pushed: u64,
    kept: Vec<(f64, f64)>,
    /// The best point of the bucket being filled and how many points it has.
    current: Option<((f64, f64), u64)>,
}

/// Whether `candidate` beats `best` (strictly larger, or `best` is NaN and
/// `candidate` is not).
fn beats(candidate: f64, best: f64) -> bool {
    candidate > best || (best.is_nan() && !candidate.is_nan())
}

impl PeakDecimator {
    /// A decimator holding at most `capacity` points (at least 2; an odd
    /// capacity is rounded down to even so that buckets merge in pairs).
    pub fn new(capacity: usize) -> Self {
        let capacity = (capacity.max(MIN_CAPACITY) / 2) * 2;
        Self {
            capacity,
            bucket: 1,
            pushed: 0,
            kept: Vec::with_capacity(capacity),
            current: None,
        }
    }

    /// Offers the next point `(t, value)` of the stream.
    pub fn push(&mut self, t: f64, value: f64) {
        self.pushed += 1;
        let (best, count) = match self.current {
            None => ((t, value), 1),
            Some((best, count)) if beats(value, best.1) => ((t, value), count + 1),
            Some((best, count)) => (best, count + 1),
        };
        if count < self.bucket {
            self.current = Some((best, count));
            return;
        }
        if self.kept.len() + 1 > self.capacity {
            // Merge pairs of full buckets; the bucket just completed becomes
            // the first half of a bucket twice as long.
            let merged: Vec<(f64, f64)> = self
                .kept
                .chunks(2)
                .filter_map(|pair| {
                    pair.iter()
                        .copied()
                        .reduce(|a, b| if beats(b.1, a.1) { b } else { a })
                })
                .collect();
            self.kept = merged;
            self.bucket *= 2;
            self.current = Some((best, count));
        } else {
            self.kept.push(best);
            self.current = None;
        }
    }

    /// The current bucket length k.
    pub fn bucket_len(&self) -> u64 {
        self.bucket
    }

    /// How many points have been pushed in all.
    pub fn pushed(&self) -> u64 {
        self.pushed
    }

    /// How many points [`Self::into_vec`] would return (the full buckets
    /// plus the best point of a partly filled one).
    pub fn len(&self) -> usize {
        self.kept.len() + usize::from(self.current.is_some())
    }

    /// Whether nothing was pushed.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The capacity (the most full buckets ever kept).
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// The kept points in push order: the peak of every full bucket, then
    /// the peak of the partly filled bucket, if any. This is at most
    /// `capacity + 1` points.
    pub fn into_vec(self) -> Vec<(f64, f64)> {
        let mut out = self.kept;
        if let Some((best, _)) = self.current {
            out.push(best);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stride_exact_below_capacity() {
        let mut d = StrideDecimator::new(100);
        for i in 0..100 {
            d.push(i);
        }
        assert_eq!(d.stride(), 1);
        assert_eq!(d.into_vec(), (0..100).collect::<Vec<_>>());
    }

    #[test]
    fn stride_bounded_and_uniform() {
        for capacity in [2, 3, 7, 64, 100, 1000] {
            for n in [0u64, 1, 5, 99, 100, 101, 1023, 1024, 1025, 50_000, 200_001] {
                let mut d = StrideDecimator::new(capacity);
                for i in 0..n {
                    d.push(i);
                    assert!(d.len() <= d.capacity());
                }
                let k = d.stride();
                let last = d.last_pushed();
                let kept = d.into_vec();
                assert!(
                    kept.len() <= capacity.max(MIN_CAPACITY),
                    "cap {capacity} n {n}"
                );
                // Kept items are exactly 0, k, 2k, ... up to n-1.
                let expected: Vec<u64> = (0..n).step_by(k as usize).collect();
                assert_eq!(kept, expected, "cap {capacity} n {n} k {k}");
                assert_eq!(last, n.checked_sub(1));
                // The buffer is at least a quarter full once decimation began.
                if k > 1 {
                    assert!(kept.len() * 4 >= capacity, "cap {capacity} n {n}");
                }
            }
        }
    }

    #[test]
    fn peak_exact_below_capacity() {
        let mut d = PeakDecimator::new(64);
        for i in 0..64 {
            d.push(i as f64 * 0.1, (i as f64).sin());
        }
        assert_eq!(d.bucket_len(), 1);
        let kept = d.into_vec();
        assert_eq!(kept.len(), 64);
        for (i, (t, v)) in kept.iter().enumerate() {
            assert_eq!(*t, i as f64 * 0.1);
            assert_eq!(*v, (i as f64).sin());
        }
    }

    /// A deterministic pseudo-random sequence in [0, 1).
    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (*seed >> 11) as f64 / (1u64 << 53) as f64
    }

    #[test]
    fn peak_bounded_keeps_global_max_and_bucket_maxima() {
        let mut seed = 42;
        for capacity in [2, 3, 10, 64, 1000] {
            for n in [1usize, 2, 63, 64, 65, 1000, 4097, 100_000] {
                let values: Vec<f64> = (0..n).map(|_| lcg(&mut seed)).collect();
                let mut d = PeakDecimator::new(capacity);
                for (i, v) in values.iter().enumerate() {
                    d.push(i as f64, *v);
                    assert!(d.len() <= d.capacity() + 1);
                }
                let k = d.bucket_len() as usize;
                let kept = d.into_vec();
                assert!(kept.len() <= capacity.max(MIN_CAPACITY) + 1);
                // Each kept point is the maximum of its bucket of k points.
                let expected: Vec<(f64, f64)> = values
                    .chunks(k)
                    .enumerate()
                    .map(|(b, chunk)| {
                        let (j, v) = chunk.iter().enumerate().fold((0, f64::MIN), |acc, (j, v)| {
                            if *v > acc.1 {
                                (j, *v)
                            } else {
                                acc
                            }
                        });
                        ((b * k + j) as f64, v)
                    })
                    .collect();
                assert_eq!(kept, expected, "cap {capacity} n {n} k {k}");
                let global = values.iter().cloned().fold(f64::MIN, f64::max);
                assert!(kept.iter().any(|p| p.1 == global), "cap {capacity} n {n}");
            }
        }
    }

    #[test]
    fn peak_keeps_single_spike() {
        let mut d = PeakDecimator::new(16);
        for i in 0..100_000 {
            d.push(i as f64, if i == 77_777 { 50.0 } else { 1.0 });
        }
        let kept = d.into_vec();
        assert!(kept.contains(&(77_777.0, 50.0)));
        assert!(kept.len() <= 17);
    }

    #[test]
    fn peak_nan_never_wins() {
        let mut d = PeakDecimator::new(2);
        for (i, v) in [f64::NAN, 1.0, f64::NAN, 3.0, 2.0, f64::NAN]
            .iter()
            .enumerate()
        {
            d.push(i as f64, *v);
        }
        let kept = d.into_vec();
        assert!(kept.contains(&(3.0, 3.0)));
    }
}
