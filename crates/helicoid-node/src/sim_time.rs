//! Simulated time (`use_sim_time`): the ROS time of `/clock`, handed from the `helicoid-ros`
//! thread, which subscribes to it, to the real-time loop, wait-free.
//!
//! [`RosTime`] is the shared slot: the newest `/clock` value (ns), how many were taken and
//! how many went backwards, three atomics with one writer. As in rclcpp, ROS time under
//! `use_sim_time` *is* the newest `/clock` message (no interpolation between two), and it is
//! unknown (rclcpp: zero) until the first one. [`SimClock`] is the loop's view of it: the
//! control time of a tick, and whether a tick without a sample is due (ROS time advanced a
//! period since the last tick, or jumped back).
//!
//! ```
//! use std::sync::Arc;
//! use helicoid_node::sim_time::{RosTime, SimClock};
//! let src = Arc::new(RosTime::new());
//! let mut clock = SimClock::new(Arc::clone(&src), 1_000_000);
//! assert_eq!(clock.read().ns, None); // no /clock yet: no tick without a sample
//! assert!(!clock.deadline_due(&clock.read()));
//! src.set(5_000_000_000); // helicoid-ros, a /clock message
//! let r = clock.read();
//! assert_eq!((r.ns, r.jumps), (Some(5_000_000_000), 0));
//! assert!(clock.deadline_due(&r)); // the first tick on the clock
//! clock.ticked(&r, false);
//! assert!(!clock.deadline_due(&clock.read())); // paused: nothing due
//! src.set(5_001_000_000);
//! assert!(clock.deadline_due(&clock.read())); // one period later
//! assert_eq!(src.set(1_000_000_000), Some(5_001_000_000)); // a reset: counted
//! let r = clock.read();
//! assert_eq!(r.jumps, 1);
//! assert!(clock.deadline_due(&r) && clock.ticked(&r, false)); // ticks at once, reports it
//! ```

use std::sync::atomic::{AtomicI64, AtomicU64, Ordering};
use std::sync::Arc;

/// The newest ROS time of `/clock`, shared between the thread that receives it (the only
/// writer) and the loop. Wait-free: three atomics, no lock, no allocation.
#[derive(Debug, Default)]
pub struct RosTime {
    ns: AtomicI64,
    received: AtomicU64,
    jumps: AtomicU64,
}

/// One reading of [`RosTime`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Reading {
    /// The newest `/clock`, ns; `None` before the first.
    pub ns: Option<i64>,
    /// `/clock` messages taken so far.
    pub received: u64,
    /// How many of them went backwards (simulator resets).
    pub jumps: u64,
}

impl RosTime {
    /// No `/clock` yet.
    pub fn new() -> RosTime {
        RosTime::default()
    }

    /// Takes a `/clock` value (ns); returns the previous value when this one is lower (a
    /// backwards jump, counted). For the one receiving thread. Wait-free.
    pub fn set(&self, ns: i64) -> Option<i64> {
        let had = self.received.load(Ordering::Relaxed) > 0;
        let prev = self.ns.load(Ordering::Relaxed);
        let back = had && ns < prev;
        // The jump is counted before the time is stored: a reader that sees the new time
        // also sees its jump (and never counts one jump twice, once by the time going down
        // and once more by the count catching up).
        if back {
            self.jumps.fetch_add(1, Ordering::Release);
        }
        self.ns.store(ns, Ordering::Release);
        self.received.fetch_add(1, Ordering::Release);
        back.then_some(prev)
    }

    /// The newest value and the counts (a time read comes with at least the jumps counted
    /// before it was stored). Wait-free, real-time safe.
    pub fn read(&self) -> Reading {
        let received = self.received.load(Ordering::Acquire);
        let ns = self.ns.load(Ordering::Acquire);
        let jumps = self.jumps.load(Ordering::Acquire);
        Reading {
            ns: (received > 0).then_some(ns),
            received,
            jumps,
        }
    }
}

