//! The one table of the node's configuration: every field of the YAML with its dotted name,
//! type, unit, range, whether it is live (may change while the node runs) or restart-only,
//! and its doc line. The node derives from [`FIELDS`] alone its range validation
//! ([`check_ranges`]), the restart check ([`first_restart_difference`]), its ROS 2 parameters
//! and their descriptors, the `--set` and `--ros-args -p` paths and the field table of
//! docs/configuration.md ([`markdown`]). A field's default is the `Default` of its section's
//! struct (serde needs it there), read back from a default configuration: it is not
//! restated here.
//!
//! Names are the YAML's (`control.hold_ms`, `allocator.solver.max_iter`); a leg's overrides
//! are `legs.*.mu` (`legs.lf.mu` for the leg named `lf`); two fields are ROS 2 standard
//! parameters under their ROS names ([`Field::parameter`]: `ros.use_sim_time` is
//! `use_sim_time`). Pure data and functions on YAML trees, no ROS.
//!
//! ```
//! use helicoid_config::schema::{self, Access, Range};
//! let f = schema::field("control.rate_hz").unwrap();
//! assert_eq!((f.access, f.range, f.unit), (Access::Restart, Range::Float(1.0, 10_000.0), "Hz"));
//! assert_eq!(schema::field("legs.*.mu").unwrap().access, Access::Live);
//! let tree: serde_norway::Value = serde_norway::from_str("control: {rate_hz: -5.0}").unwrap();
//! assert_eq!(schema::check_ranges(&tree).unwrap_err().to_string(), "control.rate_hz = -5.0 is outside [1.0, 10000.0]");
//! ```

use helicoid::contact::{FORCE_LIMIT, FRICTION_SAFETY_MIN, MU_LIMIT, MU_MIN};
use helicoid_qp::ranges as qr;
use serde_norway::Value;

/// The value type of a field (as a ROS 2 parameter: `bool`, `int64`, `float64`, `string`,
/// `string[]`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// `bool`.
    Bool,
    /// An integer.
    Integer,
    /// A floating-point number.
    Double,
    /// A string (an enumeration's YAML name included).
    String,
    /// A list of strings.
    StringArray,
}

impl Kind {
    /// The name in the documentation's table.
    pub fn as_str(self) -> &'static str {
        match self {
            Kind::Bool => "bool",
            Kind::Integer => "integer",
            Kind::Double => "double",
            Kind::String => "string",
            Kind::StringArray => "string list",
        }
    }
}

/// The accepted range of a numeric field.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Range {
    /// No numeric range.
    None,
    /// `[from, to]`, floating point.
    Float(f64, f64),
    /// `(from, to]`, floating point: above `from`.
    AboveFloat(f64, f64),
    /// `[from, to]`, integer.
    Integer(i64, i64),
}

impl Range {
    /// The closed interval ROS 2 descriptors announce (an open end as its closed bound):
    /// `(from, to)`, or `None` without a range.
    pub fn bounds(self) -> Option<(f64, f64)> {
        match self {
            Range::None => None,
            Range::Float(a, b) | Range::AboveFloat(a, b) => Some((a, b)),
            Range::Integer(a, b) => Some((a as f64, b as f64)),
        }
    }

    /// Whether `v` is inside (never NaN or ±∞).
    pub fn contains(self, v: f64) -> bool {
        match self {
            Range::None => true,
            Range::AboveFloat(a, b) => v.is_finite() && v > a && v <= b,
            Range::Float(..) | Range::Integer(..) => {
                let (a, b) = self.bounds().unwrap_or((f64::NEG_INFINITY, f64::INFINITY));
                v.is_finite() && v >= a && v <= b
            }
        }
    }
}

impl std::fmt::Display for Range {
    /// `[10, 1000000]`, `(0, 100]`; empty without a range.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Range::None => Ok(()),
            Range::Float(a, b) => write!(f, "[{a}, {b}]"),
            Range::AboveFloat(a, b) => write!(f, "({a}, {b}]"),
            Range::Integer(a, b) => write!(f, "[{a}, {b}]"),
        }
    }
}

