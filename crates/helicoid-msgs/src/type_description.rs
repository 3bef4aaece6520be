//! REP 2011 type descriptions and their RIHS01 type hashes.
//!
//! Since Iron, every ROS 2 endpoint announces the hash of its type in its DDS USER_DATA as
//! `typehash=RIHS01_<64 hex digits>;`, and tools show it (`ros2 topic info -v`, rclpy's
//! `get_publishers_info_by_topic`). The hash is the SHA-256 of the type's description (its
//! fields, and those of every type it refers to) written as JSON exactly as
//! `rosidl_generator_type_description` writes it; default values are not part of it.
//!
//! [`TypeDescription::ALL`] describes every type helicoid's node puts on an endpoint, and
//! every type those refer to, after the ROS 2 **Jazzy** definitions: `helicoid_msgs` (from
//! `ros/helicoid_msgs/msg`), the standard messages of this crate, `lifecycle_msgs` (the
//! managed-node topic and services with their request, response and event types),
//! `rcl_interfaces` (`/rosout`,
//! `/parameter_events`, the six parameter services with their request, response and event
//! types), `rmw_dds_common` (`ros_discovery_info`) and `service_msgs`. The tests compare
//! each hash with the one rosidl generates from the same definitions.
//!
//! ```
//! use helicoid_msgs::type_description::TypeDescription;
//!
//! let header = TypeDescription::find("std_msgs/msg/Header").unwrap();
//! let hash = header.hash().unwrap();
//! assert_eq!(
//!     hash.to_string(),
//!     "RIHS01_f49fb3ae2cf070f793645ff749683ac6b06203e41c891e17701b1cb597ce6a01"
//! );
//! assert_eq!(hash.user_data(), format!("typehash={hash};"));
//! ```

use std::fmt;

use sha2::{Digest, Sha256};

/// `type_description_interfaces/msg/FieldType` ids of the base types. An array of a base
/// type adds [`ARRAY`], a bounded sequence
/// [`BOUNDED_SEQUENCE`], an unbounded sequence
/// [`UNBOUNDED_SEQUENCE`].
pub mod field_type {
    /// A nested message type.
    pub const NESTED_TYPE: u8 = 1;
    /// `int8`.
    pub const INT8: u8 = 2;
    /// `uint8`.
    pub const UINT8: u8 = 3;
    /// `int16`.
    pub const INT16: u8 = 4;
    /// `uint16`.
    pub const UINT16: u8 = 5;
    /// `int32`.
    pub const INT32: u8 = 6;
    /// `uint32`.
    pub const UINT32: u8 = 7;
    /// `int64`.
    pub const INT64: u8 = 8;
    /// `uint64`.
    pub const UINT64: u8 = 9;
    /// `float32`.
    pub const FLOAT: u8 = 10;
    /// `float64`.
    pub const DOUBLE: u8 = 11;
    /// `bool`.
    pub const BOOLEAN: u8 = 15;
    /// `byte`.
    pub const BYTE: u8 = 16;
    /// `string`.
    pub const STRING: u8 = 17;
    /// `string<=N`.
    pub const BOUNDED_STRING: u8 = 21;
    /// Offset of a fixed-size array `T[N]`.
    pub const ARRAY: u8 = 48;
    /// Offset of a bounded sequence `T[<=N]`.
    pub const BOUNDED_SEQUENCE: u8 = 96;
    /// Offset of an unbounded sequence `T[]`.
    pub const UNBOUNDED_SEQUENCE: u8 = 144;
}

use field_type::*;

/// The type of a field (`type_description_interfaces/msg/FieldType`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FieldType {
    /// A [`field_type`] id.
    pub type_id: u8,
    /// Length of an array, bound of a bounded sequence, else 0.
    pub capacity: u64,
    /// Bound of a bounded string, else 0.
    pub string_capacity: u64,
    /// `package/msg/Name` of a nested type, else empty.
    pub nested_type_name: &'static str,
}

/// A field (`type_description_interfaces/msg/Field`, without its default value).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Field {
    /// The field's name.
    pub name: &'static str,
    /// Its type.
    pub field_type: FieldType,
}

/// One type (`type_description_interfaces/msg/IndividualTypeDescription`): its name and its
/// fields in definition order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TypeDescription {
    /// `package/msg/Name` or `package/srv/Name` (and `_Request`, `_Response`, `_Event`).
    pub type_name: &'static str,
    /// The fields, in `.msg` order.
    pub fields: &'static [Field],
}

/// A type named in a description that [`TypeDescription::ALL`] does not describe.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("no type description for {0} (helicoid_msgs::type_description describes the types helicoid uses)")]
pub struct UnknownType(pub String);

/// A REP 2011 type hash, version 1 (`RIHS01`): the SHA-256 of a type description.
/// Display: `RIHS01_` and 64 lowercase hex digits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct TypeHash(pub [u8; 32]);

impl fmt::Display for TypeHash {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("RIHS01_")?;
        for b in self.0 {
            write!(f, "{b:02x}")?;
        }
        Ok(())
    }
}

impl TypeHash {
    /// The USER_DATA of an endpoint of this type, as ROS 2 (rmw_dds_common) writes it:
    /// `typehash=RIHS01_<hex>;`.
    pub fn user_data(&self) -> String {
        format!("typehash={self};")
    }
}

impl TypeDescription {
    /// The description of `type_name` (`package/msg/Name`), if it is one of [`Self::ALL`].
    pub fn find(type_name: &str) -> Option<&'static TypeDescription> {
        Self::ALL.iter().find(|t| t.type_name == type_name)
    }

    /// Every type this one refers to, directly or through others, sorted by name (each once).
    pub fn referenced(&self) -> Result<Vec<&'static TypeDescription>, UnknownType> {
        let mut found: Vec<&'static TypeDescription> = Vec::new();
        let mut todo: Vec<&'static str> = self.nested_names().collect();
        while let Some(name) = todo.pop() {
            if name == self.type_name || found.iter().any(|t| t.type_name == name) {
                continue;
            }
            let t = Self::find(name).ok_or_else(|| UnknownType(name.to_string()))?;
            found.push(t);
            todo.extend(t.nested_names());
        }
        found.sort_by_key(|t| t.type_name);
        Ok(found)
    }

    fn nested_names(&self) -> impl Iterator<Item = &'static str> + '_ {
        self.fields
            .iter()
            .map(|f| f.field_type.nested_type_name)
            .filter(|n| !n.is_empty())
    }

    /// The RIHS01 hash: SHA-256 of [`Self::hash_input`].
    pub fn hash(&self) -> Result<TypeHash, UnknownType> {
        Ok(TypeHash(Sha256::digest(self.hash_input()?.as_bytes()).into()))
    }

    /// The JSON that the hash is taken of, byte for byte as rosidl writes it (Python's
    /// `json.dumps(..., separators=(', ', ': '))` of `{"type_description": ...,
    /// "referenced_type_descriptions": [...]}`, without default values).
    pub fn hash_input(&self) -> Result<String, UnknownType> {
        let mut s = String::with_capacity(4096);
        s.push_str("{\"type_description\": ");
        self.write_json(&mut s);
        s.push_str(", \"referenced_type_descriptions\": [");
        for (i, t) in self.referenced()?.iter().enumerate() {
            if i > 0 {
                s.push_str(", ");
            }
            t.write_json(&mut s);
        }
        s.push_str("]}");
        Ok(s)
    }

    fn write_json(&self, s: &mut String) {
        use std::fmt::Write;
        // Names are ROS identifiers ([A-Za-z0-9_/]): nothing to escape.
        let _ = write!(s, "{{\"type_name\": \"{}\", \"fields\": [", self.type_name);
        for (i, f) in self.fields.iter().enumerate() {
            if i > 0 {
                s.push_str(", ");
            }
            let t = &f.field_type;
            let _ = write!(
                s,
                "{{\"name\": \"{}\", \"type\": {{\"type_id\": {}, \"capacity\": {}, \
                 \"string_capacity\": {}, \"nested_type_name\": \"{}\"}}}}",
                f.name, t.type_id, t.capacity, t.string_capacity, t.nested_type_name
            );
        }
        s.push_str("]}");
    }
}

