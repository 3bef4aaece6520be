//! The six standard ROS 2 parameter services (`rcl_interfaces/srv`: `list_parameters`,
//! `get_parameters`, `get_parameter_types`, `set_parameters`, `set_parameters_atomically`,
//! `describe_parameters`) on `/<node>/...`, served by the `helicoid-ros` thread from the
//! running configuration ([`crate::params`] names it, [`LiveConfig`] changes it), as rclcpp
//! serves them: `set_parameters` applies each parameter on its own and answers one result
//! each, `set_parameters_atomically` all or none. Requests are polled every
//! [`PARAM_POLL`] and answered at once; the `helicoid-rt` loop never waits on them. The
//! services themselves (QoS, replies waiting for their reader) are the `ros::service` module's.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use ros2_client::{
    dds::rustdds::DomainParticipant,
    parameters::{raw, Parameter, ParameterValue},
    rcl_interfaces::{
        DescribeParametersRequest, DescribeParametersResponse, GetParameterTypesRequest, GetParameterTypesResponse,
        GetParametersRequest, GetParametersResponse, ListParametersRequest, ListParametersResponse,
        ListParametersResult, SetParametersAtomicallyResponse, SetParametersRequest, SetParametersResponse,
    },
    Node,
};

use super::service::{service, DiscoveredReaders, ServeErrors, Service, SERVICE_POLL};
use super::{
    config::{ParameterAccess, RosConfig},
    type_description::TypeCache,
    RosError,
};
use crate::config::NodeConfig;
use crate::live::LiveConfig;
use crate::params::{self, ParamError};
use helicoid_config::schema::Range;

/// How often the services are polled: a set takes effect within this plus one loop tick.
pub const PARAM_POLL: Duration = SERVICE_POLL;

/// The parameter services of one node.
pub struct ParamServer {
    live: Arc<Mutex<LiveConfig>>,
    participant: DomainParticipant,
    writable: bool,
    list: Service<ListParametersRequest, ListParametersResponse>,
    get: Service<GetParametersRequest, GetParametersResponse>,
    get_types: Service<GetParameterTypesRequest, GetParameterTypesResponse>,
    set: Service<SetParametersRequest, SetParametersResponse>,
    set_atomically: Service<SetParametersRequest, SetParametersAtomicallyResponse>,
    describe: Service<DescribeParametersRequest, DescribeParametersResponse>,
}

impl ParamServer {
    /// Creates the six services on `node`, `~/list_parameters` ... resolved by `cfg` (the
    /// node's namespace, name and remap rules), their types registered in `types`. `access` is
    /// [`ParameterAccess::ReadWrite`] or [`ParameterAccess::ReadOnly`].
    pub fn new(
        node: &mut Node,
        types: &mut TypeCache,
        participant: DomainParticipant,
        cfg: &RosConfig,
        live: Arc<Mutex<LiveConfig>>,
        access: ParameterAccess,
    ) -> Result<ParamServer, RosError> {
        Ok(ParamServer {
            writable: access == ParameterAccess::ReadWrite,
            list: service(node, types, cfg, "list_parameters", "rcl_interfaces", "ListParameters")?,
            get: service(node, types, cfg, "get_parameters", "rcl_interfaces", "GetParameters")?,
            get_types: service(
                node,
                types,
                cfg,
                "get_parameter_types",
                "rcl_interfaces",
                "GetParameterTypes",
            )?,
            set: service(node, types, cfg, "set_parameters", "rcl_interfaces", "SetParameters")?,
            set_atomically: service(
                node,
                types,
                cfg,
                "set_parameters_atomically",
                "rcl_interfaces",
                "SetParametersAtomically",
            )?,
            describe: service(
                node,
                types,
                cfg,
                "describe_parameters",
                "rcl_interfaces",
                "DescribeParameters",
            )?,
            participant,
            live,
        })
    }

