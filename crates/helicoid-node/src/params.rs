//! The node configuration as ROS 2 parameters: every field of the YAML is a parameter with
//! its dotted YAML name (`control.hold_ms`, `legs.defaults.mu`, `allocator.solver.max_iter`),
//! except that a leg's overrides are named after the leg (`legs.lf.mu` for the entry of
//! `legs.list` named `lf`) and `legs.list` itself is the array of leg names. Live fields
//! are writable; restart-only ones are read-only. An unset optional field (a leg without an
//! override, `ros.domain_id` left to the environment) is a parameter of type `NOT_SET`;
//! setting a leg override to `NOT_SET` removes it.
//!
//! A set is applied to the running configuration's YAML tree and goes through the same
//! deserialisation and validation as a YAML reload ([`NodeConfig`]'s serde rules,
//! [`NodeConfig::validate`], [`NodeConfig::restart_fields_differ`]), so it is refused with
//! the same messages. Pure functions, no ROS: [`crate::live`] applies the result,
//! [`crate::ros`] serves it.
//!
//! ```
//! use helicoid_node::{config::{NodeConfig, DEFAULT_CONFIG}, params};
//! use ros2_client::parameters::{Parameter, ParameterValue};
//!
//! let cfg = NodeConfig::from_yaml(DEFAULT_CONFIG).unwrap();
//! let mu = params::get(&cfg, "legs.defaults.mu");
//! assert_eq!(mu, Some(ParameterValue::Double(0.6)));
//! let set = |name: &str, value| vec![Parameter { name: name.into(), value }];
//!
//! let new = params::apply(&cfg, &set("legs.defaults.mu", ParameterValue::Double(0.3))).unwrap();
//! assert_eq!(new.legs.defaults.mu, 0.3);
//! let e = params::apply(&cfg, &set("control.rate_hz", ParameterValue::Double(500.0))).unwrap_err();
//! assert_eq!(e.to_string(), "control.rate_hz is read-only: it needs a restart (change it in the YAML file)");
//! let e = params::apply(&cfg, &set("legs.defaults.mu", ParameterValue::Double(20.0))).unwrap_err();
//! assert_eq!(e.to_string(), "legs.defaults.mu = 20: legs.list[0] (lf): mu = 20.0 is outside [0.001, 10.0]");
//! ```

use std::fmt;

use ros2_client::parameters::{Parameter, ParameterType, ParameterValue};
use serde_norway::{Mapping, Number, Value};

use crate::config::{ConfigError, NodeConfig};

/// The value kind of a parameter (the ROS 2 `ParameterType`s the configuration uses).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// `bool`.
    Bool,
    /// `int64`.
    Integer,
    /// `float64`.
    Double,
    /// `string`.
    String,
    /// `string[]`.
    StringArray,
}

impl Kind {
    /// The ROS 2 parameter type.
    pub fn parameter_type(self) -> ParameterType {
        match self {
            Kind::Bool => ParameterType::Bool,
            Kind::Integer => ParameterType::Integer,
            Kind::Double => ParameterType::Double,
            Kind::String => ParameterType::String,
            Kind::StringArray => ParameterType::StringArray,
        }
    }
}

/// A closed numeric range of a parameter, as the descriptors announce it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Range {
    /// No numeric range.
    None,
    /// `[from, to]`, floating point.
    Float(f64, f64),
    /// `[from, to]`, integer.
    Integer(i64, i64),
}

/// One parameter of the schema: `name` is a dotted YAML name, with `*` standing for a leg's
/// name in the per-leg overrides.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spec {
    /// Dotted name; `legs.*.mu` matches `legs.lf.mu`.
    pub name: &'static str,
    /// Value kind.
    pub kind: Kind,
    /// Whether the field is optional (unset is `NOT_SET`).
    pub optional: bool,
    /// Whether it may change while running (writable); otherwise read-only.
    pub live: bool,
    /// The accepted range.
    pub range: Range,
    /// Unit, or empty.
    pub unit: &'static str,
    /// What it is (the descriptor's description).
    pub description: &'static str,
    /// Constraints the range does not express, or empty.
    pub constraints: &'static str,
}

const fn spec(
    name: &'static str,
    kind: Kind,
    live: bool,
    range: Range,
    unit: &'static str,
    description: &'static str,
) -> Spec {
    Spec {
        name,
        kind,
        optional: false,
        live,
        range,
        unit,
        description,
        constraints: "",
    }
}

const BOOL: Kind = Kind::Bool;
const INT: Kind = Kind::Integer;
const DOUBLE: Kind = Kind::Double;
const STRING: Kind = Kind::String;
const STRINGS: Kind = Kind::StringArray;
const LIVE: bool = true;
const RESTART: bool = false;
const NONE: Range = Range::None;
const fn f(a: f64, b: f64) -> Range {
    Range::Float(a, b)
}
const fn i(a: i64, b: i64) -> Range {
    Range::Integer(a, b)
}

/// The name of the parameter every ROS 2 node has; helicoid's is the field
/// `ros.use_sim_time` (read-only: it needs a restart), which has no parameter of its own.
pub const USE_SIM_TIME: &str = "use_sim_time";

