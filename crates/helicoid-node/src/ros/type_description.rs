//! `~/get_type_description` (`type_description_interfaces/srv/GetTypeDescription`, REP
//! 2011), answered as rcl answers it (`rcl_node_type_description_service_handle_request`,
//! rcl 9.2, Jazzy), for the types in this node's [`TypeCache`]:
//!
//! * the type is looked up by `type_hash` alone (rcl's cache is keyed by hash; `type_name`
//!   is not compared);
//! * a hash that `rosidl_parse_type_hash_string` refuses: `successful` false,
//!   `failure_reason` `Failed to parse type hash`;
//! * a hash no endpoint of the node carries: `Type not currently in use by this node`;
//! * else the type's description (its referenced types sorted by name, default values
//!   included) and, when `include_type_sources`, the sources of the type and of every type
//!   it refers to (`.msg`/`.srv` text, `implicit` for a service's request, response and
//!   event); `extra_information` is always empty.
//!
//! The cache holds what rcl registers: each publisher's and subscription's message type, and
//! each service's and client's service type (`pkg/srv/Name`, not its `_Request`/`_Response`).
//!
//! ```
//! use helicoid_msgs::type_description::type_hash;
//! use helicoid_msgs::type_description_interfaces::GetTypeDescriptionRequest;
//! use helicoid_node::ros::type_description::TypeCache;
//!
//! let mut cache = TypeCache::default();
//! cache.register("geometry_msgs/msg/Pose")?;
//! let answer = cache.answer(&GetTypeDescriptionRequest {
//!     type_name: "geometry_msgs/msg/Pose".into(),
//!     type_hash: type_hash("geometry_msgs/msg/Pose")?.to_string(),
//!     include_type_sources: true,
//! });
//! assert!(answer.successful);
//! assert_eq!(answer.type_sources.len(), 3); // Pose, Point, Quaternion
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use helicoid_msgs::type_description::{TypeDescription, TypeHash, UnknownType};
use helicoid_msgs::type_description_interfaces::{
    type_sources, GetTypeDescriptionRequest, GetTypeDescriptionResponse, TypeDescriptionMsg,
};
use ros2_client::{dds::rustdds::DomainParticipant, Node};

use super::service::{service, DiscoveredReaders, ServeErrors, Service};
use super::{config::RosConfig, RosError};

/// rcl's reason for a hash it cannot parse.
pub const PARSE_FAILURE: &str = "Failed to parse type hash";
/// rcl's reason for a hash that no endpoint of the node carries.
pub const NOT_IN_USE: &str = "Type not currently in use by this node";

/// The service's name below the node (`~/get_type_description`).
pub const SERVICE: &str = "get_type_description";

/// The types of the node's endpoints, as rcl's node type cache holds them: each once, with
/// its hash.
#[derive(Debug, Default, Clone)]
pub struct TypeCache {
    types: Vec<(TypeHash, &'static TypeDescription)>,
}

impl TypeCache {
    /// Registers the type of an endpoint (`pkg/msg/Name`, or `pkg/srv/Name` for a service
    /// or client); a type registered already is kept once. An error names a type without a
    /// description (a bug: every type the node uses is described). Not real-time: set-up.
    pub fn register(&mut self, type_name: &str) -> Result<(), UnknownType> {
        let t = TypeDescription::find(type_name).ok_or_else(|| UnknownType(type_name.to_string()))?;
        let hash = t.hash()?;
        if !self.types.iter().any(|(h, _)| *h == hash) {
            // Answers need every source: check now, not on the first request.
            type_sources(t)?;
            self.types.push((hash, t));
        }
        Ok(())
    }

    /// The registered type names, in registration order.
    pub fn type_names(&self) -> impl Iterator<Item = &'static str> + '_ {
        self.types.iter().map(|(_, t)| t.type_name)
    }

