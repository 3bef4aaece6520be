//! The time base of the payload stamps.

/// `CLOCK_MONOTONIC` in nanoseconds (the clock of `stamp_ns` fields; Python's
/// `time.monotonic_ns()` reads the same clock on Linux). One `clock_gettime` call through the
/// vDSO: no allocation, no system call on Linux x86_64/aarch64. Real-time safe.
#[inline]
pub fn monotonic_now_ns() -> u64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: `ts` is a valid, writable timespec; CLOCK_MONOTONIC is always available on Linux.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    debug_assert_eq!(rc, 0);
    (ts.tv_sec as u64)
        .wrapping_mul(1_000_000_000)
        .wrapping_add(ts.tv_nsec as u64)
}

/// Age of a stamp in nanoseconds relative to now (0 for stamps in the future).
pub fn age_ns(stamp_ns: u64) -> u64 {
    monotonic_now_ns().saturating_sub(stamp_ns)
}