/// The source of a type as rosidl's type support hands it to rcl's type cache
/// (`type_description_interfaces/msg/TypeSource`): the interface file (`msg`, `srv`), its
/// text without its last newline (one: a file ending in a blank line keeps one); a service's `_Request`, `_Response` and `_Event` types
/// are `implicit`, with no text.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TypeSource {
    /// `package/msg/Name` or `package/srv/Name`.
    pub type_name: &'static str,
    /// `msg`, `srv` or `implicit`.
    pub encoding: &'static str,
    /// The file's text (empty when implicit).
    pub raw_file_contents: &'static str,
}

/// Default values of fields as rosidl's type description carries them (`default_value`,
/// Python's text of the value: `0.0`, `True`), for every described field with one;
/// `(type, field, value)`. Not part of the hash.
const DEFAULT_VALUES: &[(&str, &str, &str)] = &[
    ("geometry_msgs/msg/Quaternion", "x", "0.0"),
    ("geometry_msgs/msg/Quaternion", "y", "0.0"),
    ("geometry_msgs/msg/Quaternion", "z", "0.0"),
    ("geometry_msgs/msg/Quaternion", "w", "1.0"),
    ("rcl_interfaces/msg/ParameterDescriptor", "read_only", "False"),
    ("rcl_interfaces/msg/ParameterDescriptor", "dynamic_typing", "False"),
    ("type_description_interfaces/msg/FieldType", "type_id", "0"),
    (
        "type_description_interfaces/srv/GetTypeDescription_Request",
        "include_type_sources",
        "True",
    ),
];

/// The interface files of every described type that has one (`.msg`, `.srv`), verbatim from
/// the ROS 2 Jazzy packages (`ros_sources/`) and from `ros/helicoid_msgs`, sorted by name.
const SOURCES: &[(&str, &str)] = &[
    (
        "builtin_interfaces/msg/Duration",
        include_str!("../ros_sources/builtin_interfaces/msg/Duration.msg"),
    ),
    (
        "builtin_interfaces/msg/Time",
        include_str!("../ros_sources/builtin_interfaces/msg/Time.msg"),
    ),
    (
        "diagnostic_msgs/msg/DiagnosticArray",
        include_str!("../ros_sources/diagnostic_msgs/msg/DiagnosticArray.msg"),
    ),
    (
        "diagnostic_msgs/msg/DiagnosticStatus",
        include_str!("../ros_sources/diagnostic_msgs/msg/DiagnosticStatus.msg"),
    ),
    (
        "diagnostic_msgs/msg/KeyValue",
        include_str!("../ros_sources/diagnostic_msgs/msg/KeyValue.msg"),
    ),
    (
        "geometry_msgs/msg/Point",
        include_str!("../ros_sources/geometry_msgs/msg/Point.msg"),
    ),
    (
        "geometry_msgs/msg/Pose",
        include_str!("../ros_sources/geometry_msgs/msg/Pose.msg"),
    ),
    (
        "geometry_msgs/msg/Quaternion",
        include_str!("../ros_sources/geometry_msgs/msg/Quaternion.msg"),
    ),
    (
        "geometry_msgs/msg/Vector3",
        include_str!("../ros_sources/geometry_msgs/msg/Vector3.msg"),
    ),
    (
        "geometry_msgs/msg/Wrench",
        include_str!("../ros_sources/geometry_msgs/msg/Wrench.msg"),
    ),
    (
        "helicoid_msgs/msg/ContactForce",
        include_str!("../../../ros/helicoid_msgs/msg/ContactForce.msg"),
    ),
    (
        "helicoid_msgs/msg/FootForces",
        include_str!("../../../ros/helicoid_msgs/msg/FootForces.msg"),
    ),
    (
        "lifecycle_msgs/msg/State",
        include_str!("../ros_sources/lifecycle_msgs/msg/State.msg"),
    ),
    (
        "lifecycle_msgs/msg/Transition",
        include_str!("../ros_sources/lifecycle_msgs/msg/Transition.msg"),
    ),
    (
        "lifecycle_msgs/msg/TransitionDescription",
        include_str!("../ros_sources/lifecycle_msgs/msg/TransitionDescription.msg"),
    ),
    (
        "lifecycle_msgs/msg/TransitionEvent",
        include_str!("../ros_sources/lifecycle_msgs/msg/TransitionEvent.msg"),
    ),
    (
        "lifecycle_msgs/srv/ChangeState",
        include_str!("../ros_sources/lifecycle_msgs/srv/ChangeState.srv"),
    ),
    (
        "lifecycle_msgs/srv/GetAvailableStates",
        include_str!("../ros_sources/lifecycle_msgs/srv/GetAvailableStates.srv"),
    ),
    (
        "lifecycle_msgs/srv/GetAvailableTransitions",
        include_str!("../ros_sources/lifecycle_msgs/srv/GetAvailableTransitions.srv"),
    ),
    (
        "lifecycle_msgs/srv/GetState",
        include_str!("../ros_sources/lifecycle_msgs/srv/GetState.srv"),
    ),
    (
        "rcl_interfaces/msg/FloatingPointRange",
        include_str!("../ros_sources/rcl_interfaces/msg/FloatingPointRange.msg"),
    ),
    (
        "rcl_interfaces/msg/IntegerRange",
        include_str!("../ros_sources/rcl_interfaces/msg/IntegerRange.msg"),
    ),
    (
        "rcl_interfaces/msg/ListParametersResult",
        include_str!("../ros_sources/rcl_interfaces/msg/ListParametersResult.msg"),
    ),
    (
        "rcl_interfaces/msg/Log",
        include_str!("../ros_sources/rcl_interfaces/msg/Log.msg"),
    ),
    (
        "rcl_interfaces/msg/Parameter",
        include_str!("../ros_sources/rcl_interfaces/msg/Parameter.msg"),
    ),
    (
        "rcl_interfaces/msg/ParameterDescriptor",
        include_str!("../ros_sources/rcl_interfaces/msg/ParameterDescriptor.msg"),
    ),
    (
        "rcl_interfaces/msg/ParameterEvent",
        include_str!("../ros_sources/rcl_interfaces/msg/ParameterEvent.msg"),
    ),
    (
        "rcl_interfaces/msg/ParameterValue",
        include_str!("../ros_sources/rcl_interfaces/msg/ParameterValue.msg"),
    ),
    (
        "rcl_interfaces/msg/SetParametersResult",
        include_str!("../ros_sources/rcl_interfaces/msg/SetParametersResult.msg"),
    ),
    (
        "rcl_interfaces/srv/DescribeParameters",
        include_str!("../ros_sources/rcl_interfaces/srv/DescribeParameters.srv"),
    ),
    (
        "rcl_interfaces/srv/GetParameterTypes",
        include_str!("../ros_sources/rcl_interfaces/srv/GetParameterTypes.srv"),
    ),
    (
        "rcl_interfaces/srv/GetParameters",
        include_str!("../ros_sources/rcl_interfaces/srv/GetParameters.srv"),
    ),
    (
        "rcl_interfaces/srv/ListParameters",
        include_str!("../ros_sources/rcl_interfaces/srv/ListParameters.srv"),
    ),
    (
        "rcl_interfaces/srv/SetParameters",
        include_str!("../ros_sources/rcl_interfaces/srv/SetParameters.srv"),
    ),
    (
        "rcl_interfaces/srv/SetParametersAtomically",
        include_str!("../ros_sources/rcl_interfaces/srv/SetParametersAtomically.srv"),
    ),
    (
        "rosgraph_msgs/msg/Clock",
        include_str!("../ros_sources/rosgraph_msgs/msg/Clock.msg"),
    ),
    (
        "sensor_msgs/msg/CompressedImage",
        include_str!("../ros_sources/sensor_msgs/msg/CompressedImage.msg"),
    ),
    (
        "service_msgs/msg/ServiceEventInfo",
        include_str!("../ros_sources/service_msgs/msg/ServiceEventInfo.msg"),
    ),
    (
        "std_msgs/msg/ColorRGBA",
        include_str!("../ros_sources/std_msgs/msg/ColorRGBA.msg"),
    ),
    (
        "std_msgs/msg/Header",
        include_str!("../ros_sources/std_msgs/msg/Header.msg"),
    ),
    (
        "type_description_interfaces/msg/Field",
        include_str!("../ros_sources/type_description_interfaces/msg/Field.msg"),
    ),
    (
        "type_description_interfaces/msg/FieldType",
        include_str!("../ros_sources/type_description_interfaces/msg/FieldType.msg"),
    ),
    (
        "type_description_interfaces/msg/IndividualTypeDescription",
        include_str!("../ros_sources/type_description_interfaces/msg/IndividualTypeDescription.msg"),
    ),
    (
        "type_description_interfaces/msg/KeyValue",
        include_str!("../ros_sources/type_description_interfaces/msg/KeyValue.msg"),
    ),
    (
        "type_description_interfaces/msg/TypeDescription",
        include_str!("../ros_sources/type_description_interfaces/msg/TypeDescription.msg"),
    ),
    (
        "type_description_interfaces/msg/TypeSource",
        include_str!("../ros_sources/type_description_interfaces/msg/TypeSource.msg"),
    ),
    (
        "type_description_interfaces/srv/GetTypeDescription",
        include_str!("../ros_sources/type_description_interfaces/srv/GetTypeDescription.srv"),
    ),
    (
        "visualization_msgs/msg/Marker",
        include_str!("../ros_sources/visualization_msgs/msg/Marker.msg"),
    ),
    (
        "visualization_msgs/msg/MarkerArray",
        include_str!("../ros_sources/visualization_msgs/msg/MarkerArray.msg"),
    ),
    (
        "visualization_msgs/msg/MeshFile",
        include_str!("../ros_sources/visualization_msgs/msg/MeshFile.msg"),
    ),
    (
        "visualization_msgs/msg/UVCoordinate",
        include_str!("../ros_sources/visualization_msgs/msg/UVCoordinate.msg"),
    ),
];

