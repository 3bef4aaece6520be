//! Writes fixed samples of helicoid's messages, serialised as RustDDS puts them on the wire,
//! as JSON on stdout, for the cross-check against an independent CDR implementation
//! (`tests/test_msgs_cdr.py`, which uses rosbags).
//!
//! ```text
//! cargo run --release -p helicoid-msgs --example dump_cdr > samples.json
//! ```
//!
//! Output (one JSON object):
//! * `encapsulation_header`: hex of the 4-byte header every payload starts with;
//! * `types`: every message type of the crate with its ROS and DDS type names and its REP 2011
//!   type hash;
//! * `type_hashes`: `{ros_type: "RIHS01_..."}` of every type `type_description` describes
//!   (the crate's messages and the rcl_interfaces, rmw_dds_common and service_msgs types the
//!   node's endpoints carry), for the comparison with the hashes rosidl generates;
//! * `constants`: the integer constants of FootForces (`STATUS_*` then `FALLBACK_*`, the
//!   `.msg` order), DiagnosticStatus and Marker;
//! * `samples`: `{name, ros_type, value, field_types, cdr_hex}`, where `value` is the message
//!   as JSON with the keys in struct field order (so the order can be checked too),
//!   `field_types` the same tree with each primitive replaced by its ROS type (`"float64"`,
//!   `"uint32"`, `"string"`...) as the Rust struct serialises it, and `cdr_hex` the serialized
//!   payload (header + little-endian CDR) in hex.
//!
//! `field_types` exists because equal bytes do not prove equal types: a `uint32` followed by
//! padding encodes a small value exactly like a `uint16` followed by more padding.

use helicoid_msgs::{
    builtin_interfaces::{Duration, Time},
    cdr,
    diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue},
    geometry_msgs::{Point, Pose, Quaternion, Vector3, Wrench},
    sensor_msgs::CompressedImage,
    std_msgs::{ColorRGBA, Header},
    type_description::TypeDescription,
    visualization_msgs::{Marker, MarkerArray, MeshFile, UVCoordinate},
    ContactForce, FootForces, RosMessage,
};

/// A three-foot sample with varied values; names of different lengths move the alignment
/// of the following fields.
fn foot_forces() -> FootForces {
    FootForces {
        header: Header::new(Time::new(1_754_000_123, 456_789_012), "base_link"),
        input_sequence: 9_007_199_254_740_993, // 2^53 + 1: exact only as an integer
        input_stamp: Time::new(1_754_000_123, 455_000_001),
        status: FootForces::STATUS_TIMEOUT,
        fallback: FootForces::FALLBACK_WARM,
        contacts: vec![
            ContactForce {
                name: "lf".into(),
                position: Point::new(0.21, 0.135, -0.287),
                force: Vector3::new(-1.25, 3.5, 48.125),
                equilibrating: Vector3::new(-0.75, 2.0, 47.5),
                interaction: Vector3::new(-0.5, 1.5, 0.625),
                in_contact: true,
                normal_force: 47.903_118_2,
                friction_utilization: 0.081_234_567_890_123,
                // A leg: tau = -J^T F, one joint at its limit.
                has_leg: true,
                joint_torques: [-0.812_5, 4.999_999_5, -2.25e-3],
                torque_utilization: 0.999_999_9,
                torque_limited: true,
            },
            ContactForce {
                name: "right_middle".into(),
                position: Point::new(0.0, -0.19, -0.301),
                force: Vector3::new(0.0, 0.0, 0.0),
                equilibrating: Vector3::new(1e-300, -0.0, 2.5e-7),
                interaction: Vector3::new(-1e-300, 0.0, -2.5e-7),
                in_contact: false,
                normal_force: 0.0,
                friction_utilization: 0.0,
                // In swing with a leg: the torques are zero.
                has_leg: true,
                joint_torques: [0.0, -0.0, 0.0],
                torque_utilization: 0.0,
                torque_limited: false,
            },
            ContactForce {
                name: "left_hind_foot_x".into(),
                position: Point::new(-0.2099, 0.141, -0.2903),
                force: Vector3::new(2.75, -4.0625, 39.1),
                equilibrating: Vector3::new(2.5, -4.0, 40.0),
                interaction: Vector3::new(0.25, -0.0625, -0.9),
                in_contact: true,
                normal_force: 39.377,
                friction_utilization: 0.987_654_321,
                has_leg: false,
                joint_torques: [0.0; 3],
                torque_utilization: 0.0,
                torque_limited: false,
            },
        ],
        residual: Wrench {
            force: Vector3::new(1.5e-13, -2.25e-14, 0.0),
            torque: Vector3::new(-3.0e-15, 7.0e-16, -1.0e-14),
        },
        iterations: 17,
        solve_time_us: 42.375,
        screw_axis_direction: Vector3::new(
            0.267_261_241_912_424_4,
            -0.534_522_483_824_848_8,
            0.801_783_725_737_273_2,
        ),
        screw_axis_point: Point::new(0.0123, -0.0456, 0.0789),
        screw_pitch: -0.003_125,
        screw_magnitude: 12.75,
        screw_translation: false,
    }
}

