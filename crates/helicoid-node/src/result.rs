//! What the real-time loop hands to the I/O threads each tick: plain `Copy` data,
//! no heap, moved through wait-free single-slot buffers ([`triple_buffer`]).
//!
//! ```
//! use helicoid_node::result::{Status, TickResult};
//! let (mut input, mut output) = triple_buffer::TripleBuffer::new(&TickResult::default()).split();
//! let mut r = TickResult::default();
//! r.tick = 7;
//! r.status = Status::Solved;
//! input.write(r); // real-time side: never blocks, never allocates
//! assert!(output.updated());
//! assert_eq!(output.read().tick, 7); // I/O side: the newest value
//! ```

use helicoid::{ContactSet, Name, Screw, Wrench};
use helicoid_qp::{Allocation, Report};
use nalgebra::Vector3;

/// Capacity of the node: contacts per message, the core crate's capacity (which the
/// iceoryx2 payloads fix at 8, checked at compile time in `helicoid-ipc`).
pub const MAX_CONTACTS: usize = helicoid::DEFAULT_CAPACITY;
const _: () = assert!(MAX_CONTACTS == helicoid_ipc::MAX_CONTACTS);

/// The status published with every set of forces (the iceoryx2 `ForceSetpoints.status`
/// and the ROS `FootForces.status` carry its code): the allocator's outcomes plus the
/// node's input outcomes, see [`helicoid::status`].
pub use helicoid::Status;

/// One tick's answer. Every float is finite (the loop guarantees it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TickResult {
    /// Tick counter since start.
    pub tick: u64,
    /// The ROS header stamp, ns: CLOCK_REALTIME when the forces were computed (since the
    /// Unix epoch), or under `use_sim_time` the ROS time of `/clock` then (0 before the
    /// first, as rclcpp's).
    pub wall_ns: i64,
    /// CLOCK_MONOTONIC at the same moment, ns.
    pub mono_ns: u64,
    /// Sequence number of the input sample answered (0 before any input).
    pub input_sequence: u64,
    /// The input sample's stamp (publisher's CLOCK_MONOTONIC, ns).
    pub input_stamp_ns: u64,
    /// Payload version of the input sample answered: 1 (`ContactState`), 2
    /// (`ContactStateV2`), 0 before any input.
    pub input_version: u8,
    /// How the forces were obtained.
    pub status: Status,
    /// Number of valid contacts below.
    pub contact_count: usize,
    /// Contact (leg) names from the configuration.
    pub names: [Name; MAX_CONTACTS],
    /// Contact positions, m, body frame.
    pub positions: [Vector3<f64>; MAX_CONTACTS],
    /// Unit surface normals, body frame.
    pub normals: [Vector3<f64>; MAX_CONTACTS],
    /// Usable friction coefficients μ·s (for cone markers).
    pub usable_mu: [f64; MAX_CONTACTS],
    /// Stance flags.
    pub in_contact: [bool; MAX_CONTACTS],
    /// Setpoint forces (ground reaction on the robot), N, body frame.
    pub forces: [Vector3<f64>; MAX_CONTACTS],
    /// Equilibrating part of the forces, N.
    pub equilibrating: [Vector3<f64>; MAX_CONTACTS],
    /// Interaction part of the forces, N.
    pub interaction: [Vector3<f64>; MAX_CONTACTS],
    /// Normal forces, N.
    pub normal_force: [f64; MAX_CONTACTS],
    /// Friction utilisation ‖F_t‖/(μ s F_n).
    pub utilization: [f64; MAX_CONTACTS],
    /// Whether the contact had a leg (Jacobian and joint-torque limits) this tick.
    pub has_leg: [bool; MAX_CONTACTS],
    /// Joint torques τ = −Jᵀ F of the contact's leg, N·m, one per Jacobian column (zero
    /// without a leg and in swing).
    pub joint_torques: [Vector3<f64>; MAX_CONTACTS],
    /// Torque utilisation max_k |τ_k|/τ_max,k (0 without a leg and in swing).
    pub torque_utilization: [f64; MAX_CONTACTS],
    /// A torque limit of the leg is active ([`helicoid_qp::torque_limit_active`] of
    /// `torque_utilization`).
    pub torque_limited: [bool; MAX_CONTACTS],
    /// w − G F, the part of the demand not produced.
    pub residual: Wrench,
    /// Interior-point iterations.
    pub iterations: u32,
    /// `true` when the exact path (not Clarabel) found the solved forces.
    pub exact: bool,
    /// Which fallback answered, when the solve ran out of budget or failed (statuses
    /// `timeout`, `solver_failed`): the solver's last iterate, the warm or the cold fallback.
    pub fallback: Option<helicoid_qp::Fallback>,
    /// Allocation wall time, µs.
    pub solve_time_us: f64,
    /// The screw axis of the equilibrating field.
    pub screw: Screw,
}