impl TypeDescription {
    /// The default value of field `field` as the type description carries it: empty when
    /// the field has none.
    pub fn default_value(&self, field: &str) -> &'static str {
        DEFAULT_VALUES
            .iter()
            .find(|(t, f, _)| *t == self.type_name && *f == field)
            .map_or("", |(_, _, v)| v)
    }

    /// The type's source (`None` for a type whose interface file is not carried here).
    pub fn source(&self) -> Option<TypeSource> {
        let implicit = self.type_name.contains("/srv/")
            && ["_Request", "_Response", "_Event"]
                .iter()
                .any(|s| self.type_name.ends_with(s));
        if implicit {
            return Some(TypeSource {
                type_name: self.type_name,
                encoding: "implicit",
                raw_file_contents: "",
            });
        }
        let (_, text) = SOURCES.iter().find(|(t, _)| *t == self.type_name)?;
        Some(TypeSource {
            type_name: self.type_name,
            encoding: if self.type_name.contains("/srv/") { "srv" } else { "msg" },
            raw_file_contents: text.strip_suffix('\n').unwrap_or(text),
        })
    }
}

/// The hash of the type `type_name` (`package/msg/Name` or `package/srv/Name`).
pub fn type_hash(type_name: &str) -> Result<TypeHash, UnknownType> {
    TypeDescription::find(type_name)
        .ok_or_else(|| UnknownType(type_name.to_string()))?
        .hash()
}

/// The DDS type name ROS 2 gives a type on the wire: `pkg/msg/T` is `pkg::msg::dds_::T_`,
/// a service's request `pkg/srv/S_Request` is `pkg::srv::dds_::S_Request_`. `None` for a
/// name that is not `package/kind/Name`.
pub fn dds_type_name(type_name: &str) -> Option<String> {
    let mut parts = type_name.splitn(3, '/');
    match (parts.next(), parts.next(), parts.next()) {
        (Some(pkg), Some(kind), Some(name)) if !pkg.is_empty() && !kind.is_empty() && !name.is_empty() => {
            Some(format!("{pkg}::{kind}::dds_::{name}_"))
        }
        _ => None,
    }
}

/// The USER_DATA type hash of every described type under its DDS type name, as ROS 2's
/// rmw implementations announce them: an endpoint carries the hash of its own type (a
/// topic its message type; a service's request reader and reply writer the service's
/// `_Request` and `_Response` types).
pub fn endpoint_type_hashes() -> Result<Vec<(String, TypeHash)>, UnknownType> {
    TypeDescription::ALL
        .iter()
        .filter_map(|t| dds_type_name(t.type_name).map(|n| (n, t)))
        .map(|(n, t)| Ok((n, t.hash()?)))
        .collect()
}

const fn f(name: &'static str, field_type: FieldType) -> Field {
    Field { name, field_type }
}

const fn ty(type_name: &'static str, fields: &'static [Field]) -> TypeDescription {
    TypeDescription { type_name, fields }
}

const fn scalar(type_id: u8) -> FieldType {
    FieldType {
        type_id,
        capacity: 0,
        string_capacity: 0,
        nested_type_name: "",
    }
}

const fn array(type_id: u8, capacity: u64) -> FieldType {
    FieldType {
        type_id: type_id + ARRAY,
        capacity,
        ..scalar(0)
    }
}

const fn sequence(type_id: u8) -> FieldType {
    scalar(type_id + UNBOUNDED_SEQUENCE)
}

const fn bounded_string(string_capacity: u64) -> FieldType {
    FieldType {
        string_capacity,
        ..scalar(BOUNDED_STRING)
    }
}

const fn nested(name: &'static str) -> FieldType {
    FieldType {
        nested_type_name: name,
        ..scalar(NESTED_TYPE)
    }
}

