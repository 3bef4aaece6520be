//! The lifecycle state machine of a managed ROS 2 node, exactly as `rcl_lifecycle` defines
//! it (`default_state_machine.c`) and `rclcpp_lifecycle` drives it
//! (`lifecycle_node_interface_impl.cpp`, Jazzy): pure logic, no ROS, no threads.
//!
//! * [`State::ALL`]: the eleven states in rcl's registration order (what
//!   `get_available_states` lists): `unknown` 0, the primary states `unconfigured` 1,
//!   `inactive` 2, `active` 3, `finalized` 4, and the transition states `configuring` 10,
//!   `cleaningup` 11, `shuttingdown` 12, `activating` 13, `deactivating` 14,
//!   `errorprocessing` 15.
//! * [`TRANSITIONS`]: the 25 transitions in rcl's registration order (what
//!   `get_transition_graph` lists): `configure` 1, `cleanup` 2, `activate` 3, `deactivate` 4,
//!   `shutdown` 5 / 6 / 7 (from unconfigured / inactive / active), and the callback results
//!   `transition_success`, `transition_failure`, `transition_error` out of each transition
//!   state (10-12 configuring, 20-22 cleaning up, 30-32 activating, 40-42 deactivating,
//!   50-52 shutting down, 60-62 error processing).
//! * [`Machine::change_state`]: rclcpp's `change_state`: the requested transition into its
//!   transition state, that state's callback, then the callback's result transition; after
//!   `transition_error` the `on_error` callback runs in `errorprocessing` and its result
//!   leads to `unconfigured` (success) or `finalized`. Each step is one transition event.
//!   A request names its transition by label (when not empty, it takes precedence, as in
//!   rclcpp) or by id, among the current state's transitions only; anything else is refused
//!   with no change and no event.
//!
//! ```
//! use helicoid_node::lifecycle::{CallbackReturn, Machine, State};
//!
//! let mut m = Machine::new();
//! let configure = m.lookup(0, "configure").unwrap();
//! let mut events = vec![];
//! let r = m.change_state(configure, |_| CallbackReturn::Success, |t| events.push((t.start, t.goal)));
//! assert_eq!(r, CallbackReturn::Success);
//! assert_eq!(m.state(), State::Inactive);
//! assert_eq!(events, [(State::Unconfigured, State::Configuring), (State::Configuring, State::Inactive)]);
//! assert!(m.lookup(3, "").is_some()); // activate
//! assert!(m.lookup(4, "").is_none()); // deactivate: not from inactive
//! ```

/// A state of the machine (`lifecycle_msgs/msg/State` ids).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
#[repr(u8)]
pub enum State {
    /// Never current (registered by rcl all the same).
    Unknown = 0,
    /// Primary: nothing built; the initial state.
    Unconfigured = 1,
    /// Primary: built, not answering.
    Inactive = 2,
    /// Primary: answering.
    Active = 3,
    /// Primary: shut down; no transition leaves it.
    Finalized = 4,
    /// Transition state of `configure` (`on_configure`).
    Configuring = 10,
    /// Transition state of `cleanup` (`on_cleanup`).
    CleaningUp = 11,
    /// Transition state of `shutdown` (`on_shutdown`).
    ShuttingDown = 12,
    /// Transition state of `activate` (`on_activate`).
    Activating = 13,
    /// Transition state of `deactivate` (`on_deactivate`).
    Deactivating = 14,
    /// Transition state after a callback's error (`on_error`).
    ErrorProcessing = 15,
}

impl State {
    /// Every state, in rcl's registration order.
    pub const ALL: [State; 11] = [
        State::Unknown,
        State::Unconfigured,
        State::Inactive,
        State::Active,
        State::Finalized,
        State::Configuring,
        State::CleaningUp,
        State::ShuttingDown,
        State::Activating,
        State::Deactivating,
        State::ErrorProcessing,
    ];

    /// The `lifecycle_msgs/msg/State` id.
    pub fn id(self) -> u8 {
        self as u8
    }