/// The parameter rclpy and rclcpp nodes have (read-only) to switch `~/get_type_description`
/// off; helicoid's is the field `ros.start_type_description_service`.
pub const START_TYPE_DESCRIPTION_SERVICE: &str = "start_type_description_service";

/// The YAML field the parameter [`USE_SIM_TIME`] is.
const USE_SIM_TIME_FIELD: &str = "ros.use_sim_time";

/// The parameters every ROS 2 node has under their ROS names, and the YAML field each one
/// is (the field has no parameter of its own name).
const STANDARD: &[(&str, &str)] = &[
    (USE_SIM_TIME, USE_SIM_TIME_FIELD),
    (START_TYPE_DESCRIPTION_SERVICE, "ros.start_type_description_service"),
];

/// Every parameter, in name order (per-leg ones once, as `legs.*.<field>`).
pub const SCHEMA: &[Spec] = &[
    spec("allocator.exact.enabled", BOOL, LIVE, NONE, "", "try the fast exact path (certified dual Newton) before Clarabel; false: Clarabel answers every solver tick"),
    spec("allocator.exact.max_steps", INT, LIVE, i(1, 100), "", "Newton step cap of the exact path; beyond it Clarabel answers"),
    spec("allocator.friction_cones", BOOL, LIVE, NONE, "", "enforce friction cones and normal-force limits; false: equilibrating forces only (comparison baseline, never for hardware)"),
    spec("allocator.iteration_budget", INT, LIVE, i(0, 500), "", "budget of one allocation in interior-point iterations, both stages (1 to 500); 0: allocator.time_budget_us. No clock then decides the answer: repeatable runs for simulation"),
    spec("allocator.margin_weight", DOUBLE, LIVE, f(1e-3, 1e3), "", "max_margin only: weight alpha of the friction margin against the interaction norm (-alpha m + |F - F_eq|^2 / 2 S^2); 1 and above: the largest margin, smaller: towards min_interaction"),
    spec("allocator.objective", STRING, LIVE, NONE, "", "what the interaction stage optimises: min_interaction (smallest interaction forces, the default) or max_margin (largest smallest friction margin, regularised by the interaction norm)"),
    spec("allocator.priorities.force_xy", DOUBLE, LIVE, f(1e-6, 1e6), "1/N^2", "degraded stage: weight of the horizontal force errors"),
    spec("allocator.priorities.force_z", DOUBLE, LIVE, f(1e-6, 1e6), "1/N^2", "degraded stage: weight of the vertical force error"),
    spec("allocator.priorities.torque_xy", DOUBLE, LIVE, f(1e-6, 1e6), "1/(N m)^2", "degraded stage: weight of the roll and pitch moment errors"),
    spec("allocator.priorities.torque_z", DOUBLE, LIVE, f(1e-6, 1e6), "1/(N m)^2", "degraded stage: weight of the yaw moment error"),
    spec("allocator.regularization", DOUBLE, LIVE, f(1e-9, 1.0), "", "degraded stage: weight of the regulariser eps/2 |F - F_eq|^2"),
    spec("allocator.solver.iterative_refinement", BOOL, LIVE, NONE, "", "iterative refinement of the interior-point KKT solves"),
    spec("allocator.solver.max_iter", INT, LIVE, i(1, 500), "", "interior-point iteration cap of one solve"),
    spec("allocator.solver.tol_feas", DOUBLE, LIVE, f(1e-12, 1e-2), "", "primal and dual feasibility tolerance (relative)"),
    spec("allocator.solver.tol_gap_abs", DOUBLE, LIVE, f(1e-12, 1e-2), "", "absolute duality-gap tolerance"),
    spec("allocator.solver.tol_gap_rel", DOUBLE, LIVE, f(1e-12, 1e-2), "", "relative duality-gap tolerance"),
    spec("allocator.time_budget_us", DOUBLE, LIVE, f(10.0, 1e6), "us", "time budget of one allocation, both stages; not used when allocator.iteration_budget is set"),
    spec("control.future_tolerance_ms", DOUBLE, LIVE, f(0.0, 1000.0), "ms", "a sample stamped further ahead than this is rejected"),
    spec("control.hold_ms", DOUBLE, LIVE, f(0.0, 10_000.0), "ms", "after an input timeout the last forces are held this long"),
    spec("control.input_timeout_ms", DOUBLE, LIVE, f(1.0, 10_000.0), "ms", "no fresh sample for this long: status input_timeout"),
    spec("control.ramp_ms", DOUBLE, LIVE, f(0.0, 10_000.0), "ms", "then they ramp to zero over this long"),
    spec("control.rate_hz", DOUBLE, RESTART, f(1.0, 10_000.0), "Hz", "loop rate"),
    spec("control.stats_period_ms", DOUBLE, RESTART, f(10.0, 10_000.0), "ms", "loop statistics are handed to /diagnostics this often"),
    spec("control.trigger", STRING, RESTART, NONE, "", "what wakes the loop: input (each signalled sample at once, and a tick at the latest 1.25 periods after the previous one) or timer (a fixed grid at rate_hz)"),
    spec("ipc.contact_state_service", STRING, RESTART, NONE, "", "iceoryx2 input service, payload version 1 (ContactState)"),
    spec("ipc.contact_state_v2_service", STRING, RESTART, NONE, "", "iceoryx2 input service, payload version 2 (ContactStateV2: per-tick normal ranges, legs); both inputs are read"),
    spec("ipc.foot_forces_service", STRING, RESTART, NONE, "", "iceoryx2 output service (ForceSetpoints)"),
    spec("ipc.prefix", STRING, RESTART, NONE, "", "iceoryx2 global prefix; unset: iceoryx2's default").optional(),
    spec("legs.*.friction_safety", DOUBLE, LIVE, f(0.01, 1.0), "", "this leg's friction safety factor s (usable cone mu s); unset: legs.defaults.friction_safety").optional(),
    spec("legs.*.mu", DOUBLE, LIVE, f(0.001, 10.0), "", "this leg's friction coefficient mu; unset: legs.defaults.mu").optional(),
    spec("legs.*.normal_max", DOUBLE, LIVE, f(0.0, 1e8), "N", "this leg's highest normal force in stance; unset: legs.defaults.normal_max").optional().constrained("at least the leg's normal_min"),
    spec("legs.*.normal_min", DOUBLE, LIVE, f(0.0, 1e8), "N", "this leg's lowest normal force in stance; unset: legs.defaults.normal_min").optional().constrained("at most the leg's normal_max"),
    spec("legs.defaults.friction_safety", DOUBLE, LIVE, f(0.01, 1.0), "", "friction safety factor s of every leg without an override (usable cone mu s)"),
    spec("legs.defaults.mu", DOUBLE, LIVE, f(0.001, 10.0), "", "friction coefficient mu of every leg without an override"),
    spec("legs.defaults.normal_max", DOUBLE, LIVE, f(0.0, 1e8), "N", "highest normal force in stance of every leg without an override").constrained("at least normal_min"),
    spec("legs.defaults.normal_min", DOUBLE, LIVE, f(0.0, 1e8), "N", "lowest normal force in stance of every leg without an override").constrained("at most normal_max"),
    spec("legs.list", STRINGS, RESTART, NONE, "", "the legs in payload order (contact i of the input is leg i)"),
    spec("realtime.cpu", INT, RESTART, NONE, "", "CPU the loop thread is pinned to; unset: affinity left alone").optional(),
    spec("realtime.lock_memory", BOOL, RESTART, NONE, "", "mlockall at start"),
    spec("realtime.priority", INT, RESTART, i(0, 99), "", "SCHED_FIFO priority of the loop thread; 0 leaves the scheduler alone"),
    spec("realtime.spin_us", DOUBLE, RESTART, f(0.0, 500.0), "us", "busy-wait before each deadline"),
    spec("realtime.timer_slack_ns", INT, RESTART, i(1, 1_000_000), "ns", "timer slack of the loop thread; unset: the default").optional(),
    spec("ros.diagnostics_rate_hz", DOUBLE, RESTART, f(0.0, 100.0), "Hz", "rate of /diagnostics (above 0)"),
    spec("ros.diagnostics_topic", STRING, RESTART, NONE, "", "topic of diagnostic_msgs/msg/DiagnosticArray"),
    spec("ros.domain_id", INT, RESTART, i(0, 232), "", "DDS domain id; unset: ROS_DOMAIN_ID, else 0").optional(),
    spec("ros.foot_forces_qos.depth", INT, RESTART, i(1, 1000), "", "history depth (keep last) of /foot_forces"),
    spec("ros.foot_forces_qos.reliability", STRING, RESTART, NONE, "", "reliability of /foot_forces: reliable or best_effort"),
    spec("ros.foot_forces_topic", STRING, RESTART, NONE, "", "topic of helicoid_msgs/msg/FootForces"),
    spec("ros.frame_id", STRING, RESTART, NONE, "", "TF frame of every published vector: the body frame of the input"),
    spec("ros.lifecycle", BOOL, RESTART, NONE, "", "a managed (lifecycle) node: starts unconfigured, answers only when active"),
    spec("ros.localhost_only", BOOL, RESTART, NONE, "", "keep DDS on the loopback interface"),
    spec("ros.marker_axis_length_m", DOUBLE, RESTART, f(0.0, 100.0), "m", "length of the drawn screw axis (above 0)"),
    spec("ros.marker_cone_height_m", DOUBLE, RESTART, f(0.0, 10.0), "m", "smallest height of a drawn friction cone (above 0)"),
    spec("ros.marker_force_scale_m_per_n", DOUBLE, RESTART, f(0.0, 1.0), "m/N", "length of a force arrow per newton (above 0)"),
    spec("ros.markers_rate_hz", DOUBLE, RESTART, f(0.0, 100.0), "Hz", "rate of the markers (above 0)"),
    spec("ros.markers_topic", STRING, RESTART, NONE, "", "topic of visualization_msgs/msg/MarkerArray"),
    spec("ros.namespace", STRING, RESTART, NONE, "", "node namespace"),
    spec("ros.node_name", STRING, RESTART, NONE, "", "node name"),
    spec("ros.parameters", STRING, RESTART, NONE, "", "parameter services: read_write, read_only or off"),
    spec("ros.publish_rate_hz", DOUBLE, RESTART, f(0.0, 1000.0), "Hz", "highest rate of /foot_forces (above 0); unset: every answer of the loop").optional(),
    spec("ros.remappings", STRINGS, RESTART, NONE, "", "remap rules of the node's topic and service names, from:=to (after the command line's -r rules)"),
    spec("ros.rosout", BOOL, RESTART, NONE, "", "publish the log lines on /rosout (--disable-rosout-logs: false)"),
    spec(START_TYPE_DESCRIPTION_SERVICE, BOOL, RESTART, NONE, "", "serve ~/get_type_description (REP 2011): the description of every type the node's endpoints carry, as rclpy's and rclcpp's parameter of this name (the YAML field ros.start_type_description_service)"),
    spec(USE_SIM_TIME, BOOL, RESTART, NONE, "", "follow /clock (simulated time): stamps and every configured duration (input timeout, hold, ramp, deadline ticks) in ROS time; false: the system clock (the YAML field ros.use_sim_time)"),
];

