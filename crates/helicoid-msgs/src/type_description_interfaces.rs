//! `type_description_interfaces` (ROS 2 Jazzy): the messages of REP 2011's
//! `~/get_type_description` service and its request and response,
//! `type_description_interfaces/srv/GetTypeDescription`, fields in `.msg` order.
//!
//! [`TypeDescriptionMsg::of`] turns one of [`type_description::TypeDescription::ALL`] into
//! the message rcl answers with (referenced types sorted by name, default values included),
//! [`type_sources`] gives the sources rcl sends when asked for them.
//!
//! ```
//! use helicoid_msgs::type_description::TypeDescription;
//! use helicoid_msgs::type_description_interfaces::{type_sources, TypeDescriptionMsg};
//!
//! let pose = TypeDescription::find("geometry_msgs/msg/Pose").unwrap();
//! let msg = TypeDescriptionMsg::of(pose).unwrap();
//! assert_eq!(msg.type_description.type_name, "geometry_msgs/msg/Pose");
//! let names: Vec<_> = msg.referenced_type_descriptions.iter().map(|t| t.type_name.as_str()).collect();
//! assert_eq!(names, ["geometry_msgs/msg/Point", "geometry_msgs/msg/Quaternion"]);
//! assert_eq!(msg.referenced_type_descriptions[1].fields[3].default_value, "1.0");
//! assert_eq!(type_sources(pose).unwrap()[0].encoding, "msg");
//! ```

use serde::{Deserialize, Serialize};

use crate::{ros_message, type_description, type_description::UnknownType};

/// `type_description_interfaces/msg/FieldType`.
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq, Eq)]
pub struct FieldType {
    /// A [`type_description::field_type`] id.
    pub type_id: u8,
    /// Array length or sequence bound, else 0.
    pub capacity: u64,
    /// String bound, else 0.
    pub string_capacity: u64,
    /// `package/msg/Name` of a nested type (`string<=255`), else empty.
    pub nested_type_name: String,
}
ros_message!(FieldType, "type_description_interfaces", "FieldType");

/// `type_description_interfaces/msg/Field`.
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq, Eq)]
pub struct Field {
    /// The field's name.
    pub name: String,
    /// Its type.
    pub r#type: FieldType,
    /// Its default value as text, or empty.
    pub default_value: String,
}
ros_message!(Field, "type_description_interfaces", "Field");

/// `type_description_interfaces/msg/IndividualTypeDescription`.
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq, Eq)]
pub struct IndividualTypeDescription {
    /// `package/msg/Name` (`string<=255`).
    pub type_name: String,
    /// The fields in definition order.
    pub fields: Vec<Field>,
}
ros_message!(
    IndividualTypeDescription,
    "type_description_interfaces",
    "IndividualTypeDescription"
);

/// `type_description_interfaces/msg/TypeDescription`: a type and every type it refers to.
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq, Eq)]
pub struct TypeDescriptionMsg {
    /// The type itself.
    pub type_description: IndividualTypeDescription,
    /// Every type it refers to, directly or not, sorted by name.
    pub referenced_type_descriptions: Vec<IndividualTypeDescription>,
}
ros_message!(TypeDescriptionMsg, "type_description_interfaces", "TypeDescription");

/// `type_description_interfaces/msg/TypeSource`.
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq, Eq)]
pub struct TypeSource {
    /// `package/msg/Name`.
    pub type_name: String,
    /// `msg`, `srv`, `idl` or `implicit`.
    pub encoding: String,
    /// The interface file's text (empty when implicit).
    pub raw_file_contents: String,
}
ros_message!(TypeSource, "type_description_interfaces", "TypeSource");

/// `type_description_interfaces/msg/KeyValue`.
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq, Eq)]
pub struct KeyValue {
    /// Key.
    pub key: String,
    /// Value.
    pub value: String,
}
ros_message!(KeyValue, "type_description_interfaces", "KeyValue");

