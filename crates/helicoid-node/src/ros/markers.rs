//! `visualization_msgs/msg/MarkerArray`: force arrows, friction cones, the joint-torque
//! utilisation of each foot with a leg, and the screw axis, built anew each time (about
//! 10 Hz).

use helicoid::Screw;
use helicoid_msgs::{
    builtin_interfaces::{Duration as RosDuration, Time},
    geometry_msgs::Vector3 as RosVector3,
    std_msgs::{ColorRGBA, Header},
    visualization_msgs::{Marker, MarkerArray},
};
use nalgebra::Vector3;

use super::convert::p3;
use crate::result::{TickResult, MAX_CONTACTS};

/// Marker namespaces.
pub const NS_FORCES: &str = "helicoid/forces";
/// Friction cones.
pub const NS_CONES: &str = "helicoid/friction_cones";
/// The screw axis.
pub const NS_AXIS: &str = "helicoid/screw_axis";
/// Joint-torque utilisation: a text per stance foot with a leg.
pub const NS_TORQUE: &str = "helicoid/joint_torque";

/// Height of the joint-torque text, m.
pub const TORQUE_TEXT_HEIGHT_M: f64 = 0.03;
/// Distance of the joint-torque text from the foot, against the contact normal (below the
/// foot, clear of the force arrow and the cone), m.
pub const TORQUE_TEXT_OFFSET_M: f64 = 0.04;

/// The joint-torque text of a foot: `τ 63%` (the utilisation max_k |τ_k|/τ_max,k in per
/// cent), `τ LIMIT 100%` when a torque limit is active.
pub fn torque_text(utilization: f64, limited: bool) -> String {
    let pct = if utilization.is_finite() {
        (utilization * 100.0).round()
    } else {
        0.0
    };
    if limited {
        format!("τ LIMIT {pct:.0}%")
    } else {
        format!("τ {pct:.0}%")
    }
}

/// Sides of a drawn friction cone.
pub const CONE_SEGMENTS: usize = 16;

/// Settings of the markers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MarkerSettings {
    /// Arrow length per newton, m/N.
    pub force_scale_m_per_n: f64,
    /// Smallest cone height, m.
    pub cone_height_m: f64,
    /// Screw axis segment length, m.
    pub axis_length_m: f64,
    /// Lifetime of every marker (RViz drops it when no update comes), s.
    pub lifetime_s: f64,
}

/// Builds `MarkerArray`s, remembering which markers are shown to DELETE them once when
/// their contact goes to swing or the screw axis disappears.
#[derive(Debug, Clone)]
pub struct MarkerBuilder {
    frame_id: String,
    settings: MarkerSettings,
    shown_force: [bool; MAX_CONTACTS],
    shown_cone: [bool; MAX_CONTACTS],
    shown_torque: [bool; MAX_CONTACTS],
    shown_axis: bool,
}

fn utilization_color(u: f64) -> ColorRGBA {
    // Green inside the cone, through yellow at 0.8, red at the boundary and beyond.
    let u = if u.is_finite() { u.clamp(0.0, 1.0) } else { 1.0 };
    if u <= 0.8 {
        ColorRGBA::new((u / 0.8) as f32, 0.85, 0.1, 1.0)
    } else {
        ColorRGBA::new(1.0, (0.85 * (1.0 - u) / 0.2) as f32, 0.1, 1.0)
    }
}

/// Two unit vectors completing `n` (unit) to a right-handed orthonormal basis.
fn perpendicular_basis(n: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let e = if n.x.abs() <= n.y.abs() && n.x.abs() <= n.z.abs() {
        Vector3::x()
    } else if n.y.abs() <= n.z.abs() {
        Vector3::y()
    } else {
        Vector3::z()
    };
    let a = n.cross(&e).normalize();
    let b = n.cross(&a);
    (a, b)
}

impl MarkerBuilder {
    /// Markers in `frame_id`.
    pub fn new(frame_id: &str, settings: MarkerSettings) -> Self {
        MarkerBuilder {
            frame_id: frame_id.into(),
            settings,
            shown_force: [false; MAX_CONTACTS],
            shown_cone: [false; MAX_CONTACTS],
            shown_torque: [false; MAX_CONTACTS],
            shown_axis: false,
        }
    }

    fn base(&self, stamp: Time, ns: &str, id: i32, kind: i32) -> Marker {
        Marker {
            header: Header::new(stamp, self.frame_id.clone()),
            ns: ns.into(),
            id,
            r#type: kind,
            action: Marker::ADD,
            lifetime: RosDuration::from_nanos((self.settings.lifetime_s * 1e9) as i64),
            ..Default::default()
        }
    }

    fn delete(&self, stamp: Time, ns: &str, id: i32) -> Marker {
        Marker {
            action: Marker::DELETE,
            lifetime: RosDuration::ZERO,
            ..self.base(stamp, ns, id, Marker::ARROW)
        }
    }