impl Spec {
    const fn optional(self) -> Spec {
        Spec { optional: true, ..self }
    }

    const fn constrained(self, constraints: &'static str) -> Spec {
        Spec { constraints, ..self }
    }

    /// The spec of parameter `name` (a leg's override matches `legs.*.<field>` when the leg
    /// exists in `cfg`).
    pub fn find(cfg: &NodeConfig, name: &str) -> Option<&'static Spec> {
        if let Some(s) = SCHEMA.iter().find(|s| s.name == name) {
            return Some(s);
        }
        let (leg, field) = leg_field(name)?;
        cfg.legs.list.iter().any(|l| l.name == leg).then_some(())?;
        SCHEMA.iter().find(|s| s.name.strip_prefix("legs.*.") == Some(field))
    }

    /// The descriptor text: the description, then the unit and the range.
    pub fn text(&self) -> String {
        let mut s = self.description.to_string();
        match self.range {
            Range::Float(a, b) => s.push_str(&format!("; [{a}, {b}]")),
            Range::Integer(a, b) => s.push_str(&format!("; [{a}, {b}]")),
            Range::None => {}
        }
        if !self.unit.is_empty() {
            s.push_str(&format!(" {}", self.unit));
        }
        if self.live {
            s.push_str("; live");
        } else {
            s.push_str("; read-only: change it in the YAML file and restart");
        }
        s
    }
}

