//! `diagnostic_msgs/msg/DiagnosticArray`: the statuses `helicoid: loop` and
//! `helicoid: allocator`, built anew each report (about 1 Hz) from the loop's statistics.

use std::time::{Duration, Instant};

use helicoid_msgs::{
    builtin_interfaces::Time,
    diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue},
    std_msgs::Header,
};

use super::clock::{ClockStatus, CLOCK_TOPIC};
use super::report::PublisherCounts;
use crate::result::{StatsSnapshot, Status, TickResult};

/// Statuses that make the loop's diagnostic WARN when they are the newest answer.
fn warn_status(s: Status) -> bool {
    matches!(
        s,
        Status::Timeout | Status::InputTimeout | Status::RejectedInput | Status::NoInput | Status::SolverFailed
    )
}

/// The diagnostics keys of [`StatsSnapshot::fallback_answers`], in [`helicoid_qp::Fallback::ALL`] order.
const FALLBACK_LABELS: [&str; 3] = [
    "answered by the solver's last iterate",
    "answered by the warm fallback",
    "answered by the cold fallback",
];

fn kv(key: &str, value: impl ToString) -> KeyValue {
    KeyValue {
        key: key.to_string(),
        value: value.to_string(),
    }
}

/// Formats a float for a diagnostic value: up to 3 decimals, `-` when not finite.
fn fmt_f(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.3}")
    } else {
        "-".into()
    }
}

/// Builds the two `DiagnosticStatus` entries, remembering the previous report to see what
/// grew.
#[derive(Debug, Clone)]
pub struct DiagnosticsBuilder {
    hardware_id: String,
    prev: Option<StatsSnapshot>,
    last_ticks: u64,
    last_progress: Option<Instant>,
    /// No tick for this long (and at least since the previous report) is an ERROR.
    stall_after: Duration,
}

/// Names of the two statuses.
pub const LOOP_STATUS_NAME: &str = "helicoid: loop";
/// Name of the allocator status.
pub const ALLOCATOR_STATUS_NAME: &str = "helicoid: allocator";

impl DiagnosticsBuilder {
    /// `hardware_id` goes into every status (the node's fully qualified name); a loop that
    /// makes no tick for `stall_after` is reported as ERROR.
    pub fn new(hardware_id: &str, stall_after: Duration) -> Self {
        DiagnosticsBuilder {
            hardware_id: hardware_id.into(),
            prev: None,
            last_ticks: 0,
            last_progress: None,
            stall_after,
        }
    }

    /// The array for `now` on the system clock: [`build_at`](Self::build_at) without
    /// simulated time.
    pub fn build(
        &mut self,
        now: Instant,
        stamp: Time,
        stats: &StatsSnapshot,
        latest: &TickResult,
        own: &PublisherCounts,
    ) -> DiagnosticArray {
        self.build_at(now, stamp, stats, latest, own, &ClockStatus::default())
    }

