//! Conversion of the loop's plain data into ROS messages: pure functions, unit-tested.
//!
//! [`FootForcesFill`] owns one `FootForces` built once (names, frame, a `ContactForce` per
//! configured contact) and overwrites its numbers from each [`TickResult`]: no heap
//! allocation per tick. Diagnostics (about 1 Hz) and markers (about 10 Hz) are built anew
//! each time.

use std::time::{Duration, Instant};

use helicoid::Screw;
use helicoid_msgs::{
    builtin_interfaces::{Duration as RosDuration, Time},
    diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue},
    geometry_msgs::{Point, Vector3 as RosVector3, Wrench as RosWrench},
    std_msgs::{ColorRGBA, Header},
    visualization_msgs::{Marker, MarkerArray},
    ContactForce, FootForces,
};
use nalgebra::Vector3;

use crate::result::{StatsSnapshot, Status, TickResult, MAX_CONTACTS};

fn v3(v: &Vector3<f64>) -> RosVector3 {
    RosVector3::new(v.x, v.y, v.z)
}

fn p3(v: &Vector3<f64>) -> Point {
    Point::new(v.x, v.y, v.z)
}

/// ns since the Unix epoch as a ROS time (saturating).
pub fn time_from_ns(ns: i64) -> Time {
    Time::from_nanos(ns)
}

/// CLOCK_REALTIME now, as a ROS time.
pub fn wall_now() -> Time {
    let ns = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| i64::try_from(d.as_nanos()).unwrap_or(i64::MAX))
        .unwrap_or(0);
    Time::from_nanos(ns)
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
    /// not have (`i >= r.contact_count`) are zero and out of contact; swing contacts carry
    /// zero force (whatever the result holds) but keep their position.
    pub fn fill(&mut self, r: &TickResult) {
        let m = &mut self.msg;
        m.header.stamp = time_from_ns(r.wall_ns);
        m.input_sequence = r.input_sequence;
        m.input_stamp = Time::from_nanos(i64::try_from(r.input_stamp_ns).unwrap_or(i64::MAX));
        m.status = r.status.code();
        let n = r.contact_count.min(MAX_CONTACTS);
        for (i, c) in m.contacts.iter_mut().enumerate() {
            if i >= n {
                c.position = Point::default();
                c.in_contact = false;
            } else {
                if !self.name_mismatch && r.names[i].as_str() != c.name {
                    self.name_mismatch = true;
                }
                c.position = p3(&r.positions[i]);
                c.in_contact = r.in_contact[i];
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

/// Statuses that make the loop's diagnostic WARN when they are the newest answer.
fn warn_status(s: Status) -> bool {
    matches!(
        s,
        Status::Timeout | Status::InputTimeout | Status::RejectedInput | Status::NoInput | Status::SolverFailed
    )
}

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

    /// The array for `now`: `stats` is the loop's newest snapshot, `latest` its newest
    /// answer, `own` the publisher's counters.
    pub fn build(
        &mut self,
        now: Instant,
        stamp: Time,
        stats: &StatsSnapshot,
        latest: &TickResult,
        own: &PublisherCounts,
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
        if ticks == 0 {
            level = DiagnosticStatus::ERROR;
            reasons.push("no ticks yet".into());
        } else if stalled_for >= self.stall_after {
            level = DiagnosticStatus::ERROR;
            reasons.push(format!("no tick for {:.1} s", stalled_for.as_secs_f64()));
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
        values.push(kv("rate (Hz)", fmt_f(stats.rate_hz)));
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

/// Marker namespaces.
pub const NS_FORCES: &str = "helicoid/forces";
/// Friction cones.
pub const NS_CONES: &str = "helicoid/friction_cones";
/// The screw axis.
pub const NS_AXIS: &str = "helicoid/screw_axis";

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

    /// The markers of `r` stamped `stamp`: per stance contact a force ARROW and a friction
    /// cone TRIANGLE_LIST, and a LINE_LIST for a helical screw axis; DELETE for markers
    /// shown before and gone now.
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
            } else {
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
