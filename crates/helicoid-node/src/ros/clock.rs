//! Simulated time on the `helicoid-ros` thread: the `/clock` subscription under
//! `ros.use_sim_time` (`ClockInput`), and the stamp of every message this thread builds
//! (`Stamper`: ROS time, or the system clock).
//!
//! As rclcpp's time source (`rclcpp/src/rclcpp/time_source.cpp`, Jazzy): the topic is the
//! absolute `/clock`, type `rosgraph_msgs/msg/Clock`, QoS `rclcpp::ClockQoS` (keep last 1,
//! best effort, volatile); ROS time is the newest message's `clock`, zero before the first,
//! and a message lower than the previous one is taken as it is (a jump back, which rclcpp
//! reports to its jump callbacks and helicoid counts and logs).

use std::sync::Arc;
use std::time::Instant;

use helicoid_msgs::{builtin_interfaces::Time, rosgraph_msgs::Clock, RosMessage};
use ros2_client::{Name, Node, QosProfile, Subscription};

use super::convert::wall_now;
use super::logging::LogLevel;
use super::setup::create_err;
use super::RosError;
use crate::sim_time::RosTime;

/// The topic of simulated time (absolute: a namespace does not move it).
pub const CLOCK_TOPIC: &str = "/clock";

/// The QoS rclcpp's time source subscribes `/clock` with: `rclcpp::ClockQoS()`, that is
/// `rmw_qos_profile_sensor_data` with depth 1: keep last 1, best effort, volatile.
pub fn clock_qos() -> QosProfile {
    QosProfile::subscription_default()
        .history(ros2_client::qos::History::KeepLast { depth: 1 })
        .reliability_best_effort()
        .durability(ros2_client::qos::Durability::Volatile)
}

/// The stamp of the messages built on `helicoid-ros` (`/diagnostics`, `/rosout`):
/// CLOCK_REALTIME, or under `use_sim_time` the ROS time of `/clock` (zero before the first,
/// as rclcpp's `now()`).
#[derive(Clone, Debug)]
pub(super) enum Stamper {
    System,
    Sim(Arc<RosTime>),
}

impl Stamper {
    pub(super) fn now(&self) -> Time {
        match self {
            Stamper::System => wall_now(),
            Stamper::Sim(t) => Time::from_nanos(t.read().ns.unwrap_or(0)),
        }
    }
}

/// What `/diagnostics` says about the clock.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ClockStatus {
    /// `use_sim_time` is on.
    pub sim_time: bool,
    /// The newest `/clock`, ns; `None` before the first (or without simulated time).
    pub ros_ns: Option<i64>,
    /// Seconds since the newest `/clock` arrived (wall clock); `None` before the first.
    pub age_s: Option<f64>,
    /// `/clock` messages taken.
    pub received: u64,
    /// How many went backwards.
    pub jumps: u64,
    /// Seconds since ROS time last changed (wall clock); `None` before the first `/clock`.
    pub unchanged_s: Option<f64>,
}

/// The `/clock` subscription and what it learnt: the newest ROS time goes to the real-time
/// loop through [`RosTime`] (wait-free). Not real-time: runs on `helicoid-ros`.
pub(super) struct ClockInput {
    sub: Subscription<Clock>,
    time: Arc<RosTime>,
    last_rx: Option<Instant>,
    last_change: Option<Instant>,
    take_errors: u64,
}

impl ClockInput {
    /// Subscribes to `/clock` on `node`, the topic `name` ([`CLOCK_TOPIC`] after the node's
    /// remap rules, as rclcpp's time source subscribes through the node). Not real-time:
    /// set-up only.
    pub(super) fn new(node: &mut Node, name: &Name, time: Arc<RosTime>) -> Result<ClockInput, RosError> {
        let qos = clock_qos();
        let topic = node
            .create_topic(name, Clock::type_name(), &qos)
            .map_err(|e| create_err(format!("topic {CLOCK_TOPIC}"), e))?;
        let sub = node
            .create_subscription(&topic, Some(qos))
            .map_err(|e| create_err(format!("subscription {CLOCK_TOPIC}"), e))?;
        Ok(ClockInput {
            sub,
            time,
            last_rx: None,
            last_change: None,
            take_errors: 0,
        })
    }

    /// Takes every `/clock` message that arrived, oldest first, into [`RosTime`]; `log`
    /// gets a line for the first one and for each backwards jump (and for the first failed
    /// take). Not real-time; never blocks.
    pub(super) fn poll(&mut self, now: Instant, mut log: impl FnMut(LogLevel, String)) {
        loop {
            let msg = match self.sub.take() {
                Ok(Some((m, _info))) => m,
                Ok(None) => break,
                Err(e) => {
                    self.take_errors += 1;
                    if self.take_errors == 1 {
                        log(LogLevel::Warn, format!("{CLOCK_TOPIC}: cannot take a message: {e:?}"));
                    }
                    break;
                }
            };
            let ns = msg.clock.to_nanos();
            let before = self.time.read();
            let back = self.time.set(ns);
            self.last_rx = Some(now);
            if before.ns != Some(ns) {
                self.last_change = Some(now);
            }
            if before.received == 0 {
                log(
                    LogLevel::Info,
                    format!(
                        "use_sim_time: first {CLOCK_TOPIC} received, ROS time {:.6} s",
                        ns as f64 * 1e-9
                    ),
                );
            }
            if let Some(prev) = back {
                log(
                    LogLevel::Warn,
                    format!(
                        "use_sim_time: {CLOCK_TOPIC} jumped back from {:.6} s to {:.6} s (a simulator \
                         reset): the input timeout and hold restart ({} jumps so far)",
                        prev as f64 * 1e-9,
                        ns as f64 * 1e-9,
                        self.time.read().jumps
                    ),
                );
            }
        }
    }

    /// The clock's state for `/diagnostics` at `now`.
    pub(super) fn status(&self, now: Instant) -> ClockStatus {
        let r = self.time.read();
        let since = |t: Option<Instant>| t.map(|t| now.saturating_duration_since(t).as_secs_f64());
        ClockStatus {
            sim_time: true,
            ros_ns: r.ns,
            age_s: since(self.last_rx),
            received: r.received,
            jumps: r.jumps,
            unchanged_s: since(self.last_change),
        }
    }
}