    /// The answer to `req`, as rcl gives it (see the module). Not real-time: allocates.
    pub fn answer(&self, req: &GetTypeDescriptionRequest) -> GetTypeDescriptionResponse {
        let failed = |reason: &str| GetTypeDescriptionResponse {
            successful: false,
            failure_reason: reason.to_string(),
            ..Default::default()
        };
        let Some(hash) = parse_type_hash(&req.type_hash) else {
            return failed(PARSE_FAILURE);
        };
        let Some((_, t)) = self.types.iter().find(|(h, _)| *h == hash) else {
            return failed(NOT_IN_USE);
        };
        // Both were checked at registration.
        let (Ok(description), Ok(sources)) = (TypeDescriptionMsg::of(t), type_sources(t)) else {
            return failed("Failed to populate TypeDescription to response.");
        };
        GetTypeDescriptionResponse {
            successful: true,
            failure_reason: String::new(),
            type_description: description,
            type_sources: if req.include_type_sources { sources } else { vec![] },
            extra_information: vec![],
        }
    }
}

/// A type hash string as `rosidl_parse_type_hash_string` (rosidl_runtime_c 4.6, Jazzy)
/// reads it: `RIHS`, a two-digit hex version that must be 1, 71 characters in all, and 64
/// hex digits (either case) from the eighth character on; the seventh (`_`) is not checked.
pub fn parse_type_hash(s: &str) -> Option<TypeHash> {
    let b = s.as_bytes();
    let hex = |c: u8| (c as char).to_digit(16).map(|d| d as u8);
    if b.len() < 7 || !b.starts_with(b"RIHS") {
        return None;
    }
    let version = (hex(b[4])? << 4) + hex(b[5])?;
    if version != 1 || b.len() != 71 {
        return None;
    }
    let mut out = [0u8; 32];
    for (o, pair) in out.iter_mut().zip(b[7..].chunks_exact(2)) {
        *o = (hex(pair[0])? << 4) | hex(pair[1])?;
    }
    Some(TypeHash(out))
}

/// `~/get_type_description` of one node.
pub struct TypeDescriptionServer {
    participant: DomainParticipant,
    service: Service<GetTypeDescriptionRequest, GetTypeDescriptionResponse>,
    cache: TypeCache,
}

impl TypeDescriptionServer {
    /// Creates the service `~/get_type_description` on `node` (resolved by `cfg`) and
    /// registers its own type in `cache`, which it then answers from. Not real-time: set-up.
    pub fn new(
        node: &mut Node,
        participant: DomainParticipant,
        cfg: &RosConfig,
        mut cache: TypeCache,
    ) -> Result<TypeDescriptionServer, RosError> {
        let service = service(
            node,
            &mut cache,
            cfg,
            SERVICE,
            "type_description_interfaces",
            "GetTypeDescription",
        )?;
        Ok(TypeDescriptionServer {
            participant,
            service,
            cache,
        })
    }