/// `legs.<leg>.<field>` → (leg, field), for names that are not `legs.defaults.*` or
/// `legs.list`.
fn leg_field(name: &str) -> Option<(&str, &str)> {
    let rest = name.strip_prefix("legs.")?;
    let (leg, field) = rest.split_once('.')?;
    (leg != "defaults" && !field.contains('.')).then_some((leg, field))
}

/// Why a parameter set was refused. `Display` names the parameter.
#[derive(Debug, thiserror::Error)]
pub enum ParamError {
    /// No such parameter.
    #[error("{0}: no such parameter")]
    Unknown(String),
    /// A restart-only field.
    #[error("{0} is read-only: it needs a restart (change it in the YAML file)")]
    ReadOnly(String),
    /// A field only the YAML file can set (`legs.list`: the legs themselves).
    #[error("{0} can only be changed in the YAML file")]
    FileOnly(String),
    /// The value's type is not the parameter's.
    #[error("{name} is {expected}, not {got}")]
    WrongType {
        /// The parameter.
        name: String,
        /// Its type, e.g. "a double".
        expected: String,
        /// The type given.
        got: &'static str,
    },
    /// The same parameter twice in one request.
    #[error("{0} is set twice in one request")]
    Duplicate(String),
    /// The configuration with the new values is invalid (the YAML reload's message).
    #[error("{sets}: {source}")]
    Invalid {
        /// `name = value` of every parameter of the request.
        sets: String,
        /// Why, as a YAML reload says it.
        #[source]
        source: ConfigError,
    },
    /// Parameter writes are turned off (`ros.parameters: read_only`).
    #[error("parameter writes are disabled on this node (ros.parameters: read_only)")]
    WritesDisabled,
}

fn type_phrase(t: ParameterType) -> &'static str {
    match t {
        ParameterType::NotSet => "not set",
        ParameterType::Bool => "a bool",
        ParameterType::Integer => "an integer",
        ParameterType::Double => "a double",
        ParameterType::String => "a string",
        ParameterType::ByteArray => "a byte array",
        ParameterType::BoolArray => "a bool array",
        ParameterType::IntegerArray => "an integer array",
        ParameterType::DoubleArray => "a double array",
        ParameterType::StringArray => "a string array",
    }
}

fn kind_phrase(s: &Spec) -> String {
    let t = type_phrase(s.kind.parameter_type());
    if s.optional {
        format!("{t} or not set")
    } else {
        t.to_string()
    }
}

/// A parameter value as the request wrote it, for messages: `20`, `nan`, `"x"`, `not set`.
pub struct Shown<'a>(pub &'a ParameterValue);

