"""A managed (lifecycle) node, `ros.lifecycle: true`, driven from rclpy with lifecycle_msgs
service clients, as a lifecycle manager (nav2's, a launch file's) drives an rclcpp
LifecycleNode: the real `helicoid run` binary, its iceoryx2 input from the `publish` helper
of helicoid_testing.py at 500 Hz, its iceoryx2 ForceSetpoints and ROS outputs read in this
process. Each test has a ROS_DOMAIN_ID of its own (`dds_domain()`).

Every check awaits an event (a service reply, a transition event, a /diagnostics report
showing the loop ticked); absence of output is judged from the outputs' own stamps against
the times of the replies (CLOCK_MONOTONIC and the wall clock of this machine, shared by both
processes), never from how long something took.
"""

import json
import time

import pytest

import helicoid_ipc as hi
import rclpy_testing as rt
from helicoid_testing import (  # noqa: F401 (built: autouse fixture)
    report,
    timing_bound,
    Node,
    built,
    dds_domain,
    helper,
    remove_prefix_files,
    stop_all,
    with_prefix,
)

pytestmark = pytest.mark.filterwarnings("ignore:module 'sre_:DeprecationWarning")

#: Managed, the loop on SCHED_FIFO as deployed (its ticks keep their rate on a loaded machine),
#: and an input timeout a Python publisher stalled by a loaded machine cannot reach.
MANAGED = {"ros.lifecycle": "true", "control.input_timeout_ms": 1000.0, "realtime.priority": 50}
NODE = "/helicoid"
#: (id, label) of every state, in rcl_lifecycle's registration order.
STATES = [(0, "unknown"), (1, "unconfigured"), (2, "inactive"), (3, "active"), (4, "finalized"), (10, "configuring"), (11, "cleaningup"), (12, "shuttingdown"), (13, "activating"), (14, "deactivating"), (15, "errorprocessing")]


from rclpy_testing import localhost_discovery  # noqa: E402,F401 (autouse: LOCALHOST discovery for this module)


def status_values(s):
    return {kv.key: kv.value for kv in s.values}


