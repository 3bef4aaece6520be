//! `lifecycle_msgs` (ROS 2 Jazzy): the messages [`State`], [`Transition`],
//! [`TransitionDescription`], [`TransitionEvent`] and the request and response types of the
//! services [`ChangeState`](ChangeStateRequest), [`GetState`](GetStateRequest),
//! [`GetAvailableStates`](GetAvailableStatesRequest) and
//! [`GetAvailableTransitions`](GetAvailableTransitionsRequest) (also served as
//! `get_transition_graph`), the interface of a managed (lifecycle) node.
//!
//! A service whose request is empty has rosidl's placeholder field
//! `structure_needs_at_least_one_member` (one `uint8`, on the wire as in its type description).

use serde::{Deserialize, Serialize};

use crate::ros_message;

/// `lifecycle_msgs/msg/State`: a state of the lifecycle state machine.
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq, Eq)]
pub struct State {
    /// One of the `PRIMARY_STATE_*` or `TRANSITION_STATE_*` ids.
    pub id: u8,
    /// Its label (`unconfigured`, `inactive`, ...).
    pub label: String,
}
ros_message!(State, "lifecycle_msgs", "State");

impl State {
    /// Primary state: unknown (never current).
    pub const PRIMARY_STATE_UNKNOWN: u8 = 0;
    /// Primary state: unconfigured.
    pub const PRIMARY_STATE_UNCONFIGURED: u8 = 1;
    /// Primary state: inactive.
    pub const PRIMARY_STATE_INACTIVE: u8 = 2;
    /// Primary state: active.
    pub const PRIMARY_STATE_ACTIVE: u8 = 3;
    /// Primary state: finalized.
    pub const PRIMARY_STATE_FINALIZED: u8 = 4;
    /// Transition state: configuring.
    pub const TRANSITION_STATE_CONFIGURING: u8 = 10;
    /// Transition state: cleaning up.
    pub const TRANSITION_STATE_CLEANINGUP: u8 = 11;
    /// Transition state: shutting down.
    pub const TRANSITION_STATE_SHUTTINGDOWN: u8 = 12;
    /// Transition state: activating.
    pub const TRANSITION_STATE_ACTIVATING: u8 = 13;
    /// Transition state: deactivating.
    pub const TRANSITION_STATE_DEACTIVATING: u8 = 14;
    /// Transition state: error processing.
    pub const TRANSITION_STATE_ERRORPROCESSING: u8 = 15;
}

/// `lifecycle_msgs/msg/Transition`: a transition between two states.
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq, Eq)]
pub struct Transition {
    /// One of the `TRANSITION_*` ids.
    pub id: u8,
    /// Its label (`configure`, `transition_success`, ...).
    pub label: String,
}
ros_message!(Transition, "lifecycle_msgs", "Transition");

#[allow(missing_docs)]
impl Transition {
    pub const TRANSITION_CREATE: u8 = 0;
    pub const TRANSITION_CONFIGURE: u8 = 1;
    pub const TRANSITION_CLEANUP: u8 = 2;
    pub const TRANSITION_ACTIVATE: u8 = 3;
    pub const TRANSITION_DEACTIVATE: u8 = 4;
    pub const TRANSITION_UNCONFIGURED_SHUTDOWN: u8 = 5;
    pub const TRANSITION_INACTIVE_SHUTDOWN: u8 = 6;
    pub const TRANSITION_ACTIVE_SHUTDOWN: u8 = 7;
    pub const TRANSITION_DESTROY: u8 = 8;
    pub const TRANSITION_ON_CONFIGURE_SUCCESS: u8 = 10;
    pub const TRANSITION_ON_CONFIGURE_FAILURE: u8 = 11;
    pub const TRANSITION_ON_CONFIGURE_ERROR: u8 = 12;
    pub const TRANSITION_ON_CLEANUP_SUCCESS: u8 = 20;
    pub const TRANSITION_ON_CLEANUP_FAILURE: u8 = 21;
    pub const TRANSITION_ON_CLEANUP_ERROR: u8 = 22;
    pub const TRANSITION_ON_ACTIVATE_SUCCESS: u8 = 30;
    pub const TRANSITION_ON_ACTIVATE_FAILURE: u8 = 31;
    pub const TRANSITION_ON_ACTIVATE_ERROR: u8 = 32;
    pub const TRANSITION_ON_DEACTIVATE_SUCCESS: u8 = 40;
    pub const TRANSITION_ON_DEACTIVATE_FAILURE: u8 = 41;
    pub const TRANSITION_ON_DEACTIVATE_ERROR: u8 = 42;
    pub const TRANSITION_ON_SHUTDOWN_SUCCESS: u8 = 50;
    pub const TRANSITION_ON_SHUTDOWN_FAILURE: u8 = 51;
    pub const TRANSITION_ON_SHUTDOWN_ERROR: u8 = 52;
    pub const TRANSITION_ON_ERROR_SUCCESS: u8 = 60;
    pub const TRANSITION_ON_ERROR_FAILURE: u8 = 61;
    pub const TRANSITION_ON_ERROR_ERROR: u8 = 62;
    pub const TRANSITION_CALLBACK_SUCCESS: u8 = 97;
    pub const TRANSITION_CALLBACK_FAILURE: u8 = 98;
    pub const TRANSITION_CALLBACK_ERROR: u8 = 99;
}

