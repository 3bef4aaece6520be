//! DDS and ROS 2 set-up of the publisher thread: participant, node, topics, publishers,
//! QoS, and the parameter server.

use std::net::Ipv4Addr;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use helicoid_msgs::{
    diagnostic_msgs::DiagnosticArray, type_description::endpoint_type_hashes, visualization_msgs::MarkerArray,
    FootForces, RosMessage,
};
use ros2_client::{
    dds::rustdds::DomainParticipantBuilder,
    qos::Durability,
    qos::{History, WhenFull},
    Context, MessageTypeName, Name, Node, NodeName, NodeOptions, Publisher, QosProfile,
};

use super::clock::{ClockInput, Stamper};
use super::config::{check_absolute_name, ParameterAccess, RosConfig};
use super::lifecycle::{LifecycleLink, LifecycleServer};
use super::logging::RosLogger;
use super::logging::Rosout;
use super::params::ParamServer;
use super::type_description::{TypeCache, TypeDescriptionServer};
use super::RosError;
use crate::live::LiveConfig;
use crate::sim_time::RosTime;

/// A [`RosError::Create`] of `what`, keeping the reason as its source.
pub(super) fn create_err(what: impl Into<String>, e: impl Into<Box<dyn std::error::Error + Send + Sync>>) -> RosError {
    RosError::Create {
        what: what.into(),
        source: e.into(),
    }
}

/// Everything the thread owns once started.
pub(super) struct Setup {
    pub(super) node: Node,
    /// Keeps the participant alive for as long as the node (the node holds it too).
    pub(super) context: Context,
    /// Published by reference (see the `helicoid-ros` loop): `&'static` here, shortened per call
    /// by covariance, so that the message is serialised straight from the reused buffer.
    pub(super) foot_forces: Publisher<&'static FootForces>,
    pub(super) diagnostics: Publisher<DiagnosticArray>,
    pub(super) markers: Publisher<MarkerArray>,
    pub(super) rosout: Rosout,
    pub(super) params: Option<ParamServer>,
    /// `~/get_type_description`, unless off.
    pub(super) type_description: Option<TypeDescriptionServer>,
    /// The lifecycle services of a managed node.
    pub(super) lifecycle: Option<LifecycleServer>,
    pub(super) live: Option<Arc<Mutex<LiveConfig>>>,
    pub(super) fq_name: String,
    /// The `/clock` subscription (simulated time only).
    pub(super) clock: Option<ClockInput>,
    /// The stamp of what this thread builds: ROS time under simulated time.
    pub(super) stamper: Stamper,
}

/// QoS of `/rosout`: rcl's (`rcl_qos_profile_rosout_default`): reliable, transient local,
/// keep last 1000, lifespan 10 s, so that a burst of log lines reaches every subscriber and
/// a late one still gets the recent lines. Never blocking (`WhenFull::Fail`).
pub(super) fn rosout_qos() -> QosProfile {
    QosProfile::subscription_default()
        .history(History::KeepLast { depth: 1000 })
        .reliability_reliable(WhenFull::Fail)
        .durability(Durability::TransientLocal)
        .lifespan(Some(Duration::from_secs(10)))
}

/// QoS of diagnostics and markers: reliable without ever blocking (`WhenFull::Fail`),
/// volatile, keep last `depth`.
pub(super) fn side_qos(depth: usize) -> QosProfile {
    QosProfile::subscription_default()
        .history(History::KeepLast { depth })
        .reliability_reliable(WhenFull::Fail)
}

/// The topic `name` of `type_name` and a publisher on it, both with `qos`, the type
/// registered in `types`; `shown` names the topic in errors. Not real-time: set-up only.
fn publisher<M: serde::Serialize>(
    node: &mut Node,
    types: &mut TypeCache,
    name: &Name,
    type_name: MessageTypeName,
    qos: QosProfile,
    shown: &str,
) -> Result<Publisher<M>, RosError> {
    types.register(&format!("{}/msg/{}", type_name.package_name(), type_name.type_name()))?;
    let topic = node
        .create_topic(name, type_name, &qos)
        .map_err(|e| create_err(format!("topic {shown}"), e))?;
    node.create_publisher(&topic, Some(qos))
        .map_err(|e| create_err(format!("publisher {shown}"), e))
}

