//! Real-time setup and the monotonic clock with absolute sleeps.
//!
//! Each setup step warns and carries on when the system refuses it (no
//! CAP_SYS_NICE, no memlock limit, a CPU that does not exist), as ros2_control does.
//!
//! ```
//! let t = helicoid_node::rt::now_ns();
//! helicoid_node::rt::sleep_until_ns(t + 1_000_000); // real-time safe: no allocation
//! assert!(helicoid_node::rt::now_ns() >= t + 1_000_000);
//! ```

use crate::config::RealtimeConfig;

/// CLOCK_MONOTONIC, ns: the clock of the payload stamps, [`helicoid_ipc::monotonic_now_ns`]
/// under the loop's name. Real-time safe (vDSO, no syscall on Linux).
pub use helicoid_ipc::monotonic_now_ns as now_ns;

/// CLOCK_REALTIME, ns since the Unix epoch (ROS header stamps). Real-time safe.
#[inline]
pub fn wall_ns() -> i64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: as above.
    unsafe { libc::clock_gettime(libc::CLOCK_REALTIME, &mut ts) };
    ts.tv_sec * 1_000_000_000 + ts.tv_nsec
}

/// Sleeps until CLOCK_MONOTONIC reaches `deadline_ns`, with clock_nanosleep and
/// TIMER_ABSTIME (no drift), resuming after signals. Real-time safe.
pub fn sleep_until_ns(deadline_ns: u64) {
    let ts = libc::timespec {
        tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
    };
    loop {
        // SAFETY: ts is valid; the remainder pointer may be null with TIMER_ABSTIME.
        let rc =
            unsafe { libc::clock_nanosleep(libc::CLOCK_MONOTONIC, libc::TIMER_ABSTIME, &ts, std::ptr::null_mut()) };
        if rc != libc::EINTR {
            return;
        }
    }
}

/// What the real-time setup achieved: mlockall, SCHED_FIFO, affinity, timer slack.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RealtimeOutcome {
    /// mlockall succeeded.
    pub locked: bool,
    /// SCHED_FIFO was set.
    pub fifo: bool,
    /// The thread was pinned.
    pub pinned: bool,
    /// The timer slack was set.
    pub slack: bool,
}

impl RealtimeOutcome {
    /// As the `realtime` flags of the statistics.
    pub fn flags(&self) -> [bool; 4] {
        [self.locked, self.fifo, self.pinned, self.slack]
    }
}

/// Applies `cfg` to the calling thread (and mlockall to the process). Not real-time
/// safe; call once at the start of the loop thread. Never fails: refusals are logged.
pub fn setup(cfg: &RealtimeConfig) -> RealtimeOutcome {
    let mut out = RealtimeOutcome::default();
    if cfg.lock_memory {
        // SAFETY: plain syscall.
        if unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } == 0 {
            out.locked = true;
        } else {
            tracing::warn!(
                "realtime.lock_memory: mlockall refused ({}); continuing unlocked",
                std::io::Error::last_os_error()
            );
        }
    }
    if cfg.priority > 0 {
        let param = libc::sched_param {
            sched_priority: cfg.priority as i32,
        };
        // SAFETY: param is valid; pid 0 is the calling thread.
        if unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) } == 0 {
            out.fifo = true;
        } else {
            tracing::warn!(
                "realtime.priority: SCHED_FIFO {} refused ({}); continuing with the default scheduler",
                cfg.priority,
                std::io::Error::last_os_error()
            );
        }
    }
    if let Some(cpu) = cfg.cpu {
        // SAFETY: a zeroed cpu_set_t is valid; CPU_SET bounds-checks against its size.
        unsafe {
            let mut set: libc::cpu_set_t = std::mem::zeroed();
            if cpu < 8 * std::mem::size_of::<libc::cpu_set_t>() {
                libc::CPU_SET(cpu, &mut set);
                if libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) == 0 {
                    out.pinned = true;
                }
            }
        }
        if !out.pinned {
            tracing::warn!(
                "realtime.cpu: pinning to CPU {cpu} refused ({}); continuing unpinned",
                std::io::Error::last_os_error()
            );
        }
    }
    if let Some(ns) = cfg.timer_slack_ns {
        // SAFETY: plain prctl.
        if unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, ns as libc::c_ulong, 0, 0, 0) } == 0 {
            out.slack = true;
        } else {
            tracing::warn!("realtime.timer_slack_ns: refused ({})", std::io::Error::last_os_error());
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refused_settings_do_not_abort() {
        // CPU 100000 does not exist: warns, carries on.
        let cfg = RealtimeConfig {
            cpu: Some(100_000),
            ..RealtimeConfig::default()
        };
        let out = setup(&cfg);
        assert!(!out.pinned);
        assert!(out.slack);
    }

    #[test]
    fn absolute_sleep_does_not_return_early() {
        let t = now_ns();
        sleep_until_ns(t + 2_000_000);
        assert!(now_ns() >= t + 2_000_000);
        // A deadline in the past returns at once.
        sleep_until_ns(t);
    }
}
