//! The bad-input matrix: one table of inputs, each with the outcome it must have in
//! the core library, in `helicoid solve` and in the node. `tests/bad_input.rs` runs it
//! through the library, the CLI and the node's controller; `tests/node_e2e.rs` sends
//! its payload rows through the real node process. docs/reliability.md
//! is this table.
#![allow(dead_code)]

use helicoid_ipc::{ContactSample, ContactState, ContactStateV2};
use helicoid_node::controller::SampleFaultCode;

/// The hexapod's feet (config/hexapod.yaml leg order), m.
pub const FEET: [[f64; 3]; 6] = helicoid_ipc::HEXAPOD_FEET;
/// Its weight, N.
pub const WEIGHT: f64 = 196.2;

/// One foot of a case. `mu`/`limits` override the node's defaults (μ 0.6, safety
/// 0.9, normal force 2 to 150 N).
#[derive(Clone, Copy, Debug)]
pub struct Foot {
    pub p: [f64; 3],
    pub n: [f64; 3],
    pub stance: bool,
    pub mu: Option<f64>,
    pub limits: Option<(f64, f64)>,
}

/// Outcome in the library and in `helicoid solve` (the same code path behind a file).
#[derive(Clone, Copy, Debug)]
pub enum Lib {
    /// A typed `InputError`; its message (and the CLI's one line, exit 2) contains this.
    Err(&'static str),
    /// Allocated with one of these statuses; forces finite, inside cones and limits.
    Ok(&'static [&'static str]),
}

/// Outcome in the node.
#[derive(Clone, Copy, Debug)]
pub enum Node {
    /// The sample is rejected with this fault: status `rejected_input`, the last good
    /// forces kept, the rejected counter incremented.
    Reject(SampleFaultCode),
    /// Allocated with one of these statuses.
    Ok(&'static [&'static str]),
    /// The payload cannot carry it (per-leg limits): the node's configuration is the
    /// place, and a config with `legs.defaults` normal_min / normal_max set to these
    /// YAML values fails to load with a message containing the needle.
    Config {
        normal_min: &'static str,
        normal_max: &'static str,
        needle: &'static str,
    },
}

#[derive(Clone, Debug)]
pub struct Case {
    pub name: &'static str,
    pub feet: Vec<Foot>,
    pub force: [f64; 3],
    pub torque: [f64; 3],
    pub lib: Lib,
    pub node: Node,
}

pub const MEETS: &[&str] = &["fast_path", "solved"];
pub const FAST: &[&str] = &["fast_path"];
pub const DEGRADED: &[&str] = &["degraded"];

fn base() -> Vec<Foot> {
    FEET.iter()
        .map(|&p| Foot {
            p,
            n: [0.0, 0.0, 1.0],
            stance: true,
            mu: None,
            limits: None,
        })
        .collect()
}

fn case(
    name: &'static str,
    edit: impl FnOnce(&mut Vec<Foot>, &mut [f64; 3], &mut [f64; 3]),
    lib: Lib,
    node: Node,
) -> Case {
    let (mut feet, mut force, mut torque) = (base(), [0.0, 0.0, WEIGHT], [0.0; 3]);
    edit(&mut feet, &mut force, &mut torque);
    Case {
        name,
        feet,
        force,
        torque,
        lib,
        node,
    }
}

use SampleFaultCode::{Payload, Value};