/// Whether a field may change while the node runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Access {
    /// Taken over at the next tick (a file edit, a parameter set).
    Live,
    /// Needs a restart: a file edit of it is refused, its parameter is read-only.
    Restart,
}

/// Who checks a field's range.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Check {
    /// [`check_ranges`], with the message `key = value is outside [a, b]`.
    Table,
    /// The core library's contact validation, per leg after the defaults are merged, with
    /// a message naming the leg (`legs.list[0] (lf): mu = 20.0 is outside [0.001, 10.0]`);
    /// the range here is the core's own constants.
    Contact,
}

/// One field of the configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Field {
    /// Dotted YAML name; `legs.*.mu` stands for every leg's `legs.<name>.mu`.
    pub name: &'static str,
    /// The ROS 2 parameter's name when it is not `name` (a standard parameter every ROS 2
    /// node has), else empty.
    pub parameter: &'static str,
    /// Value type.
    pub kind: Kind,
    /// Whether the field may be unset (YAML null, a parameter of type `NOT_SET`).
    pub optional: bool,
    /// Live or restart-only.
    pub access: Access,
    /// The accepted range.
    pub range: Range,
    /// Who checks the range.
    pub check: Check,
    /// Unit, or empty.
    pub unit: &'static str,
    /// What it is, one line.
    pub doc: &'static str,
    /// Constraints the range does not express, or empty.
    pub constraints: &'static str,
}

impl Field {
    /// The ROS 2 parameter's name: [`parameter`](Self::parameter), else `name`.
    pub fn parameter_name(&self) -> &'static str {
        if self.parameter.is_empty() {
            self.name
        } else {
            self.parameter
        }
    }

    /// Whether the field is live.
    pub fn is_live(&self) -> bool {
        self.access == Access::Live
    }

    /// The parameter descriptor's text: the doc line, then the range and unit, then the access.
    pub fn text(&self) -> String {
        let mut s = self.doc.to_string();
        if self.range != Range::None {
            s.push_str(&format!("; {}", self.range));
        }
        if !self.unit.is_empty() {
            s.push_str(&format!(" {}", self.unit));
        }
        match self.access {
            Access::Live => s.push_str("; live"),
            Access::Restart => s.push_str("; read-only: change it in the YAML file and restart"),
        }
        s
    }

    const fn optional(self) -> Field {
        Field { optional: true, ..self }
    }

    const fn constrained(self, constraints: &'static str) -> Field {
        Field { constraints, ..self }
    }

    const fn by_contact(self) -> Field {
        Field {
            check: Check::Contact,
            ..self
        }
    }

    const fn ros_parameter(self, parameter: &'static str) -> Field {
        Field { parameter, ..self }
    }
}

const fn entry(
    name: &'static str,
    kind: Kind,
    access: Access,
    range: Range,
    unit: &'static str,
    doc: &'static str,
) -> Field {
    Field {
        name,
        parameter: "",
        kind,
        optional: false,
        access,
        range,
        check: Check::Table,
        unit,
        doc,
        constraints: "",
    }
}

const BOOL: Kind = Kind::Bool;
const INT: Kind = Kind::Integer;
const DOUBLE: Kind = Kind::Double;
const STRING: Kind = Kind::String;
const STRINGS: Kind = Kind::StringArray;
const LIVE: Access = Access::Live;
const RESTART: Access = Access::Restart;
const NONE: Range = Range::None;
const fn f(a: f64, b: f64) -> Range {
    Range::Float(a, b)
}
const fn above(a: f64, b: f64) -> Range {
    Range::AboveFloat(a, b)
}
const fn i(a: i64, b: i64) -> Range {
    Range::Integer(a, b)
}
/// An allocator setting's range, as `helicoid_qp::ranges` states it.
const fn qf((a, b): (f64, f64)) -> Range {
    Range::Float(a, b)
}
const fn qi((a, b): (u32, u32)) -> Range {
    Range::Integer(a as i64, b as i64)
}

/// Largest DDS domain id usable with the standard RTPS port mapping on Linux (as in ROS 2).
pub const MAX_DOMAIN_ID: u16 = 232;

