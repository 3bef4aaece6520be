//! `helicoid_msgs`: [`FootForces`] and [`ContactForce`], mirroring
//! `ros/helicoid_msgs/msg/FootForces.msg` and `msg/ContactForce.msg` field for field.
//!
//! All positions, vectors and wrenches are in the body-fixed frame named by
//! `FootForces::header.frame_id`, moments about its origin. Forces are ground reactions:
//! the force the ground exerts on the robot at a contact.

use helicoid::Status;
use serde::{Deserialize, Serialize};

use crate::{
    builtin_interfaces::Time,
    geometry_msgs::{Point, Vector3, Wrench},
    ros_message,
    std_msgs::Header,
};

/// The version of the interface package `ros/helicoid_msgs` these structs follow (its
/// `package.xml` `<version>`; a test checks they agree). 0.2.0 added the joint torques to
/// `ContactForce` and `fallback` to `FootForces`.
pub const PACKAGE_VERSION: &str = "0.2.0";

/// RIHS01 hash of `helicoid_msgs/msg/FootForces` at [`PACKAGE_VERSION`] (a test pins it).
pub const FOOT_FORCES_HASH: &str = "RIHS01_c816b4869a8f2516e3e357f3115168656cc37c878f638ce080cab4bb373e1149";
/// RIHS01 hash of `helicoid_msgs/msg/ContactForce` at [`PACKAGE_VERSION`].
pub const CONTACT_FORCE_HASH: &str = "RIHS01_43d2d1367cd9e3fbf1abd5886f78a2db8f2a19cc5ac11208bb04e1a88796e114";
/// RIHS01 hash of `helicoid_msgs/msg/FootForces` at version 0.1.0 (before the torques).
pub const FOOT_FORCES_HASH_0_1_0: &str = "RIHS01_89e158250c00a813c253da7aeb7b6bdad7a14f2db5e205c0e40fbb259fafec60";
/// RIHS01 hash of `helicoid_msgs/msg/ContactForce` at version 0.1.0.
pub const CONTACT_FORCE_HASH_0_1_0: &str = "RIHS01_17c83b6e7e5da3e8ba2a909803542ecfb332d8e75b9b1f49f31246890a3c36d7";

/// `helicoid_msgs/msg/ContactForce`: the force setpoint of one foot.
///
/// `force = equilibrating + interaction`: the minimum-norm (screw) field producing the
/// commanded wrench, plus internal forces in the null space of the grasp matrix.
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq)]
pub struct ContactForce {
    /// Contact (foot) name as configured, e.g. `"left_front"`.
    pub name: String,
    /// Contact point, in metres (m), body frame.
    pub position: Point,
    /// Commanded ground reaction force on the robot, in newtons (N), body frame.
    pub force: Vector3,
    /// Equilibrating part of `force` (minimum-norm field producing the wrench), in N, body frame.
    pub equilibrating: Vector3,
    /// Interaction (internal, null-space) part, `force - equilibrating`, in N, body frame.
    pub interaction: Vector3,
    /// True when the foot is in stance; false for a swing foot (zero force).
    pub in_contact: bool,
    /// Component of `force` along the contact normal (ground into robot), in newtons (N).
    pub normal_force: f64,
    /// Friction cone utilisation `||F_t|| / (mu s F_n)`, dimensionless, with `mu` the
    /// contact's friction coefficient and `s` the friction safety factor in (0, 1]: 0 on the
    /// cone axis, 1 on the boundary of the usable cone, above 1 outside it, 0 for a swing foot.
    pub friction_utilization: f64,
    /// True when the contact has a leg model this tick (Jacobian and joint-torque limits);
    /// false: the three torque fields are zero / false.
    pub has_leg: bool,
    /// Joint torques holding `force`, `tau = -J^T force`, in newton metres (N m), one per
    /// joint in the order of the Jacobian's columns; zero without a leg or in swing.
    pub joint_torques: [f64; 3],
    /// Torque utilisation `max_k |tau_k| / tau_max_k`, dimensionless: 1 when a joint is at
    /// its limit, above 1 beyond it; 0 without a leg or in swing.
    pub torque_utilization: f64,
    /// A torque limit of the leg is active: `torque_utilization >= 1 - 1e-6`
    /// (`helicoid_qp::TORQUE_ACTIVE_TOL`); false without a leg or in swing.
    pub torque_limited: bool,
}
ros_message!(ContactForce, "helicoid_msgs", "ContactForce");