/// Every row of the matrix.
pub fn cases() -> Vec<Case> {
    let nan = f64::NAN;
    let inf = f64::INFINITY;
    vec![
        case("valid standing hexapod", |_, _, _| {}, Lib::Ok(FAST), Node::Ok(FAST)),
        // Non-finite values anywhere.
        case(
            "NaN position",
            |f, _, _| f[2].p[1] = nan,
            Lib::Err("contact 2: position is not finite"),
            Node::Reject(Payload),
        ),
        case(
            "+inf position",
            |f, _, _| f[0].p[0] = inf,
            Lib::Err("contact 0: position is not finite"),
            Node::Reject(Payload),
        ),
        case(
            "NaN normal",
            |f, _, _| f[1].n[2] = nan,
            Lib::Err("contact 1: normal is not finite"),
            Node::Reject(Payload),
        ),
        case(
            "NaN wrench force",
            |_, q, _| q[2] = nan,
            Lib::Err("wrench: force is not finite"),
            Node::Reject(Payload),
        ),
        case(
            "-inf wrench torque",
            |_, _, t| t[0] = -inf,
            Lib::Err("wrench: torque is not finite"),
            Node::Reject(Payload),
        ),
        case(
            "NaN μ",
            |f, _, _| f[3].mu = Some(nan),
            Lib::Err("contact 3: mu is not finite"),
            Node::Reject(Payload),
        ),
        case(
            "NaN normal_min",
            |f, _, _| f[4].limits = Some((nan, 150.0)),
            Lib::Err("contact 4: normal_min is not finite"),
            Node::Config {
                normal_min: ".nan",
                normal_max: "150.0",
                needle: "normal_min is not finite",
            },
        ),
        case(
            "+inf normal_max",
            |f, _, _| f[5].limits = Some((2.0, inf)),
            Lib::Err("contact 5: normal_max is not finite"),
            Node::Config {
                normal_min: "2.0",
                normal_max: ".inf",
                needle: "normal_max is not finite",
            },
        ),
        // Values of absurd size.
        case(
            "position 1e30 m",
            |f, _, _| f[0].p[0] = 1e30,
            Lib::Err("contact 0: position = 1e30 is outside"),
            Node::Reject(Value),
        ),
        case(
            "wrench force 1e30 N",
            |_, q, _| q[0] = 1e30,
            Lib::Err("wrench: force = 1e30 is outside"),
            Node::Reject(Value),
        ),
        case(
            "wrench torque 1e30 N·m",
            |_, _, t| t[2] = 1e30,
            Lib::Err("wrench: torque = 1e30 is outside"),
            Node::Reject(Value),
        ),
        case(
            "normal_max 1e30 N",
            |f, _, _| f[1].limits = Some((2.0, 1e30)),
            Lib::Err("contact 1: normal_max = 1e30 is outside"),
            Node::Config {
                normal_min: "2.0",
                normal_max: "1.0e30",
                needle: "normal_max = 1e30 is outside",
            },
        ),
        // Normals.
        case(
            "zero normal in stance",
            |f, _, _| f[2].n = [0.0; 3],
            Lib::Err("contact 2: normal is zero"),
            Node::Reject(Payload),
        ),
        case(
            "non-unit normal (length 5)",
            |f, _, _| f[0].n = [0.0, 0.0, 5.0],
            Lib::Ok(FAST),
            Node::Ok(FAST),
        ),
        case(
            "non-unit tilted normals (length 1e-3)",
            |f, _, _| {
                for foot in f.iter_mut() {
                    foot.n = [1e-4, 0.0, 1e-3];
                }
            },
            Lib::Ok(MEETS),
            Node::Ok(MEETS),
        ),
        // Geometry.
        case(
            "duplicate contact (two feet at one point)",
            |f, _, _| f[1].p = f[0].p,
            Lib::Ok(MEETS),
            Node::Ok(MEETS),
        ),
        case(
            "all contacts coincident",
            |f, _, _| {
                for foot in f.iter_mut() {
                    foot.p = FEET[0];
                }
            },
            Lib::Ok(DEGRADED),
            Node::Ok(DEGRADED),
        ),
        case(
            "collinear contacts",
            |f, _, _| {
                for (i, foot) in f.iter_mut().enumerate() {
                    foot.p = [0.1 * i as f64 - 0.25, 0.0, -0.12];
                }
            },
            Lib::Ok(DEGRADED),
            Node::Ok(DEGRADED),
        ),
        case(
            "0 stance contacts",
            |f, _, _| f.iter_mut().for_each(|foot| foot.stance = false),
            Lib::Ok(DEGRADED),
            Node::Ok(DEGRADED),
        ),
        case(
            "no contacts at all",
            |f, _, _| f.clear(),
            Lib::Ok(DEGRADED),
            Node::Reject(SampleFaultCode::ContactCount),
        ),
        case(
            "1 stance contact",
            |f, _, _| f.iter_mut().skip(1).for_each(|foot| foot.stance = false),
            Lib::Ok(DEGRADED),
            Node::Ok(DEGRADED),
        ),
        case(
            "2 stance contacts",
            |f, _, _| f.iter_mut().skip(2).for_each(|foot| foot.stance = false),
            Lib::Ok(DEGRADED),
            Node::Ok(DEGRADED),
        ),
        // Friction and limits.
        case(
            "μ = 0",
            |f, _, _| f[0].mu = Some(0.0),
            Lib::Err("contact 0: mu = 0.0 must be greater than 0"),
            Node::Reject(Value),
        ),
        case(
            "μ < 0",
            |f, _, _| f[0].mu = Some(-0.5),
            Lib::Err("contact 0: mu = -0.5 must be greater than 0"),
            Node::Reject(Payload),
        ),
        case(
            "μ = 1e6",
            |f, _, _| f[0].mu = Some(1e6),
            Lib::Err("contact 0: mu = 1000000.0 is outside [0.001, 10.0]"),
            Node::Reject(Value),
        ),
        case(
            "μ = 1e-300",
            |f, _, _| f[0].mu = Some(1e-300),
            Lib::Err("contact 0: mu = 1e-300 is outside [0.001, 10.0]"),
            Node::Reject(Value),
        ),
        case(
            "μ = 10 (the limit)",
            |f, _, _| f[0].mu = Some(10.0),
            Lib::Ok(FAST),
            Node::Ok(FAST),
        ),
        case(
            "normal_min > normal_max",
            |f, _, _| f[1].limits = Some((50.0, 10.0)),
            Lib::Err("contact 1: normal_min = 50 N is greater than normal_max = 10 N"),
            Node::Config {
                normal_min: "50.0",
                normal_max: "10.0",
                needle: "greater than normal_max",
            },
        ),
        case(
            "9 contacts (capacity 8)",
            |f, _, _| {
                f.extend(base().into_iter().take(3));
                for (i, foot) in f.iter_mut().enumerate() {
                    foot.p[2] = -0.12 - 0.01 * i as f64;
                }
            },
            Lib::Err("capacity of 8"),
            Node::Reject(Payload),
        ),
        case(
            "5 contacts for a 6-legged robot",
            |f, _, _| {
                f.pop();
            },
            Lib::Ok(MEETS),
            Node::Reject(SampleFaultCode::ContactCount),
        ),
        // Demands the cones cannot meet.
        case(
            "2000 N sideways push (μ s = 0.54)",
            |_, q, _| q[1] = 2000.0,
            Lib::Ok(DEGRADED),
            Node::Ok(DEGRADED),
        ),
        case(
            "pulling on the ground (Q_z = −W)",
            |_, q, _| q[2] = -WEIGHT,
            Lib::Ok(DEGRADED),
            Node::Ok(DEGRADED),
        ),
        case(
            "500 N·m yaw torque",
            |_, _, t| t[2] = 500.0,
            Lib::Ok(DEGRADED),
            Node::Ok(DEGRADED),
        ),
        case(
            "weight above 6 × normal_max",
            |_, q, _| q[2] = 1000.0,
            Lib::Ok(DEGRADED),
            Node::Ok(DEGRADED),
        ),
    ]
}

