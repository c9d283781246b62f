//! Exact fixed-point accumulation of segment lengths.

use std::ops::{Add, AddAssign, Sub, SubAssign};

/// Coordinates beyond this many clearance radii from the bearing centre are
/// refused: no rotor is there, and the bound keeps every window sum and event
/// total far inside the `u128` range (a segment is at most `2*sqrt(2)*1e6 <
/// 2^22` radii, a window at most 2^32 segments).
pub const MAX_POSITION_RADII: f64 = 1.0e6;

const SCALE: f64 = 18_446_744_073_709_551_616.0; // 2^64
#[cfg(test)]
const INV_SCALE: f64 = 1.0 / SCALE;
const INV_SCALE_63: f64 = 2.0 / SCALE;
/// 2^63 radii: the largest length held (saturating above).
const SATURATE: f64 = 9_223_372_036_854_775_808.0;
/// 2^32.
const HALF_SCALE: f64 = 4_294_967_296.0;
/// 2^31 radii: the largest length [`FixedRadii::from_f64_below_2_31`] takes.
pub(crate) const BELOW_2_31: f64 = 2_147_483_648.0;

/// A non-negative length in clearance radii as an exact fixed-point number:
/// units of 2^-64 radius in a `u128` (integer radii in the high word,
/// fraction in the low word).
///
/// Addition and subtraction are exact, so `sum + new - old` never drifts; the
/// only rounding is the one-time truncation of each segment (at most 5.4e-20
/// radius) and the final conversion back to `f64`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct FixedRadii(u128);

impl FixedRadii {
    /// Zero radii, the empty sum.
    pub const ZERO: FixedRadii = FixedRadii(0);

    /// Quantises `radii` (finite, >= 0, < 2^63) by truncation. Negative or NaN
    /// inputs give zero and values too large saturate: callers validate
    /// first, this never panics.
    #[inline]
    pub fn from_f64(radii: f64) -> Self {
        // radii = m * 2^(e - 1075) with the 53-bit significand m, so
        // radii * 2^64 = m * 2^(e - 1011): a shift of m, truncating toward
        // zero. (The same as `(radii * 2^64) as u128`, without the call into
        // the compiler's 128-bit conversion routine.)
        if radii.is_nan() || radii <= 0.0 {
            return FixedRadii(0);
        }
        if radii >= SATURATE {
            return FixedRadii(u128::MAX);
        }
        let bits = radii.to_bits();
        let e = (bits >> 52) as i32; // sign bit is 0 here
        let m = (bits & ((1u64 << 52) - 1)) | (1u64 << 52);
        let shift = e - 1011;
        FixedRadii(if shift >= 0 {
            (m as u128) << shift
        } else if shift > -53 {
            (m >> -shift) as u128
        } else {
            0 // below 2^-64 radius (subnormals included)
        })
    }

    /// [`FixedRadii::from_f64`] of a length `radii` in `[0, 2^31)` radii
    /// (any segment between two positions in range is, at most
    /// `2 sqrt(2)` [`MAX_POSITION_RADII`]), without a branch: with
    /// `a = radii * 2^32` (exact, a power of two), `floor(radii * 2^64) =
    /// floor(a) * 2^32 + floor((a - floor(a)) * 2^32)`, where `a - floor(a)`
    /// and its product with `2^32` are exact too, and both floors are
    /// truncations of numbers below 2^63 (one instruction each).
    ///
    /// # Safety
    ///
    /// `radii` must be in `[0, 2^31)` (not NaN).
    #[inline(always)]
    pub(crate) unsafe fn from_f64_below_2_31(radii: f64) -> Self {
        let a = radii * HALF_SCALE;
        // SAFETY: 0 <= a < 2^63, so its truncation is an i64, and so is
        // that of (a - floor(a)) * 2^32 < 2^32.
        let hi: i64 = unsafe { a.to_int_unchecked() };
        let lo: i64 = unsafe { ((a - hi as f64) * HALF_SCALE).to_int_unchecked() };
        FixedRadii(((hi as u64 as u128) << 32) | lo as u64 as u128)
    }

    /// This value as an `f64`, within one ulp (high and low words converted
    /// separately; the low word's last bit, 2^-64 radius, is dropped).
    #[inline]
    pub fn to_f64(self) -> f64 {
        let hi = (self.0 >> 64) as u64;
        let lo = (self.0 as u64) >> 1;
        // Both halves fit in i64, whose conversion is one instruction.
        let hi = if hi < (1 << 63) {
            hi as i64 as f64
        } else {
            hi as f64
        };
        hi + lo as i64 as f64 * INV_SCALE_63
    }