/// Highest rate of `ros.foot_forces_topic`: the publisher thread polls the real-time loop's
/// output every 250 µs.
pub const MAX_PUBLISH_RATE_HZ: f64 = 1000.0;

/// Highest rate of `/diagnostics` and of the markers.
pub const MAX_SIDE_RATE_HZ: f64 = 100.0;

/// Every field, in name order (per-leg ones once, as `legs.*.<field>`).
pub const FIELDS: &[Field] = &[
    entry("allocator.exact.enabled", BOOL, LIVE, NONE, "", "try the fast exact path (certified dual Newton) before Clarabel; false: Clarabel answers every solver tick"),
    entry("allocator.exact.max_steps", INT, LIVE, qi(qr::EXACT_MAX_STEPS), "", "Newton step cap of the exact path; beyond it Clarabel answers"),
    entry("allocator.friction_cones", BOOL, LIVE, NONE, "", "enforce friction cones and normal-force limits; false: equilibrating forces only (comparison baseline, never for hardware)"),
    entry("allocator.iteration_budget", INT, LIVE, i(0, qr::ITERATION_BUDGET.1 as i64), "", "budget of one allocation in interior-point iterations, both stages (1 to 500); 0: allocator.time_budget_us. No clock then decides the answer: repeatable runs for simulation"),
    entry("allocator.margin_weight", DOUBLE, LIVE, qf(qr::MARGIN_WEIGHT), "", "max_margin only: weight alpha of the friction margin against the interaction norm (-alpha m + |F - F_eq|^2 / 2 S^2); 1 and above: the largest margin, smaller: towards min_interaction"),
    entry("allocator.objective", STRING, LIVE, NONE, "", "what the interaction stage optimises: min_interaction (smallest interaction forces, the default) or max_margin (largest smallest friction margin, regularised by the interaction norm)"),
    entry("allocator.priorities.force_xy", DOUBLE, LIVE, qf(qr::PRIORITY), "1/N^2", "degraded stage: weight of the horizontal force errors"),
    entry("allocator.priorities.force_z", DOUBLE, LIVE, qf(qr::PRIORITY), "1/N^2", "degraded stage: weight of the vertical force error"),
    entry("allocator.priorities.torque_xy", DOUBLE, LIVE, qf(qr::PRIORITY), "1/(N m)^2", "degraded stage: weight of the roll and pitch moment errors"),
    entry("allocator.priorities.torque_z", DOUBLE, LIVE, qf(qr::PRIORITY), "1/(N m)^2", "degraded stage: weight of the yaw moment error"),
    entry("allocator.regularization", DOUBLE, LIVE, qf(qr::REGULARIZATION), "", "degraded stage: weight of the regulariser eps/2 |F - F_eq|^2"),
    entry("allocator.solver.iterative_refinement", BOOL, LIVE, NONE, "", "iterative refinement of the interior-point KKT solves"),
    entry("allocator.solver.max_iter", INT, LIVE, qi(qr::SOLVER_MAX_ITER), "", "interior-point iteration cap of one solve"),
    entry("allocator.solver.tol_feas", DOUBLE, LIVE, qf(qr::SOLVER_TOLERANCE), "", "primal and dual feasibility tolerance (relative)"),
    entry("allocator.solver.tol_gap_abs", DOUBLE, LIVE, qf(qr::SOLVER_TOLERANCE), "", "absolute duality-gap tolerance"),
    entry("allocator.solver.tol_gap_rel", DOUBLE, LIVE, qf(qr::SOLVER_TOLERANCE), "", "relative duality-gap tolerance"),
    entry("allocator.time_budget_us", DOUBLE, LIVE, qf(qr::TIME_BUDGET_US), "us", "time budget of one allocation, both stages; not used when allocator.iteration_budget is set"),
    entry("control.future_tolerance_ms", DOUBLE, LIVE, f(0.0, 1000.0), "ms", "a sample stamped further ahead than this is rejected"),
    entry("control.hold_ms", DOUBLE, LIVE, f(0.0, 10_000.0), "ms", "after an input timeout the last forces are held this long"),
    entry("control.input_timeout_ms", DOUBLE, LIVE, f(1.0, 10_000.0), "ms", "no fresh sample for this long: status input_timeout"),
    entry("control.ramp_ms", DOUBLE, LIVE, f(0.0, 10_000.0), "ms", "then they ramp to zero over this long"),
    entry("control.rate_hz", DOUBLE, RESTART, f(1.0, 10_000.0), "Hz", "loop rate"),
    entry("control.stats_period_ms", DOUBLE, RESTART, f(10.0, 10_000.0), "ms", "loop statistics are handed to /diagnostics this often"),
    entry("control.trigger", STRING, RESTART, NONE, "", "what wakes the loop: input (each signalled sample at once, and a tick at the latest 1.25 periods after the previous one) or timer (a fixed grid at rate_hz)"),
    entry("ipc.contact_state_service", STRING, RESTART, NONE, "", "iceoryx2 input service, payload version 1 (ContactState)"),
    entry("ipc.contact_state_v2_service", STRING, RESTART, NONE, "", "iceoryx2 input service, payload version 2 (ContactStateV2: per-tick normal ranges, legs); both inputs are read"),
    entry("ipc.foot_forces_service", STRING, RESTART, NONE, "", "iceoryx2 output service (ForceSetpoints)"),
    entry("ipc.prefix", STRING, RESTART, NONE, "", "iceoryx2 global prefix; unset: iceoryx2's default").optional(),
    entry("legs.*.friction_safety", DOUBLE, LIVE, f(FRICTION_SAFETY_MIN, 1.0), "", "this leg's friction safety factor s (usable cone mu s); unset: legs.defaults.friction_safety").optional().by_contact(),
    entry("legs.*.mu", DOUBLE, LIVE, f(MU_MIN, MU_LIMIT), "", "this leg's friction coefficient mu; unset: legs.defaults.mu").optional().by_contact(),
    entry("legs.*.normal_max", DOUBLE, LIVE, f(0.0, FORCE_LIMIT), "N", "this leg's highest normal force in stance; unset: legs.defaults.normal_max").optional().constrained("at least the leg's normal_min").by_contact(),
    entry("legs.*.normal_min", DOUBLE, LIVE, f(0.0, FORCE_LIMIT), "N", "this leg's lowest normal force in stance; unset: legs.defaults.normal_min").optional().constrained("at most the leg's normal_max").by_contact(),
    entry("legs.defaults.friction_safety", DOUBLE, LIVE, f(FRICTION_SAFETY_MIN, 1.0), "", "friction safety factor s of every leg without an override (usable cone mu s)").by_contact(),
    entry("legs.defaults.mu", DOUBLE, LIVE, f(MU_MIN, MU_LIMIT), "", "friction coefficient mu of every leg without an override").by_contact(),
    entry("legs.defaults.normal_max", DOUBLE, LIVE, f(0.0, FORCE_LIMIT), "N", "highest normal force in stance of every leg without an override").constrained("at least normal_min").by_contact(),
    entry("legs.defaults.normal_min", DOUBLE, LIVE, f(0.0, FORCE_LIMIT), "N", "lowest normal force in stance of every leg without an override").constrained("at most normal_max").by_contact(),
    entry("legs.list", STRINGS, RESTART, NONE, "", "the legs in payload order (contact i of the input is leg i); the parameter is their names"),
    entry("realtime.cpu", INT, RESTART, NONE, "", "CPU the loop thread is pinned to; unset: affinity left alone").optional(),
    entry("realtime.lock_memory", BOOL, RESTART, NONE, "", "mlockall at start"),
    entry("realtime.priority", INT, RESTART, i(0, 99), "", "SCHED_FIFO priority of the loop thread; 0 leaves the scheduler alone"),
    entry("realtime.spin_us", DOUBLE, RESTART, f(0.0, 500.0), "us", "busy-wait before each deadline"),
    entry("realtime.timer_slack_ns", INT, RESTART, i(1, 1_000_000), "ns", "timer slack of the loop thread; unset: the default").optional(),
    entry("ros.diagnostics_rate_hz", DOUBLE, RESTART, above(0.0, MAX_SIDE_RATE_HZ), "Hz", "rate of /diagnostics"),
    entry("ros.diagnostics_topic", STRING, RESTART, NONE, "", "topic of diagnostic_msgs/msg/DiagnosticArray"),
    entry("ros.domain_id", INT, RESTART, i(0, MAX_DOMAIN_ID as i64), "", "DDS domain id; unset: ROS_DOMAIN_ID, else 0").optional(),
    entry("ros.foot_forces_qos.depth", INT, RESTART, i(1, 1000), "", "history depth (keep last) of /foot_forces"),
    entry("ros.foot_forces_qos.reliability", STRING, RESTART, NONE, "", "reliability of /foot_forces: reliable or best_effort"),
    entry("ros.foot_forces_topic", STRING, RESTART, NONE, "", "topic of helicoid_msgs/msg/FootForces"),
    entry("ros.frame_id", STRING, RESTART, NONE, "", "TF frame of every published vector: the body frame of the input"),
    entry("ros.lifecycle", BOOL, RESTART, NONE, "", "a managed (lifecycle) node: starts unconfigured, answers only when active"),
    entry("ros.localhost_only", BOOL, RESTART, NONE, "", "keep DDS on the loopback interface"),
    entry("ros.marker_axis_length_m", DOUBLE, RESTART, above(0.0, 100.0), "m", "length of the drawn screw axis"),
    entry("ros.marker_cone_height_m", DOUBLE, RESTART, above(0.0, 10.0), "m", "smallest height of a drawn friction cone"),
    entry("ros.marker_force_scale_m_per_n", DOUBLE, RESTART, above(0.0, 1.0), "m/N", "length of a force arrow per newton"),
    entry("ros.markers_rate_hz", DOUBLE, RESTART, above(0.0, MAX_SIDE_RATE_HZ), "Hz", "rate of the markers"),
    entry("ros.markers_topic", STRING, RESTART, NONE, "", "topic of visualization_msgs/msg/MarkerArray"),
    entry("ros.namespace", STRING, RESTART, NONE, "", "node namespace"),
    entry("ros.node_name", STRING, RESTART, NONE, "", "node name"),
    entry("ros.parameters", STRING, RESTART, NONE, "", "parameter services: read_write, read_only or off"),
    entry("ros.publish_rate_hz", DOUBLE, RESTART, above(0.0, MAX_PUBLISH_RATE_HZ), "Hz", "highest rate of /foot_forces; unset: every answer of the loop").optional(),
    entry("ros.remappings", STRINGS, RESTART, NONE, "", "remap rules of the node's topic and service names, from:=to (after the command line's -r rules)"),
    entry("ros.rosout", BOOL, RESTART, NONE, "", "publish the log lines on /rosout (--disable-rosout-logs: false)"),
    entry("ros.start_type_description_service", BOOL, RESTART, NONE, "", "serve ~/get_type_description (REP 2011): the description of every type the node's endpoints carry, as rclpy's and rclcpp's parameter start_type_description_service").ros_parameter("start_type_description_service"),
    entry("ros.use_sim_time", BOOL, RESTART, NONE, "", "follow /clock (simulated time): stamps and every configured duration (input timeout, hold, ramp, deadline ticks) in ROS time; false: the system clock (the standard parameter use_sim_time)").ros_parameter("use_sim_time"),
];