impl fmt::Display for Shown<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.0 {
            ParameterValue::NotSet => f.write_str("not set"),
            ParameterValue::Boolean(b) => write!(f, "{b}"),
            ParameterValue::Integer(i) => write!(f, "{i}"),
            ParameterValue::Double(d) => write!(f, "{d}"),
            ParameterValue::String(s) => write!(f, "{s:?}"),
            ParameterValue::StringArray(a) => write!(f, "{a:?}"),
            other => write!(f, "{other:?}"),
        }
    }
}

/// The YAML tree of a configuration.
fn tree(cfg: &NodeConfig) -> Value {
    // NodeConfig is plain data (numbers, strings, options, lists): serialising cannot fail,
    // and a failure would be a bug, reported as an empty tree (every set then refused).
    serde_norway::to_value(cfg).unwrap_or(Value::Null)
}

fn to_parameter(v: &Value) -> ParameterValue {
    match v {
        Value::Null => ParameterValue::NotSet,
        Value::Bool(b) => ParameterValue::Boolean(*b),
        Value::Number(n) if n.is_f64() => ParameterValue::Double(n.as_f64().unwrap_or(f64::NAN)),
        Value::Number(n) => match n.as_i64() {
            Some(i) => ParameterValue::Integer(i),
            None => ParameterValue::Double(n.as_f64().unwrap_or(f64::NAN)),
        },
        Value::String(s) => ParameterValue::String(s.clone()),
        Value::Sequence(items) => ParameterValue::StringArray(
            items
                .iter()
                .map(|i| i.as_str().map(str::to_owned).unwrap_or_default())
                .collect(),
        ),
        Value::Mapping(_) | Value::Tagged(_) => ParameterValue::NotSet,
    }
}

fn to_value(v: &ParameterValue) -> Value {
    match v {
        ParameterValue::NotSet => Value::Null,
        ParameterValue::Boolean(b) => Value::Bool(*b),
        ParameterValue::Integer(i) => Value::Number(Number::from(*i)),
        ParameterValue::Double(d) => Value::Number(Number::from(*d)),
        ParameterValue::String(s) => Value::String(s.clone()),
        ParameterValue::StringArray(a) => Value::Sequence(a.iter().cloned().map(Value::String).collect()),
        // Refused by the type check before it gets here.
        _ => Value::Null,
    }
}

fn flatten_into(prefix: &str, v: &Value, out: &mut Vec<(String, ParameterValue)>) {
    match v {
        Value::Mapping(m) => {
            for (k, v) in m {
                let Some(k) = k.as_str() else { continue };
                let name = if prefix.is_empty() {
                    k.to_string()
                } else {
                    format!("{prefix}.{k}")
                };
                if name == "legs.list" {
                    flatten_legs(v, out);
                } else if let Some((param, _)) = STANDARD.iter().find(|(_, f)| *f == name) {
                    out.push(((*param).into(), to_parameter(v)));
                } else {
                    flatten_into(&name, v, out);
                }
            }
        }
        other => out.push((prefix.to_string(), to_parameter(other))),
    }
}

fn flatten_legs(list: &Value, out: &mut Vec<(String, ParameterValue)>) {
    let Some(legs) = list.as_sequence() else { return };
    let mut names = Vec::new();
    for leg in legs {
        let Some(m) = leg.as_mapping() else { continue };
        let Some(name) = m.get("name").and_then(Value::as_str) else {
            continue;
        };
        names.push(name.to_string());
        for (k, v) in m {
            if let Some(k) = k.as_str().filter(|k| *k != "name") {
                out.push((format!("legs.{name}.{k}"), to_parameter(v)));
            }
        }
    }
    out.push(("legs.list".into(), ParameterValue::StringArray(names)));
}

/// Every parameter of `cfg` with its value, sorted by name (`use_sim_time` included: the
/// field `ros.use_sim_time`).
pub fn flatten(cfg: &NodeConfig) -> Vec<(String, ParameterValue)> {
    let mut out = Vec::with_capacity(64);
    flatten_into("", &tree(cfg), &mut out);
    out.sort_by(|a, b| a.0.cmp(&b.0));
    out
}

/// The value of parameter `name` in `cfg`, if there is such a parameter.
pub fn get(cfg: &NodeConfig, name: &str) -> Option<ParameterValue> {
    flatten(cfg).into_iter().find(|(n, _)| n == name).map(|(_, v)| v)
}

/// The parameters whose values differ between `a` and `b` (same names), with `b`'s values.
pub fn diff(a: &NodeConfig, b: &NodeConfig) -> Vec<Parameter> {
    let (fa, fb) = (flatten(a), flatten(b));
    fb.into_iter()
        .filter(|(name, vb)| {
            fa.iter()
                .find(|(n, _)| n == name)
                .is_none_or(|(_, va)| !same_value(va, vb))
        })
        .map(|(name, value)| Parameter { name, value })
        .collect()
}

/// Equality that holds for NaN (a value unchanged is not a change).
fn same_value(a: &ParameterValue, b: &ParameterValue) -> bool {
    match (a, b) {
        (ParameterValue::Double(x), ParameterValue::Double(y)) => x.to_bits() == y.to_bits(),
        _ => a == b,
    }
}