class Lifecycle:
    """rclpy clients of the five lifecycle services of `node`, a subscription to its
    `transition_event`, to /diagnostics and (raw) to /foot_forces, all in `peer`."""

    def __init__(self, peer, node=NODE):
        from diagnostic_msgs.msg import DiagnosticArray
        from helicoid_msgs.msg import FootForces
        from lifecycle_msgs.msg import TransitionEvent
        from lifecycle_msgs.srv import ChangeState, GetAvailableStates, GetAvailableTransitions, GetState
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        self.peer = peer
        n = peer.node
        self.change = n.create_client(ChangeState, f"{node}/change_state")
        self.get = n.create_client(GetState, f"{node}/get_state")
        self.states = n.create_client(GetAvailableStates, f"{node}/get_available_states")
        self.transitions = n.create_client(GetAvailableTransitions, f"{node}/get_available_transitions")
        self.graph = n.create_client(GetAvailableTransitions, f"{node}/get_transition_graph")
        self.events = []
        n.create_subscription(TransitionEvent, f"{node}/transition_event", self.events.append, QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
        self.diags = []  # (monotonic s, DiagnosticArray)
        n.create_subscription(DiagnosticArray, "/diagnostics", lambda m: self.diags.append((time.monotonic(), m)), 10)
        self.ff = []  # (monotonic s, FootForces)
        n.create_subscription(FootForces, "/foot_forces", lambda m: self.ff.append((time.monotonic(), m)), QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
        self.ChangeState = ChangeState
        for c in (self.change, self.get, self.states, self.transitions, self.graph):
            assert c.wait_for_service(timeout_sec=60), c.srv_name

    def call(self, client, req=None):
        return self.peer.wait(client.call_async(req or client.srv_type.Request()), 30, f"{client.srv_name} reply")

    def state(self):
        s = self.call(self.get).current_state
        return (s.id, s.label)

    def change_state(self, id=0, label=""):
        from lifecycle_msgs.msg import Transition

        req = self.ChangeState.Request(transition=Transition(id=id, label=label))
        t_req, w_req = time.monotonic(), time.time()
        ok = self.call(self.change, req).success
        return ok, (t_req, w_req), (time.monotonic(), time.time())

    def lifecycle_status(self, after):
        """The first `helicoid: lifecycle` status of a /diagnostics report received after
        monotonic time `after`, and that report's loop status (None without one)."""

        def find():
            for t, m in self.diags:
                if t > after:
                    by = {s.name: s for s in m.status}
                    if "helicoid: lifecycle" in by:
                        return status_values(by["helicoid: lifecycle"]), by.get("helicoid: loop")
            return None

        return self.peer.wait_until(find, 30, "a /diagnostics report")

    def loop_ticking(self, after):
        """Waits for two reports after `after` whose loop tick counts grew (the loop runs),
        and returns (lifecycle values, ticks) of the second."""
        l1, loop1 = self.lifecycle_status(after)
        t1 = max(t for t, _ in self.diags)
        l2, loop2 = self.lifecycle_status(t1)
        assert loop1 is not None and loop2 is not None, (l1, l2)
        n1, n2 = int(status_values(loop1)["ticks"]), int(status_values(loop2)["ticks"])
        assert n2 > n1 > 0, (n1, n2)
        return l2, n2


def first_sample(sub, timeout):
    """The oldest sample queued in iceoryx2 subscriber `sub`, waiting for one (polled every
    0.2 ms, so that the 4-sample queue does not drop the first ones)."""
    deadline = time.monotonic() + timeout
    while (x := sub.next_sample()) is None:
        assert time.monotonic() < deadline, f"no iceoryx2 output within {timeout} s"
        time.sleep(0.0002)
    return x


def stamp_wall(m):
    return m.header.stamp.sec + m.header.stamp.nanosec * 1e-9


def test_lifecycle_state_machine_and_outputs(tmp_path):
    """The whole state machine (configure, activate, deactivate, activate, deactivate,
    cleanup, configure, shutdown) with get_state after each and every transition event in
    order; invalid transitions refused; no output on either transport while unconfigured or
    inactive (while the loop ticks, as /diagnostics shows); output again at once after each
    activate."""
    domain = dds_domain()
    summary_path = tmp_path / "summary.json"
    node = Node(tmp_path, "lc", domain, extra=MANAGED, args=["--summary", summary_path])
    pub = mirror = None
    stamps_path = tmp_path / "stamps.json"
    figures = {}
    try:
        with rt.Peer(domain, "lifecycle_manager") as peer:
            lc = Lifecycle(peer)
            # iceoryx2 output, read in this process (a node of the test's own prefix).
            mirror = hi.ForceSetpointsSubscriber(with_prefix(hi.ServiceConfig.foot_forces(), node.prefix))
            pub = helper(tmp_path, "pub", "publish", "--prefix", node.prefix, "--rate", 500, "--record", stamps_path)
            pub.wait_for(lambda l: l.get("event") == "ready", 30, "first sample")

            # Unconfigured: the interface as rcl_lifecycle has it.
            assert lc.state() == (1, "unconfigured")
            assert [(s.id, s.label) for s in lc.call(lc.states).available_states] == STATES
            avail = [(t.transition.id, t.transition.label, t.start_state.id, t.goal_state.id) for t in lc.call(lc.transitions).available_transitions]
            assert avail == [(1, "configure", 1, 10), (5, "shutdown", 1, 12)]
            graph = lc.call(lc.graph).available_transitions
            assert len(graph) == 25
            assert [(t.transition.id, t.transition.label) for t in graph[:4]] == [(1, "configure"), (10, "transition_success"), (11, "transition_failure"), (12, "transition_error")]
            assert {(t.transition.id, t.start_state.label, t.goal_state.label) for t in graph} >= {(3, "inactive", "activating"), (60, "errorprocessing", "unconfigured"), (62, "errorprocessing", "finalized"), (7, "active", "shuttingdown")}
            # Invalid transitions: refused, nothing changes.
            refused = 0
            for req in ({"id": 3}, {"label": "deactivate"}, {"id": 10}, {"label": "transition_success"}):
                ok, _, _ = lc.change_state(**req)
                assert not ok, req
                refused += 1
            assert lc.state() == (1, "unconfigured")
            values, loop = lc.lifecycle_status(time.monotonic())
            assert values["state"] == "unconfigured" and loop is None, values

            states_seen = []
            windows = []  # (start, end) monotonic and wall, of each time not active
            t0 = (node.started, node.started_wall)
            first_outputs = []

            def step(label=None, id=0, expect=None, after_reply=None):
                ok, t_req, t_rep = lc.change_state(id=id, label=label or "")
                first = after_reply() if after_reply else None
                assert ok, (label, id)
                st = lc.state()
                states_seen.append(st)
                assert st == expect, (label, st)
                return t_req, t_rep, first

            # configure: the loop runs, answers nothing.
            _, t_rep, _ = step("configure", expect=(2, "inactive"))
            inactive_from = t0
            values, ticks = lc.loop_ticking(t_rep[0])
            assert values["state"] == "inactive"
            cycle = [("activate", 3), ("deactivate", 4), ("activate", 3), ("deactivate", 4)]
            for label, tid in cycle:
                if label == "activate":
                    # Nothing on iceoryx2 computed since the node left `active` (or started).
                    x = mirror.latest()
                    assert x is None or x.stamp_ns < inactive_from[0] * 1e9, (x.stamp_ns, inactive_from)
                    # By id this time. The first iceoryx2 output (the oldest of the
                    # subscriber's 4 queued, polled closely from the reply on) and the first
                    # /foot_forces received after the reply.
                    n_before = len(lc.ff)
                    t_req, t_rep, x_first = step(id=tid, expect=(3, "active"), after_reply=lambda: first_sample(mirror, 30))
                    windows.append((inactive_from, t_req))
                    m_first = peer.wait_until(lambda: next((m for t, m in lc.ff[n_before:] if t > t_rep[0]), None), 30, "/foot_forces after activate")
                    first_outputs.append((t_req, t_rep, m_first, x_first))
                else:
                    t_req, t_rep, _ = step(label, expect=(2, "inactive"))
                    inactive_from = t_rep
                    # The loop keeps ticking (and counting) with nothing out.
                    values, ticks2 = lc.loop_ticking(t_rep[0])
                    assert values["state"] == "inactive" and ticks2 > ticks
                    ticks = ticks2
            _, t_rep, _ = step("cleanup", expect=(1, "unconfigured"))
            values, loop = lc.lifecycle_status(t_rep[0])
            assert values["state"] == "unconfigured" and loop is None
            # configure again: a new loop; shutdown from inactive (by label: id 6).
            _, t_rep, _ = step("configure", expect=(2, "inactive"))
            lc.loop_ticking(t_rep[0])
            t_req, t_rep, _ = step("shutdown", expect=(4, "finalized"))
            windows.append((inactive_from, t_rep))
            assert lc.call(lc.transitions).available_transitions == []
            ok, _, _ = lc.change_state(label="configure")
            assert not ok
            refused += 1
            # The transition events: two per change_state (rcl: start and goal set,
            # timestamp 0, transition empty), in order.
            want = [(1, 10), (10, 2), (2, 13), (13, 3), (3, 14), (14, 2), (2, 13), (13, 3), (3, 14), (14, 2), (2, 11), (11, 1), (1, 10), (10, 2), (2, 12), (12, 4)]
            peer.wait_until(lambda: len(lc.events) >= len(want), 30, "every transition event")
            got = [(e.start_state.id, e.goal_state.id) for e in lc.events]
            assert got == want, got
            assert all(e.timestamp == 0 and e.transition.id == 0 and e.transition.label == "" for e in lc.events)
            assert [e.goal_state.label for e in lc.events[:2]] == ["configuring", "inactive"]
            values, loop = lc.lifecycle_status(time.monotonic())
            assert values["state"] == "finalized" and loop is None, values
            assert int(values["transitions"]) == len(want) and int(values["change_state refused"]) == refused, values
            assert values["activate (inactive -> activating)"] == "2"
            assert values["shutdown (inactive -> shuttingdown)"] == "1"
            ff = list(lc.ff)
            iox_after = mirror.latest()
        pub.stop()
        pub.wait_for(lambda l: l.get("event") == "done", 10, "publisher summary")
    finally:
        if mirror is not None:
            mirror.close()
        stop_all(pub)
        code, log = node.stop()
        remove_prefix_files(node.prefix)
    assert code == 0, log[-3000:]
    stamps = json.loads(stamps_path.read_text())["stamp_ns"]  # stamps[seq - 1]: sent, monotonic ns

    # No /foot_forces computed while not active: every message's tick (its header stamp,
    # wall) lies outside the windows between a reply that left `active` (or the start) and
    # the next activate request.
    for (s, e) in windows:
        inside = [m.input_sequence for _, m in ff if s[1] < stamp_wall(m) < e[1]]
        assert not inside, (s, e, inside[:5])
    # Nothing on iceoryx2 since the last deactivate (its newest output was computed before
    # that reply), through cleanup, configure and shutdown.
    assert iox_after is None or iox_after.stamp_ns < windows[-1][0][0] * 1e9
    # After each activate: the first /foot_forces answers the newest input at the request or
    # a later one (no answer left from before), and the first iceoryx2 output was computed
    # after the request.
    per = []
    for t_req, t_rep, m, x in first_outputs:
        k_req = next(i + 1 for i, ns in enumerate(stamps) if ns > t_req[0] * 1e9)  # first sample sent after the request
        assert m.input_sequence >= k_req - 1, (m.input_sequence, k_req)
        assert stamp_wall(m) > t_req[1]
        assert x.stamp_ns > t_req[0] * 1e9 and x.input_sequence >= k_req - 1, (x.stamp_ns, x.input_sequence, k_req)
        # The loop answered before activate's reply reached the client: the gate opens
        # before the reply is sent, and the next tick (a period at most) publishes.
        assert x.stamp_ns < t_rep[0] * 1e9, (x.stamp_ns, t_rep)
        per.append({"first_seq": m.input_sequence, "first_sample_after_request": k_req, "iceoryx2_first_output_before_reply": x.stamp_ns < t_rep[0] * 1e9, "iceoryx2_first_output_after_reply_ms": round((x.stamp_ns - t_rep[0] * 1e9) / 1e6, 3)})
    figures.update(states=states_seen, activations=per, foot_forces=len(ff), refused=refused)
    report("lifecycle", **figures)
    # The summary counts the same transitions; its loop statistics are the last loop's.
    summary = json.loads(summary_path.read_text())
    assert summary["lifecycle"]["state"] == "finalized", summary["lifecycle"]
    assert summary["lifecycle"]["transitions_total"] == 16 and summary["lifecycle"]["refused"] == refused
    assert summary["lifecycle"]["transitions"]["deactivate (active -> deactivating)"] == 2
    assert summary["lifecycle"]["transitions"]["transition_success (configuring -> inactive)"] == 2
    assert summary["ticks"] > 0
    assert "lifecycle: configure (1): unconfigured -> configuring" in log
    assert "change_state refused: no transition 3 from state unconfigured" in log


def test_lifecycle_off_is_active_at_start(tmp_path):
    """Default `ros.lifecycle: false`: answers from the start and serves no lifecycle
    service (restart-only, read-only parameter)."""
    from lifecycle_msgs.srv import GetState
    from rcl_interfaces.srv import DescribeParameters, GetParameters

    domain = dds_domain()
    node = Node(tmp_path, "plain", domain, extra={"control.input_timeout_ms": 1000.0})
    pub = None
    try:
        with rt.Peer(domain, "plain_peer") as peer:
            lc_get = peer.node.create_client(GetState, f"{NODE}/get_state")
            params = peer.node.create_client(GetParameters, f"{NODE}/get_parameters")
            describe = peer.node.create_client(DescribeParameters, f"{NODE}/describe_parameters")
            from helicoid_msgs.msg import FootForces

            ff = []
            peer.node.create_subscription(FootForces, "/foot_forces", ff.append, 10)
            pub = helper(tmp_path, "pub", "publish", "--prefix", node.prefix, "--rate", 500)
            pub.wait_for(lambda l: l.get("event") == "ready", 30, "first sample")
            peer.wait_until(lambda: ff, 30, "/foot_forces without any transition")
            assert params.wait_for_service(timeout_sec=30)
            v = peer.wait(params.call_async(GetParameters.Request(names=["ros.lifecycle"])), 30).values[0]
            assert (v.type, v.bool_value) == (1, False)
            d = peer.wait(describe.call_async(DescribeParameters.Request(names=["ros.lifecycle"])), 30).descriptors[0]
            assert d.read_only
            # The parameter services answered, so discovery is complete: no lifecycle server.
            assert not lc_get.service_is_ready()
            served = dict(peer.node.get_service_names_and_types_by_node("helicoid", "/"))
            assert f"{NODE}/get_parameters" in served and not any(n.startswith(f"{NODE}/get_state") or "change_state" in n for n in served), served
        pub.stop()
    finally:
        stop_all(pub)
        code, log = node.stop()
        remove_prefix_files(node.prefix)
    assert code == 0, log[-3000:]