    /// The array for `now`: `stats` is the loop's newest snapshot, `latest` its newest
    /// answer, `own` the publisher's counters, `clock` the state of `/clock` (simulated
    /// time: which clock is in force, how old the last `/clock` is; waiting for the first
    /// one is a WARN, and a loop that does not tick while ROS time stands still is paused,
    /// not stalled).
    pub fn build_at(
        &mut self,
        now: Instant,
        stamp: Time,
        stats: &StatsSnapshot,
        latest: &TickResult,
        own: &PublisherCounts,
        clock: &ClockStatus,
    ) -> DiagnosticArray {
        let ticks = stats.ticks.max(latest.tick);
        if ticks > self.last_ticks || self.last_progress.is_none() {
            if ticks > self.last_ticks {
                self.last_ticks = ticks;
            }
            self.last_progress = Some(now);
        }
        let stalled_for = now.saturating_duration_since(self.last_progress.unwrap_or(now));
        let prev = self.prev.unwrap_or_default();
        let grew = |i: Status| stats.status_counts[i as usize] > prev.status_counts[i as usize];

        // The loop.
        let mut reasons: Vec<String> = Vec::new();
        let mut level = DiagnosticStatus::OK;
        let waiting_for_clock = clock.sim_time && clock.received == 0;
        let paused_for = clock
            .unchanged_s
            .filter(|u| clock.sim_time && *u >= self.stall_after.as_secs_f64());
        if waiting_for_clock {
            level = DiagnosticStatus::WARN;
            reasons.push(format!("waiting for {CLOCK_TOPIC} (use_sim_time)"));
        } else if ticks == 0 {
            level = DiagnosticStatus::ERROR;
            reasons.push("no ticks yet".into());
        } else if stalled_for >= self.stall_after {
            match paused_for {
                // A paused simulation: no input and no deadline ticks, by design.
                Some(u) => reasons.push(format!("simulation paused: ROS time unchanged for {u:.1} s")),
                None => {
                    level = DiagnosticStatus::ERROR;
                    reasons.push(format!("no tick for {:.1} s", stalled_for.as_secs_f64()));
                }
            }
        }
        let new_overruns = stats.overruns.saturating_sub(prev.overruns);
        if new_overruns > 0 {
            level = level.max(DiagnosticStatus::WARN);
            reasons.push(format!("{new_overruns} overruns since the last report"));
        }
        if warn_status(latest.status) {
            level = level.max(DiagnosticStatus::WARN);
            reasons.push(format!("status {}", latest.status.as_str()));
        }
        let message = if reasons.is_empty() {
            format!("running, status {}", latest.status.as_str())
        } else {
            reasons.join("; ")
        };
        let mut values = vec![
            kv("ticks", stats.ticks),
            kv("overruns", stats.overruns),
            kv("rejected samples", stats.rejected_samples),
            kv("stale samples", stats.stale_samples),
            kv("publisher restarts", stats.input_restarts),
            kv(
                "input version",
                match stats.input_version {
                    0 => "none".to_string(),
                    v => v.to_string(),
                },
            ),
            kv("samples version 1", stats.samples_by_version[0]),
            kv("samples version 2", stats.samples_by_version[1]),
            kv("iceoryx2 errors", stats.ipc_errors),
        ];
        for (name, q) in [
            ("wakeup latency", &stats.wakeup_us),
            ("compute time", &stats.compute_us),
            ("input age", &stats.input_age_us),
        ] {
            for (label, v) in ["p50", "p99", "p99.9", "max"].iter().zip(q.iter()) {
                values.push(kv(&format!("{name} {label} (µs)"), fmt_f(*v)));
            }
        }
        if clock.sim_time {
            values.push(kv("clock", format!("ROS time ({CLOCK_TOPIC}, use_sim_time)")));
            values.push(kv(
                "ROS time (s)",
                clock.ros_ns.map_or("-".into(), |ns| format!("{:.6}", ns as f64 * 1e-9)),
            ));
            values.push(kv("last /clock age (s)", clock.age_s.map_or("-".into(), fmt_f)));
            values.push(kv("/clock received", clock.received));
            values.push(kv("/clock jumps back", clock.jumps));
            values.push(kv("idle looks (ROS time not advanced)", stats.clock_idle_looks));
        } else {
            values.push(kv("clock", "system (CLOCK_REALTIME stamps, CLOCK_MONOTONIC durations)"));
        }
        values.push(kv("rate (Hz)", fmt_f(stats.rate_hz)));
        values.push(kv("trigger", stats.trigger.as_str()));
        values.push(kv("ticks woken by input", stats.input_ticks));
        values.push(kv("reloads applied", stats.reloads_applied));
        values.push(kv("reloads rejected", stats.reloads_rejected));
        for (name, on) in ["mlockall", "SCHED_FIFO", "cpu affinity", "timer slack"]
            .iter()
            .zip(stats.realtime.iter())
        {
            values.push(kv(name, on));
        }
        values.push(kv("last tick", latest.tick));
        values.push(kv("foot_forces published", own.foot_forces));
        values.push(kv("publish errors", own.publish_errors));
        values.push(kv("log records dropped", own.logs_dropped));
        let loop_status = DiagnosticStatus {
            level,
            name: LOOP_STATUS_NAME.into(),
            message,
            hardware_id: self.hardware_id.clone(),
            values,
        };

        // The allocator.
        let mut reasons: Vec<String> = Vec::new();
        for s in [Status::Timeout, Status::SolverFailed, Status::Degraded] {
            if grew(s) {
                let d = stats.status_counts[s as usize] - prev.status_counts[s as usize];
                reasons.push(format!("{d} {} since the last report", s.as_str()));
            }
        }
        let alloc_level = if reasons.is_empty() {
            DiagnosticStatus::OK
        } else {
            DiagnosticStatus::WARN
        };
        let mut values: Vec<KeyValue> = Status::ALL
            .iter()
            .map(|s| kv(s.as_str(), stats.status_counts[*s as usize]))
            .collect();
        values.push(kv("solved by the exact path", stats.exact_answers));
        for (label, n) in FALLBACK_LABELS.iter().zip(stats.fallback_answers) {
            values.push(kv(label, n));
        }
        values.push(kv("last fallback", latest.fallback.map_or("none", |f| f.as_str())));
        values.push(kv("last status", latest.status.as_str()));
        values.push(kv("last iterations", latest.iterations));
        values.push(kv("last solve time (µs)", fmt_f(latest.solve_time_us)));
        values.push(kv("last residual force (N)", fmt_f(latest.residual.force.norm())));
        values.push(kv("last residual torque (N m)", fmt_f(latest.residual.torque.norm())));
        let alloc_status = DiagnosticStatus {
            level: alloc_level,
            name: ALLOCATOR_STATUS_NAME.into(),
            message: if reasons.is_empty() {
                format!("last status {}", latest.status.as_str())
            } else {
                reasons.join("; ")
            },
            hardware_id: self.hardware_id.clone(),
            values,
        };
        self.prev = Some(*stats);
        DiagnosticArray {
            header: Header::new(stamp, ""),
            status: vec![loop_status, alloc_status],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn loop_value<'a>(a: &'a DiagnosticArray, key: &str) -> &'a str {
        let kv = a.status[0].values.iter().find(|kv| kv.key == key);
        &kv.unwrap_or_else(|| panic!("no key {key}")).value
    }