/// `helicoid_msgs/msg/FootForces`: the per-foot force setpoints of one control tick,
/// published on `/foot_forces`.
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq)]
pub struct FootForces {
    /// `stamp`: time the forces were computed (ROS time); `frame_id`: the body frame of
    /// every vector in the message.
    pub header: Header,
    /// Sequence number of the input (commanded wrench and contact state) answered.
    pub input_sequence: u64,
    /// Stamp of that input, copied from it: the input publisher's `CLOCK_MONOTONIC` as
    /// seconds and nanoseconds (not ROS time).
    pub input_stamp: Time,
    /// Outcome of the allocation: one of the `STATUS_*` associated consts.
    pub status: u8,
    /// Which fallback produced the forces: one of the `FALLBACK_*` associated consts
    /// ([`FootForces::FALLBACK_NONE`] unless a fallback answered the solve that produced
    /// them: statuses timeout and solver_failed, or a repeated or held answer of those).
    pub fallback: u8,
    /// One entry per configured contact (stance and swing), in configuration order.
    pub contacts: Vec<ContactForce>,
    /// The part of the demanded wrench the forces do not produce, `w - G F`: force in N,
    /// torque in N m about the body-frame origin, body frame. Zero when the wrench is met.
    pub residual: Wrench,
    /// Solver iterations used (0 on the fast path).
    pub iterations: u32,
    /// Wall-clock time spent allocating forces for this tick, in microseconds (us).
    pub solve_time_us: f64,
    /// Unit direction `u = omega / |omega|` of the screw axis of the equilibrating field,
    /// dimensionless, body frame. For a pure translation: the direction of Q, the uniform
    /// field (unit vector, or zero when Q = 0).
    pub screw_axis_direction: Vector3,
    /// Point of the screw axis nearest the contacts' centroid, in metres (m), body frame;
    /// 0 for a pure translation.
    pub screw_axis_point: Point,
    /// Screw pitch `u . Q / (n |omega|)`, in metres (m); 0 for a pure translation.
    pub screw_pitch: f64,
    /// Rotational magnitude `|omega|` of the field, in newtons per metre (N/m); 0 for a pure
    /// translation.
    pub screw_magnitude: f64,
    /// True when the equilibrating field is a pure translation (including the zero field)
    /// and the axis is undefined; point, pitch and magnitude are then 0.
    pub screw_translation: bool,
}
ros_message!(FootForces, "helicoid_msgs", "FootForces");

impl FootForces {
    /// Closed-form equilibrating forces were inside every friction cone: no optimisation run.
    pub const STATUS_FAST_PATH: u8 = Status::FastPath.code();
    /// The cone-constrained optimisation was solved to tolerance.
    pub const STATUS_SOLVED: u8 = Status::Solved.code();
    /// The demand was infeasible (certified) or the stance set degenerate: every cone and
    /// limit holds, the wrench is met as well as the priorities allow; see `residual`.
    pub const STATUS_DEGRADED: u8 = Status::Degraded.code();
    /// The solver hit its per-tick deadline; the forces are the fallback answer.
    pub const STATUS_TIMEOUT: u8 = Status::Timeout.code();
    /// No fresh input within the input timeout: forces held, then ramped to zero.
    pub const STATUS_INPUT_TIMEOUT: u8 = Status::InputTimeout.code();
    /// No input has been received yet: every force is zero.
    pub const STATUS_NO_INPUT: u8 = Status::NoInput.code();
    /// The newest input failed validation and was ignored; the last good answer is repeated.
    pub const STATUS_REJECTED_INPUT: u8 = Status::RejectedInput.code();
    /// The solver stopped without an answer (iteration cap or numerical trouble); fallback
    /// forces.
    pub const STATUS_SOLVER_FAILED: u8 = Status::SolverFailed.code();