/// How a node-only row damages an otherwise valid sample.
#[derive(Clone, Copy, Debug)]
pub enum Damage {
    /// `version` set to this.
    Version(u32),
    /// `in_contact` of contact 0 set to this byte.
    InContactFlag(u8),
    /// `has_mu` of contact 0 set to this byte.
    HasMuFlag(u8),
    /// The sequence number goes back by this much.
    SequenceBack(u64),
    /// The stamp is this far in the future, ms.
    FutureMs(u64),
    /// The stamp is this old, ms (older than the input timeout).
    OldMs(u64),
}

/// What a node-only row must do.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NodeOnly {
    /// Rejected with this fault (status `rejected_input`).
    Reject(SampleFaultCode),
    /// Ignored as stale: the previous answer kept with its status, the stale counter
    /// incremented.
    Stale,
}

/// Rows that only the node's payload can express.
pub fn node_only() -> Vec<(&'static str, Damage, NodeOnly)> {
    vec![
        (
            "unknown payload version (99)",
            Damage::Version(99),
            NodeOnly::Reject(Payload),
        ),
        ("in_contact flag 2", Damage::InContactFlag(2), NodeOnly::Reject(Payload)),
        ("has_mu flag 7", Damage::HasMuFlag(7), NodeOnly::Reject(Payload)),
        (
            "sequence number going backwards",
            Damage::SequenceBack(5),
            NodeOnly::Stale,
        ),
        ("sequence number repeated", Damage::SequenceBack(0), NodeOnly::Stale),
        (
            "stamp 1 s in the future",
            Damage::FutureMs(1000),
            NodeOnly::Reject(SampleFaultCode::FutureStamp),
        ),
        ("stamp 200 ms old", Damage::OldMs(200), NodeOnly::Stale),
    ]
}

/// The case as a node input sample (its per-leg limits, if any, are not carried).
pub fn payload(c: &Case, sequence: u64, stamp_ns: u64) -> ContactState {
    let mut s = ContactState {
        contact_count: c.feet.len() as u32,
        sequence,
        stamp_ns,
        wrench_force: c.force,
        wrench_torque: c.torque,
        ..ContactState::default()
    };
    for (slot, f) in s.contacts.iter_mut().zip(&c.feet) {
        *slot = ContactSample::stance(f.p, f.n);
        slot.in_contact = f.stance as u8;
        if let Some(mu) = f.mu {
            slot.has_mu = 1;
            slot.mu = mu;
        }
    }
    s
}