/// The entry of `tree` a parameter name addresses (a leg's overrides: its entry of
/// `legs.list`).
fn slot<'a>(tree: &'a mut Value, name: &str) -> Option<&'a mut Value> {
    if let Some((leg, field)) = leg_field(name) {
        let list = tree.get_mut("legs")?.get_mut("list")?.as_sequence_mut()?;
        let entry = list
            .iter_mut()
            .find(|e| e.get("name").and_then(Value::as_str) == Some(leg))?;
        let m: &mut Mapping = entry.as_mapping_mut()?;
        if !m.contains_key(field) {
            m.insert(Value::String(field.into()), Value::Null);
        }
        return m.get_mut(field);
    }
    let mut v = tree;
    let name = STANDARD.iter().find(|(p, _)| *p == name).map_or(name, |(_, f)| *f);
    for part in name.split('.') {
        v = v.get_mut(part)?;
    }
    Some(v)
}

/// Checks each set against the schema (known, writable, of the parameter's type), writes
/// them into `cfg`'s YAML tree and returns the configuration it gives, validated as a YAML
/// reload is. All or nothing: a request with one bad member changes nothing.
pub fn apply(cfg: &NodeConfig, sets: &[Parameter]) -> Result<NodeConfig, ParamError> {
    apply_as(cfg, sets, false)
}

/// [`apply`] before the node starts (`--ros-args -p`, `--params-file`): restart-only fields
/// may be set too. `legs.list` may not: the legs are defined in the YAML file.
pub fn apply_start(cfg: &NodeConfig, sets: &[Parameter]) -> Result<NodeConfig, ParamError> {
    apply_as(cfg, sets, true)
}

