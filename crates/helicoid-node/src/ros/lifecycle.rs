//! The ROS 2 interface of a managed node (`ros.lifecycle: true`), as `rcl_lifecycle`
//! (`com_interface.c`) and `rclcpp_lifecycle` serve it: the services `~/change_state`,
//! `~/get_state`, `~/get_available_states`, `~/get_available_transitions`,
//! `~/get_transition_graph` (`lifecycle_msgs/srv/*`, ROS 2's service QoS) and the topic
//! `~/transition_event` (`lifecycle_msgs/msg/TransitionEvent`, rcl's default publisher QoS:
//! reliable, volatile, keep last 10), over the state machine of [`crate::lifecycle`].
//!
//! The `helicoid-ros` thread serves them. A `change_state` runs each transition's callback
//! on the supervising thread ([`LifecycleRequest`], sent through [`LifecycleLink`]) and waits
//! for its result, as rclcpp runs the callback inside the service call: the reply goes out
//! once the node is in its new primary state. An invalid request (no such transition from
//! the current state) answers `success: false` and changes nothing. Every transition taken
//! publishes one event (start and goal state; timestamp 0 and an empty transition, as rcl
//! fills it), is logged (tracing and `/rosout`) and counted ([`Report`]).

use std::sync::{mpsc, Arc, Mutex};
use std::time::Duration;

use helicoid_msgs::diagnostic_msgs::{DiagnosticStatus, KeyValue};
use helicoid_msgs::lifecycle_msgs::{
    self as msgs, ChangeStateRequest, ChangeStateResponse, GetAvailableStatesRequest, GetAvailableStatesResponse,
    GetAvailableTransitionsRequest, GetAvailableTransitionsResponse, GetStateRequest, GetStateResponse,
    TransitionEvent,
};
use helicoid_msgs::RosMessage;
use ros2_client::{dds::rustdds::DomainParticipant, Name, Node, Publisher};

use super::logging::{trace_log, LogLevel, RosLogger};
use super::service::{self, DiscoveredReaders, ServeErrors, Service};
use super::setup::{create_err, side_qos};
use super::{config::RosConfig, type_description::TypeCache, RosError};
use crate::lifecycle::{transitions_from, Callback, CallbackReturn, Machine, Report, State, Transition, TRANSITIONS};

/// Longest a transition's callback may take on the supervising thread before it counts as
/// an error (`transition_error`, then `on_error`). Generous: `configure` builds the solvers
/// and the iceoryx2 ports, tens of milliseconds on a loaded machine.
pub const CALLBACK_WAIT: Duration = Duration::from_secs(10);

/// Name of the diagnostic status of a managed node.
pub const LIFECYCLE_STATUS_NAME: &str = "helicoid: lifecycle";

/// One callback for the supervising thread to run: it answers on `reply`.
#[derive(Debug)]
pub struct LifecycleRequest {
    /// Which callback.
    pub callback: Callback,
    /// Where the result goes.
    pub reply: mpsc::Sender<CallbackReturn>,
}

/// What joins the `helicoid-ros` thread's lifecycle services to the supervising thread.
#[derive(Debug, Clone)]
pub struct LifecycleLink {
    /// The callbacks to run.
    pub requests: mpsc::Sender<LifecycleRequest>,
    /// The state and the counts, updated at every transition (read for `--summary`).
    pub report: Arc<Mutex<Report>>,
}

/// The lifecycle services and the transition-event publisher of one node.
pub struct LifecycleServer {
    participant: DomainParticipant,
    machine: Machine,
    link: LifecycleLink,
    logger: RosLogger,
    events: Publisher<TransitionEvent>,
    change_state: Service<ChangeStateRequest, ChangeStateResponse>,
    get_state: Service<GetStateRequest, GetStateResponse>,
    get_available_states: Service<GetAvailableStatesRequest, GetAvailableStatesResponse>,
    get_available_transitions: Service<GetAvailableTransitionsRequest, GetAvailableTransitionsResponse>,
    get_transition_graph: Service<GetAvailableTransitionsRequest, GetAvailableTransitionsResponse>,
}

fn state_msg(s: State) -> msgs::State {
    msgs::State {
        id: s.id(),
        label: s.label().into(),
    }
}

fn description(t: &Transition) -> msgs::TransitionDescription {
    msgs::TransitionDescription {
        transition: msgs::Transition {
            id: t.id,
            label: t.label.into(),
        },
        start_state: state_msg(t.start),
        goal_state: state_msg(t.goal),
    }
}

impl LifecycleServer {
    /// Creates the five services and the `~/transition_event` publisher (names resolved by
    /// `cfg`: the node's namespace, name and remap rules; types registered in `types`); the
    /// machine starts `unconfigured`. Not real-time: set-up only.
    pub fn new(
        node: &mut Node,
        types: &mut TypeCache,
        participant: DomainParticipant,
        cfg: &RosConfig,
        link: LifecycleLink,
        logger: RosLogger,
    ) -> Result<LifecycleServer, RosError> {
        let topic = cfg
            .resolve_topic("~/transition_event")
            .map_err(|reason| create_err("topic name ~/transition_event", reason))?;
        let name = Name::parse(&topic).map_err(|e| create_err(format!("topic name {topic}"), e))?;
        // rcl_publisher_get_default_options(): rmw_qos_profile_default, reliable, volatile,
        // keep last 10 (never blocking here).
        let qos = side_qos(10);
        types.register("lifecycle_msgs/msg/TransitionEvent")?;
        let t = node
            .create_topic(&name, TransitionEvent::type_name(), &qos)
            .map_err(|e| create_err(format!("topic {topic}"), e))?;
        let events = node
            .create_publisher(&t, Some(qos))
            .map_err(|e| create_err(format!("publisher {topic}"), e))?;
        let pkg = "lifecycle_msgs";
        Ok(LifecycleServer {
            change_state: service::service(node, types, cfg, "change_state", pkg, "ChangeState")?,
            get_state: service::service(node, types, cfg, "get_state", pkg, "GetState")?,
            get_available_states: service::service(
                node,
                types,
                cfg,
                "get_available_states",
                pkg,
                "GetAvailableStates",
            )?,
            get_available_transitions: service::service(
                node,
                types,
                cfg,
                "get_available_transitions",
                pkg,
                "GetAvailableTransitions",
            )?,
            get_transition_graph: service::service(
                node,
                types,
                cfg,
                "get_transition_graph",
                pkg,
                "GetAvailableTransitions",
            )?,
            machine: Machine::new(),
            participant,
            link,
            logger,
            events,
        })
    }

