//! The time base of the payload stamps, and the one bounded wait on a descriptor.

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

/// Sleeps until `fd` is readable or `timeout` has passed: `ppoll` with the timeout to the
/// nanosecond (the thread's timer slack applies). `Ok(true)` when readable, `Ok(false)` on
/// timeout or when a caught signal ends the wait (EINTR). The clients' signal wait and the
/// node's wake-up of its ROS thread both wait through it. No allocation; real-time safe (it
/// blocks, bounded by `timeout`).
pub fn wait_readable(fd: std::os::fd::RawFd, timeout: core::time::Duration) -> std::io::Result<bool> {
    wait_readable_any([fd], timeout)
}

/// [`wait_readable`] on several descriptors at once: sleeps until one of `fds` is readable or
/// `timeout` has passed (one `ppoll` on `N` descriptors, kept on the stack). `Ok(true)` when
/// at least one is readable. A negative descriptor is ignored (as `poll` does). The node waits
/// on the signals of both its input services through it
/// ([`LatestSubscriber::signal_fd`](crate::LatestSubscriber::signal_fd)). No allocation;
/// real-time safe (it blocks, bounded by `timeout`).
pub fn wait_readable_any<const N: usize>(
    fds: [std::os::fd::RawFd; N],
    timeout: core::time::Duration,
) -> std::io::Result<bool> {
    let mut pfds = fds.map(|fd| libc::pollfd {
        fd,
        events: libc::POLLIN,
        revents: 0,
    });
    let ts = libc::timespec {
        tv_sec: timeout.as_secs() as libc::time_t,
        tv_nsec: timeout.subsec_nanos() as libc::c_long,
    };
    // SAFETY: `N` valid pollfds, a valid timespec, no signal mask change.
    let rc = unsafe { libc::ppoll(pfds.as_mut_ptr(), N as libc::nfds_t, &ts, std::ptr::null()) };
    if rc < 0 {
        let e = std::io::Error::last_os_error();
        return match e.raw_os_error() {
            Some(libc::EINTR) => Ok(false),
            _ => Err(e),
        };
    }
    Ok(rc > 0)
}