    /// Answers every request waiting. Returns the failures (a request that could not be
    /// read, a response that could not be sent). Not real-time: allocates.
    pub fn poll(&mut self) -> ServeErrors {
        let mut errors = ServeErrors::new();
        let mut readers = DiscoveredReaders::new(&self.participant);
        let cache = &self.cache;
        self.service.serve(&mut readers, &mut errors, |req| cache.answer(&req));
        errors
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use helicoid_msgs::type_description::type_hash;

    fn request(type_name: &str, type_hash: &str, include_type_sources: bool) -> GetTypeDescriptionRequest {
        GetTypeDescriptionRequest {
            type_name: type_name.into(),
            type_hash: type_hash.into(),
            include_type_sources,
        }
    }

    fn cache() -> TypeCache {
        let mut c = TypeCache::default();
        for t in [
            "helicoid_msgs/msg/FootForces",
            "rcl_interfaces/msg/Log",
            "rcl_interfaces/srv/GetParameters",
            "helicoid_msgs/msg/FootForces",
        ] {
            c.register(t).unwrap();
        }
        c
    }

    #[test]
    fn registers_each_type_once_and_refuses_undescribed_ones() {
        let mut c = cache();
        assert_eq!(
            c.type_names().collect::<Vec<_>>(),
            [
                "helicoid_msgs/msg/FootForces",
                "rcl_interfaces/msg/Log",
                "rcl_interfaces/srv/GetParameters"
            ]
        );
        assert_eq!(
            c.register("nav_msgs/msg/Odometry"),
            Err(UnknownType("nav_msgs/msg/Odometry".into()))
        );
        assert_eq!(c.type_names().count(), 3);
    }

    #[test]
    fn answers_a_registered_type_with_its_description_and_sources() {
        let c = cache();
        let h = type_hash("helicoid_msgs/msg/FootForces").unwrap().to_string();
        let a = c.answer(&request("helicoid_msgs/msg/FootForces", &h, true));
        assert!(a.successful, "{}", a.failure_reason);
        assert_eq!(a.failure_reason, "");
        let td = &a.type_description;
        assert_eq!(td.type_description.type_name, "helicoid_msgs/msg/FootForces");
        assert_eq!(td.type_description.fields.len(), 14);
        assert_eq!(td.type_description.fields[5].name, "contacts");
        assert_eq!(
            td.type_description.fields[5].r#type.nested_type_name,
            "helicoid_msgs/msg/ContactForce"
        );
        let refs: Vec<_> = td
            .referenced_type_descriptions
            .iter()
            .map(|t| t.type_name.as_str())
            .collect();
        assert_eq!(
            refs,
            [
                "builtin_interfaces/msg/Time",
                "geometry_msgs/msg/Point",
                "geometry_msgs/msg/Vector3",
                "geometry_msgs/msg/Wrench",
                "helicoid_msgs/msg/ContactForce",
                "std_msgs/msg/Header"
            ]
        );
        let names: Vec<_> = a.type_sources.iter().map(|s| s.type_name.as_str()).collect();
        assert_eq!(names[0], "helicoid_msgs/msg/FootForces");
        assert_eq!(names[1..], refs[..]);
        assert!(a.type_sources.iter().all(|s| s.encoding == "msg"));
        let own = include_str!("../../../../ros/helicoid_msgs/msg/FootForces.msg");
        assert_eq!(a.type_sources[0].raw_file_contents, own.strip_suffix('\n').unwrap());
        assert!(a.extra_information.is_empty());

        let without = c.answer(&request("helicoid_msgs/msg/FootForces", &h, false));
        assert!(without.successful && without.type_sources.is_empty());
        assert_eq!(without.type_description, a.type_description);
    }

    #[test]
    fn a_service_is_its_service_type_with_implicit_request_and_response() {
        let c = cache();
        let h = type_hash("rcl_interfaces/srv/GetParameters").unwrap().to_string();
        let a = c.answer(&request("rcl_interfaces/srv/GetParameters", &h, true));
        assert!(a.successful);
        let enc: Vec<_> = a
            .type_sources
            .iter()
            .map(|s| {
                (
                    s.type_name.as_str(),
                    s.encoding.as_str(),
                    s.raw_file_contents.is_empty(),
                )
            })
            .collect();
        assert_eq!(
            enc,
            [
                ("rcl_interfaces/srv/GetParameters", "srv", false),
                ("builtin_interfaces/msg/Time", "msg", false),
                ("rcl_interfaces/msg/ParameterValue", "msg", false),
                ("rcl_interfaces/srv/GetParameters_Event", "implicit", true),
                ("rcl_interfaces/srv/GetParameters_Request", "implicit", true),
                ("rcl_interfaces/srv/GetParameters_Response", "implicit", true),
                ("service_msgs/msg/ServiceEventInfo", "msg", false),
            ]
        );
        // The request type itself is not registered (rcl registers the service type).
        let req = type_hash("rcl_interfaces/srv/GetParameters_Request")
            .unwrap()
            .to_string();
        let a = c.answer(&request("rcl_interfaces/srv/GetParameters_Request", &req, true));
        assert_eq!((a.successful, a.failure_reason.as_str()), (false, NOT_IN_USE));
    }

    #[test]
    fn looks_up_by_hash_only_as_rcl_does() {
        let c = cache();
        let h = type_hash("rcl_interfaces/msg/Log").unwrap().to_string();
        let a = c.answer(&request("some/msg/Other", &h, false));
        assert!(a.successful);
        assert_eq!(a.type_description.type_description.type_name, "rcl_interfaces/msg/Log");
        // Upper-case hex and any seventh character parse as in rosidl.
        let upper = format!("RIHS01-{}", h[7..].to_uppercase());
        assert!(c.answer(&request("", &upper, false)).successful);
    }

    #[test]
    fn unknown_and_malformed_hashes_fail_with_rcls_reasons() {
        let c = cache();
        let unknown = type_hash("geometry_msgs/msg/Pose").unwrap().to_string();
        let zeros = format!("RIHS01_{}", "0".repeat(64));
        for h in [unknown.as_str(), zeros.as_str()] {
            let a = c.answer(&request("geometry_msgs/msg/Pose", h, true));
            assert_eq!((a.successful, a.failure_reason.as_str()), (false, NOT_IN_USE), "{h}");
            assert_eq!(a.type_description, TypeDescriptionMsg::default());
            assert!(a.type_sources.is_empty() && a.extra_information.is_empty());
        }
        let good = type_hash("rcl_interfaces/msg/Log").unwrap().to_string();
        for h in [
            "",
            "garbage",
            "RIHS0",
            &good[..70],
            &format!("{good}0"),
            &good.replace("RIHS01", "RIHS02"),
            &good.replace("RIHS01", "RHIS01"),
            &format!("RIHS01_{}", "g".repeat(64)),
            &format!("{}x", &good[..70]),
        ] {
            let a = c.answer(&request("rcl_interfaces/msg/Log", h, true));
            assert_eq!(
                (a.successful, a.failure_reason.as_str()),
                (false, PARSE_FAILURE),
                "{h:?}"
            );
        }
    }

    #[test]
    fn parses_hashes_as_rosidl() {
        let h = type_hash("std_msgs/msg/Header").unwrap();
        let text = h.to_string();
        assert_eq!(parse_type_hash(&text), Some(h));
        assert_eq!(
            parse_type_hash(&text.to_uppercase().replace("RIHS01_", "RIHS01-")),
            Some(h)
        );
        for bad in [
            text.replace("RIHS", "rihs"),
            format!("{}x{}", &text[..8], &text[9..]),
            format!("{}x{}", &text[..9], &text[10..]),
            text.replace("RIHS01", "RIHS0a"),
            text.replace("RIHS01_", "RIHS1_"),
        ] {
            assert_eq!(parse_type_hash(&bad), None, "{bad}");
        }
    }
}