    /// rcl's label.
    pub fn label(self) -> &'static str {
        match self {
            State::Unknown => "unknown",
            State::Unconfigured => "unconfigured",
            State::Inactive => "inactive",
            State::Active => "active",
            State::Finalized => "finalized",
            State::Configuring => "configuring",
            State::CleaningUp => "cleaningup",
            State::ShuttingDown => "shuttingdown",
            State::Activating => "activating",
            State::Deactivating => "deactivating",
            State::ErrorProcessing => "errorprocessing",
        }
    }

    /// A primary state (0-4), as opposed to a transition state.
    pub fn is_primary(self) -> bool {
        self.id() <= 4
    }
}

/// What a transition's callback answers (rclcpp's `CallbackReturn`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CallbackReturn {
    /// Done: on to the goal (`transition_success`).
    Success,
    /// Not done, nothing changed: back to the start (`transition_failure`).
    Failure,
    /// Broken: to `errorprocessing` (`transition_error`), then `on_error`.
    Error,
}

impl CallbackReturn {
    /// The label of the transition this result takes out of a transition state.
    pub fn label(self) -> &'static str {
        match self {
            CallbackReturn::Success => SUCCESS,
            CallbackReturn::Failure => FAILURE,
            CallbackReturn::Error => ERROR,
        }
    }
}

/// A transition (`lifecycle_msgs/msg/TransitionDescription`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Transition {
    /// The `lifecycle_msgs/msg/Transition` id.
    pub id: u8,
    /// rcl's label.
    pub label: &'static str,
    /// The state it leaves.
    pub start: State,
    /// The state it enters.
    pub goal: State,
}

const SUCCESS: &str = "transition_success";
const FAILURE: &str = "transition_failure";
const ERROR: &str = "transition_error";

const fn t(id: u8, label: &'static str, start: State, goal: State) -> Transition {
    Transition { id, label, start, goal }
}

use State::*;

/// Every transition, in rcl's registration order.
pub const TRANSITIONS: [Transition; 25] = [
    t(1, "configure", Unconfigured, Configuring),
    t(10, SUCCESS, Configuring, Inactive),
    t(11, FAILURE, Configuring, Unconfigured),
    t(12, ERROR, Configuring, ErrorProcessing),
    t(2, "cleanup", Inactive, CleaningUp),
    t(20, SUCCESS, CleaningUp, Unconfigured),
    t(21, FAILURE, CleaningUp, Inactive),
    t(22, ERROR, CleaningUp, ErrorProcessing),
    t(3, "activate", Inactive, Activating),
    t(30, SUCCESS, Activating, Active),
    t(31, FAILURE, Activating, Inactive),
    t(32, ERROR, Activating, ErrorProcessing),
    t(4, "deactivate", Active, Deactivating),
    t(40, SUCCESS, Deactivating, Inactive),
    t(41, FAILURE, Deactivating, Active),
    t(42, ERROR, Deactivating, ErrorProcessing),
    t(5, "shutdown", Unconfigured, ShuttingDown),
    t(6, "shutdown", Inactive, ShuttingDown),
    t(7, "shutdown", Active, ShuttingDown),
    t(50, SUCCESS, ShuttingDown, Finalized),
    t(51, FAILURE, ShuttingDown, Finalized),
    t(52, ERROR, ShuttingDown, ErrorProcessing),
    t(60, SUCCESS, ErrorProcessing, Unconfigured),
    t(61, FAILURE, ErrorProcessing, Finalized),
    t(62, ERROR, ErrorProcessing, Finalized),
];

/// The transitions out of `state`, in rcl's order (`get_available_transitions`).
pub fn transitions_from(state: State) -> impl Iterator<Item = &'static Transition> {
    TRANSITIONS.iter().filter(move |t| t.start == state)
}

/// The index of `t` in [`TRANSITIONS`] (for per-transition counters).
pub fn index_of(t: &Transition) -> usize {
    TRANSITIONS.iter().position(|x| x == t).unwrap_or(0)
}

/// The callback a transition state runs (rclcpp's `on_configure`, ..., `on_error`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Callback {
    /// `on_configure` (in `configuring`).
    Configure,
    /// `on_cleanup` (in `cleaningup`).
    Cleanup,
    /// `on_activate` (in `activating`).
    Activate,
    /// `on_deactivate` (in `deactivating`).
    Deactivate,
    /// `on_shutdown` (in `shuttingdown`).
    Shutdown,
    /// `on_error` (in `errorprocessing`).
    Error,
}

