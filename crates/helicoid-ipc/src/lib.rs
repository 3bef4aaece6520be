//! Shared-memory interface of helicoid over iceoryx2 0.10.
//!
//! A state estimator or simulator publishes [`ContactState`] (contacts + desired body wrench) on
//! the service [`DEFAULT_CONTACT_STATE_SERVICE`]; the 1 kHz force-allocation node reads the
//! newest sample each tick with [`LatestSubscriber::latest`] (a [`ContactStateSubscriber`]) and
//! mirrors its result as [`ForceSetpoints`] on [`DEFAULT_FOOT_FORCES_SERVICE`] for local
//! zero-copy consumers. Python programs use `python/helicoid_ipc` (ctypes structures with the same layout and type names,
//! the same service settings).
//!
//! ```no_run
//! use helicoid_ipc::{ContactState, ContactStatePublisher, ContactStateSubscriber, ServiceConfig};
//! # fn main() -> Result<(), helicoid_ipc::IpcError> {
//! let cfg = ServiceConfig::contact_state();
//! let publisher = ContactStatePublisher::new(&cfg)?;
//! let mut subscriber = ContactStateSubscriber::new(&cfg)?;
//! let mut state = ContactState::standing_hexapod(4.4);
//! state.sequence = 1;
//! state.stamp_ns = helicoid_ipc::monotonic_now_ns();
//! publisher.publish(&state)?;
//! if let Some(s) = subscriber.latest()? {
//!     s.validate().expect("valid input");
//! }
//! # Ok(()) }
//! ```
//!
//! # Conventions
//!
//! SI units, one body-fixed frame. `F_i` is the force the ground exerts on the robot at contact
//! `i`; the wrench is the net force and the net moment about the body-frame origin the contact
//! forces must exert on the body. `stamp_ns` fields are `CLOCK_MONOTONIC` ns of the publishing
//! process ([`monotonic_now_ns`]; Python `time.monotonic_ns()`), so the age of a sample can be
//! computed by any process on the same machine.
//!
//! # Byte layout
//!
//! `#[repr(C)]`, alignment 8, little-endian, no implicit padding (checked at compile time).
//!
//! `ContactSample` (64 bytes):
//!
//! | offset | size | type      | field        |
//! |-------:|-----:|-----------|--------------|
//! |      0 |   24 | `[f64;3]` | `position`   |
//! |     24 |   24 | `[f64;3]` | `normal`     |
//! |     48 |    1 | `u8`      | `in_contact` |
//! |     49 |    1 | `u8`      | `has_mu`     |
//! |     50 |    6 | `[u8;6]`  | `_pad`       |
//! |     56 |    8 | `f64`     | `mu`         |
//!
//! `ContactState` (584 bytes, type name `helicoid::ContactState`):
//!
//! | offset | size | type                 | field           |
//! |-------:|-----:|----------------------|-----------------|
//! |      0 |    4 | `u32`                | `version`       |
//! |      4 |    4 | `u32`                | `contact_count` |
//! |      8 |    8 | `u64`                | `sequence`      |
//! |     16 |    8 | `u64`                | `stamp_ns`      |
//! |     24 |   24 | `[f64;3]`            | `wrench_force`  |
//! |     48 |   24 | `[f64;3]`            | `wrench_torque` |
//! |     72 |  512 | `[ContactSample;8]`  | `contacts` (contact `i` at 72 + 64 i) |
//!
//! Payload version 2 ([`ContactStateV2`], its own service [`DEFAULT_CONTACT_STATE_V2_SERVICE`];
//! version 1 stays accepted): per contact an optional normal-force range for this tick and an
//! optional leg (Jacobian and joint-torque limits). `ContactSampleV2` (176 bytes, type name
//! `helicoid::ContactSampleV2`):
//!
//! | offset | size | type      | field              |
//! |-------:|-----:|-----------|--------------------|
//! |      0 |   24 | `[f64;3]` | `position`         |
//! |     24 |   24 | `[f64;3]` | `normal`           |
//! |     48 |    1 | `u8`      | `in_contact`       |
//! |     49 |    1 | `u8`      | `has_mu`           |
//! |     50 |    1 | `u8`      | `has_normal_range` |
//! |     51 |    1 | `u8`      | `has_leg`          |
//! |     52 |    4 | `[u8;4]`  | `_pad`             |
//! |     56 |    8 | `f64`     | `mu`               |
//! |     64 |    8 | `f64`     | `normal_min` (N)   |
//! |     72 |    8 | `f64`     | `normal_max` (N)   |
//! |     80 |   72 | `[f64;9]` | `jacobian` (m), row-major: J\[r\]\[c\] at 80 + 8·(3r + c) |
//! |    152 |   24 | `[f64;3]` | `torque_max` (N·m) |
//!
//! Flags are 0 or 1. With `has_normal_range` the range (finite, 0 ≤ `normal_min` ≤
//! `normal_max` ≤ 1e8 N) replaces the configured normal-force range of that contact for that
//! tick; with `has_leg` the Jacobian (body frame, foot velocity = J q̇, finite, |entry| ≤ 100 m)
//! and the limits (finite, 0 < τ_max ≤ 1e6 N·m) are the contact's leg for that tick, so the
//! allocation keeps |(Jᵀ F)_k| ≤ τ_max,k (τ = −Jᵀ F); without it, no torque limit.
//!
//! `ContactStateV2` (1480 bytes, type name `helicoid::ContactStateV2`): the header of
//! `ContactState` (offsets 0–71, `version` = 2), then `contacts: [ContactSampleV2; 8]` at 72
//! (contact `i` at 72 + 176 i).
//!
//! `ForceSetpoints` (432 bytes, type name `helicoid::ForceSetpoints`):
//!
//! | offset | size | type          | field            |
//! |-------:|-----:|---------------|------------------|
//! |      0 |    4 | `u32`         | `version`        |
//! |      4 |    4 | `u32`         | `status`         |
//! |      8 |    4 | `u32`         | `contact_count`  |
//! |     12 |    4 | `u32`         | `_pad0`          |
//! |     16 |    8 | `u64`         | `input_sequence` |
//! |     24 |    8 | `u64`         | `input_stamp_ns` |
//! |     32 |    8 | `u64`         | `stamp_ns`       |
//! |     40 |  192 | `[[f64;3];8]` | `forces`         |
//! |    232 |   64 | `[f64;8]`     | `normal_force`   |
//! |    296 |   64 | `[f64;8]`     | `utilization`    |
//! |    360 |    8 | `[u8;8]`      | `in_contact`     |
//! |    368 |   24 | `[f64;3]`     | `residual_force` |
//! |    392 |   24 | `[f64;3]`     | `residual_torque`|
//! |    416 |    4 | `u32`         | `iterations`     |
//! |    420 |    4 | `u32`         | `_pad1`          |
//! |    424 |    8 | `f64`         | `solve_time_us`  |
//!
//! # Service settings
//!
//! Every opener, Rust or Python, asks for the same settings (iceoryx2 refuses an opener asking
//! for more than the creator made): `history_size` 1, `subscriber_max_buffer_size` 4,
//! `max_publishers` 2, `max_subscribers` 8, `enable_safe_overflow` true,
//! `subscriber_max_borrowed_samples` 2, `max_nodes` 20, user header `()`; its event service:
//! `max_notifiers` 2, `max_listeners` 8, `max_nodes` 20. See [`config`].
//!
//! # Real-time behaviour
//!
//! See [`client`]: setup allocates and creates files. In steady state `latest` / `next_sample` make no
//! heap operation, and neither does `publish` (the workspace's iceoryx2 reuses the per-loan
//! shared state that 0.10 allocates: `third_party/iceoryx2/PATCHES.md`, upstream #101) or
//! `wait_for_signal`, so a real-time tick can receive, wait and publish. Connection changes (a
//! peer port appearing or leaving) allocate and map memory once.
//!
//! # Signals
//!
//! Beside each publish-subscribe service is an iceoryx2 *event* service of the same name. A
//! publisher notifies it after every sample ([`SamplePublisher::publish`]); a subscriber sleeps
//! until the next signal with [`LatestSubscriber::wait_for_signal`]. The node wakes on the
//! input's signal (`control.trigger: input`) and signals each answer, so a lockstep simulator
//! sleeps until its answer instead of polling. Every opener asks for `max_notifiers` =
//! `max_publishers`, `max_listeners` = `max_subscribers` and `max_nodes` 20, nothing else. A
//! program that publishes without notifying (raw iceoryx2) still works: the node answers it at
//! its next deadline.
//!
//! # Dead peers
//!
//! A peer killed with SIGKILL leaves its iceoryx2 resources (files, shared memory, its ports in
//! the service) until some process creates or drops an iceoryx2 node. [`remove_dead_nodes`]
//! removes them on demand, from a non-real-time thread (the node sweeps once a second).

