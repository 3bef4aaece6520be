//! The tables of the fallback examples (`helicoid-qp`'s `fallback_table`, `helicoid-node`'s
//! `fallback_soak`): one summary of a sample of forces.

/// Median, p99 and max of `v` (N or N·m), through an hdrhistogram of nano-units with 5
/// significant digits (the tables print 3 decimals); NaN for no values.
pub fn stats(v: Vec<f64>) -> (f64, f64, f64) {
    if v.is_empty() {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    let mut h = hdrhistogram::Histogram::<u64>::new_with_bounds(1, 1 << 50, 5).expect("valid bounds");
    for x in v {
        h.saturating_record((x * 1e9).round() as u64);
    }
    let unit = |n: u64| n as f64 / 1e9;
    (
        unit(h.value_at_quantile(0.5)),
        unit(h.value_at_quantile(0.99)),
        unit(h.max()),
    )
}