/// The field named `name` (a YAML name, `legs.*.<field>` for a leg's override).
pub fn field(name: &str) -> Option<&'static Field> {
    FIELDS.iter().find(|f| f.name == name)
}

/// The field of the ROS 2 parameter `name` (`use_sim_time` is `ros.use_sim_time`;
/// `legs.<leg>.<field>` is `legs.*.<field>` when `legs` names that leg).
pub fn field_of_parameter(name: &str, legs: &[String]) -> Option<&'static Field> {
    if let Some(f) = FIELDS.iter().find(|f| f.parameter_name() == name) {
        return Some(f);
    }
    let (leg, rest) = leg_field(name)?;
    legs.iter().any(|l| l == leg).then_some(())?;
    FIELDS.iter().find(|f| f.name.strip_prefix("legs.*.") == Some(rest))
}

/// `legs.<leg>.<field>` → (leg, field), for names that are not `legs.defaults.*` or
/// `legs.list...`.
pub fn leg_field(name: &str) -> Option<(&str, &str)> {
    let rest = name.strip_prefix("legs.")?;
    let (leg, field) = rest.split_once('.')?;
    (leg != "defaults" && leg != "list" && !field.contains('.')).then_some((leg, field))
}

/// A value outside its field's range. `Display`: `key = value is outside [a, b]`.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{key} = {}", self.reason())]
pub struct RangeError {
    /// The field's dotted name.
    pub key: &'static str,
    /// The value (an integer as a float).
    pub value: f64,
    /// The field's range.
    pub range: Range,
}

