//! `helicoid_msgs/msg/FootForces`: [`FootForcesFill`] owns one message built once (names,
//! frame, a `ContactForce` per configured contact) and overwrites its numbers from each
//! [`TickResult`]: no heap allocation per tick.

use helicoid::Screw;
use helicoid_msgs::{
    builtin_interfaces::Time,
    geometry_msgs::{Point, Vector3 as RosVector3, Wrench as RosWrench},
    std_msgs::Header,
    ContactForce, FootForces,
};
use helicoid_qp::Fallback;

use super::convert::{p3, time_from_ns, v3};
use crate::result::{TickResult, MAX_CONTACTS};

/// The `FootForces.fallback` value of a fallback kind: [`FootForces::FALLBACK_NONE`] for
/// none, else `1 + Fallback::index` (`FALLBACK_LAST_ITERATE`, `FALLBACK_WARM`,
/// `FALLBACK_COLD`).
pub const fn fallback_code(fallback: Option<Fallback>) -> u8 {
    match fallback {
        None => FootForces::FALLBACK_NONE,
        Some(f) => 1 + f.index() as u8,
    }
}

/// The `FootForces` of one node, allocated once and refilled every tick.
#[derive(Debug, Clone)]
pub struct FootForcesFill {
    msg: FootForces,
    /// Whether a result's contact names differed from the configured ones (reported once).
    pub name_mismatch: bool,
}

impl FootForcesFill {
    /// A message with one contact per configured leg (names copied once) in `frame_id`.
    /// Names beyond [`MAX_CONTACTS`] are ignored (the caller rejects them).
    pub fn new(frame_id: &str, leg_names: &[String]) -> Self {
        let contacts = leg_names
            .iter()
            .take(MAX_CONTACTS)
            .map(|n| ContactForce {
                name: n.clone(),
                ..Default::default()
            })
            .collect();
        FootForcesFill {
            msg: FootForces {
                header: Header::new(Time::ZERO, frame_id),
                status: FootForces::STATUS_NO_INPUT,
                contacts,
                // No field yet: zero, which the message calls a translation.
                screw_translation: true,
                ..Default::default()
            },
            name_mismatch: false,
        }
    }

    /// The message as last filled.
    pub fn msg(&self) -> &FootForces {
        &self.msg
    }

    /// Overwrites every number of the message from `r`; allocates nothing.
    ///
    /// Contact `i` of the message is contact `i` of the result. Contacts the result does
    /// not have (`i >= r.contact_count`) are zero, out of contact and without a leg; swing
    /// contacts carry zero force and zero torques (whatever the result holds) but keep their
    /// position and `has_leg`. `fallback` is [`fallback_code`] of the result's.
    pub fn fill(&mut self, r: &TickResult) {
        let m = &mut self.msg;
        m.header.stamp = time_from_ns(r.wall_ns);
        m.input_sequence = r.input_sequence;
        m.input_stamp = Time::from_nanos(i64::try_from(r.input_stamp_ns).unwrap_or(i64::MAX));
        m.status = r.status.code();
        m.fallback = fallback_code(r.fallback);
        let n = r.contact_count.min(MAX_CONTACTS);
        for (i, c) in m.contacts.iter_mut().enumerate() {
            if i >= n {
                c.position = Point::default();
                c.in_contact = false;
                c.has_leg = false;
            } else {
                if !self.name_mismatch && r.names[i].as_str() != c.name {
                    self.name_mismatch = true;
                }
                c.position = p3(&r.positions[i]);
                c.in_contact = r.in_contact[i];
                c.has_leg = r.has_leg[i];
            }
            if c.in_contact {
                c.force = v3(&r.forces[i]);
                c.equilibrating = v3(&r.equilibrating[i]);
                c.interaction = v3(&r.interaction[i]);
                c.normal_force = r.normal_force[i];
                c.friction_utilization = r.utilization[i];
            } else {
                c.force = RosVector3::ZERO;
                c.equilibrating = RosVector3::ZERO;
                c.interaction = RosVector3::ZERO;
                c.normal_force = 0.0;
                c.friction_utilization = 0.0;
            }
            // τ = −Jᵀ F: only a stance contact with a leg has torques.
            if c.in_contact && c.has_leg {
                let t = &r.joint_torques[i];
                c.joint_torques = [t.x, t.y, t.z];
                c.torque_utilization = r.torque_utilization[i];
                c.torque_limited = r.torque_limited[i];
            } else {
                c.joint_torques = [0.0; 3];
                c.torque_utilization = 0.0;
                c.torque_limited = false;
            }
        }
        m.residual = RosWrench {
            force: v3(&r.residual.force),
            torque: v3(&r.residual.torque),
        };
        m.iterations = r.iterations;
        m.solve_time_us = r.solve_time_us;
        match r.screw {
            Screw::Zero => {
                m.screw_axis_direction = RosVector3::ZERO;
                m.screw_axis_point = Point::default();
                m.screw_pitch = 0.0;
                m.screw_magnitude = 0.0;
                m.screw_translation = true;
            }
            Screw::Translation { direction } => {
                m.screw_axis_direction = v3(&direction);
                m.screw_axis_point = Point::default();
                m.screw_pitch = 0.0;
                m.screw_magnitude = 0.0;
                m.screw_translation = true;
            }
            Screw::Helix { u, l, h, rho } => {
                m.screw_axis_direction = v3(&u);
                m.screw_axis_point = p3(&rho);
                m.screw_pitch = h;
                m.screw_magnitude = l;
                m.screw_translation = false;
            }
        }
    }
}