    /// Every status constant with its `.msg` name, in value order: `STATUS_` and the
    /// upper-case [`Status::as_str`] (checked by a test against `FootForces.msg`).
    pub const STATUSES: [(&'static str, u8); Status::COUNT] = [
        ("STATUS_FAST_PATH", Self::STATUS_FAST_PATH),
        ("STATUS_SOLVED", Self::STATUS_SOLVED),
        ("STATUS_DEGRADED", Self::STATUS_DEGRADED),
        ("STATUS_TIMEOUT", Self::STATUS_TIMEOUT),
        ("STATUS_INPUT_TIMEOUT", Self::STATUS_INPUT_TIMEOUT),
        ("STATUS_NO_INPUT", Self::STATUS_NO_INPUT),
        ("STATUS_REJECTED_INPUT", Self::STATUS_REJECTED_INPUT),
        ("STATUS_SOLVER_FAILED", Self::STATUS_SOLVER_FAILED),
    ];

    /// No fallback: the forces are a solver's, the closed form's or the node's own.
    pub const FALLBACK_NONE: u8 = 0;
    /// The solver's last iterate (`helicoid_qp::Fallback::Iterate`).
    pub const FALLBACK_LAST_ITERATE: u8 = 1;
    /// Warm: the previous interaction forces carried over, clipped
    /// (`helicoid_qp::Fallback::Warm`).
    pub const FALLBACK_WARM: u8 = 2;
    /// Cold: the equilibrating forces clipped (`helicoid_qp::Fallback::Cold`).
    pub const FALLBACK_COLD: u8 = 3;

    /// Every fallback constant with its `.msg` name, in value order (checked by a test
    /// against `FootForces.msg`; the node checks that value `1 + Fallback::index` names
    /// each `helicoid_qp::Fallback`).
    pub const FALLBACKS: [(&'static str, u8); 4] = [
        ("FALLBACK_NONE", Self::FALLBACK_NONE),
        ("FALLBACK_LAST_ITERATE", Self::FALLBACK_LAST_ITERATE),
        ("FALLBACK_WARM", Self::FALLBACK_WARM),
        ("FALLBACK_COLD", Self::FALLBACK_COLD),
    ];

    /// The `.msg` name of a fallback value (e.g. `"FALLBACK_WARM"`), if it is one.
    pub fn fallback_name(fallback: u8) -> Option<&'static str> {
        Self::FALLBACKS.iter().find(|(_, v)| *v == fallback).map(|(n, _)| *n)
    }

    /// The `.msg` name of a status value (e.g. `"STATUS_SOLVED"`), if it is one.
    pub fn status_name(status: u8) -> Option<&'static str> {
        Self::STATUSES.iter().find(|(_, v)| *v == status).map(|(n, _)| *n)
    }

