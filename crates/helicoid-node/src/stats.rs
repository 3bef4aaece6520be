//! Fixed-size log-linear histograms for loop statistics: `Copy`, no heap, O(1)
//! record, about 3 % resolution from 1 ns to 18 minutes.
//!
//! ```
//! let mut h = helicoid_node::stats::Histogram::new();
//! for v in 1..=1000u64 { h.record(v * 1000); } // 1 µs .. 1 ms in ns
//! let p50 = h.percentile(0.5) as f64;
//! assert!((p50 - 500_000.0).abs() / 500_000.0 < 0.04);
//! ```

/// Sub-buckets per power of two.
const SUB: usize = 32;
const SUB_BITS: u32 = 5;
/// Powers of two covered: values up to 2^40 ns.
const OCTAVES: usize = 40;

/// A histogram of u64 values (ns by convention). Real-time safe.
#[derive(Clone, Copy, Debug)]
pub struct Histogram {
    counts: [u32; SUB * OCTAVES],
    total: u64,
    max: u64,
}

impl Default for Histogram {
    fn default() -> Self {
        Self::new()
    }
}

impl Histogram {
    /// An empty histogram.
    pub const fn new() -> Self {
        Histogram {
            counts: [0; SUB * OCTAVES],
            total: 0,
            max: 0,
        }
    }

    fn index(v: u64) -> usize {
        if v < SUB as u64 {
            return v as usize;
        }
        let octave = 63 - v.leading_zeros(); // ≥ SUB_BITS
        let sub = ((v >> (octave - SUB_BITS)) as usize) & (SUB - 1);
        let i = (octave - SUB_BITS + 1) as usize * SUB + sub;
        i.min(SUB * OCTAVES - 1)
    }

    fn lower_bound(i: usize) -> u64 {
        if i < SUB {
            return i as u64;
        }
        let octave = (i / SUB) as u32 + SUB_BITS - 1;
        let sub = (i % SUB) as u64;
        (1u64 << octave) + (sub << (octave - SUB_BITS))
    }

    /// Records one value.
    #[inline]
    pub fn record(&mut self, v: u64) {
        let i = Self::index(v);
        self.counts[i] = self.counts[i].saturating_add(1);
        self.total += 1;
        self.max = self.max.max(v);
    }

    /// Number of values recorded.
    pub fn count(&self) -> u64 {
        self.total
    }

    /// Largest value recorded.
    pub fn max(&self) -> u64 {
        self.max
    }

    /// The value at quantile `q` in [0, 1] (the bucket's lower bound; exact max at 1).
    pub fn percentile(&self, q: f64) -> u64 {
        if self.total == 0 {
            return 0;
        }
        if q >= 1.0 {
            return self.max;
        }
        let rank = ((self.total as f64) * q).ceil().max(1.0) as u64;
        let mut seen = 0u64;
        for (i, &c) in self.counts.iter().enumerate() {
            seen += c as u64;
            if seen >= rank {
                return Self::lower_bound(i).min(self.max);
            }
        }
        self.max
    }

    /// p50, p99, p99.9 and max, in µs (values recorded in ns).
    pub fn summary_us(&self) -> [f64; 4] {
        [0.5, 0.99, 0.999, 1.0].map(|q| self.percentile(q) as f64 / 1e3)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn buckets_are_monotone_and_tight() {
        let mut prev = 0;
        for v in (0..1_000_000u64).step_by(7).chain([u64::MAX / 2]) {
            let i = Histogram::index(v);
            assert!(i >= prev);
            prev = i;
            let lo = Histogram::lower_bound(i);
            assert!(lo <= v || i == SUB * OCTAVES - 1);
            let clamped = i == SUB * OCTAVES - 1;
            assert!(
                v < 64 || clamped || (v - lo) as f64 / v as f64 <= 1.0 / SUB as f64 + 1e-12,
                "{v} {lo}"
            );
        }
    }

    #[test]
    fn percentiles_of_a_known_distribution() {
        let mut h = Histogram::new();
        for v in 0..10_000u64 {
            h.record(v);
        }
        assert_eq!(h.count(), 10_000);
        assert_eq!(h.max(), 9_999);
        let p99 = h.percentile(0.99) as f64;
        assert!((p99 - 9_900.0).abs() / 9_900.0 < 0.04, "{p99}");
        assert_eq!(Histogram::new().percentile(0.5), 0);
    }
}
