"""`helicoid run ... --ros-args ...` against real rclpy (issue 20, item 2): the node started
with `-r __ns:=/hex1 -r __node:=legs -p ... --params-file F` shows up as /hex1/legs, publishes
/hex1/foot_forces (its markers as /hex1/legs/markers, /diagnostics absolute) and reports the
values through its parameter services; a topic remap moves one topic; two nodes in two
namespaces on one domain each answer their own input and neither publishes the other's
topics; bad ROS arguments are refused before anything starts, naming the argument.

A DDS domain of its own for each test (`dds_domain()`). Events are awaited (graph entries, services,
messages); no wall-clock bound is asserted.
"""

import json
import math
import subprocess

import pytest

import rclpy_testing as rt
# The in-process peers discover as the nodes do, on localhost (autouse, as in the other rclpy
# modules). Without it they used Jazzy's default range (SUBNET: multicast and locators on
# the machine's network interface) against localhost-only nodes; in the full suite they then
# at times saw neither node of test_two_namespaces_on_one_domain in 30 s.
from rclpy_testing import localhost_discovery  # noqa: E402,F401 (autouse: LOCALHOST discovery for this module)
from helicoid_testing import BIN, ROOT, Node, built, dds_domain, helper, remove_prefix_files, stop_all  # noqa: F401 (built: autouse fixture)

pytestmark = pytest.mark.filterwarnings("ignore:module 'sre_:DeprecationWarning")

#: As test_ros_rclpy.py: an input timeout a Python publisher stalled by a loaded machine
#: cannot reach (these tests are about names and parameters, not the input).
EXTRA = {"control.input_timeout_ms": 1000.0}
#: The topics that stay absolute whatever the namespace, as ROS's conventions have them.
ABSOLUTE = {"/diagnostics", "/rosout", "/parameter_events"}


def publish(tmp_path, node, name, lateral):
    pub = helper(tmp_path, name, "publish", "--prefix", node.prefix, "--rate", 200, "--lateral", lateral)
    pub.wait_for(lambda l: l.get("event") == "ready", 30, "first sample")
    return pub


class Tap:
    """Every FootForces on `topic` (default QoS, decoded: 200 Hz is cheap enough)."""

    def __init__(self, peer, topic):
        from helicoid_msgs.msg import FootForces

        self.got = []
        peer.node.create_subscription(FootForces, topic, self.got.append, 100)


def answered(msgs):
    """The messages that carry an allocation of an input (status fast_path or solved)."""
    return [m for m in msgs if m.status in (0, 1) and m.input_sequence > 0]


def lateral(m):
    return sum(c.force.y for c in m.contacts)


def publishers(peer, topic):
    return sorted(f"{i.node_namespace.rstrip('/')}/{i.node_name}" for i in peer.node.get_publishers_info_by_topic(topic))