    /// The current state.
    pub fn state(&self) -> State {
        self.machine.state()
    }

    /// Answers every request waiting; a `change_state` waits for its callbacks (at most
    /// [`CALLBACK_WAIT`] each). Returns the failures. Not real-time.
    pub fn poll(&mut self) -> ServeErrors {
        let mut errors = ServeErrors::new();
        let LifecycleServer {
            participant,
            machine,
            link,
            logger,
            events,
            change_state,
            get_state,
            get_available_states,
            get_available_transitions,
            get_transition_graph,
        } = self;
        let mut readers = DiscoveredReaders::new(participant);
        let log = |level: LogLevel, line: String| {
            trace_log!(level, line);
            logger.log(level, line);
        };
        let mut event_errors = Vec::new();
        change_state.serve(&mut readers, &mut errors, |req| {
            let (id, label) = (req.transition.id, req.transition.label.as_str());
            let Some(t) = machine.lookup(id, label) else {
                if let Ok(mut r) = link.report.lock() {
                    r.refused += 1;
                }
                let asked = if label.is_empty() {
                    format!("{id}")
                } else {
                    format!("{label:?}")
                };
                log(
                    LogLevel::Warn,
                    format!(
                        "lifecycle: change_state refused: no transition {asked} from state {}",
                        machine.state().label()
                    ),
                );
                return ChangeStateResponse { success: false };
            };
            let result = machine.change_state(
                t,
                |state| run_callback(link, state, &log),
                |t| {
                    if let Ok(mut r) = link.report.lock() {
                        r.note(t);
                    }
                    log(
                        LogLevel::Info,
                        format!(
                            "lifecycle: {} ({}): {} -> {}",
                            t.label,
                            t.id,
                            t.start.label(),
                            t.goal.label()
                        ),
                    );
                    let event = TransitionEvent {
                        start_state: state_msg(t.start),
                        goal_state: state_msg(t.goal),
                        ..TransitionEvent::default()
                    };
                    if let Err(e) = events.publish(event) {
                        event_errors.push(("transition_event", e.to_string()));
                    }
                },
            );
            ChangeStateResponse {
                success: result == CallbackReturn::Success,
            }
        });
        errors.append(&mut event_errors);
        let current = machine.state();
        get_state.serve(&mut readers, &mut errors, |_| GetStateResponse {
            current_state: state_msg(current),
        });
        get_available_states.serve(&mut readers, &mut errors, |_| GetAvailableStatesResponse {
            available_states: State::ALL.into_iter().map(state_msg).collect(),
        });
        get_available_transitions.serve(&mut readers, &mut errors, |_| GetAvailableTransitionsResponse {
            available_transitions: transitions_from(current).map(description).collect(),
        });
        get_transition_graph.serve(&mut readers, &mut errors, |_| GetAvailableTransitionsResponse {
            available_transitions: TRANSITIONS.iter().map(description).collect(),
        });
        errors
    }

    /// The diagnostic status: OK when active, WARN otherwise (the node answers nothing), with
    /// the state, the transitions taken (in all and each) and the requests refused.
    pub fn status(&self, hardware_id: &str) -> DiagnosticStatus {
        let report = self.link.report.lock().map(|r| *r).unwrap_or_default();
        let state = self.machine.state();
        let kv = |key: &str, value: String| KeyValue { key: key.into(), value };
        let mut values = vec![
            kv("state", state.label().into()),
            kv("state id", state.id().to_string()),
            kv("transitions", report.total().to_string()),
            kv("change_state refused", report.refused.to_string()),
        ];
        values.extend(report.counts().into_iter().map(|(k, n)| kv(&k, n.to_string())));
        DiagnosticStatus {
            level: if state == State::Active {
                DiagnosticStatus::OK
            } else {
                DiagnosticStatus::WARN
            },
            name: LIFECYCLE_STATUS_NAME.into(),
            message: format!("{} (managed node)", state.label()),
            hardware_id: hardware_id.into(),
            values,
        }
    }
}

/// Runs the callback of transition state `state` on the supervising thread and waits for
/// its result; no answer (the supervisor gone, or later than [`CALLBACK_WAIT`]) is an error.
fn run_callback(link: &LifecycleLink, state: State, log: &impl Fn(LogLevel, String)) -> CallbackReturn {
    let Some(callback) = Callback::of(state) else {
        return CallbackReturn::Error;
    };
    let (reply, answer) = mpsc::channel();
    if link.requests.send(LifecycleRequest { callback, reply }).is_err() {
        log(
            LogLevel::Error,
            format!("lifecycle: {callback:?}: the node is stopping"),
        );
        return CallbackReturn::Error;
    }
    match answer.recv_timeout(CALLBACK_WAIT) {
        Ok(r) => r,
        Err(e) => {
            log(
                LogLevel::Error,
                format!("lifecycle: {callback:?} gave no result ({e}): transition_error"),
            );
            CallbackReturn::Error
        }
    }
}