/// A message before any input: no contacts, pure translation.
fn foot_forces_no_input() -> FootForces {
    FootForces {
        header: Header::new(Time::new(5, 1), "b"),
        status: FootForces::STATUS_NO_INPUT,
        screw_translation: true,
        ..Default::default()
    }
}

fn diagnostic_array() -> DiagnosticArray {
    DiagnosticArray {
        header: Header::new(Time::new(1_754_000_124, 7), ""),
        status: vec![
            DiagnosticStatus {
                level: DiagnosticStatus::OK,
                name: "helicoid: force allocation".into(),
                message: "solved".into(),
                hardware_id: "".into(),
                values: vec![
                    KeyValue::new("solve time p50 (us)", "31.2"),
                    KeyValue::new("solve time p99 (us)", "68.0"),
                    KeyValue::new("fast path share", "0.93"),
                ],
            },
            DiagnosticStatus {
                level: DiagnosticStatus::WARN,
                name: "helicoid: input".into(),
                message: "input late".into(),
                hardware_id: "imu0".into(),
                values: vec![KeyValue::new("age (ms)", "12")],
            },
            DiagnosticStatus {
                level: DiagnosticStatus::STALE,
                name: "x".into(),
                message: String::new(),
                hardware_id: String::new(),
                values: vec![],
            },
        ],
    }
}

fn marker_array() -> MarkerArray {
    let stamp = Time::new(1_754_000_125, 999_999_999);
    MarkerArray {
        markers: vec![
            Marker {
                header: Header::new(stamp, "base_link"),
                ns: "foot_forces".into(),
                id: 0,
                r#type: Marker::LINE_LIST,
                action: Marker::ADD,
                pose: Pose::default(),
                scale: Vector3::new(0.005, 0.0, 0.0),
                color: ColorRGBA::new(0.0, 0.5, 1.0, 0.75),
                lifetime: Duration::new(0, 200_000_000),
                frame_locked: true,
                points: vec![
                    Point::new(0.21, 0.135, -0.287),
                    Point::new(0.197_5, 0.17, 0.194_25),
                    Point::new(-0.2099, 0.141, -0.2903),
                    Point::new(-0.182_4, 0.100_375, 0.100_7),
                ],
                colors: vec![
                    ColorRGBA::new(1.0, 0.0, 0.0, 1.0),
                    ColorRGBA::new(1.0, 0.25, 0.0, 1.0),
                    ColorRGBA::new(0.0, 1.0, 0.125, 0.5),
                    ColorRGBA::new(0.0, 0.875, 0.0625, 0.5),
                ],
                ..Default::default()
            },
            Marker {
                header: Header::new(stamp, "odom"),
                ns: "screw".into(),
                id: -7,
                r#type: Marker::TRIANGLE_LIST,
                action: Marker::MODIFY,
                pose: Pose {
                    position: Point::new(1.0, -2.0, 0.5),
                    orientation: Quaternion::new(0.0, 0.0, 0.382_683_432_365_089_8, 0.923_879_532_511_286_7),
                },
                scale: Vector3::new(1.0, 1.0, 1.0),
                color: ColorRGBA::new(0.25, 0.5, 0.75, 1.0),
                lifetime: Duration::new(-1, 500_000_000),
                frame_locked: false,
                points: vec![
                    Point::new(0.0, 0.0, 0.0),
                    Point::new(0.1, 0.0, 0.0),
                    Point::new(0.0, 0.1, 0.0),
                ],
                colors: vec![],
                texture_resource: "embedded://tex".into(),
                texture: CompressedImage {
                    header: Header::new(Time::new(3, 4), "cam"),
                    format: "png".into(),
                    data: vec![0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a],
                },
                uv_coordinates: vec![
                    UVCoordinate { u: 0.0, v: 0.0 },
                    UVCoordinate { u: 1.0, v: 0.0 },
                    UVCoordinate { u: 0.0, v: 0.5 },
                ],
                text: "triangle".into(),
                ..Default::default()
            },
            Marker {
                header: Header::new(stamp, "lf_foot"),
                ns: "feet".into(),
                id: 2_147_483_647,
                r#type: Marker::MESH_RESOURCE,
                action: Marker::ADD,
                pose: Pose::default(),
                scale: Vector3::new(0.001, 0.001, 0.001),
                color: ColorRGBA::new(0.5, 0.5, 0.5, 1.0),
                mesh_resource: "embedded://foot.stl".into(),
                mesh_file: MeshFile {
                    filename: "foot.stl".into(),
                    data: (0u8..=255).step_by(17).collect(),
                },
                mesh_use_embedded_materials: true,
                ..Default::default()
            },
            Marker {
                action: Marker::DELETEALL,
                ..Default::default()
            },
        ],
    }
}