def test_namespace_name_parameters_and_params_file(tmp_path):
    from rclpy.parameter_client import AsyncParameterClient

    domain = dds_domain()
    params = tmp_path / "params.yaml"
    params.write_text(
        "/**:\n  ros__parameters:\n    control:\n      hold_ms: 150.0\n"
        "/hex1/legs:\n  ros__parameters:\n    legs.lf.mu: 0.25\n    legs.defaults.mu: 0.5\n"
        "/hex2/legs:\n  ros__parameters:\n    control.ramp_ms: 1.0\n"
    )
    node = Node(tmp_path, "args", domain, extra=EXTRA, ros_args=[
        "-r", "__ns:=/hex1", "-r", "__node:=legs", "-p", "legs.defaults.mu:=0.3", "--params-file", params,
        "-r", "~/markers:=viz", "--log-level", "info",
    ])
    pub = None
    try:
        with rt.Peer(domain, "args_peer") as peer:
            tap = Tap(peer, "/hex1/foot_forces")
            peer.wait_until(lambda: "/hex1/legs" in peer.node_names(), 30, "/hex1/legs in the graph")
            assert "/helicoid" not in peer.node_names()
            peer.wait_until(lambda: publishers(peer, "/hex1/foot_forces") == ["/hex1/legs"], 30, "/hex1/foot_forces publisher")
            # Private names follow the node; the remap moved the markers (relative: /hex1/viz).
            peer.wait_until(lambda: publishers(peer, "/hex1/viz") == ["/hex1/legs"], 30, "the remapped markers")
            assert publishers(peer, "/diagnostics") == ["/hex1/legs"]
            assert publishers(peer, "/foot_forces") == [] and publishers(peer, "/hex1/legs/markers") == []
            types = dict(peer.node.get_topic_names_and_types())
            assert types["/hex1/foot_forces"] == ["helicoid_msgs/msg/FootForces"]

            c = AsyncParameterClient(peer.node, "/hex1/legs")
            assert c.wait_for_services(timeout_sec=30), "parameter services of /hex1/legs"
            names = ["legs.defaults.mu", "legs.lf.mu", "control.hold_ms", "control.ramp_ms", "ros.namespace", "ros.node_name", "ros.remappings"]
            got = peer.wait(c.get_parameters(names), 10, "get_parameters").values
            v = dict(zip(names, got))
            assert v["legs.defaults.mu"].double_value == 0.3, "-p beats the params file"
            assert v["legs.lf.mu"].double_value == 0.25, "the node's own key of the params file"
            assert v["control.hold_ms"].double_value == 150.0, "the /** key"
            assert v["control.ramp_ms"].double_value != 1.0, "another node's key does not apply"
            assert (v["ros.namespace"].string_value, v["ros.node_name"].string_value) == ("/hex1", "legs")
            assert list(v["ros.remappings"].string_array_value) == ["~/markers:=viz"]

            pub = publish(tmp_path, node, "pub", 10.0)
            peer.wait_until(lambda: answered(tap.got), 30, "an answer on /hex1/foot_forces")
            m = answered(tap.got)[-1]
            assert math.isclose(lateral(m), 10.0, abs_tol=1e-6), lateral(m)
        code, log = node.stop()
        assert code == 0, log[-2000:]
        assert "helicoid node /hex1/legs" in log, log[:2000]
    finally:
        stop_all(pub)
        node.stop()
        remove_prefix_files(node.prefix)


def test_standard_parameters_from_the_command_line(tmp_path):
    """`-p use_sim_time:=true -p start_type_description_service:=false`, the parameters every
    ROS 2 node has (launch files set them): the node follows /clock and serves no
    ~/get_type_description, and reports both values."""
    from rclpy.parameter_client import AsyncParameterClient

    domain = dds_domain()
    node = Node(tmp_path, "stdparams", domain, ros_args=["-p", "use_sim_time:=true", "-p", "start_type_description_service:=false"])
    try:
        with rt.Peer(domain, "stdparams_peer") as peer:
            peer.wait_until(lambda: "/helicoid" in peer.node_names(), 30, "/helicoid in the graph")
            c = AsyncParameterClient(peer.node, "/helicoid")
            assert c.wait_for_services(timeout_sec=30), "parameter services"
            got = peer.wait(c.get_parameters(["use_sim_time", "start_type_description_service"]), 10, "get_parameters").values
            assert (got[0].bool_value, got[1].bool_value) == (True, False)
            subs = lambda: sorted(f"{i.node_namespace.rstrip('/')}/{i.node_name}" for i in peer.node.get_subscriptions_info_by_topic("/clock"))  # noqa: E731
            peer.wait_until(lambda: subs() == ["/helicoid"], 30, "the node's /clock subscription")
            services = {n for n, _ in peer.node.get_service_names_and_types_by_node("helicoid", "/")}
            assert "/helicoid/get_parameters" in services and "/helicoid/get_type_description" not in services, services
        code, log = node.stop()
        assert code == 0, log[-2000:]
    finally:
        node.stop()
        remove_prefix_files(node.prefix)