/// `type_description_interfaces/srv/GetTypeDescription_Request`.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Eq)]
pub struct GetTypeDescriptionRequest {
    /// `package/msg/Name` of the type asked for.
    pub type_name: String,
    /// Its REP 2011 hash, `RIHS01_<64 hex>`.
    pub type_hash: String,
    /// Whether to send the sources too (`.srv` default: true).
    pub include_type_sources: bool,
}
impl ros2_client::Message for GetTypeDescriptionRequest {}

impl Default for GetTypeDescriptionRequest {
    /// As the `.srv` file: `include_type_sources` true.
    fn default() -> Self {
        GetTypeDescriptionRequest {
            type_name: String::new(),
            type_hash: String::new(),
            include_type_sources: true,
        }
    }
}

/// `type_description_interfaces/srv/GetTypeDescription_Response`.
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq, Eq)]
pub struct GetTypeDescriptionResponse {
    /// Whether the type was found.
    pub successful: bool,
    /// Why not, or empty.
    pub failure_reason: String,
    /// The description (empty when not successful).
    pub type_description: TypeDescriptionMsg,
    /// The sources, when asked for.
    pub type_sources: Vec<TypeSource>,
    /// Anything else (rcl sends nothing).
    pub extra_information: Vec<KeyValue>,
}
impl ros2_client::Message for GetTypeDescriptionResponse {}

fn individual(t: &type_description::TypeDescription) -> IndividualTypeDescription {
    IndividualTypeDescription {
        type_name: t.type_name.to_string(),
        fields: t
            .fields
            .iter()
            .map(|f| Field {
                name: f.name.to_string(),
                r#type: FieldType {
                    type_id: f.field_type.type_id,
                    capacity: f.field_type.capacity,
                    string_capacity: f.field_type.string_capacity,
                    nested_type_name: f.field_type.nested_type_name.to_string(),
                },
                default_value: t.default_value(f.name).to_string(),
            })
            .collect(),
    }
}

impl TypeDescriptionMsg {
    /// The message of `t`: itself and every type it refers to (sorted by name), with default
    /// values, as rosidl generates it for rcl's type cache. Not real-time (allocates).
    pub fn of(t: &type_description::TypeDescription) -> Result<TypeDescriptionMsg, UnknownType> {
        Ok(TypeDescriptionMsg {
            type_description: individual(t),
            referenced_type_descriptions: t.referenced()?.into_iter().map(individual).collect(),
        })
    }
}