impl Default for TickResult {
    fn default() -> Self {
        TickResult {
            tick: 0,
            wall_ns: 0,
            mono_ns: 0,
            input_sequence: 0,
            input_stamp_ns: 0,
            input_version: 0,
            status: Status::NoInput,
            contact_count: 0,
            names: [Name::default(); MAX_CONTACTS],
            positions: [Vector3::zeros(); MAX_CONTACTS],
            normals: [Vector3::z(); MAX_CONTACTS],
            usable_mu: [0.0; MAX_CONTACTS],
            in_contact: [false; MAX_CONTACTS],
            forces: [Vector3::zeros(); MAX_CONTACTS],
            equilibrating: [Vector3::zeros(); MAX_CONTACTS],
            interaction: [Vector3::zeros(); MAX_CONTACTS],
            normal_force: [0.0; MAX_CONTACTS],
            utilization: [0.0; MAX_CONTACTS],
            has_leg: [false; MAX_CONTACTS],
            joint_torques: [Vector3::zeros(); MAX_CONTACTS],
            torque_utilization: [0.0; MAX_CONTACTS],
            torque_limited: [false; MAX_CONTACTS],
            residual: Wrench::zero(),
            iterations: 0,
            exact: false,
            fallback: None,
            solve_time_us: 0.0,
            screw: Screw::Zero,
        }
    }
}

impl TickResult {
    /// Writes an allocation of `set` into this result: the contacts (names, positions,
    /// normals, usable μ, stance, whether each has a leg), the forces and their analysis
    /// (friction and torque utilisation, joint torques, the torque-limit flags), the
    /// status, residual, iterations, stage, fallback, solve time and screw. Leaves the tick,
    /// the stamps and the input's sequence and stamp alone. Real-time safe: copies only.
    pub fn set_allocation(&mut self, set: &ContactSet<MAX_CONTACTS>, a: &Allocation<MAX_CONTACTS>, report: &Report) {
        self.status = report.status;
        self.contact_count = set.len();
        for (i, c) in set.iter().enumerate() {
            self.names[i] = c.name;
            self.positions[i] = c.position;
            self.normals[i] = c.normal;
            self.usable_mu[i] = c.usable_mu();
            self.in_contact[i] = c.in_contact;
            self.has_leg[i] = c.leg.is_some();
        }
        for i in set.len()..MAX_CONTACTS {
            self.has_leg[i] = false;
        }
        self.forces = a.forces;
        self.equilibrating = a.equilibrating;
        self.interaction = a.interaction;
        self.normal_force = a.normal_force;
        self.utilization = a.utilization;
        self.joint_torques = a.joint_torques;
        self.torque_utilization = a.torque_utilization;
        self.torque_limited = a.torque_limited;
        self.residual = report.residual;
        self.iterations = report.iterations;
        self.exact = report.stage == helicoid_qp::Stage::Exact;
        self.fallback = report.fallback;
        self.solve_time_us = report.solve_time_us;
        self.screw = a.field.screw;
    }
}

/// Loop statistics published on `/diagnostics`: a snapshot the real-time thread
/// writes every few hundred ticks. Percentiles in µs. Serialised as one JSON object
/// with these field names by `helicoid run --summary FILE`.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct StatsSnapshot {
    /// Ticks run since start.
    pub ticks: u64,
    /// Periods skipped because a tick overran (each counted once).
    pub overruns: u64,
    /// Ticks per status, indexed by [`Status::code`].
    pub status_counts: [u64; Status::COUNT],
    /// Samples rejected as invalid.
    pub rejected_samples: u64,
    /// Samples ignored because their sequence did not advance.
    pub stale_samples: u64,
    /// Input streams taken as a restarted publisher (sequence began again after a timeout).
    pub input_restarts: u64,
    /// iceoryx2 receive or send errors in the loop (the tick carried on without them).
    pub ipc_errors: u64,
    /// Wake-up latency: after the deadline on a deadline tick, after the input's stamp on a
    /// tick an input woke; p50, p99, p99.9, max (µs).
    pub wakeup_us: [f64; 4],
    /// Compute time per tick (read → allocate → write): p50, p99, p99.9, max (µs).
    pub compute_us: [f64; 4],
    /// Input age at use (now − sample stamp): p50, p99, p99.9, max (µs).
    pub input_age_us: [f64; 4],
    /// Configured loop rate, Hz.
    pub rate_hz: f64,
    /// Config reloads applied / rejected.
    pub reloads_applied: u64,
    /// Config reloads rejected (invalid or needing a restart).
    pub reloads_rejected: u64,
    /// Whether each real-time setting took effect: mlockall, SCHED_FIFO, affinity, timer slack.
    pub realtime: [bool; 4],
    /// Solved ticks whose forces the exact path found (the rest of `solved`: Clarabel).
    pub exact_answers: u64,
    /// What wakes the loop (`control.trigger`).
    pub trigger: helicoid_config::control::Trigger,
    /// Allocations a fallback answered, by kind: the solver's last iterate, warm, cold
    /// (indexed by [`helicoid_qp::Fallback::index`]).
    pub fallback_answers: [u64; 3],
    /// Ticks an input's signal woke (input mode); the rest ran at their deadline.
    pub input_ticks: u64,
    /// Samples the loop took per payload version: `[version 1, version 2]` (the newest of
    /// each tick, valid or not; older ones queued behind it are not counted).
    pub samples_by_version: [u64; 2],
    /// Payload version of the newest sample the loop took: 1, 2, or 0 before any
    /// (`/diagnostics` "input version": 1, 2 or "none").
    pub input_version: u8,
    /// Simulated time in force (`ros.use_sim_time`): the control clock is `/clock`.
    pub use_sim_time: bool,
    /// Backwards jumps of `/clock` (simulator resets) so far.
    pub clock_jumps: u64,
    /// Simulated time: wall-clock deadlines the loop looked at without ticking, because no
    /// sample came and ROS time had not advanced a period (paused, slow, or no `/clock`).
    pub clock_idle_looks: u64,
}