impl RangeError {
    /// `value is outside [a, b]`, without the key.
    pub fn reason(&self) -> String {
        format!("{:?} is outside {}", self.value, shown(self.range))
    }
}

/// A range as range errors show it, with `{:?}` floats: `[1.0, 10000.0]`, `(0.0, 100.0]`.
fn shown(r: Range) -> String {
    match r {
        Range::AboveFloat(a, b) => format!("({a:?}, {b:?}]"),
        other => match other.bounds() {
            Some((a, b)) => format!("[{a:?}, {b:?}]"),
            None => String::new(),
        },
    }
}

/// The node at dotted `name` of a YAML tree; `legs.list` is the list of the legs' names.
pub fn value_at<'a>(tree: &'a Value, name: &str) -> Option<&'a Value> {
    let mut v = tree;
    for part in name.split('.') {
        v = v.get(part)?;
    }
    Some(v)
}

fn leg_names(tree: &Value) -> Vec<Option<&str>> {
    value_at(tree, "legs.list")
        .and_then(Value::as_sequence)
        .map(|l| l.iter().map(|e| e.get("name").and_then(Value::as_str)).collect())
        .unwrap_or_default()
}

fn number(v: &Value) -> Option<f64> {
    v.as_f64()
        .or_else(|| v.as_i64().map(|i| i as f64))
        .or_else(|| v.as_u64().map(|u| u as f64))
}