/// The real-time loop's simulated clock: reads [`RosTime`] and keeps the ROS time of its
/// last tick, to tell whether a tick without a sample is due. Real-time safe (no allocation,
/// atomics only).
#[derive(Debug)]
pub struct SimClock {
    src: Arc<RosTime>,
    period_ns: u64,
    /// The ROS time of the last tick; `None` before the first tick on the clock.
    last_ns: Option<i64>,
    /// A tick without a sample is due from this ROS time on.
    next_ns: i64,
    /// The jump count the last tick saw.
    seen_jumps: u64,
}

impl SimClock {
    /// A clock on `src` for a loop of period `period_ns` (of ROS time).
    pub fn new(src: Arc<RosTime>, period_ns: u64) -> SimClock {
        SimClock {
            src,
            period_ns,
            last_ns: None,
            next_ns: 0,
            seen_jumps: 0,
        }
    }

    /// The newest ROS time. Real-time safe.
    pub fn read(&self) -> Reading {
        self.src.read()
    }

    /// Whether the loop should tick although no sample came: ROS time advanced to the
    /// deadline set by the last tick ([`ticked`](Self::ticked)), or this is the first tick
    /// on the clock, or the clock jumped back. Never before the first `/clock` (and a paused
    /// clock never makes one due). Real-time safe.
    pub fn deadline_due(&self, r: &Reading) -> bool {
        let Some(ns) = r.ns else { return false };
        match self.last_ns {
            None => true,
            Some(last) => r.jumps != self.seen_jumps || ns < last || ns >= self.next_ns,
        }
    }

    /// Records a tick made at reading `r`: the next tick without a sample is due one period
    /// of ROS time later, plus a quarter period after a tick an input woke (as the wall-clock
    /// deadlines, [`helicoid_config::control::INPUT_GRACE_DIV`]). Returns whether the clock jumped back
    /// since the previous tick (then the controller restarts its timing). Real-time safe.
    pub fn ticked(&mut self, r: &Reading, input_woke: bool) -> bool {
        let Some(ns) = r.ns else { return false };
        let jumped = r.jumps != self.seen_jumps || self.last_ns.is_some_and(|last| ns < last);
        self.seen_jumps = r.jumps;
        let grace = if input_woke {
            self.period_ns / helicoid_config::control::INPUT_GRACE_DIV
        } else {
            0
        };
        self.next_ns = ns.saturating_add(i64::try_from(self.period_ns + grace).unwrap_or(i64::MAX));
        self.last_ns = Some(ns);
        jumped
    }
}

/// A ROS time (ns, possibly negative) as a control time of [`crate::controller`]: ns, at
/// least 0.
pub fn control_ns(ros_ns: i64) -> u64 {
    ros_ns.max(0) as u64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deadlines_follow_ros_time_with_the_input_grace() {
        let src = Arc::new(RosTime::new());
        let mut c = SimClock::new(Arc::clone(&src), 1_000);
        src.set(10_000);
        let r = c.read();
        assert!(c.deadline_due(&r));
        assert!(!c.ticked(&r, true));
        for (t, due) in [(10_999, false), (11_249, false), (11_250, true)] {
            src.set(t);
            assert_eq!(c.deadline_due(&c.read()), due, "{t}");
        }
        c.ticked(&c.read(), false);
        src.set(12_249);
        assert!(!c.deadline_due(&c.read()));
        src.set(12_250);
        assert!(c.deadline_due(&c.read()));
        // Backwards, even by 1 ns: due at once, counted once, reported by the next tick.
        src.set(12_249);
        let r = c.read();
        assert_eq!(r.jumps, 1);
        assert!(c.deadline_due(&r));
        assert!(c.ticked(&r, false));
        assert!(!c.ticked(&c.read(), false), "reported once");
        assert_eq!(r.received, 7);
    }

    #[test]
    fn the_first_clock_is_not_a_jump_and_negative_time_is_zero_control_time() {
        let src = RosTime::new();
        assert_eq!(src.read(), Reading::default());
        assert_eq!(src.set(-5), None);
        assert_eq!(src.read().ns, Some(-5));
        assert_eq!(control_ns(-5), 0);
        assert_eq!(control_ns(7), 7);
    }
}