/// Creates the DDS participant (every endpoint announcing its type hash), the node, its
/// publishers, unless off the parameter server and `~/get_type_description`, with
/// `ros_time` (simulated time) the `/clock` subscription that feeds it, and with `lifecycle`
/// the lifecycle services. Not real-time: runs once on the `helicoid-ros` thread before it
/// reports ready.
pub(super) fn setup(
    cfg: &RosConfig,
    domain_id: u16,
    localhost: bool,
    live: Option<Arc<Mutex<LiveConfig>>>,
    ros_time: Option<Arc<RosTime>>,
    lifecycle: Option<(LifecycleLink, RosLogger)>,
) -> Result<Setup, RosError> {
    let mut builder = DomainParticipantBuilder::new(domain_id);
    if localhost {
        builder = builder.with_only_networks([Ipv4Addr::LOCALHOST]);
    }
    let participant = builder
        .build()
        .map_err(|e| create_err(format!("DDS participant (domain {domain_id})"), e))?;
    // Its participant id picks its unicast ports (RTPS 9.6.2.3): what to look for when a
    // peer on the same host does not see this node.
    tracing::info!(
        domain_id,
        participant_id = participant.participant_id(),
        "DDS participant"
    );
    // REP 2011: every endpoint announces its type's hash in USER_DATA, as Jazzy's rmw
    // implementations do (set before any endpoint exists: the context creates some).
    for (dds_type, hash) in endpoint_type_hashes()? {
        participant.set_endpoint_user_data_for_type(&dds_type, hash.user_data().into_bytes());
    }
    let context = Context::from_domain_participant(participant)
        .map_err(|e| create_err(format!("ROS context (domain {domain_id})"), e))?;
    let node_name = NodeName::new(&cfg.namespace, &cfg.node_name)
        .map_err(|e| create_err(format!("node name {}", cfg.node_name), e))?;
    let fq_name = node_name.fully_qualified_name();
    // rcl's logger name: the fully qualified node name, '.'-separated, no leading dot.
    let logger_name = fq_name.trim_start_matches('/').replace('/', ".");
    // ros2-client's own parameter services stay off: `params` serves them. Its parameter
    // store only turns the changes `LiveConfig` reports into `/parameter_events`.
    let serve_params = cfg.parameters != ParameterAccess::Off;
    // `/rosout` is this node's own writer (`rosout_qos`): ros2-client's keeps only the
    // newest line.
    let mut options = NodeOptions::new()
        .enable_rosout(false)
        .start_parameter_services(false)
        .allow_undeclared_parameters(true);
    if let Some(l) = live.as_ref().filter(|_| serve_params) {
        let running = l
            .lock()
            .map_err(|_| create_err("parameters", "the configuration lock is poisoned"))?
            .running()
            .clone();
        for (name, value) in crate::params::flatten(&running) {
            options = options.declare_parameter(&name, value);
        }
    }
    let mut node = context
        .new_node(node_name, options)
        .map_err(|e| create_err(format!("node {fq_name}"), e))?;

    // The types of the node's endpoints, as rcl's node type cache registers them. The
    // node's own `/parameter_events` writer (ros2-client's) carries ParameterEvent.
    let mut types = TypeCache::default();
    types.register("rcl_interfaces/msg/ParameterEvent")?;
    // Expanded against the node and remapped (`RosConfig::resolve_topic`), as rcl does.
    let topic_name = |key: &str, t: &str| {
        cfg.resolve_topic(t)
            .and_then(|full| check_absolute_name(&full))
            .map_err(|reason| create_err(format!("topic {key} {t}"), reason))
    };
    let ff_name = topic_name("foot_forces_topic", &cfg.foot_forces_topic)?;
    let diag_name = topic_name("diagnostics_topic", &cfg.diagnostics_topic)?;
    let markers_name = topic_name("markers_topic", &cfg.markers_topic)?;

    let foot_forces = publisher(
        &mut node,
        &mut types,
        &ff_name,
        FootForces::type_name(),
        cfg.foot_forces_qos.profile(),
        &cfg.foot_forces_topic,
    )?;
    let diagnostics = publisher(
        &mut node,
        &mut types,
        &diag_name,
        DiagnosticArray::type_name(),
        side_qos(1),
        &cfg.diagnostics_topic,
    )?;
    let markers = publisher(
        &mut node,
        &mut types,
        &markers_name,
        MarkerArray::type_name(),
        side_qos(1),
        &cfg.markers_topic,
    )?;
    let rosout = if cfg.rosout {
        let rosout_name = Name::new("/", "rosout").map_err(|e| create_err("topic /rosout", e))?;
        Some(publisher(
            &mut node,
            &mut types,
            &rosout_name,
            MessageTypeName::new("rcl_interfaces", "Log"),
            rosout_qos(),
            "/rosout",
        )?)
    } else {
        None
    };
    let (clock, stamper) = match ros_time {
        Some(t) => {
            let name = topic_name("clock", super::clock::CLOCK_TOPIC)?;
            // A subscription's type is in the node's type cache too (rcl registers it).
            types.register("rosgraph_msgs/msg/Clock")?;
            (
                Some(ClockInput::new(&mut node, &name, Arc::clone(&t))?),
                Stamper::Sim(t),
            )
        }
        None => (None, Stamper::System),
    };
    let params = match live.as_ref().filter(|_| serve_params) {
        Some(l) => Some(ParamServer::new(
            &mut node,
            &mut types,
            context.domain_participant(),
            cfg,
            Arc::clone(l),
            cfg.parameters,
        )?),
        None => None,
    };
    let lifecycle = match lifecycle {
        Some((link, logger)) => Some(LifecycleServer::new(
            &mut node,
            &mut types,
            context.domain_participant(),
            cfg,
            link,
            logger,
        )?),
        None => None,
    };
    // Last, so that every endpoint's type is in the cache it answers from.
    let type_description = if cfg.start_type_description_service {
        Some(TypeDescriptionServer::new(
            &mut node,
            context.domain_participant(),
            cfg,
            types,
        )?)
    } else {
        None
    };
    Ok(Setup {
        node,
        context,
        foot_forces,
        diagnostics,
        markers,
        rosout: Rosout {
            publisher: rosout,
            logger_name,
            stamper: stamper.clone(),
        },
        params,
        type_description,
        lifecycle,
        live,
        fq_name,
        clock,
        stamper,
    })
}