/// A node-only row applied to a valid sample with `sequence` (the next one) after
/// `last` was sent, stamped relative to `now_ns`.
pub fn damaged(d: Damage, sequence: u64, last: u64, now_ns: u64) -> ContactState {
    let mut s = payload(&cases()[0], sequence, now_ns);
    match d {
        Damage::Version(v) => s.version = v,
        Damage::InContactFlag(b) => s.contacts[0].in_contact = b,
        Damage::HasMuFlag(b) => s.contacts[0].has_mu = b,
        Damage::SequenceBack(k) => s.sequence = last - k,
        Damage::FutureMs(ms) => s.stamp_ns = now_ns + ms * 1_000_000,
        Damage::OldMs(ms) => s.stamp_ns = now_ns.saturating_sub(ms * 1_000_000),
    }
    // A heavier demand: using the sample by mistake would show in the forces.
    s.wrench_force[2] = 1.5 * WEIGHT;
    s
}

/// How a version-2 row damages an otherwise valid version-2 sample (contact 2 carries a
/// range and a leg).
#[derive(Clone, Copy, Debug)]
pub enum DamageV2 {
    /// A NaN entry of contact 2's Jacobian.
    NanJacobian,
    /// A Jacobian entry beyond 100 m.
    HugeJacobian,
    /// `normal_min > normal_max` on contact 2.
    InvertedRange,
    /// A negative `normal_min`.
    NegativeRange,
    /// One joint's `torque_max` 0.
    TorqueMaxZero,
    /// `has_leg` of contact 2 set to this byte.
    LegFlag(u8),
    /// `has_normal_range` of contact 2 set to this byte.
    RangeFlag(u8),
}

/// The version-2 rows: each is rejected as a payload fault whose message names contact 2
/// and the field.
pub fn v2_rows() -> Vec<(&'static str, DamageV2, &'static str)> {
    vec![
        (
            "v2 NaN Jacobian",
            DamageV2::NanJacobian,
            "non-finite value in contacts[2].jacobian",
        ),
        (
            "v2 Jacobian entry 1000 m",
            DamageV2::HugeJacobian,
            "contacts[2].jacobian has an entry beyond ±100 m",
        ),
        (
            "v2 inverted normal range",
            DamageV2::InvertedRange,
            "contacts[2].normal_min exceeds normal_max",
        ),
        (
            "v2 negative normal_min",
            DamageV2::NegativeRange,
            "contacts[2].normal_min outside [0, 1e8] N",
        ),
        (
            "v2 torque_max 0",
            DamageV2::TorqueMaxZero,
            "contacts[2].torque_max outside (0, 1e6] N·m",
        ),
        (
            "v2 has_leg flag 2",
            DamageV2::LegFlag(2),
            "contacts[2].has_leg = 2, expected 0 or 1",
        ),
        (
            "v2 has_normal_range flag 9",
            DamageV2::RangeFlag(9),
            "contacts[2].has_normal_range = 9, expected 0 or 1",
        ),
    ]
}

/// A valid version-2 sample: `cases()[0]` with, on contact 2, a normal range of [2, 100] N
/// and a leg (a diagonal 0.1 m Jacobian, 50 N·m per joint: never binding at this load).
pub fn payload_v2(sequence: u64, stamp_ns: u64) -> ContactStateV2 {
    let mut s = ContactStateV2::from_v1(&payload(&cases()[0], sequence, stamp_ns));
    s.contacts[2].set_normal_range(Some((2.0, 100.0)));
    s.contacts[2].set_leg(Some(&helicoid::Leg::new(
        nalgebra::Matrix3::identity() * 0.1,
        nalgebra::Vector3::repeat(50.0),
    )));
    s
}

/// A version-2 row applied to [`payload_v2`].
pub fn damaged_v2(d: DamageV2, sequence: u64, now_ns: u64) -> ContactStateV2 {
    let mut s = payload_v2(sequence, now_ns);
    let c = &mut s.contacts[2];
    match d {
        DamageV2::NanJacobian => c.jacobian[4] = f64::NAN,
        DamageV2::HugeJacobian => c.jacobian[8] = -1000.0,
        DamageV2::InvertedRange => c.set_normal_range(Some((80.0, 20.0))),
        DamageV2::NegativeRange => c.normal_min = -1.0,
        DamageV2::TorqueMaxZero => c.torque_max[1] = 0.0,
        DamageV2::LegFlag(b) => c.has_leg = b,
        DamageV2::RangeFlag(b) => c.has_normal_range = b,
    }
    // A heavier demand: using the sample by mistake would show in the forces.
    s.wrench_force[2] = 1.5 * WEIGHT;
    s
}

/// The status name of a node output code.
pub fn status_name(code: u32) -> &'static str {
    helicoid_node::result::Status::ALL
        .iter()
        .find(|s| **s as u32 == code)
        .map_or("unknown", |s| s.as_str())
}