/// Checks every field whose range [`Check::Table`] checks, in table order, in the YAML tree
/// of a configuration that deserialised (an unset optional field is not checked).
pub fn check_ranges(tree: &Value) -> Result<(), RangeError> {
    for f in FIELDS
        .iter()
        .filter(|f| f.check == Check::Table && f.range != Range::None)
    {
        let Some(value) = value_at(tree, f.name).and_then(number) else {
            continue;
        };
        if !f.range.contains(value) {
            return Err(RangeError {
                key: f.name,
                value,
                range: f.range,
            });
        }
    }
    Ok(())
}

/// The first restart-only field whose value differs between the YAML trees `new` and
/// `running`, in table order (`legs.list`: the legs' names or count).
pub fn first_restart_difference(new: &Value, running: &Value) -> Option<&'static str> {
    FIELDS
        .iter()
        .filter(|f| f.access == Access::Restart)
        .map(|f| f.name)
        .find(|name| {
            if *name == "legs.list" {
                leg_names(new) != leg_names(running)
            } else {
                value_at(new, name) != value_at(running, name)
            }
        })
}

/// The field table of docs/configuration.md, one row per field: name (per-leg fields as
/// `legs.<leg>.<field>`), type, unit, range, live or restart, default, doc line. `default`
/// gives a field's default cell (empty: none, e.g. a required field).
pub fn markdown(default: impl Fn(&Field) -> String) -> String {
    let mut s =
        String::from("| field | type | unit | range | live | default | what |\n|---|---|---|---|---|---|---|\n");
    for f in FIELDS {
        let name = f.name.replace('*', "<leg>");
        let name = if f.parameter.is_empty() {
            format!("`{name}`")
        } else {
            format!("`{name}` (parameter `{}`)", f.parameter)
        };
        let kind = if f.optional {
            format!("{} or unset", f.kind.as_str())
        } else {
            f.kind.as_str().to_string()
        };
        let range = match (f.range, f.constraints) {
            (Range::None, "") => String::new(),
            (Range::None, c) => c.to_string(),
            (r, "") => r.to_string(),
            (r, c) => format!("{r}, {c}"),
        };
        let live = match f.access {
            Access::Live => "live",
            Access::Restart => "restart",
        };
        let default = default(f);
        let doc = f.doc.replace('|', "\\|");
        s.push_str(&format!(
            "| {name} | {kind} | {} | {range} | {live} | {default} | {doc} |\n",
            f.unit
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_is_sorted_and_names_are_unique() {
        for w in FIELDS.windows(2) {
            assert!(w[0].name < w[1].name, "{} before {}", w[0].name, w[1].name);
        }
        for f in FIELDS {
            assert_eq!(
                FIELDS
                    .iter()
                    .filter(|g| g.parameter_name() == f.parameter_name())
                    .count(),
                1,
                "{}",
                f.name
            );
            assert_eq!(
                f.check == Check::Contact,
                f.name.starts_with("legs.") && f.range != Range::None,
                "{}: only the legs' ranges are the contact validation's",
                f.name
            );
        }
    }

    #[test]
    fn ranges_and_their_messages() {
        let tree = |yaml: &str| serde_norway::from_str::<Value>(yaml).unwrap();
        let e = |yaml: &str| check_ranges(&tree(yaml)).unwrap_err().to_string();
        assert_eq!(
            e("ros: {markers_rate_hz: 0}"),
            "ros.markers_rate_hz = 0.0 is outside (0.0, 100.0]"
        );
        assert_eq!(
            e("realtime: {priority: 120}"),
            "realtime.priority = 120.0 is outside [0.0, 99.0]"
        );
        assert_eq!(
            e("allocator: {solver: {max_iter: 0}}"),
            "allocator.solver.max_iter = 0.0 is outside [1.0, 500.0]"
        );
        assert_eq!(
            e("control: {hold_ms: .nan}"),
            "control.hold_ms = NaN is outside [0.0, 10000.0]"
        );
        assert!(check_ranges(&tree("ros: {publish_rate_hz: null, markers_rate_hz: 100}")).is_ok());
        assert!(
            check_ranges(&tree("legs: {defaults: {mu: 20}}")).is_ok(),
            "the contact validation's"
        );
        assert!(Range::AboveFloat(0.0, 1.0).contains(1.0) && !Range::AboveFloat(0.0, 1.0).contains(0.0));
        assert!(!Range::Float(0.0, 1.0).contains(f64::INFINITY));
    }

    #[test]
    fn restart_differences_follow_the_access() {
        let tree = |yaml: &str| serde_norway::from_str::<Value>(yaml).unwrap();
        let a = tree("legs: {list: [{name: a}, {name: b, mu: 0.3}]}\ncontrol: {rate_hz: 100, hold_ms: 5}");
        let live = tree("legs: {list: [{name: a}, {name: b, mu: 0.4}]}\ncontrol: {rate_hz: 100, hold_ms: 6}");
        assert_eq!(first_restart_difference(&live, &a), None);
        let legs = tree("legs: {list: [{name: a}, {name: c}]}\ncontrol: {rate_hz: 100, hold_ms: 5}");
        assert_eq!(first_restart_difference(&legs, &a), Some("legs.list"));
        let rate = tree("legs: {list: [{name: a}, {name: b, mu: 0.3}]}\ncontrol: {rate_hz: 200, hold_ms: 5}");
        assert_eq!(first_restart_difference(&rate, &a), Some("control.rate_hz"));
    }

    #[test]
    fn parameters_and_legs() {
        let legs = ["lf".to_string(), "rf".to_string()];
        assert_eq!(
            field_of_parameter("use_sim_time", &legs).map(|f| f.name),
            Some("ros.use_sim_time")
        );
        assert_eq!(field_of_parameter("ros.use_sim_time", &legs), None);
        assert_eq!(
            field_of_parameter("legs.rf.mu", &legs).map(|f| f.name),
            Some("legs.*.mu")
        );
        assert_eq!(field_of_parameter("legs.zz.mu", &legs), None);
        assert_eq!(leg_field("legs.list.1"), None);
        assert_eq!(
            field("allocator.time_budget_us").unwrap().text(),
            "time budget of one allocation, both stages; not used when allocator.iteration_budget is set; [10, 1000000] us; live"
        );
    }
}