    /// The decoded `status`, `None` for an unknown value.
    pub const fn status(&self) -> Option<Status> {
        Status::from_code(self.status as u32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{cdr, RosMessage};

    fn sample() -> FootForces {
        FootForces {
            header: Header::new(Time::new(10, 20), "body"),
            input_sequence: u64::MAX - 1,
            input_stamp: Time::new(9, 999_000_000),
            status: FootForces::STATUS_DEGRADED,
            fallback: FootForces::FALLBACK_WARM,
            contacts: vec![
                ContactForce {
                    name: "lf".into(),
                    position: Point::new(0.3, 0.2, -0.4),
                    force: Vector3::new(1.0, 2.0, 30.0),
                    equilibrating: Vector3::new(0.5, 1.0, 29.0),
                    interaction: Vector3::new(0.5, 1.0, 1.0),
                    in_contact: true,
                    normal_force: 30.0,
                    friction_utilization: 0.149,
                    has_leg: true,
                    joint_torques: [-1.5, 0.25, 4.999_999],
                    torque_utilization: 0.999_999_8,
                    torque_limited: true,
                },
                ContactForce {
                    name: "rh_swing".into(),
                    ..Default::default()
                },
            ],
            residual: Wrench {
                force: Vector3::new(0.0, 0.0, 1e-9),
                torque: Vector3::new(-1e-12, 0.0, 0.0),
            },
            iterations: 12,
            solve_time_us: 31.5,
            screw_axis_direction: Vector3::new(0.0, 0.0, 1.0),
            screw_axis_point: Point::new(0.01, -0.02, 0.0),
            screw_pitch: 0.003,
            screw_magnitude: 4.5,
            screw_translation: false,
        }
    }

    #[test]
    fn round_trip() {
        let msg = sample();
        let bytes = cdr::to_payload(&msg).unwrap();
        assert_eq!(cdr::from_payload::<FootForces>(&bytes).unwrap(), msg);
    }

    /// The fixed-size head of the message, laid out by hand from the `.msg` field order.
    #[test]
    fn wire_layout_of_the_head() {
        let msg = FootForces {
            contacts: vec![],
            ..sample()
        };
        let b = cdr::to_body(&msg).unwrap();
        let mut want: Vec<u8> = Vec::new();
        want.extend_from_slice(&10i32.to_le_bytes()); // header.stamp.sec @0
        want.extend_from_slice(&20u32.to_le_bytes()); // header.stamp.nanosec @4
        want.extend_from_slice(&5u32.to_le_bytes()); // frame_id length (with NUL) @8
        want.extend_from_slice(b"body\0"); // @12..17
        want.extend_from_slice(&[0; 7]); // pad to 8 for the u64 @24
        want.extend_from_slice(&(u64::MAX - 1).to_le_bytes());
        want.extend_from_slice(&9i32.to_le_bytes()); // input_stamp @32
        want.extend_from_slice(&999_000_000u32.to_le_bytes());
        want.push(FootForces::STATUS_DEGRADED); // status @40
        want.push(FootForces::FALLBACK_WARM); // fallback @41
        want.extend_from_slice(&[0; 2]); // pad to 4 for the sequence length @44
        want.extend_from_slice(&0u32.to_le_bytes());
        for v in [0.0f64, 0.0, 1e-9, -1e-12, 0.0, 0.0] {
            want.extend_from_slice(&v.to_le_bytes()); // residual @48
        }
        want.extend_from_slice(&12u32.to_le_bytes()); // iterations @96
        want.extend_from_slice(&[0; 4]); // pad to 8
        want.extend_from_slice(&31.5f64.to_le_bytes()); // solve_time_us @104
        assert_eq!(b[..want.len()], want[..]);
        // screw direction, point, pitch, magnitude (8 f64) and the translation flag.
        assert_eq!(b.len(), want.len() + 8 * 8 + 1);
        assert_eq!(*b.last().unwrap(), 0);
    }

    /// One contact's bytes, laid out by hand: the torque fields follow `friction_utilization`.
    #[test]
    fn wire_layout_of_a_contact() {
        let c = sample().contacts[0].clone();
        let b = cdr::to_body(&c).unwrap();
        let mut want: Vec<u8> = Vec::new();
        want.extend_from_slice(&3u32.to_le_bytes()); // name length with NUL @0
        want.extend_from_slice(b"lf\0"); // @4..7
        want.push(0); // pad to 8 @7
        for v in [0.3, 0.2, -0.4, 1.0, 2.0, 30.0, 0.5, 1.0, 29.0, 0.5, 1.0, 1.0f64] {
            want.extend_from_slice(&v.to_le_bytes()); // position, force, equilibrating, interaction @8
        }
        want.push(1); // in_contact @104
        want.extend_from_slice(&[0; 7]); // pad to 8
        want.extend_from_slice(&30.0f64.to_le_bytes()); // normal_force @112
        want.extend_from_slice(&0.149f64.to_le_bytes()); // friction_utilization @120
        want.push(1); // has_leg @128
        want.extend_from_slice(&[0; 7]); // pad to 8
        for v in [-1.5, 0.25, 4.999_999f64] {
            want.extend_from_slice(&v.to_le_bytes()); // joint_torques[3] @136, no length
        }
        want.extend_from_slice(&0.999_999_8f64.to_le_bytes()); // torque_utilization @160
        want.push(1); // torque_limited @168
        assert_eq!(b, want);
    }

    /// The interface version: a change of either message changes its RIHS01 hash, which a
    /// ROS user sees as a new interface; the package version in `package.xml` says which.
    /// When this fails after a `.msg` change, bump `<version>` in
    /// `ros/helicoid_msgs/package.xml` (and `CHANGELOG.rst`, docs/ros.md) and pin the new
    /// hashes here.
    #[test]
    fn the_package_version_pins_the_type_hashes() {
        let xml = include_str!("../../../ros/helicoid_msgs/package.xml");
        let version = xml
            .split_once("<version>")
            .and_then(|(_, r)| r.split_once("</version>"))
            .map(|(v, _)| v.trim())
            .expect("a <version> in package.xml");
        assert_eq!(version, crate::helicoid_msgs::PACKAGE_VERSION);
        let pinned = [
            ("0.1.0", FOOT_FORCES_HASH_0_1_0, CONTACT_FORCE_HASH_0_1_0),
            (PACKAGE_VERSION, FOOT_FORCES_HASH, CONTACT_FORCE_HASH),
        ];
        let now = (
            FootForces::type_hash().unwrap().to_string(),
            ContactForce::type_hash().unwrap().to_string(),
        );
        assert_eq!(
            (now.0.as_str(), now.1.as_str()),
            (FOOT_FORCES_HASH, CONTACT_FORCE_HASH),
            "the messages changed: bump the package version"
        );
        // A new version has new hashes.
        assert_ne!(pinned[0].0, pinned[1].0);
        assert_ne!(pinned[0].1, pinned[1].1);
        assert_ne!(pinned[0].2, pinned[1].2);
    }

    #[test]
    fn fallback_names() {
        for (i, (name, v)) in FootForces::FALLBACKS.iter().enumerate() {
            assert_eq!(*v as usize, i);
            assert_eq!(FootForces::fallback_name(*v), Some(*name));
        }
        assert_eq!(FootForces::fallback_name(4), None);
    }

    #[test]
    fn type_names() {
        assert_eq!(FootForces::ros_type(), "helicoid_msgs/msg/FootForces");
        assert_eq!(
            FootForces::type_name().dds_msg_type(),
            "helicoid_msgs::msg::dds_::FootForces_"
        );
        assert_eq!(
            ContactForce::type_name().dds_msg_type(),
            "helicoid_msgs::msg::dds_::ContactForce_"
        );
    }

    #[test]
    fn status_names() {
        assert_eq!(
            FootForces::status_name(FootForces::STATUS_TIMEOUT),
            Some("STATUS_TIMEOUT")
        );
        assert_eq!(FootForces::status_name(7), Some("STATUS_SOLVER_FAILED"));
        assert_eq!(FootForces::status_name(8), None);
        for (i, (_, v)) in FootForces::STATUSES.iter().enumerate() {
            assert_eq!(*v as usize, i);
        }
        for (s, (name, v)) in Status::ALL.into_iter().zip(FootForces::STATUSES) {
            assert_eq!(name, format!("STATUS_{}", s.as_str().to_uppercase()));
            assert_eq!(v, s.code());
            let msg = FootForces {
                status: v,
                ..Default::default()
            };
            assert_eq!(msg.status(), Some(s));
        }
        let msg = FootForces {
            status: 8,
            ..Default::default()
        };
        assert_eq!(msg.status(), None);
    }

    /// The `FALLBACK_*` constants of `FootForces.msg` are [`FootForces::FALLBACKS`].
    #[test]
    fn msg_file_constants_are_the_fallback_table() {
        let text = include_str!("../../../ros/helicoid_msgs/msg/FootForces.msg");
        let consts: Vec<(String, u8)> = text
            .lines()
            .filter_map(|l| l.trim().strip_prefix("uint8 FALLBACK_"))
            .map(|l| {
                let (name, value) = l.split_once('=').expect("a constant");
                (
                    format!("FALLBACK_{}", name.trim()),
                    value.trim().parse().expect("a uint8"),
                )
            })
            .collect();
        let want: Vec<(String, u8)> = FootForces::FALLBACKS.iter().map(|(n, v)| (n.to_string(), *v)).collect();
        assert_eq!(consts, want);
    }

    /// The constants of `ros/helicoid_msgs/msg/FootForces.msg` are the status table.
    #[test]
    fn msg_file_constants_are_the_status_table() {
        let text = include_str!("../../../ros/helicoid_msgs/msg/FootForces.msg");
        let consts: Vec<(String, u8)> = text
            .lines()
            .filter_map(|l| l.trim().strip_prefix("uint8 STATUS_"))
            .map(|l| {
                let (name, value) = l.split_once('=').expect("a constant");
                (
                    format!("STATUS_{}", name.trim()),
                    value.trim().parse().expect("a uint8"),
                )
            })
            .collect();
        let want: Vec<(String, u8)> = Status::ALL
            .iter()
            .map(|s| (format!("STATUS_{}", s.as_str().to_uppercase()), s.code()))
            .collect();
        assert_eq!(consts, want);
    }

    #[test]
    fn decoding_rejects_bad_payloads() {
        let bytes = cdr::to_payload(&sample()).unwrap();
        assert!(matches!(
            cdr::from_payload::<FootForces>(&bytes[..3]),
            Err(cdr::DecodeError::TooShort(3))
        ));
        let mut pl = bytes.clone();
        pl[1] = 0x03; // PL_CDR_LE
        assert!(matches!(
            cdr::from_payload::<FootForces>(&pl),
            Err(cdr::DecodeError::UnsupportedEncapsulation([0, 3]))
        ));
        assert!(matches!(
            cdr::from_payload::<FootForces>(&bytes[..bytes.len() - 1]),
            Err(cdr::DecodeError::Cdr(_))
        ));
        // Up to 3 bytes of trailing padding (as Fast DDS sends) are fine, more are not.
        let mut padded = bytes.clone();
        padded.extend_from_slice(&[0; 3]);
        assert_eq!(cdr::from_payload::<FootForces>(&padded).unwrap(), sample());
        padded.push(0);
        assert!(matches!(
            cdr::from_payload::<FootForces>(&padded),
            Err(cdr::DecodeError::TrailingBytes { .. })
        ));
    }

    #[test]
    fn big_endian_payloads_decode() {
        let h = Header::new(Time::new(1, 2), "x");
        let be = [0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 2, 0, 0, 0, 2, b'x', 0];
        assert_eq!(cdr::from_payload::<Header>(&be).unwrap(), h);
    }
}
