//! ROS 2 output of the node over DDS (ros2-client 0.12 / RustDDS 0.15): one non-real-time
//! thread, `helicoid-ros`, reads the real-time loop's newest answer from a triple buffer
//! and publishes
//!
//! * `helicoid_msgs/msg/FootForces` on [`RosConfig::foot_forces_topic`] (every new answer,
//!   or decimated to [`RosConfig::publish_rate_hz`]), QoS [`RosConfig::foot_forces_qos`];
//! * `diagnostic_msgs/msg/DiagnosticArray` on [`RosConfig::diagnostics_topic`] with the
//!   statuses `helicoid: loop` and `helicoid: allocator`;
//! * `visualization_msgs/msg/MarkerArray` on [`RosConfig::markers_topic`]: force arrows,
//!   friction cones and the screw axis in [`RosConfig::frame_id`];
//! * `rcl_interfaces/msg/Log` on `/rosout`, from [`RosOutput::log`] / [`RosLogger::log`]
//!   (for other non-real-time threads: start-up information, removed iceoryx2 peers) and
//!   from [`LiveConfig`](crate::live::LiveConfig) (configuration changes);
//! * the ROS 2 parameter services and `/parameter_events` ([`params`]): the running
//!   configuration as parameters, live fields writable ([`RosConfig::parameters`]);
//! * `~/get_type_description` ([`type_description`], REP 2011): the description of every
//!   type the node's endpoints carry ([`RosConfig::start_type_description_service`]).
//! * with [`RosConfig::lifecycle`], the lifecycle services and `~/transition_event`
//!   ([`lifecycle`]): a managed node.
//!
//! Every endpoint announces its type's REP 2011 hash in its USER_DATA, as ROS 2 Jazzy's
//! rmw implementations do (`helicoid_msgs::type_description`; RustDDS is patched for it,
//! `third_party/rustdds/PATCHES.md`).
//!
//! The real-time thread only writes the triple buffers (wait-free); it never touches DDS.
//! Diagnostics, markers and `/rosout` are reliable with `WhenFull::Fail`, so no `publish`
//! of this thread ever blocks; a failed publish is counted and reported once a second.
//!
//! Modules by responsibility: `setup` (participant, node, publishers, QoS), `logging`
//! (`/rosout` and its queue), [`schedule`] (what is published when: a table driving the
//! thread's one loop), `thread` (spawn handshake, loop, shutdown), `report` (counters,
//! rate-limited failure reports), one builder per message ([`foot_forces`],
//! [`diagnostics`], [`markers`]), `service` (the services' QoS and replies), [`params`]
//! (the parameter services) and [`type_description`] (`~/get_type_description`).
//!
//! ```no_run
//! use std::sync::{atomic::AtomicBool, Arc};
//! use helicoid_node::result::{StatsSnapshot, TickResult};
//! use helicoid_node::ros::{LogLevel, RosConfig, RosOutput};
//!
//! let (mut results_in, results_out) = triple_buffer::triple_buffer(&TickResult::default());
//! let (_stats_in, stats_out) = triple_buffer::triple_buffer(&StatsSnapshot::default());
//! let stop = Arc::new(AtomicBool::new(false));
//! let legs = vec!["lf".to_string(), "rf".into(), "lh".into(), "rh".into()];
//! let ros = RosOutput::spawn(&RosConfig::default(), &legs, results_out, stats_out, None, stop.clone())?;
//! ros.log(LogLevel::Info, "helicoid: started");
//! results_in.write(TickResult::default()); // the real-time loop, every tick
//! stop.store(true, std::sync::atomic::Ordering::Release);
//! ros.join()?;
//! # Ok::<(), helicoid_node::ros::RosError>(())
//! ```

pub mod clock;
// The `ros:` section is a module of its own (crate::ros_config), outside `ros`: the
// configuration reads it without depending on the DDS side.
use crate::ros_config as config;
mod convert;
pub mod diagnostics;
pub mod foot_forces;
pub mod lifecycle;
mod logging;
pub mod markers;
pub mod params;
mod report;
pub mod schedule;
mod service;
mod setup;
mod thread;
pub mod type_description;

pub use config::{
    check_absolute_name, ParameterAccess, QosConfig, Reliability, RosConfig, RosConfigError, MAX_DOMAIN_ID,
    MAX_PUBLISH_RATE_HZ, MAX_SIDE_RATE_HZ,
};
pub use convert::{time_from_ns, wall_now};
pub use lifecycle::{LifecycleLink, LifecycleRequest};
pub(crate) use logging::trace_log;
pub use logging::{LogLevel, RosLogger, LOG_QUEUE};
pub use report::PublisherCounts;
pub use thread::{RosOutput, FLUSH_DELAY, POLL_PERIOD};

use helicoid_msgs::type_description::UnknownType;

use crate::result::MAX_CONTACTS;

/// Name of the publisher thread.
pub const THREAD_NAME: &str = "helicoid-ros";

/// Why the ROS output could not start, or failed.
#[derive(Debug, thiserror::Error)]
pub enum RosError {
    /// An invalid `ros:` setting.
    #[error(transparent)]
    Config(#[from] RosConfigError),
    /// More contact names than a message can carry.
    #[error("{0} contacts configured, at most {MAX_CONTACTS} are supported")]
    TooManyContacts(usize),
    /// DDS or ROS 2 refused to create an entity.
    #[error("cannot create the {what}: {source}")]
    Create {
        /// What: "DDS participant (domain 7)", "node /helicoid", "topic /foot_forces", ...
        what: String,
        /// The error of ros2-client / RustDDS (or why a name is refused).
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// A type the node publishes has no type description (a bug: every one is described).
    #[error(transparent)]
    TypeDescription(#[from] UnknownType),
    /// The thread could not be started.
    #[error("cannot start the {THREAD_NAME} thread: {0}")]
    Spawn(#[source] std::io::Error),
    /// The loop's wake-up for the thread (an eventfd) could not be created.
    #[error("cannot create the {THREAD_NAME} thread's wake-up eventfd: {0}")]
    Wake(#[source] std::io::Error),
    /// The thread panicked (a bug).
    #[error("the {THREAD_NAME} thread panicked: {0}")]
    Panicked(String),
}

#[cfg(test)]
mod tests;