def test_two_namespaces_on_one_domain(tmp_path):
    domain = dds_domain()
    nodes = [Node(tmp_path, f"ns{i}", domain, extra=EXTRA, tag=str(i), ros_args=["-r", f"__ns:=/hex{i}"]) for i in (1, 2)]
    pubs = []
    try:
        # The peer joins once both nodes are up. Joining while two RustDDS participants were
        # starting, an in-process rclpy peer of a process that had had other contexts at
        # times never listed one of them (or either), although its Fast DDS participant had
        # acknowledged all their SEDP data (captured on lo); a second peer in the same
        # process, or one in a new process, listed both at once (docs/ros.md).
        for n in nodes:
            n.wait_ros_started()
        with rt.Peer(domain, "two_ns_peer") as peer:
            taps = {i: Tap(peer, f"/hex{i}/foot_forces") for i in (1, 2)}
            for i in (1, 2):
                seen = []
                ok = lambda i=i: seen.append(publishers(peer, f"/hex{i}/foot_forces")) or seen[-1] == [f"/hex{i}/helicoid"]  # noqa: E731
                try:
                    peer.wait_until(ok, 30, f"/hex{i}/foot_forces")
                except TimeoutError:
                    # Which node is missing, whether it still runs, and what it logged (its DDS
                    # participant id among it).
                    state = {f"hex{j}": {"exit code": n.proc.poll(), "log": n.log_text()[-1500:]} for j, n in ((1, nodes[0]), (2, nodes[1]))}
                    pytest.fail(f"/hex{i}/foot_forces publishers: {seen[-1]}, nodes {peer.node_names()}; the nodes: {state}")
            # Each node publishes only its own namespace's topics.
            assert publishers(peer, "/foot_forces") == []
            for i in (1, 2):
                assert publishers(peer, f"/hex{i}/helicoid/markers") == [f"/hex{i}/helicoid"]
                # Every topic the node publishes is in its namespace, but ROS's absolute ones.
                mine = {t for t, _ in peer.node.get_publisher_names_and_types_by_node("helicoid", f"/hex{i}")}
                assert {f"/hex{i}/foot_forces", f"/hex{i}/helicoid/markers", "/diagnostics"} <= mine, mine
                assert all(t.startswith(f"/hex{i}/") or t in ABSOLUTE for t in mine), mine
            pubs = [publish(tmp_path, n, f"pub{i}", push) for i, n, push in ((1, nodes[0], 5.0), (2, nodes[1], 20.0))]
            for i in (1, 2):
                peer.wait_until(lambda i=i: answered(taps[i].got), 30, f"an answer on /hex{i}/foot_forces")
            # Each answers its own input: the lateral push of its own publisher, every message.
            for i, push in ((1, 5.0), (2, 20.0)):
                got = answered(taps[i].got)
                assert all(math.isclose(lateral(m), push, abs_tol=1e-6) for m in got), (i, {round(lateral(m), 3) for m in got})
        for n in nodes:
            code, log = n.stop()
            assert code == 0, log[-2000:]
    finally:
        stop_all(*pubs)
        for n in nodes:
            n.stop()
            remove_prefix_files(n.prefix)


BAD = json.loads((ROOT / "tests" / "bad_ros_args.json").read_text())["rows"]


@pytest.mark.parametrize("row", BAD, ids=[r["name"] for r in BAD])
def test_bad_ros_arguments_are_refused(row):
    args, message = row["args"], row["refused"]
    r = subprocess.run([str(BIN), "check-config", "config/hexapod.yaml", "--ros-args", *args], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert message in r.stderr, r.stderr
    # `run` refuses the same before starting anything.
    r = subprocess.run([str(BIN), "run", "--duration", "1", "--ros-args", *args], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and message in r.stderr, (r.returncode, r.stderr)
