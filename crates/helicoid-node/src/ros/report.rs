//! The publisher thread's counters ([`PublisherCounts`], shared with [`super::RosOutput`]
//! and reported on `/diagnostics`) and the once-a-second report of failed publications.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// Counters of the publisher thread itself, reported on `/diagnostics`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PublisherCounts {
    /// `FootForces` messages handed to DDS.
    pub foot_forces: u64,
    /// `DiagnosticArray` messages handed to DDS.
    pub diagnostics: u64,
    /// `MarkerArray` messages handed to DDS.
    pub markers: u64,
    /// Log records published on `/rosout`.
    pub logs: u64,
    /// Log records dropped because the channel was full.
    pub logs_dropped: u64,
    /// `publish` calls that failed (any topic).
    pub publish_errors: u64,
}

/// The publisher thread's counters, shared with [`super::RosOutput`] and the loggers.
#[derive(Debug, Default)]
pub(super) struct Counters {
    pub(super) foot_forces: AtomicU64,
    pub(super) diagnostics: AtomicU64,
    pub(super) markers: AtomicU64,
    pub(super) logs: AtomicU64,
    pub(super) logs_dropped: AtomicU64,
    pub(super) publish_errors: AtomicU64,
}

impl Counters {
    /// The values now. Wait-free (relaxed loads).
    pub(super) fn snapshot(&self) -> PublisherCounts {
        PublisherCounts {
            foot_forces: self.foot_forces.load(Ordering::Relaxed),
            diagnostics: self.diagnostics.load(Ordering::Relaxed),
            markers: self.markers.load(Ordering::Relaxed),
            logs: self.logs.load(Ordering::Relaxed),
            logs_dropped: self.logs_dropped.load(Ordering::Relaxed),
            publish_errors: self.publish_errors.load(Ordering::Relaxed),
        }
    }
}

/// Rate-limited reporting of failed publications: counted at once, one `tracing` warning
/// a second with the first failure's text.
pub(super) struct ErrorReport {
    since_report: u64,
    last: Option<String>,
    next_report: Instant,
}

impl ErrorReport {
    /// The first report is due one second after `start`.
    pub(super) fn new(start: Instant) -> Self {
        ErrorReport {
            since_report: 0,
            last: None,
            next_report: start + Duration::from_secs(1),
        }
    }

    /// Counts a failure of `what`. Not real-time: formats the first failure of a second.
    pub(super) fn record(&mut self, counters: &Counters, what: &str, e: impl std::fmt::Display) {
        counters.publish_errors.fetch_add(1, Ordering::Relaxed);
        self.since_report += 1;
        if self.last.is_none() {
            self.last = Some(format!("{what}: {e}"));
        }
    }

    /// Writes the warning when a second has passed since the last one (or `now` is
    /// forced by [`ErrorReport::flush`]). Not real-time: writes to the log.
    pub(super) fn maybe_report(&mut self, now: Instant) {
        if now >= self.next_report {
            if self.since_report > 0 {
                tracing::warn!(
                    failed = self.since_report,
                    first = self.last.as_deref().unwrap_or(""),
                    "ROS 2 publications failed in the last second"
                );
            }
            self.since_report = 0;
            self.last = None;
            self.next_report = now + Duration::from_secs(1);
        }
    }

    /// Reports what is pending now, whatever the time (at shutdown).
    pub(super) fn flush(&mut self) {
        let now = Instant::now();
        self.next_report = now;
        self.maybe_report(now);
    }
}