impl Callback {
    /// The callback of a transition state; `None` for a primary state.
    pub fn of(state: State) -> Option<Callback> {
        Some(match state {
            Configuring => Callback::Configure,
            CleaningUp => Callback::Cleanup,
            Activating => Callback::Activate,
            Deactivating => Callback::Deactivate,
            ShuttingDown => Callback::Shutdown,
            ErrorProcessing => Callback::Error,
            Unknown | Unconfigured | Inactive | Active | Finalized => return None,
        })
    }
}

/// What a managed node reports about its lifecycle (`/diagnostics`, `--summary`): the
/// current state, how often each transition was taken, how many requests were refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Report {
    /// The current state.
    pub state: State,
    /// Per transition, in [`TRANSITIONS`] order: how often it was taken.
    pub taken: [u64; TRANSITIONS.len()],
    /// `change_state` requests refused (no such transition from the current state).
    pub refused: u64,
}

impl Default for Report {
    fn default() -> Self {
        Report {
            state: Unconfigured,
            taken: [0; TRANSITIONS.len()],
            refused: 0,
        }
    }
}

impl Report {
    /// Counts `t` as taken; its goal becomes the state.
    pub fn note(&mut self, t: &Transition) {
        self.taken[index_of(t)] += 1;
        self.state = t.goal;
    }

    /// Every transition taken at least once with its count, in [`TRANSITIONS`] order, named
    /// `label (start -> goal)`.
    pub fn counts(&self) -> Vec<(String, u64)> {
        TRANSITIONS
            .iter()
            .zip(self.taken)
            .filter(|(_, n)| *n > 0)
            .map(|(t, n)| (format!("{} ({} -> {})", t.label, t.start.label(), t.goal.label()), n))
            .collect()
    }

    /// Transitions taken in all.
    pub fn total(&self) -> u64 {
        self.taken.iter().sum()
    }
}

/// The current state and the transitions between states.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Machine {
    state: State,
}

impl Default for Machine {
    fn default() -> Self {
        Machine::new()
    }
}

impl Machine {
    /// A machine in `unconfigured`, as rcl starts one.
    pub fn new() -> Machine {
        Machine { state: Unconfigured }
    }

    /// The current state.
    pub fn state(&self) -> State {
        self.state
    }

