//! The node's ROS 2 services (ros2-client `Server`s), as rmw_fastrtps serves them: created
//! with `ServiceMapping::Enhanced` and ROS 2's service QoS, polled by the `helicoid-ros`
//! thread every [`SERVICE_POLL`] ([`Service::serve`] answers every request waiting). Used by
//! the parameter services ([`super::params`]) and `~/get_type_description`
//! ([`super::type_description`]).
//!
//! A request can arrive before this side has discovered the client's reply reader (the
//! client starts asking when it has discovered the service, not when the service has
//! discovered it), and a reply written then would never reach it. As rmw_fastrtps does,
//! such a reply waits until the reader is discovered (then one more poll, for the writer to
//! match it), at most [`REPLY_WAIT`].

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use ros2_client::{
    dds::rustdds::DomainParticipant,
    qos::{History, WhenFull},
    Gid, Name, Node, QosProfile, RmwRequestId, Server, ServiceMapping, ServiceTypeName,
};

use super::{config::RosConfig, setup::create_err, type_description::TypeCache, RosError};

/// How often the services are polled (the `helicoid-ros` schedule's parameters entry).
pub const SERVICE_POLL: Duration = Duration::from_millis(2);

/// Longest a reply waits for this side to discover the client's reply reader. Generous:
/// on a loaded 2-core machine discovery can take longer than a second (a fresh-clone
/// test run under load timed out waiting for a `list_parameters` reply with a 1 s wait
/// here); it holds only that reply, never the thread.
pub const REPLY_WAIT: Duration = Duration::from_secs(5);

/// One service: its server, its reply topic and the replies waiting for their reader.
pub(super) struct Service<Req, Resp>
where
    Req: ros2_client::Message,
    Resp: ros2_client::Message,
{
    server: Server<Req, Resp>,
    what: &'static str,
    reply_topic: String,
    waiting: VecDeque<Waiting<Resp>>,
}

struct Waiting<Resp> {
    id: RmwRequestId,
    reply: Resp,
    since: Instant,
    reader_seen: Option<Instant>,
}

/// The readers discovery knows, as (GID, GUID prefix, topic), read from it at most once.
pub(super) struct DiscoveredReaders<'a> {
    participant: &'a DomainParticipant,
    cache: Option<Vec<(Gid, [u8; 12], String)>>,
}

impl<'a> DiscoveredReaders<'a> {
    /// The readers `participant`'s discovery knows, read when first needed.
    pub(super) fn new(participant: &'a DomainParticipant) -> Self {
        DiscoveredReaders {
            participant,
            cache: None,
        }
    }

    fn get(&mut self) -> &[(Gid, [u8; 12], String)] {
        let participant = self.participant;
        self.cache.get_or_insert_with(|| {
            participant
                .discovered_readers()
                .into_iter()
                .map(|r| {
                    let gid = Gid::from(r.reader_proxy.remote_reader_guid);
                    let prefix = std::array::from_fn(|i| gid.as_bytes()[i]);
                    (gid, prefix, r.subscription_topic_data.topic_name().clone())
                })
                .collect()
        })
    }
}

/// The client's reply reader, as discovery knows it: the reader whose GID the request
/// names (Fast DDS clients name their reply reader), else any reader of the reply topic in
/// the client's participant.
fn reader_known(readers: &[(Gid, [u8; 12], String)], id: &RmwRequestId, reply_topic: &str) -> bool {
    let prefix: [u8; 12] = std::array::from_fn(|i| id.writer_gid.as_bytes()[i]);
    readers
        .iter()
        .any(|(gid, p, topic)| *gid == id.writer_gid || (*p == prefix && topic == reply_topic))
}

/// QoS of the services, requests and replies: ROS 2's `rmw_qos_profile_parameters`
/// (reliable, volatile, keep last 1000), never blocking. History depth does not take part
/// in QoS matching, but a reliable endpoint still loses what its history cannot hold:
/// - requests: with `rmw_qos_profile_services_default`'s keep last 10, the requests that
///   came while this thread was held up for more than 10 of them were overwritten before it
///   read them, acknowledged and never answered (a 1 kHz parameter flood on a loaded machine
///   lost 21 in a row);
/// - replies: a client that stops reading for a moment (a descheduled process under a burst
///   of requests) gets every reply repaired; with keep last 10 a 1 kHz client lost 257
///   replies in one such stall.
fn service_qos() -> QosProfile {
    QosProfile::subscription_default()
        .history(History::KeepLast { depth: 1000 })
        .reliability_reliable(WhenFull::Fail)
}

