"""The node's `~/get_type_description` (REP 2011, `type_description_interfaces/srv/
GetTypeDescription`) against rclpy's own (issue 20, "Deliver" 5).

The real `helicoid run` binary (helicoid_testing.Node) and an rclpy node in this process
(rclpy_testing.Peer) that carries the same types: its own /rosout, /parameter_events,
parameter services and get_type_description service, plus publishers of FootForces,
DiagnosticArray and MarkerArray. Each type the helicoid node's endpoints carry (read from
the ROS graph: its publishers' types and its services' types) is asked of both services
with the hash rclpy computes (a topic's: the rclpy publisher's announced hash; a service's:
the hash rosidl generated, which rclpy's type support carries) and the two whole answers,
decoded by rclpy (so the CDR layout of helicoid's reply is checked too), must be equal:
`successful`, `failure_reason`, the type description with every referenced type and field
(type ids, capacities, nested names, default values), the type sources, the extra
information. Then the failures: a hash of a type neither node uses, a wrong hash under a
used type's name, malformed hashes; and a used type's hash under another name (rcl looks up
by hash alone). Both answers must again be equal, with rcl's failure reasons.

Two DDS domains of its own (`dds_domain()`). About 20 s.
"""

import json
import time

import pytest

import rclpy_testing as rt
from helicoid_testing import Node, built, dds_domain, remove_prefix_files  # noqa: F401 (built: autouse fixture)
from rclpy_testing import localhost_discovery  # noqa: F401 (autouse fixture)

pytestmark = pytest.mark.filterwarnings("ignore:module 'sre_:DeprecationWarning")

DOMAIN, DOMAIN_OFF = dds_domain(), dds_domain()

#: What the node's endpoints carry, as rclpy's graph shows them and as rcl's node type cache
#: holds them: a topic's message type, a service's service type.
TOPIC_TYPES = {
    "helicoid_msgs/msg/FootForces",
    "diagnostic_msgs/msg/DiagnosticArray",
    "visualization_msgs/msg/MarkerArray",
    "rcl_interfaces/msg/Log",
    "rcl_interfaces/msg/ParameterEvent",
}
SERVICE_TYPES = {
    "rcl_interfaces/srv/ListParameters",
    "rcl_interfaces/srv/GetParameters",
    "rcl_interfaces/srv/GetParameterTypes",
    "rcl_interfaces/srv/SetParameters",
    "rcl_interfaces/srv/SetParametersAtomically",
    "rcl_interfaces/srv/DescribeParameters",
    "type_description_interfaces/srv/GetTypeDescription",
}


def as_py(m):
    """A ROS message as plain Python (dicts in field order, lists), for whole comparisons."""
    if hasattr(m, "get_fields_and_field_types"):
        return {f: as_py(getattr(m, f)) for f in m.get_fields_and_field_types()}
    if isinstance(m, (list, tuple)) or type(m).__name__ == "array":
        return [as_py(x) for x in m]
    return m


def first_difference(a, b, path="response"):
    """The path and both values of the first place where `a` and `b` differ, or None."""
    if isinstance(a, dict) and isinstance(b, dict) and a.keys() == b.keys():
        return next((d for k in a if (d := first_difference(a[k], b[k], f"{path}.{k}"))), None)
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        return next((d for i, (x, y) in enumerate(zip(a, b)) if (d := first_difference(x, y, f"{path}[{i}]"))), None)
    return None if a == b else (path, a, b)