fn apply_as(cfg: &NodeConfig, sets: &[Parameter], start: bool) -> Result<NodeConfig, ParamError> {
    let mut t = tree(cfg);
    for (k, p) in sets.iter().enumerate() {
        let name = p.name.as_str();
        if sets[..k].iter().any(|q| q.name == name) {
            return Err(ParamError::Duplicate(name.into()));
        }
        let spec = Spec::find(cfg, name).ok_or_else(|| ParamError::Unknown(name.into()))?;
        if name == "legs.list" && start {
            return Err(ParamError::FileOnly(name.into()));
        }
        if !spec.live && !start {
            return Err(ParamError::ReadOnly(name.into()));
        }
        let t_got = p.value.to_parameter_type();
        if t_got != spec.kind.parameter_type() && !(spec.optional && t_got == ParameterType::NotSet) {
            return Err(ParamError::WrongType {
                name: name.into(),
                expected: kind_phrase(spec),
                got: type_phrase(p.value.to_parameter_type()),
            });
        }
        let place = slot(&mut t, name).ok_or_else(|| ParamError::Unknown(name.into()))?;
        *place = to_value(&p.value);
    }
    let invalid = |source: ConfigError| ParamError::Invalid {
        sets: sets
            .iter()
            .map(|p| format!("{} = {}", p.name, Shown(&p.value)))
            .collect::<Vec<_>>()
            .join(", "),
        source,
    };
    let new: NodeConfig = serde_norway::from_value(t).map_err(|e| invalid(ConfigError::Yaml(e)))?;
    new.validate().map_err(invalid)?;
    if let Some(field) = new.restart_fields_differ(cfg).filter(|_| !start) {
        // Unreachable through the schema (only live fields are written); kept as the guard
        // the YAML reload has.
        return Err(ParamError::ReadOnly(field.into()));
    }
    Ok(new)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::DEFAULT_CONFIG;

    fn cfg() -> NodeConfig {
        NodeConfig::from_yaml(DEFAULT_CONFIG).unwrap()
    }

    fn set(name: &str, value: ParameterValue) -> Vec<Parameter> {
        vec![Parameter {
            name: name.into(),
            value,
        }]
    }

    #[test]
    fn every_field_is_a_parameter_of_the_schema_and_back() {
        let c = cfg();
        let flat = flatten(&c);
        for (name, value) in &flat {
            let s = Spec::find(&c, name).unwrap_or_else(|| panic!("{name} is not in the schema"));
            let t = value.to_parameter_type();
            assert!(
                t == s.kind.parameter_type() || (s.optional && t == ParameterType::NotSet),
                "{name}: {t:?} vs {:?}",
                s.kind
            );
        }
        // Every schema entry is used: per-leg ones once per leg.
        for s in SCHEMA {
            match s.name.strip_prefix("legs.*.") {
                Some(field) => {
                    assert_eq!(
                        flat.iter()
                            .filter(|(n, _)| n.ends_with(&format!(".{field}")) && leg_field(n).is_some())
                            .count(),
                        6,
                        "{}",
                        s.name
                    )
                }
                None => assert!(flat.iter().any(|(n, _)| n == s.name), "{} is not a field", s.name),
            }
        }
        for w in SCHEMA.windows(2) {
            assert!(w[0].name < w[1].name, "{} before {}", w[0].name, w[1].name);
        }
        assert_eq!(get(&c, "legs.list"), Some(ParameterValue::StringArray(c.legs.names())));
        assert_eq!(get(&c, "legs.lf.mu"), Some(ParameterValue::NotSet));
        assert_eq!(get(&c, "allocator.solver.max_iter"), Some(ParameterValue::Integer(50)));
        assert_eq!(
            get(&c, "ros.foot_forces_qos.reliability"),
            Some(ParameterValue::String("reliable".into()))
        );
    }

    /// `use_sim_time` is the field `ros.use_sim_time` (which has no parameter of its own):
    /// its value, and the field a set of it writes.
    #[test]
    fn use_sim_time_is_the_ros_field() {
        let mut c = cfg();
        assert_eq!(get(&c, USE_SIM_TIME), Some(ParameterValue::Boolean(false)));
        c.ros.use_sim_time = true;
        assert_eq!(get(&c, USE_SIM_TIME), Some(ParameterValue::Boolean(true)));
        assert_eq!(get(&c, USE_SIM_TIME_FIELD), None);
        let mut t = tree(&cfg());
        *slot(&mut t, USE_SIM_TIME).unwrap() = to_value(&ParameterValue::Boolean(true));
        let back: NodeConfig = serde_norway::from_value(t).unwrap();
        assert!(back.ros.use_sim_time);
        assert_eq!(Spec::find(&c, USE_SIM_TIME).map(|s| s.live), Some(false));
    }

    /// The schema's live flags are the reload's: a live parameter set to another valid
    /// value needs no restart; a read-only one is refused.
    #[test]
    fn live_flags_follow_the_reload_rules() {
        let c = cfg();
        for (name, value) in flatten(&c) {
            let s = Spec::find(&c, &name).unwrap();
            if !s.live {
                assert!(
                    matches!(apply(&c, &set(&name, value)), Err(ParamError::ReadOnly(_))),
                    "{name}"
                );
                continue;
            }
            let other = match (&value, s.range) {
                (ParameterValue::Boolean(b), _) => ParameterValue::Boolean(!b),
                (ParameterValue::Integer(i), _) => ParameterValue::Integer(i + 1),
                (ParameterValue::Double(d), _) => ParameterValue::Double(d * 0.99),
                (ParameterValue::String(v), _) if name == "allocator.objective" => ParameterValue::String(
                    if v == "min_interaction" {
                        "max_margin"
                    } else {
                        "min_interaction"
                    }
                    .into(),
                ),
                (ParameterValue::NotSet, Range::Float(a, b)) => {
                    ParameterValue::Double(if name.ends_with("normal_max") {
                        140.0
                    } else if name.ends_with("normal_min") {
                        3.0
                    } else {
                        (a + b) / 2.0
                    })
                }
                (v, _) => panic!("{name}: {v:?}"),
            };
            let new = apply(&c, &set(&name, other.clone())).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(get(&new, &name), Some(other), "{name}");
            assert_eq!(diff(&c, &new).len(), 1, "{name}");
        }
    }

    /// The schema's ranges are the validation's: the ends are accepted, just outside refused.
    #[test]
    fn ranges_follow_the_validation() {
        let c = cfg();
        for s in SCHEMA.iter().filter(|s| s.live) {
            let name = s.name.replace('*', "lm");
            let (lo, hi, below, above) = match s.range {
                Range::Float(a, b) => (
                    ParameterValue::Double(a),
                    ParameterValue::Double(b),
                    ParameterValue::Double(a - a.abs().max(1e-300) * 1e-9 - f64::MIN_POSITIVE),
                    ParameterValue::Double(b + b.abs() * 1e-9),
                ),
                Range::Integer(a, b) => (
                    ParameterValue::Integer(a),
                    ParameterValue::Integer(b),
                    ParameterValue::Integer(a - 1),
                    ParameterValue::Integer(b + 1),
                ),
                Range::None => continue,
            };
            // normal_min and normal_max bound each other: move the partner out of the way.
            let partner = |v: f64| -> Vec<Parameter> {
                let (pre, field) = name.rsplit_once('.').unwrap();
                match field {
                    "normal_min" => vec![Parameter {
                        name: format!("{pre}.normal_max"),
                        value: ParameterValue::Double(v.max(150.0)),
                    }],
                    "normal_max" => vec![Parameter {
                        name: format!("{pre}.normal_min"),
                        value: ParameterValue::Double(v.min(2.0)),
                    }],
                    _ => vec![],
                }
            };
            for (v, ok) in [(lo, true), (hi, true), (below, false), (above, false)] {
                let x = match v {
                    ParameterValue::Double(d) => d,
                    ParameterValue::Integer(i) => i as f64,
                    _ => 0.0,
                };
                let mut sets = set(&name, v.clone());
                sets.extend(partner(x.clamp(0.0, 1e8)));
                let r = apply(&c, &sets);
                assert_eq!(
                    r.is_ok(),
                    ok,
                    "{name} = {}: {:?}",
                    Shown(&v),
                    r.err().map(|e| e.to_string())
                );
            }
        }
    }

    #[test]
    fn refusals_name_the_parameter_and_change_nothing() {
        let c = cfg();
        let msg = |sets: &[Parameter]| apply(&c, sets).unwrap_err().to_string();
        let d = ParameterValue::Double;
        assert_eq!(
            msg(&set("legs.defaults.mu", ParameterValue::Integer(1))),
            "legs.defaults.mu is a double, not an integer"
        );
        assert_eq!(
            msg(&set("legs.defaults.mu", ParameterValue::NotSet)),
            "legs.defaults.mu is a double, not not set"
        );
        assert_eq!(
            msg(&set("legs.defaults.mu", d(f64::NAN))),
            "legs.defaults.mu = NaN: legs.list[0] (lf): mu is not finite"
        );
        assert_eq!(
            msg(&set("legs.defaults.mu", d(f64::INFINITY))),
            "legs.defaults.mu = inf: legs.list[0] (lf): mu is not finite"
        );
        assert_eq!(
            msg(&set("legs.defaults.mu", d(f64::NEG_INFINITY))),
            "legs.defaults.mu = -inf: legs.list[0] (lf): mu is not finite"
        );
        assert_eq!(
            msg(&set("legs.defaults.muu", d(0.5))),
            "legs.defaults.muu: no such parameter"
        );
        assert_eq!(msg(&set("legs.xx.mu", d(0.5))), "legs.xx.mu: no such parameter");
        assert_eq!(
            msg(&set("ros.domain_id", ParameterValue::Integer(3))),
            "ros.domain_id is read-only: it needs a restart (change it in the YAML file)"
        );
        assert_eq!(
            msg(&set(USE_SIM_TIME, ParameterValue::Boolean(true))),
            "use_sim_time is read-only: it needs a restart (change it in the YAML file)"
        );
        let atomic = [
            Parameter {
                name: "legs.defaults.mu".into(),
                value: d(0.3),
            },
            Parameter {
                name: "control.hold_ms".into(),
                value: d(-1.0),
            },
        ];
        assert_eq!(
            msg(&atomic),
            "legs.defaults.mu = 0.3, control.hold_ms = -1: control.hold_ms = -1.0 is outside [0.0, 10000.0]"
        );
        let twice = [
            Parameter {
                name: "legs.defaults.mu".into(),
                value: d(0.3),
            },
            Parameter {
                name: "legs.defaults.mu".into(),
                value: d(0.4),
            },
        ];
        assert_eq!(msg(&twice), "legs.defaults.mu is set twice in one request");
        // The objective is a string parameter with two values.
        let objective = |v: &str| set("allocator.objective", ParameterValue::String(v.into()));
        let new = apply(&c, &objective("max_margin")).unwrap();
        assert_eq!(new.allocator.objective, helicoid_qp::Objective::MaxMargin);
        assert_eq!(
            get(&new, "allocator.objective"),
            Some(ParameterValue::String("max_margin".into()))
        );
        let e = msg(&objective("fastest"));
        assert!(
            e.starts_with("allocator.objective = \"fastest\": ") && e.contains("min_interaction"),
            "{e}"
        );
        assert_eq!(
            msg(&set("allocator.margin_weight", d(0.0))),
            "allocator.margin_weight = 0: allocator.margin_weight = 0.0 is outside [0.001, 1000.0]"
        );
        // Cross-field: both ends of the normal range in one request are fine.
        let both = [
            Parameter {
                name: "legs.defaults.normal_min".into(),
                value: d(200.0),
            },
            Parameter {
                name: "legs.defaults.normal_max".into(),
                value: d(300.0),
            },
        ];
        let new = apply(&c, &both).unwrap();
        assert_eq!(
            (new.legs.defaults.normal_min, new.legs.defaults.normal_max),
            (200.0, 300.0)
        );
        assert!(apply(&c, &both[..1]).is_err(), "normal_min above normal_max alone");
    }

    #[test]
    fn leg_overrides_set_and_unset() {
        let c = cfg();
        let new = apply(&c, &set("legs.rm.mu", ParameterValue::Double(0.2))).unwrap();
        assert_eq!(new.legs.list[4].mu, Some(0.2));
        assert_eq!(new.live().unwrap().legs[4].mu, 0.2);
        assert_eq!(new.live().unwrap().legs[3].mu, 0.6);
        let back = apply(&new, &set("legs.rm.mu", ParameterValue::NotSet)).unwrap();
        assert_eq!(back, c);
        let changed = diff(&c, &new);
        assert_eq!(changed.len(), 1);
        assert_eq!(changed[0].name, "legs.rm.mu");
    }

    #[test]
    fn descriptions_carry_unit_range_and_access() {
        let c = cfg();
        let s = Spec::find(&c, "allocator.time_budget_us").unwrap();
        assert_eq!(
            s.text(),
            "time budget of one allocation, both stages; not used when allocator.iteration_budget is set; [10, 1000000] us; live"
        );
        let s = Spec::find(&c, "control.rate_hz").unwrap();
        assert!(
            s.text().ends_with("read-only: change it in the YAML file and restart"),
            "{}",
            s.text()
        );
        assert_eq!(Spec::find(&c, "legs.lf.normal_max").unwrap().name, "legs.*.normal_max");
        assert!(Spec::find(&c, "legs.zz.normal_max").is_none());
    }
}