    /// The markers of `r` stamped `stamp`: per stance contact a force ARROW (coloured by
    /// friction utilisation) and a friction cone TRIANGLE_LIST; per stance contact with a
    /// leg a TEXT_VIEW_FACING with its joint-torque utilisation ([`torque_text`], coloured
    /// green through yellow at 80 % to red at a limit); a LINE_LIST for a helical screw
    /// axis; DELETE for markers shown before and gone now.
    pub fn build(&mut self, stamp: Time, r: &TickResult) -> MarkerArray {
        let s = self.settings;
        let mut markers = Vec::new();
        let n = r.contact_count.min(MAX_CONTACTS);
        for i in 0..MAX_CONTACTS {
            let id = i as i32;
            let stance = i < n && r.in_contact[i];
            if stance {
                let p = r.positions[i];
                let f = r.forces[i];
                let mut arrow = self.base(stamp, NS_FORCES, id, Marker::ARROW);
                arrow.points = vec![p3(&p), p3(&(p + f * s.force_scale_m_per_n))];
                arrow.scale = RosVector3::new(0.008, 0.016, 0.02);
                arrow.color = utilization_color(r.utilization[i]);
                markers.push(arrow);
                self.shown_force[i] = true;

                let normal = r.normals[i];
                let mu = r.usable_mu[i];
                let unit = normal.norm();
                if mu.is_finite() && mu > 0.0 && (unit - 1.0).abs() < 1e-3 {
                    let nrm = normal / unit;
                    let height = s.cone_height_m.max(r.normal_force[i] * s.force_scale_m_per_n);
                    let radius = mu * height;
                    let (a, b) = perpendicular_basis(&nrm);
                    let centre = p + nrm * height;
                    let rim = |k: usize| {
                        let phi = std::f64::consts::TAU * (k % CONE_SEGMENTS) as f64 / CONE_SEGMENTS as f64;
                        p3(&(centre + (a * phi.cos() + b * phi.sin()) * radius))
                    };
                    let mut cone = self.base(stamp, NS_CONES, id, Marker::TRIANGLE_LIST);
                    cone.scale = RosVector3::new(1.0, 1.0, 1.0);
                    cone.color = ColorRGBA::new(0.2, 0.5, 1.0, 0.25);
                    cone.points = Vec::with_capacity(3 * CONE_SEGMENTS);
                    for k in 0..CONE_SEGMENTS {
                        cone.points.push(p3(&p));
                        cone.points.push(rim(k));
                        cone.points.push(rim(k + 1));
                    }
                    markers.push(cone);
                    self.shown_cone[i] = true;
                } else if self.shown_cone[i] {
                    markers.push(self.delete(stamp, NS_CONES, id));
                    self.shown_cone[i] = false;
                }
                if r.has_leg[i] {
                    let mut text = self.base(stamp, NS_TORQUE, id, Marker::TEXT_VIEW_FACING);
                    // Below the foot: against the (unit) contact normal.
                    let n_hat = if (unit - 1.0).abs() < 1e-3 {
                        normal / unit
                    } else {
                        Vector3::z()
                    };
                    text.pose.position = p3(&(p - n_hat * TORQUE_TEXT_OFFSET_M));
                    text.scale = RosVector3::new(0.0, 0.0, TORQUE_TEXT_HEIGHT_M);
                    text.color = utilization_color(r.torque_utilization[i]);
                    text.text = torque_text(r.torque_utilization[i], r.torque_limited[i]);
                    markers.push(text);
                    self.shown_torque[i] = true;
                } else if self.shown_torque[i] {
                    markers.push(self.delete(stamp, NS_TORQUE, id));
                    self.shown_torque[i] = false;
                }
            } else {
                if self.shown_torque[i] {
                    markers.push(self.delete(stamp, NS_TORQUE, id));
                    self.shown_torque[i] = false;
                }
                if self.shown_force[i] {
                    markers.push(self.delete(stamp, NS_FORCES, id));
                    self.shown_force[i] = false;
                }
                if self.shown_cone[i] {
                    markers.push(self.delete(stamp, NS_CONES, id));
                    self.shown_cone[i] = false;
                }
            }
        }
        match r.screw {
            Screw::Helix { u, rho, .. } => {
                let half = u * (s.axis_length_m / 2.0);
                let mut axis = self.base(stamp, NS_AXIS, 0, Marker::LINE_LIST);
                axis.points = vec![p3(&(rho - half)), p3(&(rho + half))];
                axis.scale = RosVector3::new(0.005, 0.0, 0.0);
                axis.color = ColorRGBA::new(0.9, 0.2, 0.9, 1.0);
                markers.push(axis);
                self.shown_axis = true;
            }
            _ => {
                if self.shown_axis {
                    markers.push(self.delete(stamp, NS_AXIS, 0));
                    self.shown_axis = false;
                }
            }
        }
        MarkerArray { markers }
    }
}