/// The sources of `t` and of every type it refers to, in that order (the referenced ones
/// sorted by name), as rosidl generates them: an error names a type whose interface file is
/// not carried. Not real-time (allocates).
pub fn type_sources(t: &type_description::TypeDescription) -> Result<Vec<TypeSource>, UnknownType> {
    std::iter::once(t)
        .chain(t.referenced()?)
        .map(|t| {
            let s = t
                .source()
                .ok_or_else(|| UnknownType(format!("{} (its source)", t.type_name)))?;
            Ok(TypeSource {
                type_name: s.type_name.to_string(),
                encoding: s.encoding.to_string(),
                raw_file_contents: s.raw_file_contents.to_string(),
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::type_description::TypeDescription;

    /// The names a struct serialises, in the order serde visits them.
    fn serde_names<T: Serialize>(msg: &T) -> Vec<String> {
        match serde_json::to_value(msg).expect("JSON") {
            serde_json::Value::Object(m) => m.keys().cloned().collect(),
            v => panic!("not a struct: {v}"),
        }
    }

    fn described(type_name: &str) -> Vec<String> {
        let t = TypeDescription::find(type_name).unwrap_or_else(|| panic!("{type_name} is not described"));
        t.fields.iter().map(|f| f.name.to_string()).collect()
    }

    #[test]
    fn every_struct_has_the_fields_of_its_description() {
        let p = "type_description_interfaces/msg/";
        let check = |got: Vec<String>, t: &str| {
            let (mut got, mut want) = (got, described(t));
            got.sort_unstable();
            want.sort_unstable();
            assert_eq!(got, want, "{t}");
        };
        check(serde_names(&FieldType::default()), &format!("{p}FieldType"));
        check(serde_names(&Field::default()), &format!("{p}Field"));
        check(
            serde_names(&IndividualTypeDescription::default()),
            &format!("{p}IndividualTypeDescription"),
        );
        check(
            serde_names(&TypeDescriptionMsg::default()),
            &format!("{p}TypeDescription"),
        );
        check(serde_names(&TypeSource::default()), &format!("{p}TypeSource"));
        check(serde_names(&KeyValue::default()), &format!("{p}KeyValue"));
        let s = "type_description_interfaces/srv/GetTypeDescription";
        check(
            serde_names(&GetTypeDescriptionRequest::default()),
            &format!("{s}_Request"),
        );
        check(
            serde_names(&GetTypeDescriptionResponse::default()),
            &format!("{s}_Response"),
        );
        assert!(GetTypeDescriptionRequest::default().include_type_sources);
    }

    /// The field names of an interface file's text (comments and constants, `T NAME=V`,
    /// skipped; a bound `<=N` in the type is not a constant).
    fn field_names(text: &str) -> Vec<String> {
        text.lines()
            .map(|l| l.split('#').next().unwrap_or("").trim())
            .filter_map(|l| l.split_once(char::is_whitespace))
            .filter(|(_, rest)| !rest.contains('='))
            .map(|(_, rest)| rest.split_whitespace().next().expect("a name").to_string())
            .collect()
    }

    /// Every carried source is the file of its type: the same fields in the same order (a
    /// service's request and response parts those of its `_Request` and `_Response`).
    #[test]
    fn every_source_has_the_fields_of_its_description() {
        let mut seen = 0;
        for t in TypeDescription::ALL {
            let Some(src) = t.source() else {
                assert!(
                    t.type_name.starts_with("rmw_dds_common/"),
                    "{} has no source",
                    t.type_name
                );
                continue;
            };
            match src.encoding {
                "implicit" => assert_eq!(src.raw_file_contents, ""),
                "msg" => assert_eq!(
                    field_names(src.raw_file_contents),
                    described(t.type_name),
                    "{}",
                    t.type_name
                ),
                "srv" => {
                    // The request and the response, split at the `---` line (the first line
                    // when the request is empty, as in lifecycle_msgs/srv/GetState).
                    let text = format!("\n{}", src.raw_file_contents);
                    let (req, resp) = text.split_once("\n---").expect("a .srv file");
                    // rosidl gives an empty structure one member of its own.
                    let fields = |part: &str| match field_names(part) {
                        f if f.is_empty() => vec!["structure_needs_at_least_one_member".to_string()],
                        f => f,
                    };
                    assert_eq!(
                        fields(req),
                        described(&format!("{}_Request", t.type_name)),
                        "{}",
                        t.type_name
                    );
                    assert_eq!(
                        fields(resp),
                        described(&format!("{}_Response", t.type_name)),
                        "{}",
                        t.type_name
                    );
                }
                e => panic!("{}: encoding {e}", t.type_name),
            }
            seen += 1;
        }
        assert_eq!(seen, TypeDescription::ALL.len() - 3);
    }

    #[test]
    fn descriptions_carry_default_values() {
        let t = TypeDescription::find("geometry_msgs/msg/Quaternion").unwrap();
        let msg = TypeDescriptionMsg::of(t).unwrap();
        let d: Vec<_> = msg
            .type_description
            .fields
            .iter()
            .map(|f| f.default_value.as_str())
            .collect();
        assert_eq!(d, ["0.0", "0.0", "0.0", "1.0"]);
        let t = TypeDescription::find("type_description_interfaces/srv/GetTypeDescription_Request").unwrap();
        assert_eq!(t.default_value("include_type_sources"), "True");
        assert_eq!(t.default_value("type_name"), "");
        let src = type_sources(TypeDescription::find("rcl_interfaces/srv/GetParameters").unwrap()).unwrap();
        assert_eq!(src.len(), 7);
    }
}