/// One sample of the output.
fn sample<T: RosMessage>(name: &str, msg: &T) -> String {
    let value = serde_json::to_string(msg).expect("JSON serialisation of a sample");
    let types = field_types::of(msg).expect("field types of a sample");
    let payload = cdr::to_payload(msg).expect("CDR serialisation of a sample");
    format!(
        "{{\"name\":{},\"ros_type\":{},\"value\":{value},\"field_types\":{types},\"cdr_hex\":\"{}\"}}",
        json_str(name),
        json_str(&T::ros_type()),
        hex(&payload)
    )
}

/// `{"ros_type": ..., "dds_type": ..., "type_hash": ...}` of a type.
fn type_entry<T: RosMessage>() -> String {
    format!(
        "{{\"ros_type\":{},\"dds_type\":{},\"type_hash\":\"{}\"}}",
        json_str(&T::ros_type()),
        json_str(&T::type_name().dds_msg_type()),
        T::type_hash().expect("every message of the crate is described")
    )
}

/// A JSON object of named integer constants, in the given order.
fn constants(items: &[(&str, i64)]) -> String {
    let body: Vec<String> = items.iter().map(|(k, v)| format!("{}:{v}", json_str(k))).collect();
    format!("{{{}}}", body.join(","))
}

fn json_str(s: &str) -> String {
    serde_json::to_string(s).expect("JSON string")
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn main() {
    let types = [
        type_entry::<Time>(),
        type_entry::<Duration>(),
        type_entry::<Header>(),
        type_entry::<ColorRGBA>(),
        type_entry::<Point>(),
        type_entry::<Vector3>(),
        type_entry::<Quaternion>(),
        type_entry::<Pose>(),
        type_entry::<Wrench>(),
        type_entry::<KeyValue>(),
        type_entry::<DiagnosticStatus>(),
        type_entry::<DiagnosticArray>(),
        type_entry::<CompressedImage>(),
        type_entry::<UVCoordinate>(),
        type_entry::<MeshFile>(),
        type_entry::<Marker>(),
        type_entry::<MarkerArray>(),
        type_entry::<ContactForce>(),
        type_entry::<FootForces>(),
    ];

    let status: Vec<(&str, i64)> = FootForces::STATUSES
        .iter()
        .chain(&FootForces::FALLBACKS)
        .map(|&(n, v)| (n, v as i64))
        .collect();
    let level = [
        ("OK", DiagnosticStatus::OK as i64),
        ("WARN", DiagnosticStatus::WARN as i64),
        ("ERROR", DiagnosticStatus::ERROR as i64),
        ("STALE", DiagnosticStatus::STALE as i64),
    ];
    let marker = [
        ("ARROW", Marker::ARROW),
        ("CUBE", Marker::CUBE),
        ("SPHERE", Marker::SPHERE),
        ("CYLINDER", Marker::CYLINDER),
        ("LINE_STRIP", Marker::LINE_STRIP),
        ("LINE_LIST", Marker::LINE_LIST),
        ("CUBE_LIST", Marker::CUBE_LIST),
        ("SPHERE_LIST", Marker::SPHERE_LIST),
        ("POINTS", Marker::POINTS),
        ("TEXT_VIEW_FACING", Marker::TEXT_VIEW_FACING),
        ("MESH_RESOURCE", Marker::MESH_RESOURCE),
        ("TRIANGLE_LIST", Marker::TRIANGLE_LIST),
        ("ARROW_STRIP", Marker::ARROW_STRIP),
        ("ADD", Marker::ADD),
        ("MODIFY", Marker::MODIFY),
        ("DELETE", Marker::DELETE),
        ("DELETEALL", Marker::DELETEALL),
    ]
    .map(|(n, v)| (n, v as i64));

    let samples = [
        sample("foot_forces", &foot_forces()),
        sample("foot_forces_no_input", &foot_forces_no_input()),
        sample("diagnostic_array", &diagnostic_array()),
        sample("marker_array", &marker_array()),
    ];

    println!("{{");
    println!("\"encapsulation_header\":\"{}\",", hex(&cdr::CDR_LE_HEADER));
    println!("\"types\":[\n{}\n],", types.join(",\n"));
    let hashes: Vec<String> = TypeDescription::ALL
        .iter()
        .map(|t| {
            format!(
                "{}:\"{}\"",
                json_str(t.type_name),
                t.hash().expect("a complete description")
            )
        })
        .collect();
    println!("\"type_hashes\":{{\n{}\n}},", hashes.join(",\n"));
    println!("\"constants\":{{");
    println!("{}:{},", json_str(&FootForces::ros_type()), constants(&status));
    println!("{}:{},", json_str(&DiagnosticStatus::ros_type()), constants(&level));
    println!("{}:{}", json_str(&Marker::ros_type()), constants(&marker));
    println!("}},");
    println!("\"samples\":[\n{}\n]", samples.join(",\n"));
    println!("}}");
}

/// A serde serializer that, instead of values, records the ROS primitive type each value of a
/// message is serialised as: structs become JSON objects, sequences and fixed arrays JSON
/// arrays (one entry per element), primitives their ROS type name.
mod field_types {
    use serde::ser::{self, Impossible, Serialize};
    use serde_json::{Map, Value};

    /// A Rust type with no ROS message counterpart.
    #[derive(Debug)]
    pub struct Error(String);

    impl std::fmt::Display for Error {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.write_str(&self.0)
        }
    }

    impl std::error::Error for Error {}

    impl ser::Error for Error {
        fn custom<T: std::fmt::Display>(msg: T) -> Self {
            Error(msg.to_string())
        }
    }

    /// The type tree of `msg`.
    pub fn of<T: Serialize>(msg: &T) -> Result<Value, Error> {
        msg.serialize(Types)
    }

    struct Types;

    /// Collects the elements of a sequence or array.
    struct Seq(Vec<Value>);

    /// Collects the fields of a struct.
    struct Struct(Map<String, Value>);

    fn leaf(ros_type: &str) -> Result<Value, Error> {
        Ok(Value::String(ros_type.to_owned()))
    }

    fn unsupported(what: &str) -> Error {
        Error(format!("{what} has no ROS message counterpart"))
    }

    impl ser::Serializer for Types {
        type Ok = Value;
        type Error = Error;
        type SerializeSeq = Seq;
        type SerializeTuple = Seq;
        type SerializeTupleStruct = Impossible<Value, Error>;
        type SerializeTupleVariant = Impossible<Value, Error>;
        type SerializeMap = Impossible<Value, Error>;
        type SerializeStruct = Struct;
        type SerializeStructVariant = Impossible<Value, Error>;

        fn serialize_bool(self, _: bool) -> Result<Value, Error> {
            leaf("bool")
        }
        fn serialize_i8(self, _: i8) -> Result<Value, Error> {
            leaf("int8")
        }
        fn serialize_i16(self, _: i16) -> Result<Value, Error> {
            leaf("int16")
        }
        fn serialize_i32(self, _: i32) -> Result<Value, Error> {
            leaf("int32")
        }
        fn serialize_i64(self, _: i64) -> Result<Value, Error> {
            leaf("int64")
        }
        fn serialize_u8(self, _: u8) -> Result<Value, Error> {
            leaf("uint8")
        }
        fn serialize_u16(self, _: u16) -> Result<Value, Error> {
            leaf("uint16")
        }
        fn serialize_u32(self, _: u32) -> Result<Value, Error> {
            leaf("uint32")
        }
        fn serialize_u64(self, _: u64) -> Result<Value, Error> {
            leaf("uint64")
        }
        fn serialize_f32(self, _: f32) -> Result<Value, Error> {
            leaf("float32")
        }
        fn serialize_f64(self, _: f64) -> Result<Value, Error> {
            leaf("float64")
        }
        fn serialize_char(self, _: char) -> Result<Value, Error> {
            Err(unsupported("char"))
        }
        fn serialize_str(self, _: &str) -> Result<Value, Error> {
            leaf("string")
        }
        fn serialize_bytes(self, _: &[u8]) -> Result<Value, Error> {
            Err(unsupported("a byte buffer"))
        }
        fn serialize_none(self) -> Result<Value, Error> {
            Err(unsupported("Option"))
        }
        fn serialize_some<T: ?Sized + Serialize>(self, _: &T) -> Result<Value, Error> {
            Err(unsupported("Option"))
        }
        fn serialize_unit(self) -> Result<Value, Error> {
            Err(unsupported("()"))
        }
        fn serialize_unit_struct(self, name: &'static str) -> Result<Value, Error> {
            Err(unsupported(name))
        }
        fn serialize_unit_variant(self, name: &'static str, _: u32, _: &'static str) -> Result<Value, Error> {
            Err(unsupported(name))
        }
        fn serialize_newtype_struct<T: ?Sized + Serialize>(self, _: &'static str, value: &T) -> Result<Value, Error> {
            value.serialize(self)
        }
        fn serialize_newtype_variant<T: ?Sized + Serialize>(
            self,
            name: &'static str,
            _: u32,
            _: &'static str,
            _: &T,
        ) -> Result<Value, Error> {
            Err(unsupported(name))
        }
        fn serialize_seq(self, len: Option<usize>) -> Result<Seq, Error> {
            Ok(Seq(Vec::with_capacity(len.unwrap_or(0))))
        }
        fn serialize_tuple(self, len: usize) -> Result<Seq, Error> {
            Ok(Seq(Vec::with_capacity(len)))
        }
        fn serialize_tuple_struct(self, name: &'static str, _: usize) -> Result<Self::SerializeTupleStruct, Error> {
            Err(unsupported(name))
        }
        fn serialize_tuple_variant(
            self,
            name: &'static str,
            _: u32,
            _: &'static str,
            _: usize,
        ) -> Result<Self::SerializeTupleVariant, Error> {
            Err(unsupported(name))
        }
        fn serialize_map(self, _: Option<usize>) -> Result<Self::SerializeMap, Error> {
            Err(unsupported("a map"))
        }
        fn serialize_struct(self, _: &'static str, _: usize) -> Result<Struct, Error> {
            Ok(Struct(Map::new()))
        }
        fn serialize_struct_variant(
            self,
            name: &'static str,
            _: u32,
            _: &'static str,
            _: usize,
        ) -> Result<Self::SerializeStructVariant, Error> {
            Err(unsupported(name))
        }
    }

    impl ser::SerializeSeq for Seq {
        type Ok = Value;
        type Error = Error;
        fn serialize_element<T: ?Sized + Serialize>(&mut self, value: &T) -> Result<(), Error> {
            self.0.push(value.serialize(Types)?);
            Ok(())
        }
        fn end(self) -> Result<Value, Error> {
            Ok(Value::Array(self.0))
        }
    }

    impl ser::SerializeTuple for Seq {
        type Ok = Value;
        type Error = Error;
        fn serialize_element<T: ?Sized + Serialize>(&mut self, value: &T) -> Result<(), Error> {
            ser::SerializeSeq::serialize_element(self, value)
        }
        fn end(self) -> Result<Value, Error> {
            ser::SerializeSeq::end(self)
        }
    }

    impl ser::SerializeStruct for Struct {
        type Ok = Value;
        type Error = Error;
        fn serialize_field<T: ?Sized + Serialize>(&mut self, key: &'static str, value: &T) -> Result<(), Error> {
            self.0.insert(key.to_owned(), value.serialize(Types)?);
            Ok(())
        }
        fn end(self) -> Result<Value, Error> {
            Ok(Value::Object(self.0))
        }
    }
}