def test_get_type_description_answers_as_rclpy(tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray
    from helicoid_msgs.msg import FootForces
    from rclpy.qos import qos_profile_services_default
    from type_description_interfaces.srv import GetTypeDescription
    from visualization_msgs.msg import MarkerArray

    node = Node(tmp_path, "typedesc", DOMAIN)
    asked = []  # (type name, hash, include sources, helicoid's answer, rclpy's answer)
    try:
        with rt.Peer(DOMAIN, "td_reference") as peer:
            n = peer.node
            reference_topics = {
                "helicoid_msgs/msg/FootForces": "/td_reference/foot_forces",
                "diagnostic_msgs/msg/DiagnosticArray": "/td_reference/diagnostics",
                "visualization_msgs/msg/MarkerArray": "/td_reference/markers",
                "rcl_interfaces/msg/Log": "/rosout",
                "rcl_interfaces/msg/ParameterEvent": "/parameter_events",
            }
            for typ, topic in ((FootForces, "/td_reference/foot_forces"), (DiagnosticArray, "/td_reference/diagnostics"), (MarkerArray, "/td_reference/markers")):
                n.create_publisher(typ, topic, 10)
            clients = {
                who: n.create_client(GetTypeDescription, f"/{who}/get_type_description", qos_profile=qos_profile_services_default)
                for who in ("helicoid", "td_reference")
            }
            for who, c in clients.items():
                assert c.wait_for_service(timeout_sec=30), f"/{who}/get_type_description not found"

            # What helicoid's endpoints carry, from the graph (once the node and all its
            # endpoints are known: a name not yet discovered raises).
            peer.wait_until(lambda: "/helicoid" in peer.node_names(), 20, "the node /helicoid")

            def graph():
                topics = {t for _, ts in n.get_publisher_names_and_types_by_node("helicoid", "/") for t in ts}
                services = {t for _, ts in n.get_service_names_and_types_by_node("helicoid", "/") for t in ts}
                return (topics, services) if len(topics) >= len(TOPIC_TYPES) and len(services) >= len(SERVICE_TYPES) else None

            graph_topics, graph_services = peer.wait_until(graph, 20, "helicoid's publishers and services")

            def rclpy_topic_hash(typ):
                infos = [i for i in n.get_publishers_info_by_topic(reference_topics[typ]) if i.node_name == "td_reference"]
                return str(infos[0].topic_type_hash) if infos else None

            hashes = {t: peer.wait_until(lambda t=t: rclpy_topic_hash(t), 10, f"the hash of {t}") for t in TOPIC_TYPES}
            hashes |= {t: rt.rosidl_hash(t) for t in SERVICE_TYPES}

            def ask(type_name, type_hash, sources=True):
                req = GetTypeDescription.Request(type_name=type_name, type_hash=type_hash, include_type_sources=sources)
                answers = [peer.wait(clients[who].call_async(req), 20, f"/{who}/get_type_description's answer") for who in ("helicoid", "td_reference")]
                asked.append((type_name, type_hash, sources, *answers))
                return answers

            for t in sorted(TOPIC_TYPES | SERVICE_TYPES):
                ask(t, hashes[t])
            ask("helicoid_msgs/msg/FootForces", hashes["helicoid_msgs/msg/FootForces"], sources=False)
            ask("rcl_interfaces/srv/DescribeParameters", hashes["rcl_interfaces/srv/DescribeParameters"], sources=False)
            # Failures, and a lookup by hash alone.
            unknown = rt.rosidl_hash("geometry_msgs/msg/PoseStamped")
            ask("geometry_msgs/msg/PoseStamped", unknown)
            ask("helicoid_msgs/msg/FootForces", "RIHS01_" + "0" * 64)
            ask("helicoid_msgs/msg/FootForces", hashes["helicoid_msgs/msg/FootForces"][:-1] + "x")
            ask("helicoid_msgs/msg/FootForces", "")
            ask("helicoid_msgs/msg/FootForces", "not a hash")
            ask("rcl_interfaces/srv/GetParameters_Request", rt.rosidl_hash("rcl_interfaces/srv/GetParameters_Request"))
            ask("some_pkg/msg/Other", hashes["rcl_interfaces/msg/Log"])
    finally:
        code, log = node.stop()
        remove_prefix_files(node.prefix)
    assert code == 0, log[-3000:]

    assert graph_topics == TOPIC_TYPES, graph_topics
    assert graph_services == SERVICE_TYPES, graph_services
    rows = []
    for type_name, type_hash, sources, ours, theirs in asked:
        a, b = as_py(ours), as_py(theirs)
        td = a["type_description"]
        rows.append(
            {
                "type": type_name,
                "sources": sources,
                "successful": a["successful"],
                "reason": a["failure_reason"],
                "referenced": len(td["referenced_type_descriptions"]),
                "fields": len(td["type_description"]["fields"]) + sum(len(r["fields"]) for r in td["referenced_type_descriptions"]),
                "type_sources": len(a["type_sources"]),
                "equal": a == b,
            }
        )
        assert a == b, (type_name, type_hash, sources, first_difference(a, b))
    print("\n[get_type_description] " + json.dumps(rows))

    used = len(TOPIC_TYPES | SERVICE_TYPES)
    # Every type the node's endpoints carry is answered, with its description and sources.
    for r in rows[:used]:
        assert r["successful"] and r["reason"] == "", r
        assert r["type_sources"] == r["referenced"] + 1, r
    served = {type_name: ours for type_name, _, sources, ours, _ in asked if sources and ours.successful}
    ff = served["helicoid_msgs/msg/FootForces"].type_description
    assert ff.type_description.type_name == "helicoid_msgs/msg/FootForces"
    assert [t.type_name for t in ff.referenced_type_descriptions] == sorted(t.type_name for t in ff.referenced_type_descriptions)
    assert "helicoid_msgs/msg/ContactForce" in [t.type_name for t in ff.referenced_type_descriptions]
    srv = served["rcl_interfaces/srv/DescribeParameters"]
    assert {s.type_name: s.encoding for s in srv.type_sources}["rcl_interfaces/srv/DescribeParameters_Request"] == "implicit"
    # Defaults travel: Quaternion.w 1.0 (MarkerArray), ParameterDescriptor.read_only False.
    quat = next(t for t in served["visualization_msgs/msg/MarkerArray"].type_description.referenced_type_descriptions if t.type_name == "geometry_msgs/msg/Quaternion")
    assert [f.default_value for f in quat.fields] == ["0.0", "0.0", "0.0", "1.0"]
    # Without sources: none.
    no_sources = [r for r in rows if not r["sources"]]
    assert len(no_sources) == 2 and all(r["successful"] and r["type_sources"] == 0 for r in no_sources), no_sources
    # Failures with rcl's reasons; a used type's hash under another name is that type.
    tail = rows[used + 2 :]
    assert [(r["type"], r["successful"], r["reason"]) for r in tail] == [
        ("geometry_msgs/msg/PoseStamped", False, "Type not currently in use by this node"),
        ("helicoid_msgs/msg/FootForces", False, "Type not currently in use by this node"),
        ("helicoid_msgs/msg/FootForces", False, "Failed to parse type hash"),
        ("helicoid_msgs/msg/FootForces", False, "Failed to parse type hash"),
        ("helicoid_msgs/msg/FootForces", False, "Failed to parse type hash"),
        ("rcl_interfaces/srv/GetParameters_Request", False, "Type not currently in use by this node"),
        ("some_pkg/msg/Other", True, ""),
    ], tail
    assert asked[-1][3].type_description.type_description.type_name == "rcl_interfaces/msg/Log"


def test_start_type_description_service_false_serves_none(tmp_path):
    """`ros.start_type_description_service: false`: no ~/get_type_description, the parameter
    services stay; the parameter reads back false and is read-only."""
    from rclpy.parameter_client import AsyncParameterClient

    node = Node(tmp_path, "typedesc_off", DOMAIN_OFF, extra={"ros.start_type_description_service": "false"})
    try:
        with rt.Peer(DOMAIN_OFF, "td_off_peer") as peer:
            c = AsyncParameterClient(peer.node, "helicoid")
            assert c.wait_for_services(timeout_sec=30)
            peer.wait_until(lambda: "/helicoid" in peer.node_names(), 20, "the node /helicoid")
            value = peer.wait(c.get_parameters(["start_type_description_service"])).values[0]
            desc = peer.wait(c.describe_parameters(["start_type_description_service"])).descriptors[0]
            # A service that is not there cannot be awaited: give discovery a moment after
            # the parameter services (created just before it would be).
            time.sleep(1.0)
            services = dict(peer.node.get_service_names_and_types_by_node("helicoid", "/"))
    finally:
        code, log = node.stop()
        remove_prefix_files(node.prefix)
    assert code == 0, log[-3000:]
    assert (value.type, value.bool_value) == (1, False), value
    assert desc.read_only, desc
    assert "/helicoid/get_parameters" in services, services
    assert "/helicoid/get_type_description" not in services, services