    /// Simulated time: waiting for the first `/clock` is a WARN (not the "no ticks" ERROR), a
    /// loop that stops ticking while ROS time stands still is paused (OK), and one that stops
    /// while ROS time runs on is stalled (ERROR); the clock's keys are there.
    #[test]
    fn simulated_time_waiting_paused_and_stalled() {
        let t0 = Instant::now();
        let s = |n: u64| Duration::from_secs(n);
        let own = PublisherCounts::default();
        let mut b = DiagnosticsBuilder::new("/helicoid", s(1));
        let mut clock = ClockStatus {
            sim_time: true,
            ..ClockStatus::default()
        };
        let a = b.build_at(
            t0,
            Time::ZERO,
            &StatsSnapshot::default(),
            &TickResult::default(),
            &own,
            &clock,
        );
        assert_eq!(a.status[0].level, DiagnosticStatus::WARN, "{}", a.status[0].message);
        assert!(
            a.status[0].message.contains("waiting for /clock"),
            "{}",
            a.status[0].message
        );
        assert_eq!(loop_value(&a, "clock"), "ROS time (/clock, use_sim_time)");
        assert_eq!(loop_value(&a, "ROS time (s)"), "-");
        assert_eq!(loop_value(&a, "last /clock age (s)"), "-");
        // Ticking on the clock, then no tick for 3 s with ROS time unchanged for 3 s: paused.
        let stats = StatsSnapshot {
            ticks: 100,
            status_counts: [100, 0, 0, 0, 0, 0, 0, 0],
            ..StatsSnapshot::default()
        };
        let latest = TickResult {
            tick: 99,
            status: Status::FastPath,
            ..TickResult::default()
        };
        clock = ClockStatus {
            sim_time: true,
            ros_ns: Some(12_500_000_000),
            age_s: Some(0.0),
            received: 100,
            jumps: 1,
            unchanged_s: Some(0.0),
        };
        let a = b.build_at(t0 + s(1), Time::ZERO, &stats, &latest, &own, &clock);
        assert_eq!(a.status[0].level, DiagnosticStatus::OK, "{}", a.status[0].message);
        assert_eq!(loop_value(&a, "ROS time (s)"), "12.500000");
        assert_eq!(loop_value(&a, "/clock jumps back"), "1");
        // The newest /clock `age` s old, ROS time unchanged since.
        let aged = |age: f64| ClockStatus {
            age_s: Some(age),
            unchanged_s: Some(age),
            ..clock
        };
        let a = b.build_at(t0 + s(4), Time::ZERO, &stats, &latest, &own, &aged(3.0));
        assert_eq!(a.status[0].level, DiagnosticStatus::OK, "{}", a.status[0].message);
        assert!(
            a.status[0].message.contains("simulation paused"),
            "{}",
            a.status[0].message
        );
        assert_eq!(loop_value(&a, "last /clock age (s)"), "3.000");
        // ROS time ran on (changed 0.1 s ago) without a tick for 5 s: a stall.
        let a = b.build_at(t0 + s(6), Time::ZERO, &stats, &latest, &own, &aged(0.1));
        assert_eq!(a.status[0].level, DiagnosticStatus::ERROR, "{}", a.status[0].message);
        assert!(a.status[0].message.contains("no tick for"), "{}", a.status[0].message);
        // Without simulated time the clock key says so, and the clock keys are absent.
        let a = DiagnosticsBuilder::new("/helicoid", s(1)).build(t0, Time::ZERO, &stats, &latest, &own);
        assert!(loop_value(&a, "clock").starts_with("system"));
        assert!(a.status[0].values.iter().all(|kv| kv.key != "ROS time (s)"));
    }
}