const fn nested_bounded(name: &'static str, capacity: u64) -> FieldType {
    FieldType {
        type_id: NESTED_TYPE + BOUNDED_SEQUENCE,
        capacity,
        ..nested(name)
    }
}

const fn nested_sequence(name: &'static str) -> FieldType {
    FieldType {
        type_id: NESTED_TYPE + UNBOUNDED_SEQUENCE,
        ..nested(name)
    }
}

impl TypeDescription {
    /// Every type described, sorted by name.
    pub const ALL: &'static [TypeDescription] = &[
        ty(
            "builtin_interfaces/msg/Duration",
            &[f("sec", scalar(INT32)), f("nanosec", scalar(UINT32))],
        ),
        ty(
            "builtin_interfaces/msg/Time",
            &[f("sec", scalar(INT32)), f("nanosec", scalar(UINT32))],
        ),
        ty(
            "diagnostic_msgs/msg/DiagnosticArray",
            &[
                f("header", nested("std_msgs/msg/Header")),
                f("status", nested_sequence("diagnostic_msgs/msg/DiagnosticStatus")),
            ],
        ),
        ty(
            "diagnostic_msgs/msg/DiagnosticStatus",
            &[
                f("level", scalar(BYTE)),
                f("name", scalar(STRING)),
                f("message", scalar(STRING)),
                f("hardware_id", scalar(STRING)),
                f("values", nested_sequence("diagnostic_msgs/msg/KeyValue")),
            ],
        ),
        ty(
            "diagnostic_msgs/msg/KeyValue",
            &[f("key", scalar(STRING)), f("value", scalar(STRING))],
        ),
        ty(
            "geometry_msgs/msg/Point",
            &[f("x", scalar(DOUBLE)), f("y", scalar(DOUBLE)), f("z", scalar(DOUBLE))],
        ),
        ty(
            "geometry_msgs/msg/Pose",
            &[
                f("position", nested("geometry_msgs/msg/Point")),
                f("orientation", nested("geometry_msgs/msg/Quaternion")),
            ],
        ),
        ty(
            "geometry_msgs/msg/Quaternion",
            &[
                f("x", scalar(DOUBLE)),
                f("y", scalar(DOUBLE)),
                f("z", scalar(DOUBLE)),
                f("w", scalar(DOUBLE)),
            ],
        ),
        ty(
            "geometry_msgs/msg/Vector3",
            &[f("x", scalar(DOUBLE)), f("y", scalar(DOUBLE)), f("z", scalar(DOUBLE))],
        ),
        ty(
            "geometry_msgs/msg/Wrench",
            &[
                f("force", nested("geometry_msgs/msg/Vector3")),
                f("torque", nested("geometry_msgs/msg/Vector3")),
            ],
        ),
        ty(
            "helicoid_msgs/msg/ContactForce",
            &[
                f("name", scalar(STRING)),
                f("position", nested("geometry_msgs/msg/Point")),
                f("force", nested("geometry_msgs/msg/Vector3")),
                f("equilibrating", nested("geometry_msgs/msg/Vector3")),
                f("interaction", nested("geometry_msgs/msg/Vector3")),
                f("in_contact", scalar(BOOLEAN)),
                f("normal_force", scalar(DOUBLE)),
                f("friction_utilization", scalar(DOUBLE)),
                f("has_leg", scalar(BOOLEAN)),
                f("joint_torques", array(DOUBLE, 3)),
                f("torque_utilization", scalar(DOUBLE)),
                f("torque_limited", scalar(BOOLEAN)),
            ],
        ),
        ty(
            "helicoid_msgs/msg/FootForces",
            &[
                f("header", nested("std_msgs/msg/Header")),
                f("input_sequence", scalar(UINT64)),
                f("input_stamp", nested("builtin_interfaces/msg/Time")),
                f("status", scalar(UINT8)),
                f("fallback", scalar(UINT8)),
                f("contacts", nested_sequence("helicoid_msgs/msg/ContactForce")),
                f("residual", nested("geometry_msgs/msg/Wrench")),
                f("iterations", scalar(UINT32)),
                f("solve_time_us", scalar(DOUBLE)),
                f("screw_axis_direction", nested("geometry_msgs/msg/Vector3")),
                f("screw_axis_point", nested("geometry_msgs/msg/Point")),
                f("screw_pitch", scalar(DOUBLE)),
                f("screw_magnitude", scalar(DOUBLE)),
                f("screw_translation", scalar(BOOLEAN)),
            ],
        ),
        ty(
            "lifecycle_msgs/msg/State",
            &[f("id", scalar(UINT8)), f("label", scalar(STRING))],
        ),
        ty(
            "lifecycle_msgs/msg/Transition",
            &[f("id", scalar(UINT8)), f("label", scalar(STRING))],
        ),
        ty(
            "lifecycle_msgs/msg/TransitionDescription",
            &[
                f("transition", nested("lifecycle_msgs/msg/Transition")),
                f("start_state", nested("lifecycle_msgs/msg/State")),
                f("goal_state", nested("lifecycle_msgs/msg/State")),
            ],
        ),
        ty(
            "lifecycle_msgs/msg/TransitionEvent",
            &[
                f("timestamp", scalar(UINT64)),
                f("transition", nested("lifecycle_msgs/msg/Transition")),
                f("start_state", nested("lifecycle_msgs/msg/State")),
                f("goal_state", nested("lifecycle_msgs/msg/State")),
            ],
        ),
        ty(
            "lifecycle_msgs/srv/ChangeState",
            &[
                f("request_message", nested("lifecycle_msgs/srv/ChangeState_Request")),
                f("response_message", nested("lifecycle_msgs/srv/ChangeState_Response")),
                f("event_message", nested("lifecycle_msgs/srv/ChangeState_Event")),
            ],
        ),
        ty(
            "lifecycle_msgs/srv/ChangeState_Event",
            &[
                f("info", nested("service_msgs/msg/ServiceEventInfo")),
                f("request", nested_bounded("lifecycle_msgs/srv/ChangeState_Request", 1)),
                f("response", nested_bounded("lifecycle_msgs/srv/ChangeState_Response", 1)),
            ],
        ),
        ty(
            "lifecycle_msgs/srv/ChangeState_Request",
            &[f("transition", nested("lifecycle_msgs/msg/Transition"))],
        ),
        ty(
            "lifecycle_msgs/srv/ChangeState_Response",
            &[f("success", scalar(BOOLEAN))],
        ),
        ty(
            "lifecycle_msgs/srv/GetAvailableStates",
            &[
                f(
                    "request_message",
                    nested("lifecycle_msgs/srv/GetAvailableStates_Request"),
                ),
                f(
                    "response_message",
                    nested("lifecycle_msgs/srv/GetAvailableStates_Response"),
                ),
                f("event_message", nested("lifecycle_msgs/srv/GetAvailableStates_Event")),
            ],
        ),
        ty(
            "lifecycle_msgs/srv/GetAvailableStates_Event",
            &[
                f("info", nested("service_msgs/msg/ServiceEventInfo")),
                f(
                    "request",
                    nested_bounded("lifecycle_msgs/srv/GetAvailableStates_Request", 1),
                ),
                f(
                    "response",
                    nested_bounded("lifecycle_msgs/srv/GetAvailableStates_Response", 1),
                ),
            ],
        ),
        ty(
            "lifecycle_msgs/srv/GetAvailableStates_Request",
            &[f("structure_needs_at_least_one_member", scalar(UINT8))],
        ),
        ty(
            "lifecycle_msgs/srv/GetAvailableStates_Response",
            &[f("available_states", nested_sequence("lifecycle_msgs/msg/State"))],
        ),
        ty(
            "lifecycle_msgs/srv/GetAvailableTransitions",
            &[
                f(
                    "request_message",
                    nested("lifecycle_msgs/srv/GetAvailableTransitions_Request"),
                ),
                f(
                    "response_message",
                    nested("lifecycle_msgs/srv/GetAvailableTransitions_Response"),
                ),
                f(
                    "event_message",
                    nested("lifecycle_msgs/srv/GetAvailableTransitions_Event"),
                ),
            ],
        ),
        ty(
            "lifecycle_msgs/srv/GetAvailableTransitions_Event",
            &[
                f("info", nested("service_msgs/msg/ServiceEventInfo")),
                f(
                    "request",
                    nested_bounded("lifecycle_msgs/srv/GetAvailableTransitions_Request", 1),
                ),
                f(
                    "response",
                    nested_bounded("lifecycle_msgs/srv/GetAvailableTransitions_Response", 1),
                ),
            ],
        ),
        ty(
            "lifecycle_msgs/srv/GetAvailableTransitions_Request",
            &[f("structure_needs_at_least_one_member", scalar(UINT8))],
        ),
        ty(
            "lifecycle_msgs/srv/GetAvailableTransitions_Response",
            &[f(
                "available_transitions",
                nested_sequence("lifecycle_msgs/msg/TransitionDescription"),
            )],
        ),
        ty(
            "lifecycle_msgs/srv/GetState",
            &[
                f("request_message", nested("lifecycle_msgs/srv/GetState_Request")),
                f("response_message", nested("lifecycle_msgs/srv/GetState_Response")),
                f("event_message", nested("lifecycle_msgs/srv/GetState_Event")),
            ],
        ),
        ty(
            "lifecycle_msgs/srv/GetState_Event",
            &[
                f("info", nested("service_msgs/msg/ServiceEventInfo")),
                f("request", nested_bounded("lifecycle_msgs/srv/GetState_Request", 1)),
                f("response", nested_bounded("lifecycle_msgs/srv/GetState_Response", 1)),
            ],
        ),
        ty(
            "lifecycle_msgs/srv/GetState_Request",
            &[f("structure_needs_at_least_one_member", scalar(UINT8))],
        ),
        ty(
            "lifecycle_msgs/srv/GetState_Response",
            &[f("current_state", nested("lifecycle_msgs/msg/State"))],
        ),
        ty(
            "rcl_interfaces/msg/FloatingPointRange",
            &[
                f("from_value", scalar(DOUBLE)),
                f("to_value", scalar(DOUBLE)),
                f("step", scalar(DOUBLE)),
            ],
        ),
        ty(
            "rcl_interfaces/msg/IntegerRange",
            &[
                f("from_value", scalar(INT64)),
                f("to_value", scalar(INT64)),
                f("step", scalar(UINT64)),
            ],
        ),
        ty(
            "rcl_interfaces/msg/ListParametersResult",
            &[f("names", sequence(STRING)), f("prefixes", sequence(STRING))],
        ),
        ty(
            "rcl_interfaces/msg/Log",
            &[
                f("stamp", nested("builtin_interfaces/msg/Time")),
                f("level", scalar(UINT8)),
                f("name", scalar(STRING)),
                f("msg", scalar(STRING)),
                f("file", scalar(STRING)),
                f("function", scalar(STRING)),
                f("line", scalar(UINT32)),
            ],
        ),
        ty(
            "rcl_interfaces/msg/Parameter",
            &[
                f("name", scalar(STRING)),
                f("value", nested("rcl_interfaces/msg/ParameterValue")),
            ],
        ),
        ty(
            "rcl_interfaces/msg/ParameterDescriptor",
            &[
                f("name", scalar(STRING)),
                f("type", scalar(UINT8)),
                f("description", scalar(STRING)),
                f("additional_constraints", scalar(STRING)),
                f("read_only", scalar(BOOLEAN)),
                f("dynamic_typing", scalar(BOOLEAN)),
                f(
                    "floating_point_range",
                    nested_bounded("rcl_interfaces/msg/FloatingPointRange", 1),
                ),
                f("integer_range", nested_bounded("rcl_interfaces/msg/IntegerRange", 1)),
            ],
        ),
        ty(
            "rcl_interfaces/msg/ParameterEvent",
            &[
                f("stamp", nested("builtin_interfaces/msg/Time")),
                f("node", scalar(STRING)),
                f("new_parameters", nested_sequence("rcl_interfaces/msg/Parameter")),
                f("changed_parameters", nested_sequence("rcl_interfaces/msg/Parameter")),
                f("deleted_parameters", nested_sequence("rcl_interfaces/msg/Parameter")),
            ],
        ),
        ty(
            "rcl_interfaces/msg/ParameterValue",
            &[
                f("type", scalar(UINT8)),
                f("bool_value", scalar(BOOLEAN)),
                f("integer_value", scalar(INT64)),
                f("double_value", scalar(DOUBLE)),
                f("string_value", scalar(STRING)),
                f("byte_array_value", sequence(BYTE)),
                f("bool_array_value", sequence(BOOLEAN)),
                f("integer_array_value", sequence(INT64)),
                f("double_array_value", sequence(DOUBLE)),
                f("string_array_value", sequence(STRING)),
            ],
        ),
        ty(
            "rcl_interfaces/msg/SetParametersResult",
            &[f("successful", scalar(BOOLEAN)), f("reason", scalar(STRING))],
        ),
        ty(
            "rcl_interfaces/srv/DescribeParameters",
            &[
                f(
                    "request_message",
                    nested("rcl_interfaces/srv/DescribeParameters_Request"),
                ),
                f(
                    "response_message",
                    nested("rcl_interfaces/srv/DescribeParameters_Response"),
                ),
                f("event_message", nested("rcl_interfaces/srv/DescribeParameters_Event")),
            ],
        ),
        ty(
            "rcl_interfaces/srv/DescribeParameters_Event",
            &[
                f("info", nested("service_msgs/msg/ServiceEventInfo")),
                f(
                    "request",
                    nested_bounded("rcl_interfaces/srv/DescribeParameters_Request", 1),
                ),
                f(
                    "response",
                    nested_bounded("rcl_interfaces/srv/DescribeParameters_Response", 1),
                ),
            ],
        ),
        ty(
            "rcl_interfaces/srv/DescribeParameters_Request",
            &[f("names", sequence(STRING))],
        ),
        ty(
            "rcl_interfaces/srv/DescribeParameters_Response",
            &[f(
                "descriptors",
                nested_sequence("rcl_interfaces/msg/ParameterDescriptor"),
            )],
        ),
        ty(
            "rcl_interfaces/srv/GetParameterTypes",
            &[
                f(
                    "request_message",
                    nested("rcl_interfaces/srv/GetParameterTypes_Request"),
                ),
                f(
                    "response_message",
                    nested("rcl_interfaces/srv/GetParameterTypes_Response"),
                ),
                f("event_message", nested("rcl_interfaces/srv/GetParameterTypes_Event")),
            ],
        ),
        ty(
            "rcl_interfaces/srv/GetParameterTypes_Event",
            &[
                f("info", nested("service_msgs/msg/ServiceEventInfo")),
                f(
                    "request",
                    nested_bounded("rcl_interfaces/srv/GetParameterTypes_Request", 1),
                ),
                f(
                    "response",
                    nested_bounded("rcl_interfaces/srv/GetParameterTypes_Response", 1),
                ),
            ],
        ),
        ty(
            "rcl_interfaces/srv/GetParameterTypes_Request",
            &[f("names", sequence(STRING))],
        ),
        ty(
            "rcl_interfaces/srv/GetParameterTypes_Response",
            &[f("types", sequence(UINT8))],
        ),
        ty(
            "rcl_interfaces/srv/GetParameters",
            &[
                f("request_message", nested("rcl_interfaces/srv/GetParameters_Request")),
                f("response_message", nested("rcl_interfaces/srv/GetParameters_Response")),
                f("event_message", nested("rcl_interfaces/srv/GetParameters_Event")),
            ],
        ),
        ty(
            "rcl_interfaces/srv/GetParameters_Event",
            &[
                f("info", nested("service_msgs/msg/ServiceEventInfo")),
                f("request", nested_bounded("rcl_interfaces/srv/GetParameters_Request", 1)),
                f(
                    "response",
                    nested_bounded("rcl_interfaces/srv/GetParameters_Response", 1),
                ),
            ],
        ),
        ty(
            "rcl_interfaces/srv/GetParameters_Request",
            &[f("names", sequence(STRING))],
        ),
        ty(
            "rcl_interfaces/srv/GetParameters_Response",
            &[f("values", nested_sequence("rcl_interfaces/msg/ParameterValue"))],
        ),
        ty(
            "rcl_interfaces/srv/ListParameters",
            &[
                f("request_message", nested("rcl_interfaces/srv/ListParameters_Request")),
                f("response_message", nested("rcl_interfaces/srv/ListParameters_Response")),
                f("event_message", nested("rcl_interfaces/srv/ListParameters_Event")),
            ],
        ),
        ty(
            "rcl_interfaces/srv/ListParameters_Event",
            &[
                f("info", nested("service_msgs/msg/ServiceEventInfo")),
                f(
                    "request",
                    nested_bounded("rcl_interfaces/srv/ListParameters_Request", 1),
                ),
                f(
                    "response",
                    nested_bounded("rcl_interfaces/srv/ListParameters_Response", 1),
                ),
            ],
        ),
        ty(
            "rcl_interfaces/srv/ListParameters_Request",
            &[f("prefixes", sequence(STRING)), f("depth", scalar(UINT64))],
        ),
        ty(
            "rcl_interfaces/srv/ListParameters_Response",
            &[f("result", nested("rcl_interfaces/msg/ListParametersResult"))],
        ),
        ty(
            "rcl_interfaces/srv/SetParameters",
            &[
                f("request_message", nested("rcl_interfaces/srv/SetParameters_Request")),
                f("response_message", nested("rcl_interfaces/srv/SetParameters_Response")),
                f("event_message", nested("rcl_interfaces/srv/SetParameters_Event")),
            ],
        ),
        ty(
            "rcl_interfaces/srv/SetParametersAtomically",
            &[
                f(
                    "request_message",
                    nested("rcl_interfaces/srv/SetParametersAtomically_Request"),
                ),
                f(
                    "response_message",
                    nested("rcl_interfaces/srv/SetParametersAtomically_Response"),
                ),
                f(
                    "event_message",
                    nested("rcl_interfaces/srv/SetParametersAtomically_Event"),
                ),
            ],
        ),
        ty(
            "rcl_interfaces/srv/SetParametersAtomically_Event",
            &[
                f("info", nested("service_msgs/msg/ServiceEventInfo")),
                f(
                    "request",
                    nested_bounded("rcl_interfaces/srv/SetParametersAtomically_Request", 1),
                ),
                f(
                    "response",
                    nested_bounded("rcl_interfaces/srv/SetParametersAtomically_Response", 1),
                ),
            ],
        ),
        ty(
            "rcl_interfaces/srv/SetParametersAtomically_Request",
            &[f("parameters", nested_sequence("rcl_interfaces/msg/Parameter"))],
        ),
        ty(
            "rcl_interfaces/srv/SetParametersAtomically_Response",
            &[f("result", nested("rcl_interfaces/msg/SetParametersResult"))],
        ),
        ty(
            "rcl_interfaces/srv/SetParameters_Event",
            &[
                f("info", nested("service_msgs/msg/ServiceEventInfo")),
                f("request", nested_bounded("rcl_interfaces/srv/SetParameters_Request", 1)),
                f(
                    "response",
                    nested_bounded("rcl_interfaces/srv/SetParameters_Response", 1),
                ),
            ],
        ),
        ty(
            "rcl_interfaces/srv/SetParameters_Request",
            &[f("parameters", nested_sequence("rcl_interfaces/msg/Parameter"))],
        ),
        ty(
            "rcl_interfaces/srv/SetParameters_Response",
            &[f("results", nested_sequence("rcl_interfaces/msg/SetParametersResult"))],
        ),
        ty("rmw_dds_common/msg/Gid", &[f("data", array(UINT8, 16))]),
        ty(
            "rmw_dds_common/msg/NodeEntitiesInfo",
            &[
                f("node_namespace", bounded_string(256)),
                f("node_name", bounded_string(256)),
                f("reader_gid_seq", nested_sequence("rmw_dds_common/msg/Gid")),
                f("writer_gid_seq", nested_sequence("rmw_dds_common/msg/Gid")),
            ],
        ),
        ty(
            "rmw_dds_common/msg/ParticipantEntitiesInfo",
            &[
                f("gid", nested("rmw_dds_common/msg/Gid")),
                f(
                    "node_entities_info_seq",
                    nested_sequence("rmw_dds_common/msg/NodeEntitiesInfo"),
                ),
            ],
        ),
        ty(
            "rosgraph_msgs/msg/Clock",
            &[f("clock", nested("builtin_interfaces/msg/Time"))],
        ),
        ty(
            "sensor_msgs/msg/CompressedImage",
            &[
                f("header", nested("std_msgs/msg/Header")),
                f("format", scalar(STRING)),
                f("data", sequence(UINT8)),
            ],
        ),
        ty(
            "service_msgs/msg/ServiceEventInfo",
            &[
                f("event_type", scalar(UINT8)),
                f("stamp", nested("builtin_interfaces/msg/Time")),
                f("client_gid", array(UINT8, 16)),
                f("sequence_number", scalar(INT64)),
            ],
        ),
        ty(
            "std_msgs/msg/ColorRGBA",
            &[
                f("r", scalar(FLOAT)),
                f("g", scalar(FLOAT)),
                f("b", scalar(FLOAT)),
                f("a", scalar(FLOAT)),
            ],
        ),
        ty(
            "std_msgs/msg/Header",
            &[
                f("stamp", nested("builtin_interfaces/msg/Time")),
                f("frame_id", scalar(STRING)),
            ],
        ),
        ty(
            "type_description_interfaces/msg/Field",
            &[
                f("name", scalar(STRING)),
                f("type", nested("type_description_interfaces/msg/FieldType")),
                f("default_value", scalar(STRING)),
            ],
        ),
        ty(
            "type_description_interfaces/msg/FieldType",
            &[
                f("type_id", scalar(UINT8)),
                f("capacity", scalar(UINT64)),
                f("string_capacity", scalar(UINT64)),
                f("nested_type_name", bounded_string(255)),
            ],
        ),
        ty(
            "type_description_interfaces/msg/IndividualTypeDescription",
            &[
                f("type_name", bounded_string(255)),
                f("fields", nested_sequence("type_description_interfaces/msg/Field")),
            ],
        ),
        ty(
            "type_description_interfaces/msg/KeyValue",
            &[f("key", scalar(STRING)), f("value", scalar(STRING))],
        ),
        ty(
            "type_description_interfaces/msg/TypeDescription",
            &[
                f(
                    "type_description",
                    nested("type_description_interfaces/msg/IndividualTypeDescription"),
                ),
                f(
                    "referenced_type_descriptions",
                    nested_sequence("type_description_interfaces/msg/IndividualTypeDescription"),
                ),
            ],
        ),
        ty(
            "type_description_interfaces/msg/TypeSource",
            &[
                f("type_name", scalar(STRING)),
                f("encoding", scalar(STRING)),
                f("raw_file_contents", scalar(STRING)),
            ],
        ),
        ty(
            "type_description_interfaces/srv/GetTypeDescription",
            &[
                f(
                    "request_message",
                    nested("type_description_interfaces/srv/GetTypeDescription_Request"),
                ),
                f(
                    "response_message",
                    nested("type_description_interfaces/srv/GetTypeDescription_Response"),
                ),
                f(
                    "event_message",
                    nested("type_description_interfaces/srv/GetTypeDescription_Event"),
                ),
            ],
        ),
        ty(
            "type_description_interfaces/srv/GetTypeDescription_Event",
            &[
                f("info", nested("service_msgs/msg/ServiceEventInfo")),
                f(
                    "request",
                    nested_bounded("type_description_interfaces/srv/GetTypeDescription_Request", 1),
                ),
                f(
                    "response",
                    nested_bounded("type_description_interfaces/srv/GetTypeDescription_Response", 1),
                ),
            ],
        ),
        ty(
            "type_description_interfaces/srv/GetTypeDescription_Request",
            &[
                f("type_name", scalar(STRING)),
                f("type_hash", scalar(STRING)),
                f("include_type_sources", scalar(BOOLEAN)),
            ],
        ),
        ty(
            "type_description_interfaces/srv/GetTypeDescription_Response",
            &[
                f("successful", scalar(BOOLEAN)),
                f("failure_reason", scalar(STRING)),
                f(
                    "type_description",
                    nested("type_description_interfaces/msg/TypeDescription"),
                ),
                f(
                    "type_sources",
                    nested_sequence("type_description_interfaces/msg/TypeSource"),
                ),
                f(
                    "extra_information",
                    nested_sequence("type_description_interfaces/msg/KeyValue"),
                ),
            ],
        ),
        ty(
            "visualization_msgs/msg/Marker",
            &[
                f("header", nested("std_msgs/msg/Header")),
                f("ns", scalar(STRING)),
                f("id", scalar(INT32)),
                f("type", scalar(INT32)),
                f("action", scalar(INT32)),
                f("pose", nested("geometry_msgs/msg/Pose")),
                f("scale", nested("geometry_msgs/msg/Vector3")),
                f("color", nested("std_msgs/msg/ColorRGBA")),
                f("lifetime", nested("builtin_interfaces/msg/Duration")),
                f("frame_locked", scalar(BOOLEAN)),
                f("points", nested_sequence("geometry_msgs/msg/Point")),
                f("colors", nested_sequence("std_msgs/msg/ColorRGBA")),
                f("texture_resource", scalar(STRING)),
                f("texture", nested("sensor_msgs/msg/CompressedImage")),
                f("uv_coordinates", nested_sequence("visualization_msgs/msg/UVCoordinate")),
                f("text", scalar(STRING)),
                f("mesh_resource", scalar(STRING)),
                f("mesh_file", nested("visualization_msgs/msg/MeshFile")),
                f("mesh_use_embedded_materials", scalar(BOOLEAN)),
            ],
        ),
        ty(
            "visualization_msgs/msg/MarkerArray",
            &[f("markers", nested_sequence("visualization_msgs/msg/Marker"))],
        ),
        ty(
            "visualization_msgs/msg/MeshFile",
            &[f("filename", scalar(STRING)), f("data", sequence(UINT8))],
        ),
        ty(
            "visualization_msgs/msg/UVCoordinate",
            &[f("u", scalar(FLOAT)), f("v", scalar(FLOAT))],
        ),
    ];
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{
        builtin_interfaces::{Duration, Time},
        diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue},
        geometry_msgs::{Point, Pose, Quaternion, Vector3, Wrench},
        sensor_msgs::CompressedImage,
        std_msgs::{ColorRGBA, Header},
        visualization_msgs::{Marker, MarkerArray, MeshFile, UVCoordinate},
        ContactForce, FootForces, RosMessage,
    };

    #[test]
    fn every_type_is_described_once_in_order_and_its_references_resolve() {
        for w in TypeDescription::ALL.windows(2) {
            assert!(
                w[0].type_name < w[1].type_name,
                "{} before {}",
                w[0].type_name,
                w[1].type_name
            );
        }
        for t in TypeDescription::ALL {
            let refs = t.referenced().unwrap_or_else(|e| panic!("{}: {e}", t.type_name));
            assert!(refs.iter().all(|r| r.type_name != t.type_name));
            assert!(t.hash().is_ok());
        }
    }

    #[test]
    fn default_values_name_described_fields() {
        for (t, field, _) in DEFAULT_VALUES {
            let desc = TypeDescription::find(t).unwrap_or_else(|| panic!("{t}"));
            assert!(desc.fields.iter().any(|f| f.name == *field), "{t}.{field}");
        }
        assert_eq!(
            TypeDescription::find("std_msgs/msg/Header")
                .unwrap()
                .default_value("frame_id"),
            ""
        );
    }

    #[test]
    fn unknown_types_are_named() {
        assert_eq!(
            type_hash("nav_msgs/msg/Odometry"),
            Err(UnknownType("nav_msgs/msg/Odometry".into()))
        );
        static BROKEN: TypeDescription = ty("x/msg/A", &[f("b", nested("x/msg/Missing"))]);
        assert_eq!(BROKEN.hash(), Err(UnknownType("x/msg/Missing".into())));
    }

    #[test]
    fn endpoints_carry_their_own_types_hash() {
        let all = endpoint_type_hashes().unwrap();
        let get = |dds: &str| all.iter().find(|(n, _)| n == dds).map(|(_, h)| *h);
        assert_eq!(
            get("rcl_interfaces::srv::dds_::SetParameters_Request_"),
            Some(type_hash("rcl_interfaces/srv/SetParameters_Request").unwrap())
        );
        assert_eq!(
            get("rcl_interfaces::srv::dds_::SetParameters_Response_"),
            Some(type_hash("rcl_interfaces/srv/SetParameters_Response").unwrap())
        );
        assert_eq!(
            get("helicoid_msgs::msg::dds_::FootForces_"),
            Some(type_hash("helicoid_msgs/msg/FootForces").unwrap())
        );
        assert_eq!(all.len(), TypeDescription::ALL.len());
    }

    #[test]
    fn dds_type_names_of_messages_and_services() {
        assert_eq!(
            dds_type_name("helicoid_msgs/msg/FootForces").as_deref(),
            Some("helicoid_msgs::msg::dds_::FootForces_")
        );
        assert_eq!(
            dds_type_name("rcl_interfaces/srv/GetParameters_Request").as_deref(),
            Some("rcl_interfaces::srv::dds_::GetParameters_Request_")
        );
        assert_eq!(dds_type_name("FootForces"), None);
        assert_eq!(dds_type_name("a//b"), None);
    }

    /// The helicoid_msgs descriptions are the .msg files of `ros/helicoid_msgs`, field for
    /// field (constants are not fields).
    #[test]
    fn helicoid_msgs_descriptions_follow_the_msg_files() {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../ros/helicoid_msgs/msg");
        let mut seen = 0;
        for entry in std::fs::read_dir(dir).expect("ros/helicoid_msgs/msg") {
            let path = entry.expect("a directory entry").path();
            let Some(stem) = path.file_stem().and_then(|s| s.to_str()) else {
                continue;
            };
            if path.extension().and_then(|e| e.to_str()) != Some("msg") {
                continue;
            }
            let text = std::fs::read_to_string(&path).expect("a .msg file");
            let want: Vec<(String, FieldType)> = text
                .lines()
                .map(|l| l.split('#').next().unwrap_or("").trim())
                .filter(|l| !l.is_empty() && !l.contains('='))
                .map(|l| {
                    let (t, name) = l.split_once(char::is_whitespace).expect("type and name");
                    (name.trim().to_string(), msg_field_type(t))
                })
                .collect();
            let desc = TypeDescription::find(&format!("helicoid_msgs/msg/{stem}"))
                .unwrap_or_else(|| panic!("{stem} is not described"));
            let got: Vec<(String, FieldType)> =
                desc.fields.iter().map(|f| (f.name.to_string(), f.field_type)).collect();
            assert_eq!(got, want, "{stem}");
            seen += 1;
        }
        assert_eq!(seen, 2);
    }

    /// The field type of a .msg type token, for the types helicoid_msgs uses.
    fn msg_field_type(t: &str) -> FieldType {
        // A fixed-size array `T[N]` of a base type.
        if let Some((base, n)) = t.strip_suffix(']').and_then(|r| r.split_once('[')) {
            if !n.is_empty() {
                let FieldType { type_id, .. } = msg_field_type(base);
                assert!(type_id < NESTED_TYPE + ARRAY && type_id != NESTED_TYPE, "{t}");
                return array(type_id, n.parse().expect("an array length"));
            }
        }
        let (base, seq) = match t.strip_suffix("[]") {
            Some(b) => (b, true),
            None => (t, false),
        };
        let id = match base {
            "bool" => Some(BOOLEAN),
            "uint8" => Some(UINT8),
            "uint32" => Some(UINT32),
            "uint64" => Some(UINT64),
            "float64" => Some(DOUBLE),
            "string" => Some(STRING),
            _ => None,
        };
        let nested_name = |b: &str| match b.split_once('/') {
            Some((pkg, name)) => TypeDescription::find(&format!("{pkg}/msg/{name}")),
            None => TypeDescription::find(&format!("helicoid_msgs/msg/{b}")),
        };
        match (id, seq) {
            (Some(id), false) => scalar(id),
            (Some(id), true) => sequence(id),
            (None, false) => nested(nested_name(base).expect(t).type_name),
            (None, true) => nested_sequence(nested_name(base).expect(t).type_name),
        }
    }

    /// The names a message struct serialises, in the order serde visits them.
    fn serde_field_names<T: serde::Serialize>(msg: &T) -> Vec<String> {
        match serde_json::to_value(msg).expect("JSON") {
            serde_json::Value::Object(m) => m.keys().cloned().collect(),
            v => panic!("not a struct: {v}"),
        }
    }

    fn check<T: RosMessage + serde::Serialize + Default>() {
        let desc =
            TypeDescription::find(&T::ros_type()).unwrap_or_else(|| panic!("{} is not described", T::ros_type()));
        let mut want: Vec<&str> = desc.fields.iter().map(|f| f.name).collect();
        let mut got = serde_field_names(&T::default());
        // serde's own name for a Rust keyword (`r#type`) is the ROS name.
        want.sort_unstable();
        got.sort_unstable();
        assert_eq!(got, want, "{}", T::ros_type());
        assert!(T::type_hash().is_ok());
    }

    #[test]
    fn every_message_struct_has_the_fields_of_its_description() {
        check::<Time>();
        check::<Duration>();
        check::<Header>();
        check::<ColorRGBA>();
        check::<Point>();
        check::<Vector3>();
        check::<Quaternion>();
        check::<Pose>();
        check::<Wrench>();
        check::<KeyValue>();
        check::<DiagnosticStatus>();
        check::<DiagnosticArray>();
        check::<CompressedImage>();
        check::<UVCoordinate>();
        check::<MeshFile>();
        check::<Marker>();
        check::<MarkerArray>();
        check::<ContactForce>();
        check::<FootForces>();
        check::<crate::rosgraph_msgs::Clock>();
    }

    /// The lifecycle types' hashes, as rosidl generated them for Jazzy's lifecycle_msgs 2.0.3
    /// (its installed `msg/*.json`, `srv/*.json`); the test of `tests/test_msgs_cdr.py`
    /// compares every described type with rosidl's.
    #[test]
    fn lifecycle_hashes_are_rosidls() {
        use crate::lifecycle_msgs::{State, Transition, TransitionDescription, TransitionEvent};
        check::<State>();
        check::<Transition>();
        check::<TransitionDescription>();
        check::<TransitionEvent>();
        for (t, h) in [
            (
                "lifecycle_msgs/msg/TransitionEvent",
                "RIHS01_d5f8873a2f0146498f812d7885c7327ce27e463d36811d8792f35ee38c0d6c38",
            ),
            (
                "lifecycle_msgs/msg/State",
                "RIHS01_dd2d02b82f3ebc858e53c431b1e6e91f3ffc71436fc81d0715214ac6ee2107a0",
            ),
            (
                "lifecycle_msgs/srv/ChangeState_Request",
                "RIHS01_d74c6f524e14cade7b67e7297190360ed749264af300524fc1456f27cc2a553a",
            ),
            (
                "lifecycle_msgs/srv/ChangeState_Response",
                "RIHS01_e1ddfed0271fefe63767aa71561926e4d9eac0f1ddf9e71a8873eb46b36deac2",
            ),
            (
                "lifecycle_msgs/srv/GetState",
                "RIHS01_800a0a5aae599782b02932de0caf563f6dc4e7e94b794eadde075ba2cbef9795",
            ),
            (
                "lifecycle_msgs/srv/GetState_Request",
                "RIHS01_77a9c844e7975f15bc2221e8bbebafc4d118afb78c7f7071eef91f83f940f2f6",
            ),
        ] {
            assert_eq!(type_hash(t).unwrap().to_string(), h, "{t}");
        }
    }
}