    /// Answers every request waiting. Returns the failures (a request that could not be
    /// read, a response that could not be sent).
    pub fn poll(&mut self) -> ServeErrors {
        let mut errors = ServeErrors::new();
        let live = Arc::clone(&self.live);
        let writable = self.writable;
        // Discovery's readers, read once a poll and only when a reply waits.
        let mut readers = DiscoveredReaders::new(&self.participant);
        let snapshot = || live.lock().map(|l| l.running().clone()).ok();
        self.list
            .serve(&mut readers, &mut errors, |req| ListParametersResponse {
                result: snapshot().map(|c| list(&c, &req)).unwrap_or(ListParametersResult {
                    names: vec![],
                    prefixes: vec![],
                }),
            });
        self.get.serve(&mut readers, &mut errors, |req| {
            let flat = snapshot().map(|c| params::flatten(&c)).unwrap_or_default();
            let value = |n: &String| flat.iter().find(|(k, _)| k == n).map(|(_, v)| v.clone());
            GetParametersResponse {
                values: req
                    .names
                    .iter()
                    .map(|n| value(n).unwrap_or(ParameterValue::NotSet).into())
                    .collect(),
            }
        });
        self.get_types.serve(&mut readers, &mut errors, |req| {
            let flat = snapshot().map(|c| params::flatten(&c)).unwrap_or_default();
            GetParameterTypesResponse {
                values: req
                    .names
                    .iter()
                    .map(|n| {
                        flat.iter()
                            .find(|(k, _)| k == n)
                            .map_or(0, |(_, v)| v.to_parameter_type() as u8)
                    })
                    .collect(),
            }
        });
        self.describe.serve(&mut readers, &mut errors, |req| {
            let cfg = snapshot();
            DescribeParametersResponse {
                values: req.names.iter().map(|n| describe(cfg.as_ref(), n, writable)).collect(),
            }
        });
        self.set.serve(&mut readers, &mut errors, |req| SetParametersResponse {
            results: req
                .parameter
                .iter()
                .map(|p| apply(&live, writable, std::slice::from_ref(&Parameter::from(p.clone()))))
                .collect(),
        });
        self.set_atomically.serve(&mut readers, &mut errors, |req| {
            let sets: Vec<Parameter> = req.parameter.iter().cloned().map(Parameter::from).collect();
            SetParametersAtomicallyResponse {
                result: apply(&live, writable, &sets),
            }
        });
        errors
    }
}

/// A set request through `live` (refused when not `writable`).
fn apply(live: &Mutex<LiveConfig>, writable: bool, sets: &[Parameter]) -> raw::SetParametersResult {
    let Ok(mut live) = live.lock() else {
        return result(Err("the node is stopping".into()));
    };
    if !writable {
        let e = ParamError::WritesDisabled;
        live.refused(format!("parameter set refused: {e}"));
        return result(Err(e.to_string()));
    }
    result(live.set_parameters(sets).map_err(|e| e.to_string()))
}

fn result(r: Result<(), String>) -> raw::SetParametersResult {
    match r {
        Ok(()) => raw::SetParametersResult {
            successful: true,
            reason: String::new(),
        },
        Err(reason) => raw::SetParametersResult {
            successful: false,
            reason,
        },
    }
}

/// `list_parameters` as rclcpp answers it: the names under `prefixes` (all when empty) at
/// most `depth` levels deep (0: any depth), and the prefixes of the names listed.
fn list(cfg: &NodeConfig, req: &ListParametersRequest) -> ListParametersResult {
    let deep_enough = |s: &str| req.depth == 0 || (s.matches('.').count() as u64) < req.depth;
    let mut out = ListParametersResult {
        names: vec![],
        prefixes: vec![],
    };
    for (name, _) in params::flatten(cfg) {
        let all = req.prefixes.is_empty() && deep_enough(&name);
        let under = req.prefixes.iter().any(|p| {
            name == *p
                || name
                    .strip_prefix(p.as_str())
                    .is_some_and(|rest| rest.starts_with('.') && deep_enough(rest))
        });
        if all || under {
            if let Some((prefix, _)) = name.rsplit_once('.') {
                if !out.prefixes.iter().any(|p| p == prefix) {
                    out.prefixes.push(prefix.to_string());
                }
            }
            out.names.push(name);
        }
    }
    out
}