/// `lifecycle_msgs/msg/TransitionDescription`: a transition with its start and goal states.
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq, Eq)]
pub struct TransitionDescription {
    /// The transition.
    pub transition: Transition,
    /// The state it leaves.
    pub start_state: State,
    /// The state it enters.
    pub goal_state: State,
}
ros_message!(TransitionDescription, "lifecycle_msgs", "TransitionDescription");

/// `lifecycle_msgs/msg/TransitionEvent`: published on `~/transition_event` at every change of
/// state.
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq, Eq)]
pub struct TransitionEvent {
    /// Time of the event, ns (rcl_lifecycle leaves it 0).
    pub timestamp: u64,
    /// The transition taken (rcl_lifecycle leaves it zero: id 0, empty label).
    pub transition: Transition,
    /// The state left.
    pub start_state: State,
    /// The state entered.
    pub goal_state: State,
}
ros_message!(TransitionEvent, "lifecycle_msgs", "TransitionEvent");

/// Request of `lifecycle_msgs/srv/ChangeState`.
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq, Eq)]
pub struct ChangeStateRequest {
    /// The transition to take, by its label when not empty, else by its id.
    pub transition: Transition,
}
impl ros2_client::Message for ChangeStateRequest {}

/// Response of `lifecycle_msgs/srv/ChangeState`.
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq, Eq)]
pub struct ChangeStateResponse {
    /// The transition was taken and its callback succeeded.
    pub success: bool,
}
impl ros2_client::Message for ChangeStateResponse {}

/// Request of `lifecycle_msgs/srv/GetState` (empty).
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq, Eq)]
pub struct GetStateRequest {
    /// rosidl's placeholder of an empty structure.
    pub structure_needs_at_least_one_member: u8,
}
impl ros2_client::Message for GetStateRequest {}

/// Response of `lifecycle_msgs/srv/GetState`.
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq, Eq)]
pub struct GetStateResponse {
    /// The current state.
    pub current_state: State,
}
impl ros2_client::Message for GetStateResponse {}

/// Request of `lifecycle_msgs/srv/GetAvailableStates` (empty).
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq, Eq)]
pub struct GetAvailableStatesRequest {
    /// rosidl's placeholder of an empty structure.
    pub structure_needs_at_least_one_member: u8,
}
impl ros2_client::Message for GetAvailableStatesRequest {}

/// Response of `lifecycle_msgs/srv/GetAvailableStates`.
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq, Eq)]
pub struct GetAvailableStatesResponse {
    /// Every state of the machine.
    pub available_states: Vec<State>,
}
impl ros2_client::Message for GetAvailableStatesResponse {}

/// Request of `lifecycle_msgs/srv/GetAvailableTransitions` (empty; also the type of
/// `get_transition_graph`).
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq, Eq)]
pub struct GetAvailableTransitionsRequest {
    /// rosidl's placeholder of an empty structure.
    pub structure_needs_at_least_one_member: u8,
}
impl ros2_client::Message for GetAvailableTransitionsRequest {}

/// Response of `lifecycle_msgs/srv/GetAvailableTransitions`.
#[derive(Serialize, Deserialize, Clone, Debug, Default, PartialEq, Eq)]
pub struct GetAvailableTransitionsResponse {
    /// The transitions (of the current state, or every one for `get_transition_graph`).
    pub available_transitions: Vec<TransitionDescription>,
}
impl ros2_client::Message for GetAvailableTransitionsResponse {}