    /// The transition a `change_state` request names out of the current state: by `label`
    /// when it is not empty (rclcpp: "the label takes precedence"), else by `id`; `None` when
    /// the current state has no such transition.
    pub fn lookup(&self, id: u8, label: &str) -> Option<&'static Transition> {
        transitions_from(self.state).find(|t| if label.is_empty() { t.id == id } else { t.label == label })
    }

    /// Takes `t` (one of the current state's transitions, from [`Self::lookup`]) as rclcpp
    /// does: into its transition state, `callback(transition state)`, then the result's
    /// transition; after an error `callback(ErrorProcessing)` (`on_error`) and its result's
    /// transition. `event` gets every transition taken, in order. Returns the first
    /// callback's result (`change_state` answers `success` when it is
    /// [`CallbackReturn::Success`]). A `t` that does not leave the current state changes
    /// nothing and returns [`CallbackReturn::Error`].
    pub fn change_state(
        &mut self,
        t: &Transition,
        mut callback: impl FnMut(State) -> CallbackReturn,
        mut event: impl FnMut(&Transition),
    ) -> CallbackReturn {
        if t.start != self.state || !TRANSITIONS.contains(t) {
            return CallbackReturn::Error;
        }
        self.take(t, &mut event);
        let result = callback(self.state);
        self.take_result(result, &mut event);
        if result == CallbackReturn::Error {
            let on_error = callback(self.state);
            self.take_result(on_error, &mut event);
        }
        result
    }

    fn take(&mut self, t: &Transition, event: &mut impl FnMut(&Transition)) {
        self.state = t.goal;
        event(t);
    }

    fn take_result(&mut self, r: CallbackReturn, event: &mut impl FnMut(&Transition)) {
        if let Some(t) = transitions_from(self.state).find(|t| t.label == r.label()) {
            self.take(t, event);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PRIMARY: [State; 4] = [Unconfigured, Inactive, Active, Finalized];

    fn run(
        m: &mut Machine,
        id: u8,
        label: &str,
        results: &[CallbackReturn],
    ) -> (CallbackReturn, Vec<(u8, State, State)>) {
        let t = m.lookup(id, label).expect("a valid transition");
        let mut calls = results.iter();
        let mut events = vec![];
        let r = m.change_state(
            t,
            |_| *calls.next().expect("one result per callback"),
            |t| events.push((t.id, t.start, t.goal)),
        );
        assert!(calls.next().is_none(), "every callback result used");
        (r, events)
    }

    fn machine_in(s: State) -> Machine {
        Machine { state: s }
    }

    #[test]
    fn ids_and_labels_are_rcls() {
        let ids: Vec<(u8, &str)> = State::ALL.iter().map(|s| (s.id(), s.label())).collect();
        assert_eq!(
            ids,
            [
                (0, "unknown"),
                (1, "unconfigured"),
                (2, "inactive"),
                (3, "active"),
                (4, "finalized"),
                (10, "configuring"),
                (11, "cleaningup"),
                (12, "shuttingdown"),
                (13, "activating"),
                (14, "deactivating"),
                (15, "errorprocessing")
            ]
        );
        let primary: Vec<(u8, &str)> = TRANSITIONS
            .iter()
            .filter(|t| t.start.is_primary())
            .map(|t| (t.id, t.label))
            .collect();
        assert_eq!(
            primary,
            [
                (1, "configure"),
                (2, "cleanup"),
                (3, "activate"),
                (4, "deactivate"),
                (5, "shutdown"),
                (6, "shutdown"),
                (7, "shutdown")
            ]
        );
        // Every transition state has exactly success, failure, error, ids base+0..2.
        for s in State::ALL.iter().filter(|s| !s.is_primary()) {
            let out: Vec<&Transition> = transitions_from(*s).collect();
            assert_eq!(out.len(), 3, "{s:?}");
            assert_eq!(
                out.iter().map(|t| t.label).collect::<Vec<_>>(),
                [SUCCESS, FAILURE, ERROR]
            );
            assert_eq!(out[1].id, out[0].id + 1);
            assert_eq!(out[2].id, out[0].id + 2);
        }
        // Ids unique.
        for (i, a) in TRANSITIONS.iter().enumerate() {
            assert!(TRANSITIONS[i + 1..].iter().all(|b| b.id != a.id), "{}", a.id);
            assert_eq!(index_of(a), i);
        }
    }

    #[test]
    fn available_transitions_of_each_primary_state() {
        let of = |s| transitions_from(s).map(|t| t.id).collect::<Vec<_>>();
        assert_eq!(of(Unconfigured), [1, 5]);
        assert_eq!(of(Inactive), [2, 3, 6]);
        assert_eq!(of(Active), [4, 7]);
        assert_eq!(of(Finalized), Vec::<u8>::new());
        assert_eq!(of(Unknown), Vec::<u8>::new());
    }

    #[test]
    fn every_valid_transition_with_each_callback_result() {
        use CallbackReturn::*;
        // (from, id, label, goal on success, goal on failure, on-error's goals on success/failure)
        let cases = [
            (Unconfigured, 1, "configure", Inactive, Unconfigured),
            (Inactive, 2, "cleanup", Unconfigured, Inactive),
            (Inactive, 3, "activate", Active, Inactive),
            (Active, 4, "deactivate", Inactive, Active),
            (Unconfigured, 5, "shutdown", Finalized, Finalized),
            (Inactive, 6, "shutdown", Finalized, Finalized),
            (Active, 7, "shutdown", Finalized, Finalized),
        ];
        for (from, id, label, on_success, on_failure) in cases {
            let mid = TRANSITIONS.iter().find(|t| t.id == id).unwrap().goal;
            // By id and by label (label with a wrong id: the label wins).
            for (rid, rlabel) in [(id, ""), (99, label)] {
                let mut m = machine_in(from);
                let (r, ev) = run(&mut m, rid, rlabel, &[Success]);
                assert_eq!((r, m.state()), (Success, on_success), "{label} from {from:?}");
                assert_eq!(ev.len(), 2);
                assert_eq!((ev[0].0, ev[0].1, ev[0].2), (id, from, mid));
                assert_eq!((ev[1].1, ev[1].2), (mid, on_success));
            }
            let mut m = machine_in(from);
            let (r, ev) = run(&mut m, id, "", &[Failure]);
            assert_eq!((r, m.state()), (Failure, on_failure), "{label} failing from {from:?}");
            assert_eq!(ev[1].2, on_failure);
            // Error: errorprocessing, then on_error decides.
            for (on_error, end) in [(Success, Unconfigured), (Failure, Finalized), (Error, Finalized)] {
                let mut m = machine_in(from);
                let (r, ev) = run(&mut m, id, "", &[Error, on_error]);
                assert_eq!(
                    (r, m.state()),
                    (Error, end),
                    "{label} erring from {from:?}, on_error {on_error:?}"
                );
                let states: Vec<State> = ev.iter().map(|e| e.2).collect();
                assert_eq!(states, [mid, ErrorProcessing, end]);
            }
        }
    }

    #[test]
    fn every_invalid_transition_is_refused() {
        for s in State::ALL {
            let m = machine_in(s);
            for id in 0..=u8::MAX {
                let valid = transitions_from(s).any(|t| t.id == id);
                assert_eq!(m.lookup(id, "").is_some(), valid, "{id} from {s:?}");
            }
            for label in [
                "configure",
                "cleanup",
                "activate",
                "deactivate",
                "shutdown",
                SUCCESS,
                "bogus",
            ] {
                let valid = transitions_from(s).any(|t| t.label == label);
                assert_eq!(m.lookup(0, label).is_some(), valid, "{label} from {s:?}");
            }
        }
        // Nothing leaves finalized; callback results are not requests from a primary state.
        for s in PRIMARY {
            assert!(machine_in(s).lookup(0, SUCCESS).is_none());
            assert!(machine_in(s).lookup(10, "").is_none());
        }
        // A transition of another state changes nothing and emits nothing.
        let mut m = Machine::new();
        let activate = TRANSITIONS.iter().find(|t| t.id == 3).unwrap();
        let mut events = 0;
        let r = m.change_state(activate, |_| CallbackReturn::Success, |_| events += 1);
        assert_eq!((r, m.state(), events), (CallbackReturn::Error, Unconfigured, 0));
    }

    #[test]
    fn callbacks_of_transition_states_and_the_report() {
        for s in State::ALL {
            assert_eq!(Callback::of(s).is_some(), !s.is_primary(), "{s:?}");
        }
        assert_eq!(Callback::of(ErrorProcessing), Some(Callback::Error));
        let mut r = Report::default();
        let mut m = Machine::new();
        let t = m.lookup(1, "").unwrap();
        m.change_state(t, |_| CallbackReturn::Success, |t| r.note(t));
        assert_eq!((r.state, r.total()), (Inactive, 2));
        assert_eq!(
            r.counts(),
            [
                ("configure (unconfigured -> configuring)".to_string(), 1),
                ("transition_success (configuring -> inactive)".to_string(), 1)
            ]
        );
    }

    #[test]
    fn the_whole_cycle() {
        use CallbackReturn::Success;
        let mut m = Machine::new();
        let mut seen = vec![m.state()];
        for label in [
            "configure",
            "activate",
            "deactivate",
            "activate",
            "deactivate",
            "cleanup",
            "configure",
            "shutdown",
        ] {
            let (r, ev) = run(&mut m, 0, label, &[Success]);
            assert_eq!(r, Success);
            assert_eq!(ev[0].1, *seen.last().unwrap());
            seen.push(m.state());
        }
        assert_eq!(
            seen,
            [
                Unconfigured,
                Inactive,
                Active,
                Inactive,
                Active,
                Inactive,
                Unconfigured,
                Inactive,
                Finalized
            ]
        );
    }
}
