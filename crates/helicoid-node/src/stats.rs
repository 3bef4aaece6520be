//! Loop statistics: [`Histogram`] is an [`hdrhistogram`] of nanoseconds with fixed bounds
//! (1 ns to 2⁴⁰ ns, about 18 minutes; larger values are clamped) and two significant
//! digits (1 % resolution). Its buckets are allocated once at construction; recording and
//! percentiles never allocate, so the real-time loop records every tick.
//!
//! ```
//! let mut h = helicoid_node::stats::Histogram::new();
//! for v in 1..=1000u64 { h.record(v * 1000); } // 1 µs .. 1 ms in ns
//! let p50 = h.percentile(0.5) as f64;
//! assert!((p50 - 500_000.0).abs() / 500_000.0 < 0.01);
//! let max_us = h.summary_us()[3]; // the upper end of the largest value's bucket
//! assert!(max_us >= 1000.0 && max_us < 1010.0);
//! ```

/// Highest value kept apart, ns (2⁴⁰ ≈ 18 min).
pub const HIGHEST_NS: u64 = 1 << 40;
/// Significant decimal digits kept.
pub const SIGNIFICANT_DIGITS: u8 = 2;

/// A histogram of u64 values (ns by convention). Real-time safe after construction.
#[derive(Clone, Debug)]
pub struct Histogram(hdrhistogram::Histogram<u64>);

impl Default for Histogram {
    fn default() -> Self {
        Self::new()
    }
}

impl Histogram {
    /// An empty histogram (allocates its buckets, about 35 kB).
    pub fn new() -> Self {
        // The bounds are constants that hdrhistogram accepts (low 1, high ≥ 2 low,
        // sigfig ≤ 5): `tests::the_bounds_are_accepted` checks them.
        let h = hdrhistogram::Histogram::new_with_bounds(1, HIGHEST_NS, SIGNIFICANT_DIGITS)
            .unwrap_or_else(|_| unreachable!("constant bounds are valid"));
        Histogram(h)
    }

    /// Records one value (clamped to [`HIGHEST_NS`]).
    #[inline]
    pub fn record(&mut self, v: u64) {
        self.0.saturating_record(v);
    }

    /// Number of values recorded.
    pub fn count(&self) -> u64 {
        self.0.len()
    }

    /// Largest value recorded (the upper end of its bucket; 0 when empty).
    pub fn max(&self) -> u64 {
        if self.0.is_empty() {
            0
        } else {
            self.0.max()
        }
    }

    /// The value at quantile `q` in [0, 1] (the upper end of its bucket; 0 when empty).
    pub fn percentile(&self, q: f64) -> u64 {
        if self.0.is_empty() {
            0
        } else {
            self.0.value_at_quantile(q)
        }
    }

    /// p50, p99, p99.9 and max, in µs (values recorded in ns; zeros when empty).
    pub fn summary_us(&self) -> [f64; 4] {
        [0.5, 0.99, 0.999, 1.0].map(|q| self.percentile(q) as f64 / 1e3)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bounds_are_accepted() {
        assert!(hdrhistogram::Histogram::<u64>::new_with_bounds(1, HIGHEST_NS, SIGNIFICANT_DIGITS).is_ok());
        let mut h = Histogram::new();
        h.record(u64::MAX);
        assert_eq!(h.count(), 1);
        assert!(
            h.max() >= HIGHEST_NS && h.max() < HIGHEST_NS + HIGHEST_NS / 50,
            "{}",
            h.max()
        );
    }

    #[test]
    fn percentiles_of_a_known_distribution() {
        let mut h = Histogram::new();
        for v in 0..10_000u64 {
            h.record(v);
        }
        assert_eq!(h.count(), 10_000);
        assert!((h.max() as f64 - 9_999.0).abs() / 9_999.0 < 0.01, "{}", h.max());
        let p99 = h.percentile(0.99) as f64;
        assert!((p99 - 9_900.0).abs() / 9_900.0 < 0.01, "{p99}");
        assert_eq!(h.percentile(0.0), 0);
        assert_eq!(Histogram::new().percentile(0.5), 0);
        assert_eq!(Histogram::new().summary_us(), [0.0; 4]);
    }
}