/// The descriptor of `name`: type, description with unit and range, read-only for restart
/// fields (and every field when writes are off), the range. An unknown name gets type
/// `NOT_SET` and says so.
fn describe(cfg: Option<&NodeConfig>, name: &str, writable: bool) -> raw::ParameterDescriptor {
    let spec = cfg.and_then(|c| params::find(c, name));
    let mut d = raw::ParameterDescriptor {
        name: name.to_string(),
        r#type: raw::ParameterType::NOT_SET,
        description: "no such parameter".into(),
        additional_constraints: String::new(),
        read_only: true,
        dynamic_typing: false,
        floating_point_range: vec![],
        integer_range: vec![],
    };
    if let Some(s) = spec {
        d.r#type = params::parameter_type(s.kind) as u8;
        d.description = s.text();
        d.additional_constraints = s.constraints.to_string();
        d.read_only = !s.is_live() || !writable;
        // An optional field is NOT_SET or of its kind.
        d.dynamic_typing = s.optional;
        match s.range {
            // rcl_interfaces ranges are closed: an open end is announced as its bound (the
            // description says which).
            Range::Float(from_value, to_value) | Range::AboveFloat(from_value, to_value) => {
                d.floating_point_range.push(raw::FloatingPointRange {
                    from_value,
                    to_value,
                    step: 0.0,
                })
            }
            Range::Integer(from_value, to_value) => d.integer_range.push(raw::IntegerRange {
                from_value,
                to_value,
                step: 0,
            }),
            Range::None => {}
        }
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::DEFAULT_CONFIG;

    fn cfg() -> NodeConfig {
        NodeConfig::from_yaml(DEFAULT_CONFIG).unwrap()
    }

    fn names(prefixes: &[&str], depth: u64) -> (Vec<String>, Vec<String>) {
        let r = list(
            &cfg(),
            &ListParametersRequest {
                prefixes: prefixes.iter().map(|s| s.to_string()).collect(),
                depth,
            },
        );
        (r.names, r.prefixes)
    }

    #[test]
    fn list_follows_rclcpp() {
        let (all, prefixes) = names(&[], 0);
        assert_eq!(all.len(), params::flatten(&cfg()).len());
        assert!(prefixes.contains(&"legs.defaults".to_string()));
        let (top, _) = names(&[], 1);
        assert_eq!(top, ["start_type_description_service", "use_sim_time"]);
        let (two, _) = names(&[], 2);
        assert!(two.contains(&"control.rate_hz".to_string()) && !two.contains(&"legs.defaults.mu".to_string()));
        let (legs, p) = names(&["legs.defaults"], 0);
        assert_eq!(legs.len(), 4);
        assert_eq!(p, ["legs.defaults"]);
        let (lf, _) = names(&["legs.lf"], 0);
        assert_eq!(
            lf,
            [
                "legs.lf.friction_safety",
                "legs.lf.mu",
                "legs.lf.normal_max",
                "legs.lf.normal_min"
            ]
        );
        let (exact, _) = names(&["control.hold_ms"], 0);
        assert_eq!(exact, ["control.hold_ms"]);
    }

    #[test]
    fn descriptors_give_type_range_and_access() {
        let c = cfg();
        let d = describe(Some(&c), "legs.defaults.mu", true);
        assert_eq!(d.r#type, raw::ParameterType::DOUBLE);
        assert!(!d.read_only);
        assert_eq!(d.floating_point_range[0].from_value, 0.001);
        assert_eq!(d.floating_point_range[0].to_value, 10.0);
        assert!(describe(Some(&c), "legs.defaults.mu", false).read_only);
        let d = describe(Some(&c), "allocator.solver.max_iter", true);
        assert_eq!((d.integer_range[0].from_value, d.integer_range[0].to_value), (1, 500));
        let d = describe(Some(&c), "control.rate_hz", true);
        assert!(d.read_only);
        let d = describe(Some(&c), "legs.rf.mu", true);
        assert!(d.dynamic_typing && !d.read_only);
        let d = describe(Some(&c), "nope", true);
        assert_eq!(
            (d.r#type, d.description.as_str()),
            (raw::ParameterType::NOT_SET, "no such parameter")
        );
    }
}
