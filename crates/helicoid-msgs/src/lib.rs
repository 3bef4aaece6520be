//! ROS 2 message types of helicoid as serde structs, for `ros2-client` 0.12 (RustDDS 0.15).
//!
//! * [`helicoid_msgs`]: [`FootForces`] and [`ContactForce`], matching the interface package
//!   `ros/helicoid_msgs` (`msg/FootForces.msg`, `msg/ContactForce.msg`) field for field.
//! * The standard messages helicoid uses, which `ros2-client` does not ship, defined here
//!   after the ROS 2 **Jazzy** definitions (identical to Humble for every type here, except
//!   that Jazzy adds the constant `Marker::ARROW_STRIP`):
//!   [`builtin_interfaces`], [`std_msgs`], [`geometry_msgs`], [`diagnostic_msgs`],
//!   [`sensor_msgs`] (only `CompressedImage`, needed by `Marker`), [`rosgraph_msgs`] (only
//!   `Clock`, the message of `/clock`) and [`visualization_msgs`].
//!   [`sensor_msgs`] (only `CompressedImage`, needed by `Marker`), [`visualization_msgs`] and
//!   [`lifecycle_msgs`] (the managed-node interface).
//!
//! Every struct lists its fields in `.msg` order: CDR has no field names or tags, so the
//! field order *is* the wire format. Each message type implements [`ros2_client::Message`]
//! and [`RosMessage`], which gives its ROS type name for `Node::create_topic`.
//! Integer constants of a `.msg` file are associated consts of the struct
//! (e.g. [`FootForces::STATUS_SOLVED`]), as in the generated C++ and Python code.
//!
//! Defaults follow the `.msg` defaults: zero, empty, `false`, except
//! [`geometry_msgs::Quaternion`], which defaults to the identity (`w = 1`) as in ROS.
//!
//! [`type_description`] gives each type's REP 2011 description and RIHS01 hash, the hash
//! every ROS 2 endpoint announces for its type; [`type_description_interfaces`] the messages
//! of the `~/get_type_description` service that serves them.
//!
//! [`cdr`] serialises exactly as a `ros2_client::Publisher<T>` does on the wire (RustDDS's
//! `CDRSerializerAdapter`, little endian) and adds the 4-byte encapsulation header
//! `00 01 00 00` (CDR_LE) that the RTPS serialized payload carries.
//!
//! ```
//! use helicoid_msgs::{
//!     cdr, builtin_interfaces::Time, geometry_msgs::{Point, Vector3}, std_msgs::Header,
//!     ContactForce, FootForces, RosMessage,
//! };
//!
//! let msg = FootForces {
//!     header: Header::new(Time::new(1_700_000_000, 250_000_000), "base_link"),
//!     input_sequence: 42,
//!     status: FootForces::STATUS_SOLVED,
//!     contacts: vec![ContactForce {
//!         name: "left_front".into(),
//!         position: Point::new(0.2, 0.15, -0.3),
//!         force: Vector3::new(1.0, -0.5, 40.0),
//!         in_contact: true,
//!         normal_force: 40.0,
//!         ..Default::default()
//!     }],
//!     iterations: 9,
//!     ..Default::default()
//! };
//!
//! // The topic type for `node.create_topic(&name, FootForces::type_name(), &qos)`.
//! assert_eq!(FootForces::type_name().dds_msg_type(), "helicoid_msgs::msg::dds_::FootForces_");
//! assert_eq!(FootForces::ros_type(), "helicoid_msgs/msg/FootForces");
//!
//! // The serialized payload a RustDDS writer sends: encapsulation header, then CDR.
//! let bytes = cdr::to_payload(&msg).unwrap();
//! assert_eq!(bytes[..4], cdr::CDR_LE_HEADER);
//! let back: FootForces = cdr::from_payload(&bytes).unwrap();
//! assert_eq!(back, msg);
//! ```

pub mod builtin_interfaces;
pub mod cdr;
pub mod diagnostic_msgs;
pub mod geometry_msgs;
pub mod helicoid_msgs;
pub mod lifecycle_msgs;
pub mod rosgraph_msgs;
pub mod sensor_msgs;
pub mod std_msgs;
pub mod type_description;
pub mod type_description_interfaces;
pub mod visualization_msgs;

pub use crate::helicoid_msgs::{ContactForce, FootForces};

use ros2_client::MessageTypeName;

/// A ROS 2 message type: its package and name, as in `package/msg/Name`.
///
/// Implemented by every message struct of this crate.
pub trait RosMessage: ros2_client::Message {
    /// ROS 2 package of the type, e.g. `"helicoid_msgs"`.
    const PACKAGE: &'static str;
    /// Name of the type in its package, e.g. `"FootForces"`.
    const NAME: &'static str;

    /// The type name `ros2-client` wants for a topic of this type
    /// (`Node::create_topic`); over DDS it is `package::msg::dds_::Name_`.
    fn type_name() -> MessageTypeName {
        MessageTypeName::new(Self::PACKAGE, Self::NAME)
    }

    /// The ROS 2 type string, `package/msg/Name` (as `ros2 topic info` shows it).
    fn ros_type() -> String {
        format!("{}/msg/{}", Self::PACKAGE, Self::NAME)
    }

    /// The type's REP 2011 hash (see [`type_description`]); every type of this crate is
    /// described.
    fn type_hash() -> Result<type_description::TypeHash, type_description::UnknownType> {
        type_description::type_hash(&Self::ros_type())
    }
}

/// Implements [`ros2_client::Message`] and [`RosMessage`] for a message struct.
macro_rules! ros_message {
    ($ty:ty, $package:literal, $name:literal) => {
        impl ros2_client::Message for $ty {}
        impl $crate::RosMessage for $ty {
            const PACKAGE: &'static str = $package;
            const NAME: &'static str = $name;
        }
    };
}
pub(crate) use ros_message;