    /// The value of [`FixedRadii::raw`] back (units of 2^-64 radius).
    #[inline]
    pub const fn from_raw(raw: u128) -> Self {
        FixedRadii(raw)
    }

    /// The raw count of 2^-64 radii.
    pub fn raw(self) -> u128 {
        self.0
    }

    /// Saturating addition, for totals that cannot overflow in practice.
    #[inline]
    pub fn saturating_add(self, other: Self) -> Self {
        FixedRadii(self.0.saturating_add(other.0))
    }
}

impl Add for FixedRadii {
    type Output = FixedRadii;
    #[inline]
    fn add(self, rhs: Self) -> Self {
        FixedRadii(self.0 + rhs.0)
    }
}

impl AddAssign for FixedRadii {
    #[inline]
    fn add_assign(&mut self, rhs: Self) {
        self.0 += rhs.0;
    }
}

impl Sub for FixedRadii {
    type Output = FixedRadii;
    #[inline]
    fn sub(self, rhs: Self) -> Self {
        FixedRadii(self.0 - rhs.0)
    }
}

impl SubAssign for FixedRadii {
    #[inline]
    fn sub_assign(&mut self, rhs: Self) {
        self.0 -= rhs.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_is_within_one_quantum() {
        for &v in &[0.0, 1e-18, 1e-9, 0.123456789, 1.0, 3.5, 2.8e6] {
            let q = FixedRadii::from_f64(v);
            assert!((q.to_f64() - v).abs() <= 1.1e-19 + v * 1.2e-16, "{v}");
        }
    }

    #[test]
    fn matches_the_reference_cast() {
        let mut v = 1e-25;
        while v < 1e18 {
            for k in [1.0, 1.000_000_1, 1.5, 1.999_999_9] {
                let x = v * k;
                assert_eq!(FixedRadii::from_f64(x).raw(), (x * SCALE) as u128, "{x}");
                let q = FixedRadii::from_f64(x);
                let exact = q.raw() as f64 * INV_SCALE;
                assert!(
                    (q.to_f64() - exact).abs() <= exact * 2.3e-16 + INV_SCALE,
                    "{x}"
                );
            }
            v *= 1.37;
        }
    }

    #[test]
    fn the_branch_free_conversion_is_the_reference() {
        let mut v = 1e-300;
        while v < BELOW_2_31 {
            for k in [1.0, 1.000_000_1, 1.5, 1.999_999_9] {
                let x = v * k;
                if x < BELOW_2_31 {
                    // SAFETY: in range.
                    assert_eq!(
                        unsafe { FixedRadii::from_f64_below_2_31(x) },
                        FixedRadii::from_f64(x),
                        "{x}"
                    );
                }
            }
            v *= 1.37;
        }
        let edges = [
            0.0,
            f64::MIN_POSITIVE,
            f64::from_bits(1),
            1.0 / SCALE,
            0.5 / SCALE,
            1.0 - f64::EPSILON / 2.0,
            1.0,
            0.5,
            BELOW_2_31 - 1.0,
            BELOW_2_31 * (1.0 - f64::EPSILON / 2.0),
        ];
        for x in edges {
            // SAFETY: in range.
            assert_eq!(
                unsafe { FixedRadii::from_f64_below_2_31(x) },
                FixedRadii::from_f64(x),
                "{x}"
            );
        }
    }

    #[test]
    fn invalid_inputs_never_panic() {
        assert_eq!(FixedRadii::from_f64(f64::NAN), FixedRadii::ZERO);
        assert_eq!(FixedRadii::from_f64(-1.0), FixedRadii::ZERO);
        assert_eq!(FixedRadii::from_f64(f64::INFINITY).raw(), u128::MAX);
    }

    #[test]
    fn sums_are_exact_and_order_free() {
        let vals = [0.1, 1e-12, 7.25, 3.3e-7, 0.999];
        let fwd = vals
            .iter()
            .fold(FixedRadii::ZERO, |a, &v| a + FixedRadii::from_f64(v));
        let rev = vals
            .iter()
            .rev()
            .fold(FixedRadii::ZERO, |a, &v| a + FixedRadii::from_f64(v));
        assert_eq!(fwd, rev);
        let back = vals.iter().fold(fwd, |a, &v| a - FixedRadii::from_f64(v));
        assert_eq!(back, FixedRadii::ZERO);
    }
}
