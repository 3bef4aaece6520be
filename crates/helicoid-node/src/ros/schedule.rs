//! When the publisher thread publishes what: the schedule is a table ([`Schedule::new`])
//! of the periodic outputs with their periods, driving the thread's one loop.
//!
//! ```
//! use std::time::{Duration, Instant};
//! use helicoid_node::ros::schedule::{Entry, Schedule, Trigger};
//! let start = Instant::now();
//! let ms = Duration::from_millis;
//! let mut s = Schedule::from_entries([
//!     Entry::periodic("ticks", ms(10), start),
//!     Entry { trigger: Trigger::NewResult { period: None }, ..Entry::periodic("each", ms(0), start) },
//! ]);
//! let due = |s: &mut Schedule<2, &'static str>, t: u64, fresh: bool| s.due(start + ms(t), fresh, false).into_iter().flatten().collect::<Vec<_>>();
//! assert_eq!(due(&mut s, 0, false), ["ticks"]);
//! assert_eq!(due(&mut s, 5, true), ["each"]);
//! assert_eq!(due(&mut s, 10, false), ["ticks"]);
//! assert_eq!(due(&mut s, 35, false), ["ticks"]); // missed periods are skipped, not burst
//! assert_eq!(due(&mut s, 40, false), Vec::<&str>::new());
//! assert_eq!(due(&mut s, 45, false), ["ticks"]);
//! ```

use std::time::{Duration, Instant};

use super::params::PARAM_POLL;
use super::RosConfig;

/// What the publisher thread does when an entry is due.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Output {
    /// Serve the parameter services and publish the configuration's notices
    /// (`/rosout` lines, `/parameter_events`).
    Parameters,
    /// Publish the newest answer on the foot-forces topic.
    FootForces,
    /// Publish `/diagnostics`.
    Diagnostics,
    /// Publish the markers.
    Markers,
}

/// When an entry is due.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Trigger {
    /// Once per period (skipping missed periods instead of bursting).
    Every(Duration),
    /// When a new result arrived since the entry last ran: every one (`period: None`) or
    /// at most once per period. Also once more when the thread stops (the final answer).
    NewResult {
        /// Smallest interval between two runs; `None`: every new result.
        period: Option<Duration>,
    },
}

/// One row of the schedule.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Entry<T> {
    /// What to do.
    pub output: T,
    /// When.
    pub trigger: Trigger,
    /// The next time it may run.
    pub next: Instant,
}

impl<T> Entry<T> {
    /// `output` once per `period`, the first time at `first`.
    pub const fn periodic(output: T, period: Duration, first: Instant) -> Self {
        Entry {
            output,
            trigger: Trigger::Every(period),
            next: first,
        }
    }
}

/// The period of a rate in Hz.
pub fn period(hz: f64) -> Duration {
    Duration::from_secs_f64(1.0 / hz)
}

/// Advances a deadline by one period, skipping missed periods instead of bursting.
fn advance(next: &mut Instant, period: Duration, now: Instant) {
    *next += period;
    if *next <= now {
        *next = now + period;
    }
}

/// A fixed table of entries, checked in table order (the order outputs go out in one
/// pass of the loop).
#[derive(Clone, Debug)]
pub struct Schedule<const N: usize, T = Output> {
    entries: [Entry<T>; N],
}

/// The node's outputs, in the order one pass publishes them.
pub const OUTPUTS: usize = 4;

impl Schedule<OUTPUTS> {
    /// The table of the ROS output of `cfg`, starting at `start`:
    ///
    /// | output | when | first |
    /// |---|---|---|
    /// | parameters | every [`PARAM_POLL`] | at once |
    /// | foot forces | each new result, or at most [`RosConfig::publish_rate_hz`]; and at stop | the first result |
    /// | diagnostics | [`RosConfig::diagnostics_rate_hz`] | after one period (before, the loop has not ticked: an ERROR) |
    /// | markers | [`RosConfig::markers_rate_hz`] | at once |
    pub fn new(cfg: &RosConfig, start: Instant) -> Self {
        let diagnostics = period(cfg.diagnostics_rate_hz);
        Schedule::from_entries([
            Entry::periodic(Output::Parameters, PARAM_POLL, start),
            Entry {
                output: Output::FootForces,
                trigger: Trigger::NewResult {
                    period: cfg.publish_rate_hz.map(period),
                },
                next: start,
            },
            Entry::periodic(Output::Diagnostics, diagnostics, start + diagnostics),
            Entry::periodic(Output::Markers, period(cfg.markers_rate_hz), start),
        ])
    }
}

impl<const N: usize, T: Copy> Schedule<N, T> {
    /// A schedule of these entries.
    pub const fn from_entries(entries: [Entry<T>; N]) -> Self {
        Schedule { entries }
    }

    /// The outputs due at `now`, in table order (`None` for those not due), and their next
    /// times advanced. `fresh`: a result arrived that no `NewResult` entry has used yet;
    /// `stopping`: the last pass, when `NewResult` entries run whatever the time. No heap
    /// operation.
    pub fn due(&mut self, now: Instant, fresh: bool, stopping: bool) -> [Option<T>; N] {
        let mut due = [None; N];
        for (slot, e) in due.iter_mut().zip(self.entries.iter_mut()) {
            let run = match e.trigger {
                Trigger::Every(p) => {
                    let run = now >= e.next;
                    if run {
                        advance(&mut e.next, p, now);
                    }
                    run
                }
                Trigger::NewResult { period: None } => fresh || stopping,
                Trigger::NewResult { period: Some(p) } => {
                    let on_time = fresh && now >= e.next;
                    if on_time {
                        advance(&mut e.next, p, now);
                    }
                    on_time || stopping
                }
            };
            if run {
                *slot = Some(e.output);
            }
        }
        due
    }
}
