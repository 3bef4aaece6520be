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
//! the same messages. Each parameter's type, range, access and description are its row of
//! the configuration table ([`helicoid_config::schema::FIELDS`]); this module translates
//! between that table, the YAML tree and ros2-client's parameter values. Pure functions, no
//! DDS: [`crate::live`] applies the result, [`crate::ros`] serves it.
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

use helicoid_config::schema::{self, Field, Kind, FIELDS};

use crate::config::{ConfigError, NodeConfig};

/// The ROS 2 parameter type of a field's kind.
pub fn parameter_type(kind: Kind) -> ParameterType {
    match kind {
        Kind::Bool => ParameterType::Bool,
        Kind::Integer => ParameterType::Integer,
        Kind::Double => ParameterType::Double,
        Kind::String => ParameterType::String,
        Kind::StringArray => ParameterType::StringArray,
    }
}

/// The name of the parameter every ROS 2 node has; helicoid's is the field
/// `ros.use_sim_time` (read-only: it needs a restart), which has no parameter of its own.
pub const USE_SIM_TIME: &str = "use_sim_time";

/// The parameter rclpy and rclcpp nodes have (read-only) to switch `~/get_type_description`
/// off; helicoid's is the field `ros.start_type_description_service`.
pub const START_TYPE_DESCRIPTION_SERVICE: &str = "start_type_description_service";

/// The field of parameter `name` (a leg's override matches `legs.*.<field>` when the leg
/// exists in `cfg`).
pub fn find(cfg: &NodeConfig, name: &str) -> Option<&'static Field> {
    schema::field_of_parameter(name, &cfg.legs.names())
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

fn kind_phrase(s: &Field) -> String {
    let t = type_phrase(parameter_type(s.kind));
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
    cfg.tree()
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
                } else if let Some(f) = FIELDS.iter().find(|f| !f.parameter.is_empty() && f.name == name) {
                    out.push((f.parameter.into(), to_parameter(v)));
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
    if let Some((leg, field)) = schema::leg_field(name) {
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
    let name = FIELDS.iter().find(|f| f.parameter == name).map_or(name, |f| f.name);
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
    let running = tree(cfg);
    let mut t = running.clone();
    for (k, p) in sets.iter().enumerate() {
        let name = p.name.as_str();
        if sets[..k].iter().any(|q| q.name == name) {
            return Err(ParamError::Duplicate(name.into()));
        }
        let spec = find(cfg, name).ok_or_else(|| ParamError::Unknown(name.into()))?;
        if name == "legs.list" && start {
            return Err(ParamError::FileOnly(name.into()));
        }
        if !spec.is_live() && !start {
            return Err(ParamError::ReadOnly(name.into()));
        }
        let t_got = p.value.to_parameter_type();
        if t_got != parameter_type(spec.kind) && !(spec.optional && t_got == ParameterType::NotSet) {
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
    let new: NodeConfig = serde_norway::from_value(t.clone()).map_err(|e| invalid(ConfigError::Yaml(e)))?;
    // `t` is the tree `new` was deserialised from: the table's checks read it.
    new.validate_tree(&t).map_err(invalid)?;
    if let Some(field) = schema::first_restart_difference(&t, &running).filter(|_| !start) {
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
    use helicoid_config::schema::Range;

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
            let s = find(&c, name).unwrap_or_else(|| panic!("{name} is not in the schema"));
            let t = value.to_parameter_type();
            assert!(
                t == parameter_type(s.kind) || (s.optional && t == ParameterType::NotSet),
                "{name}: {t:?} vs {:?}",
                s.kind
            );
        }
        // Every schema entry is used: per-leg ones once per leg.
        for s in FIELDS {
            match s.name.strip_prefix("legs.*.") {
                Some(field) => {
                    assert_eq!(
                        flat.iter()
                            .filter(|(n, _)| n.ends_with(&format!(".{field}")) && schema::leg_field(n).is_some())
                            .count(),
                        6,
                        "{}",
                        s.name
                    )
                }
                None => assert!(
                    flat.iter().any(|(n, _)| n == s.parameter_name()),
                    "{} is not a field",
                    s.name
                ),
            }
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
        assert_eq!(get(&c, "ros.use_sim_time"), None);
        let mut t = tree(&cfg());
        *slot(&mut t, USE_SIM_TIME).unwrap() = to_value(&ParameterValue::Boolean(true));
        let back: NodeConfig = serde_norway::from_value(t).unwrap();
        assert!(back.ros.use_sim_time);
        assert_eq!(find(&c, USE_SIM_TIME).map(|s| s.is_live()), Some(false));
    }

    /// The table's live flags are the reload's and the loop's: a live parameter set to
    /// another valid value needs no restart and changes the live snapshot; a read-only one
    /// is refused.
    #[test]
    fn live_flags_follow_the_reload_rules() {
        let c = cfg();
        for (name, value) in flatten(&c) {
            let s = find(&c, &name).unwrap();
            if !s.is_live() {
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
            // Every live field of the table reaches the loop: the live snapshot changes.
            assert_ne!(new.live().unwrap(), c.live().unwrap(), "{name} is live but not in Live");
        }
    }

    /// The schema's ranges are the validation's: the ends are accepted, just outside refused.
    #[test]
    fn ranges_follow_the_validation() {
        // Every field with a range, restart-only ones included (set as at start).
        let c = cfg();
        for s in FIELDS {
            let name = s.parameter_name().replace('*', "lm");
            let double = |a: f64, b: f64| {
                let up = a.abs().max(b.abs()).max(1e-300) * 1e-9;
                (
                    ParameterValue::Double(a),
                    ParameterValue::Double(b),
                    ParameterValue::Double(a - a.abs().max(1e-300) * 1e-9 - f64::MIN_POSITIVE),
                    ParameterValue::Double(b + b.abs() * 1e-9),
                    up,
                )
            };
            let cases = match s.range {
                Range::Float(a, b) => {
                    let (lo, hi, below, above, _) = double(a, b);
                    [(lo, true), (hi, true), (below, false), (above, false)]
                }
                Range::AboveFloat(a, b) => {
                    let (lo, hi, _, above, up) = double(a, b);
                    [
                        (lo, false),
                        (hi, true),
                        (ParameterValue::Double(a + up), true),
                        (above, false),
                    ]
                }
                Range::Integer(a, b) => [
                    (ParameterValue::Integer(a), true),
                    (ParameterValue::Integer(b), true),
                    (ParameterValue::Integer(a - 1), false),
                    (ParameterValue::Integer(b + 1), false),
                ],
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
            for (v, ok) in cases {
                let x = match v {
                    ParameterValue::Double(d) => d,
                    ParameterValue::Integer(i) => i as f64,
                    _ => 0.0,
                };
                let mut sets = set(&name, v.clone());
                sets.extend(partner(x.clamp(0.0, 1e8)));
                let r = apply_start(&c, &sets);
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
        let s = find(&c, "allocator.time_budget_us").unwrap();
        assert_eq!(
            s.text(),
            "time budget of one allocation, both stages; not used when allocator.iteration_budget is set; [10, 1000000] us; live"
        );
        let s = find(&c, "control.rate_hz").unwrap();
        assert!(
            s.text().ends_with("read-only: change it in the YAML file and restart"),
            "{}",
            s.text()
        );
        assert_eq!(find(&c, "legs.lf.normal_max").unwrap().name, "legs.*.normal_max");
        assert!(find(&c, "legs.zz.normal_max").is_none());
    }
}