#![warn(missing_docs)]

pub mod cleanup;
pub mod client;
mod clock;
pub mod config;
mod iox_config;
mod payload;
mod validate;

pub use cleanup::{remove_dead_nodes, DeadNode, SweepError, SweepReport};
pub use client::{
    ContactStatePublisher, ContactStateSubscriber, ContactStateV2Publisher, ContactStateV2Subscriber,
    ForceSetpointsPublisher, ForceSetpointsSubscriber, IpcError, IpcService, LatestSubscriber, Payload, ReceiveStats,
    SamplePublisher,
};
pub use clock::{age_ns, monotonic_now_ns, wait_readable, wait_readable_any};
pub use config::{
    remove_prefix_segment, ServiceConfig, DEFAULT_CONTACT_STATE_SERVICE, DEFAULT_CONTACT_STATE_V2_SERVICE,
    DEFAULT_FOOT_FORCES_SERVICE,
};
/// The status codes of [`ForceSetpoints::status`]: helicoid's one status type.
pub use helicoid::Status;
pub use iox_config::{iceoryx2_config, Iceoryx2ConfigSource};
pub use payload::{
    ContactSample, ContactSampleV2, ContactState, ContactStateV2, ForceSetpoints, CONTACT_STATE_TYPE_NAME,
    CONTACT_STATE_V2_TYPE_NAME, CONTACT_STATE_V2_VERSION, CONTACT_STATE_VERSION, FORCE_SETPOINTS_TYPE_NAME,
    FORCE_SETPOINTS_VERSION, HEXAPOD_FEET, MAX_CONTACTS,
};
pub use validate::{PayloadError, PayloadField, MIN_NORMAL_NORM};

#[cfg(test)]
mod tests;