/// The name of the node's service `~/<what>` (the one place it is built): expanded against
/// the node's namespace and name, then remapped ([`RosConfig::resolve_service`], as rcl
/// resolves a service name).
pub(super) fn service_name(cfg: &RosConfig, what: &str) -> Result<Name, RosError> {
    let full = cfg
        .resolve_service(&format!("~/{what}"))
        .map_err(|reason| create_err(format!("service name ~/{what}"), reason))?;
    Name::parse(&full).map_err(|e| create_err(format!("service name {full}"), e))
}

/// The DDS topic of the replies of service `name` (absolute): `rr/<node>/<service>Reply`.
fn reply_topic(name: &Name) -> String {
    format!("rr{name}Reply")
}

/// The node's service `~/<what>` (see [`service_name`]) of type `package/srv/ty`, mapped as Fast DDS maps
/// services (`ServiceMapping::Enhanced`), with the services' QoS; its type is registered in
/// `types` (as `rcl_service_init` registers it). Not real-time: set-up.
pub(super) fn service<Req, Resp>(
    node: &mut Node,
    types: &mut TypeCache,
    cfg: &RosConfig,
    what: &'static str,
    package: &str,
    ty: &str,
) -> Result<Service<Req, Resp>, RosError>
where
    Req: ros2_client::Message + Clone + 'static,
    Resp: ros2_client::Message + 'static,
{
    let name = service_name(cfg, what)?;
    types.register(&format!("{package}/srv/{ty}"))?;
    let server = node
        .create_server(
            ServiceMapping::Enhanced,
            &name,
            &ServiceTypeName::new(package, ty),
            service_qos(),
            service_qos(),
        )
        .map_err(|e| create_err(format!("service {name}"), e))?;
    Ok(Service {
        server,
        what,
        reply_topic: reply_topic(&name),
        waiting: VecDeque::new(),
    })
}

impl<Req, Resp> Service<Req, Resp>
where
    Req: ros2_client::Message + Clone + 'static,
    Resp: ros2_client::Message + 'static,
{
    /// Answers the requests waiting with `answer` (replies whose reader is unknown wait).
    pub(super) fn serve(
        &mut self,
        readers: &mut DiscoveredReaders<'_>,
        errors: &mut ServeErrors,
        mut answer: impl FnMut(Req) -> Resp,
    ) {
        loop {
            match self.server.receive_request() {
                Ok(Some((id, req))) => {
                    tracing::debug!(service = self.what, ?id, "service request");
                    self.waiting.push_back(Waiting {
                        id,
                        reply: answer(req),
                        since: Instant::now(),
                        reader_seen: None,
                    });
                }
                Ok(None) => break,
                Err(e) => {
                    errors.push((self.what, e.to_string()));
                    break;
                }
            }
        }
        if self.waiting.is_empty() {
            return;
        }
        let known = readers.get();
        let now = Instant::now();
        let mut i = 0;
        while i < self.waiting.len() {
            let w = &mut self.waiting[i];
            let known_now = reader_known(known, &w.id, &self.reply_topic);
            // Known when the request came: send now. Found later: give the writer one
            // poll to match it first.
            let ready = match (w.reader_seen, known_now) {
                (None, true) if now.duration_since(w.since) < SERVICE_POLL => true,
                (None, true) => {
                    w.reader_seen = Some(now);
                    false
                }
                (Some(t), _) => now.duration_since(t) >= SERVICE_POLL,
                (None, false) => false,
            } || now.duration_since(w.since) >= REPLY_WAIT;
            if ready {
                if let Some(w) = self.waiting.remove(i) {
                    if let Err(e) = self.server.send_response(w.id, w.reply) {
                        errors.push((self.what, e.to_string()));
                    }
                }
            } else {
                i += 1;
            }
        }
    }
}

/// Failures of the services while running, for the thread's error report.
pub type ServeErrors = Vec<(&'static str, String)>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_reply_topics_follow_the_nodes_name() {
        let hex1 = RosConfig {
            namespace: "/hex1".into(),
            node_name: "legs".into(),
            ..RosConfig::default()
        };
        let name = service_name(&hex1, "get_type_description").unwrap();
        assert_eq!(name.to_string(), "/hex1/legs/get_type_description");
        assert_eq!(reply_topic(&name), "rr/hex1/legs/get_type_descriptionReply");
        let root = service_name(&RosConfig::default(), "get_parameters").unwrap();
        assert_eq!(reply_topic(&root), "rr/helicoid/get_parametersReply");
        // A remap rule moves a service as rcl moves it.
        let moved = RosConfig {
            remappings: vec!["rosservice://~/get_parameters:=/elsewhere/get".into()],
            ..RosConfig::default()
        };
        assert_eq!(
            reply_topic(&service_name(&moved, "get_parameters").unwrap()),
            "rr/elsewhere/getReply"
        );
    }
}
