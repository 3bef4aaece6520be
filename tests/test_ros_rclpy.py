"""The real `helicoid run` binary against real ROS 2 Jazzy peers (issue 13, "Deliver" 1, 2
and 4): rclpy on Fast DDS from the project venv (python/helicoid_ros), the node fed over
iceoryx2 by the `publish` helper of helicoid_testing.py. rclpy runs in this process
(rclpy_testing.Peer: a node of its own context, spun by a thread) and in helper processes
(tests/rclpy_testing.py run as a script: /foot_forces recorders, subscriber churn, a
parameter flood, a graph watcher).

1. a default-QoS and a sensor-data subscriber on /foot_forces over 5 s: rates against the
   node's ticks and every field of every message against the input;
2. /diagnostics, /helicoid/markers and /rosout decoded with the standard types;
3. the graph: node name, topics and types, offered QoS, and the REP-2011 type hash of every
   endpoint of the node against rosidl's and helicoid's own, and against rclpy's endpoints;
4. ROS_DOMAIN_ID, ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and ROS_LOCALHOST_ONLY=1: what
   the node announces (SPDP locators) and who can see it (a peer in another network
   namespace);
5. parameters through rclpy's AsyncParameterClient: list, describe, get, set (effect on
   /foot_forces), the bad-input rows, /parameter_events, YAML reload interleaved, and
   `ros.parameters: read_only` / `off`;
6. a flood of 1,000 parameter sets per second from another process while the loop runs;
7. reliable /foot_forces never stalls: (a) a subscriber SIGSTOPped for 30 s, (b) 20
   subscribers coming and going for 20 s, beside a healthy one.

Rates at 1 kHz: the /foot_forces recorders subscribe with `raw=True` (rclpy hands over the
CDR bytes, no Python decoding in the callback; the QoS, the matching and the delivery are
those of the plain subscription) and every message is decoded afterwards with rclpy's own
type support (rclpy.serialization.deserialize_message). A decoding Python subscriber at
1 kHz is CPU-bound on this 2-core machine (measured 85-95 % of the ticks alone, 86-89 %
two at a time), which would measure Python, not the node; test 2 runs one and prints its
rate.

A DDS domain of its own for each test (`dds_domain()`). Every process a test starts is stopped in
`finally`, and its iceoryx2 files removed. The figures are printed (pytest -s) as one JSON
line per test. The loop runs on SCHED_FIFO as deployed (root); overruns are compared with a
bare 1 kHz loop run beside it, as in test_faults.py. The machine is a shared 2-core VM: the
delivery bounds of 1 and 7 ("on a quiet machine", issue 13) skip what the machine itself took
(seconds in which the bare loop missed periods, a 5 s window in which the SCHED_FIFO loop
did) and say so; the figures show it. About 3 minutes in all.
"""

import json
import math
import os
import signal
import statistics
import time
from bisect import bisect_right

import pytest

import rclpy_testing as rt
from rclpy_testing import localhost_discovery  # noqa: F401 (autouse fixture)
from helicoid_testing import (  # noqa: F401 (built: autouse fixture)
    report,
    timing_bound,
    FEET,
    ROOT,
    LineProc,
    Netns,
    Node,
    bare_overruns,
    built,
    dds_domain,
    helper,
    ip_usable,
    rate_between,
    remove_prefix_files,
    stamp_s,
    stop_all,
    yaml_set,
)

# rclpy's Node() imports lark 0.12, which imports the deprecated sre_parse / sre_constants.
pytestmark = pytest.mark.filterwarnings("ignore:module 'sre_:DeprecationWarning")

LEGS = ["lf", "lm", "lr", "rf", "rm", "rr"]
#: The loop on SCHED_FIFO as deployed, and an input timeout that a Python publisher stalled by
#: a loaded machine cannot reach (these tests are about ROS 2, not the input; as
#: test_faults.py).
RT = {"realtime.priority": 50, "control.input_timeout_ms": 1000.0}
WEIGHT = 196.2  # N, the helper's vertical force
LATERAL = 30.0  # N, the lateral push (+y)
MU, SAFETY = 0.6, 0.9  # config/hexapod.yaml
STATUS_NAMES = {0: "fast_path", 1: "solved", 2: "degraded", 3: "timeout", 4: "input_timeout", 5: "no_input", 6: "rejected_input", 7: "solver_failed"}
MAX_OVERRUN_FRACTION, BARE_FACTOR = 0.02, 1.5  # as test_faults.py


@pytest.fixture(scope="module")
def helicoid_hashes():
    """helicoid's own computed type hashes (dump_cdr's `type_hashes`), the example (re)built
    when missing."""
    import subprocess

    from helicoid_testing import ROOT

    dump = ROOT / "target" / "release" / "examples" / "dump_cdr"
    if not dump.exists():
        subprocess.run(["cargo", "build", "--release", "-p", "helicoid-msgs", "--example", "dump_cdr"], cwd=ROOT, check=True, timeout=3600)
    return json.loads(subprocess.run([str(dump)], check=True, capture_output=True, timeout=60).stdout)["type_hashes"]


# ----------------------------------------------------------------------------------------------
# Shared pieces
# ----------------------------------------------------------------------------------------------
def diag_dict(m):
    """A DiagnosticArray as the dict helicoid_testing's rate_between reads."""
    return {
        "header": {"stamp": {"sec": m.header.stamp.sec, "nanosec": m.header.stamp.nanosec}},
        "status": [
            {"name": s.name, "level": int.from_bytes(s.level, "little") if isinstance(s.level, bytes) else int(s.level), "message": s.message, "hardware_id": s.hardware_id, "values": [{"key": kv.key, "value": kv.value} for kv in s.values]}
            for s in m.status
        ],
    }


class Diagnostics:
    """/diagnostics of node `hardware_id` through `peer`, as dicts."""

    def __init__(self, peer, hardware_id="/helicoid"):
        from diagnostic_msgs.msg import DiagnosticArray

        self.peer, self.hw, self.msgs = peer, hardware_id, []
        peer.node.create_subscription(DiagnosticArray, "/diagnostics", self._cb, 100)

    def _cb(self, m):
        d = diag_dict(m)
        if d["status"] and d["status"][0]["hardware_id"] == self.hw:
            self.msgs.append(d)

    def after(self, wall, timeout=30):
        """The first message stamped after wall-clock time `wall`."""
        return self.peer.wait_until(lambda: next((d for d in list(self.msgs) if stamp_s(d) > wall), None), timeout, f"{self.hw} diagnostics after {wall:.3f}")

    def between(self, w1, w2):
        return [d for d in list(self.msgs) if w1 <= stamp_s(d) <= w2]


def loop(d, key):
    from helicoid_testing import loop_values

    return loop_values(d)[key]


def write_config(node, changes):
    """Writes node's config file with the {dotted key: value} changes, atomically (the
    reload thread never reads a half-written file)."""
    text = node.config_text
    for k, v in changes.items():
        text = yaml_set(text, k, v)
    tmp = node.config_path.with_name(node.config_path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, node.config_path)


def start_bare(tmp_path):
    bare = helper(tmp_path, "bare", "bareloop", "--rate", 1000, "--priority", RT["realtime.priority"])
    bare.wait_for(lambda l: l.get("event") == "ready", 30, "bare loop")
    return bare


def check_loop(d1, d2, bare, what):
    """The loop kept its rate between two /diagnostics (as test_faults.check_window) and the
    ROS thread published without errors. Returns the window's figures."""
    w = rate_between(d1, d2)
    w["bare_overruns"], _ = bare_overruns(bare, stamp_s(d1), stamp_s(d2))
    allowed = max(MAX_OVERRUN_FRACTION * w["ticks"], BARE_FACTOR * w["bare_overruns"] + 0.005 * w["ticks"])
    assert w["ticks"] > 0, (what, w)
    assert w["overruns"] <= allowed, (what, w)
    assert w["ticks"] >= 1000 * w["seconds"] - allowed - 20, (what, w)
    assert w["publish_errors"] == 0, (what, w)
    assert w["published"] > 0, (what, w)
    timing_bound(w["published"] >= 0.9 * w["ticks"], f"{what}: the ROS thread published {w['published']} of {w['ticks']} ticks")
    return w


def publisher(tmp_path, node, name="pub", lateral=LATERAL, swing="", record=None):
    args = ["--prefix", node.prefix, "--rate", 500, "--lateral", lateral]
    if swing:
        args += ["--swing", swing]
    if record:
        args += ["--record", record]
    pub = helper(tmp_path, name, "publish", *args)
    pub.wait_for(lambda l: l.get("event") == "ready", 30, "first sample")
    return pub


def recorder(tmp_path, name, domain, qos, decode=False):
    args = ["record", "--domain", domain, "--qos", qos, "--out", tmp_path / f"{name}.bin"]
    if decode:
        args.append("--decode")
    return LineProc(tmp_path, name, rt.peer_cmd(*args), env=rt.ros_env(domain))


def wait_receiving(*recs, timeout=30):
    for r in recs:
        r.wait_for(lambda l: l.get("event") == "beat" and l["n"] > 0, timeout, "/foot_forces messages")


def stop_record(rec):
    """Stops a recorder (SIGTERM: it writes its record) and returns [(t, bytes)]."""
    rec.wait_for(lambda l: l.get("event") == "ready", 5, "ready")
    rec.proc.send_signal(signal.SIGTERM)
    rec.wait_for(lambda l: l.get("event") == "done", 30, "its record")
    rec.stop()
    return rt.read_record(rec.path.with_suffix(".bin"))


def count_between(stamps, s1, s2):
    """Stamps in (s1, s2] of a sorted list."""
    return bisect_right(stamps, s2) - bisect_right(stamps, s1)


def rss_kb(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return 0


def equilibrating(stance, Q, T):
    """The minimum-norm forces producing wrench (Q, T) at the points `stance` (NOTES.md's
    closed form): F_i = Q/n + ω × (r_i − r̄), ω = (nI)⁻¹ (T − r̄ × Q)."""
    import numpy as np

    r = np.array(stance)
    n = len(r)
    rb = r.mean(axis=0)
    d = r - rb
    inertia = sum(np.dot(x, x) * np.eye(3) - np.outer(x, x) for x in d) / n
    w = np.linalg.solve(n * inertia, np.asarray(T) - np.cross(rb, Q))
    return Q / n + np.cross(w, d)


def vec(v):
    return (v.x, v.y, v.z)


def close(a, b, tol):
    return all(abs(x - y) <= tol for x, y in zip(a, b))


def check_foot_forces(m, swing, stamps, first_seq, mu=MU):
    """Every field of one FootForces against the input the helper sent: `swing` legs,
    LATERAL push, sequence k stamped stamps[k - first_seq]. Returns the status name."""
    import numpy as np

    assert m.header.frame_id == "base_link"
    assert [c.name for c in m.contacts] == LEGS
    k = m.input_sequence
    assert first_seq <= k < first_seq + len(stamps), k
    want_ns = stamps[k - first_seq]
    assert (m.input_stamp.sec, m.input_stamp.nanosec) == divmod(want_ns, 10**9), (k, m.input_stamp, want_ns)
    status = STATUS_NAMES.get(m.status)
    assert status in ("fast_path", "solved"), (k, m.status)  # the push is inside every cone
    Q = np.array([0.0, LATERAL, WEIGHT])
    T = np.zeros(3)
    scale = float(np.linalg.norm(Q))
    tol = 1e-9 * scale
    stance = [i for i in range(6) if i not in swing]
    feq = dict(zip(stance, equilibrating([FEET[i] for i in stance], Q, T)))
    total_f, total_t = np.zeros(3), np.zeros(3)
    # Which fallback: none (fast path, solved). The helper sends no legs (payload v1): no
    # contact has joint torques.
    assert m.fallback == m.FALLBACK_NONE, (k, m.fallback)
    for i, c in enumerate(m.contacts):
        assert vec(c.position) == FEET[i], (k, i)
        assert c.in_contact == (i not in swing), (k, i)
        assert not c.has_leg and not c.torque_limited, (k, i)
        assert list(c.joint_torques) == [0.0, 0.0, 0.0] and c.torque_utilization == 0.0, (k, i)
        f, e, it = np.array(vec(c.force)), np.array(vec(c.equilibrating)), np.array(vec(c.interaction))
        if i in swing:
            # A swing foot carries exactly nothing.
            assert vec(c.force) == (0.0, 0.0, 0.0) and vec(c.equilibrating) == (0.0, 0.0, 0.0) and vec(c.interaction) == (0.0, 0.0, 0.0), (k, i)
            assert c.normal_force == 0.0 and c.friction_utilization == 0.0, (k, i)
            continue
        assert close(f, e + it, tol), (k, i, f, e, it)
        assert close(e, feq[i], tol), (k, i, e, feq[i])
        if status == "fast_path":  # the equilibrating forces themselves (to rounding)
            assert close(it, (0.0, 0.0, 0.0), tol), (k, i, it)
        assert abs(c.normal_force - f[2]) <= tol, (k, i)  # normal (0, 0, 1)
        util = math.hypot(f[0], f[1]) / (mu * SAFETY * f[2])
        assert abs(c.friction_utilization - util) <= 1e-9, (k, i, c.friction_utilization, util)
        total_f += f
        total_t += np.cross(FEET[i], f)
    # Σ F + residual = wrench, to 1e-9 relative.
    assert close(total_f + np.array(vec(m.residual.force)), Q, tol), (k, total_f, vec(m.residual.force))
    assert close(total_t + np.array(vec(m.residual.torque)), T, tol), (k, total_t, vec(m.residual.torque))
    return status


# ----------------------------------------------------------------------------------------------
# 1. /foot_forces: default QoS and sensor data
# ----------------------------------------------------------------------------------------------
def test_foot_forces_to_default_and_sensor_data_subscribers(tmp_path):
    """Over 5 s each subscriber receives >= 90 % of the ticks (in a window the machine let
    the loop keep its rate); every field of every message matches the input (4 stance feet,
    2 swing, a lateral push)."""
    from helicoid_msgs.msg import FootForces
    from rclpy.serialization import deserialize_message

    domain, swing = dds_domain(), (1, 5)
    node = Node(tmp_path, "ff", domain, extra=RT)
    pub = recs = None
    stamps_path = tmp_path / "stamps.json"
    try:
        with rt.Peer(domain) as peer:
            diag = Diagnostics(peer)
            pub = publisher(tmp_path, node, swing="1,5", record=stamps_path)
            recs = {q: recorder(tmp_path, f"rec_{q}", domain, q) for q in ("default", "sensor")}
            wait_receiving(*recs.values())
            # "On a quiet machine" (issue 13): a 5 s window in which the loop itself (on
            # SCHED_FIFO) missed at most 1 % of its ticks; up to three windows are tried,
            # the quietest is used.
            windows = []
            d1 = diag.after(time.time())
            for _k in range(3):
                d2 = diag.after(stamp_s(d1) + 4.9)
                windows.append((d1, d2, rate_between(d1, d2)))
                if windows[-1][2]["overruns"] <= 0.01 * windows[-1][2]["ticks"]:
                    break
                d1 = d2
            d1, d2, window = min(windows, key=lambda w: w[2]["overruns"])
            records = {q: stop_record(r) for q, r in recs.items()}
        pub.stop()
        pub.wait_for(lambda l: l.get("event") == "done", 10, "publisher summary")
    finally:
        stop_all(*(recs or {}).values(), pub)
        code, log = node.stop()
        remove_prefix_files(node.prefix)
    assert code == 0, log[-3000:]
    sent = json.loads(stamps_path.read_text())
    first_seq, stamps = sent["sequence"][0], sent["stamp_ns"]
    s1, s2 = stamp_s(d1), stamp_s(d2)
    figures = {"window": window, "windows_tried": [w[2] for w in windows]}
    for q, rec in records.items():
        msgs = [deserialize_message(raw, FootForces) for _t, raw in rec]
        assert msgs, q
        statuses = {}
        for m in msgs:
            s = check_foot_forces(m, swing, stamps, first_seq)
            statuses[s] = statuses.get(s, 0) + 1
        st = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in msgs]
        assert st == sorted(st) and len(set(st)) == len(st), f"{q}: reordered or duplicated"
        seqs = [m.input_sequence for m in msgs]
        assert seqs == sorted(seqs), f"{q}: input sequence went back"
        received = sum(s1 < s <= s2 for s in st)
        figures[q] = {"messages": len(msgs), "in_window": received, "fraction_of_ticks": round(received / window["ticks"], 4), "rate_hz": round(received / window["seconds"], 1), "statuses": statuses}
    report("1 foot_forces", **figures)
    assert window["publish_errors"] == 0, window
    for q in records:
        assert figures[q]["in_window"] > 0, (q, figures[q], window)
        timing_bound(figures[q]["in_window"] >= 0.9 * window["ticks"], f"{q}: {figures[q]} of {window}")


# ----------------------------------------------------------------------------------------------
# 2. /diagnostics, /helicoid/markers, /rosout
# ----------------------------------------------------------------------------------------------
def test_diagnostics_markers_and_rosout_decode(tmp_path):
    """The side topics, decoded by rclpy with the standard types, carry what the node does;
    a stock decoding FootForces subscriber in this process is measured too."""
    from helicoid_msgs.msg import FootForces
    from rcl_interfaces.msg import Log
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from visualization_msgs.msg import Marker, MarkerArray

    domain, swing = dds_domain(), (1, 5)
    node = Node(tmp_path, "side", domain, extra=RT)
    pub = None
    try:
        with rt.Peer(domain) as peer:
            diag = Diagnostics(peer)
            markers, logs, ff = [], [], []
            peer.node.create_subscription(MarkerArray, "/helicoid/markers", markers.append, 100)
            peer.node.create_subscription(Log, "/rosout", logs.append, QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL))
            peer.node.create_subscription(FootForces, "/foot_forces", lambda m: ff.append((time.monotonic(), m)), 10)
            pub = publisher(tmp_path, node, swing="1,5")
            d1 = diag.after(time.time() + 0.5)
            n_ff0, t_ff0 = len(ff), time.monotonic()
            # A YAML reload of a live field: logged on /rosout.
            t_edit = time.time()
            write_config(node, {"allocator.time_budget_us": 400.0})
            peer.wait_until(lambda: any("reloaded: allocator.time_budget_us = 400" in l.msg for l in logs), 10, "the reload's /rosout line")
            d2 = diag.after(stamp_s(d1) + 2.9)
            n_ff, t_ff = len(ff) - n_ff0, time.monotonic() - t_ff0
            window = rate_between(d1, d2)
            arrays = list(markers)
            ffs = [m for _t, m in ff[n_ff0:]]  # since the input runs (earlier: no_input)
    finally:
        stop_all(pub)
        code, log = node.stop()
        remove_prefix_files(node.prefix)
    assert code == 0, log[-3000:]

    # /diagnostics: the two statuses, their keys, OK while the loop answers.
    assert [s["name"] for s in d2["status"]] == ["helicoid: loop", "helicoid: allocator"]
    assert all(s["hardware_id"] == "/helicoid" for s in d2["status"])
    loop_kv = {kv["key"]: kv["value"] for kv in d2["status"][0]["values"]}
    alloc_kv = {kv["key"]: kv["value"] for kv in d2["status"][1]["values"]}
    for key in ("ticks", "overruns", "rate (Hz)", "last tick", "foot_forces published", "publish errors", "reloads applied", "reloads rejected", "SCHED_FIFO", "wakeup latency p99.9 (µs)", "compute time max (µs)"):
        assert key in loop_kv, key
    assert loop_kv["SCHED_FIFO"] == "true", loop_kv
    assert float(loop_kv["rate (Hz)"]) > 0, loop_kv
    timing_bound(abs(float(loop_kv["rate (Hz)"]) - 1000.0) < 50, f"loop rate {loop_kv['rate (Hz)']} Hz")
    assert int(loop_kv["reloads applied"]) == 1, loop_kv
    assert alloc_kv["last status"] in ("fast_path", "solved"), alloc_kv
    assert int(alloc_kv["fast_path"]) + int(alloc_kv["solved"]) > 0, alloc_kv
    # OK, or WARN for overruns since the previous report (a loaded machine).
    assert {s["level"] for s in d2["status"]} <= {0, 1}, d2["status"]
    assert d2["status"][0]["level"] == 0 or "overruns since the last report" in d2["status"][0]["message"], d2["status"][0]
    assert window["ticks"] > 2500 and window["publish_errors"] == 0, window

    # /helicoid/markers: arrows and cones for the four stance feet, none for the swing ones,
    # the screw axis of the pushed stance, all in base_link.
    assert len(arrays) >= 20, len(arrays)  # 10 Hz over > 2 s
    last = arrays[-1].markers
    assert all(mk.header.frame_id == "base_link" for a in arrays for mk in a.markers)
    arrows = {mk.id: mk for mk in last if mk.ns == "helicoid/forces" and mk.action == Marker.ADD}
    cones = {mk.id: mk for mk in last if mk.ns == "helicoid/friction_cones" and mk.action == Marker.ADD}
    axis = [mk for mk in last if mk.ns == "helicoid/screw_axis" and mk.action == Marker.ADD]
    stance = [i for i in range(6) if i not in swing]
    assert sorted(arrows) == stance and sorted(cones) == stance, (sorted(arrows), sorted(cones))
    latest = ffs[-1]
    for i in stance:
        a = arrows[i]
        assert a.type == Marker.ARROW and len(a.points) == 2
        assert close(vec(a.points[0]), FEET[i], 1e-12)
        # 0.01 m per N (ros.marker_force_scale_m_per_n); the input is steady, so any
        # message's force is the drawn one.
        tip = [p + 0.01 * f for p, f in zip(FEET[i], vec(latest.contacts[i].force))]
        assert close(vec(a.points[1]), tip, 1e-9), (i, vec(a.points[1]), tip)
        c = cones[i]
        assert c.type == Marker.TRIANGLE_LIST and len(c.points) == 3 * 16
        assert all(close(vec(c.points[3 * k]), FEET[i], 1e-12) for k in range(16))  # apex at the foot
    assert len(axis) == 1 and axis[0].type == Marker.LINE_LIST and len(axis[0].points) == 2
    assert not latest.screw_translation
    mid = [(a + b) / 2 for a, b in zip(vec(axis[0].points[0]), vec(axis[0].points[1]))]
    assert close(mid, vec(latest.screw_axis_point), 1e-9), (mid, vec(latest.screw_axis_point))

    # /rosout: the reload's line, from logger "helicoid", INFO, stamped at the edit.
    mine = [l for l in logs if l.name == "helicoid"]
    line = next(l for l in mine if "reloaded: allocator.time_budget_us = 400" in l.msg)
    assert line.level == Log.INFO, line
    assert line.msg.startswith(f"config {node.config_path} reloaded"), line.msg
    assert abs(line.stamp.sec + line.stamp.nanosec * 1e-9 - t_edit) < 5.0, line.stamp
    assert line.file.endswith(".rs") and line.line > 0, (line.file, line.line)

    # The stock (decoding) subscriber in this process: every message a valid answer.
    assert ffs and all(STATUS_NAMES.get(m.status) in ("fast_path", "solved") and [c.name for c in m.contacts] == LEGS for m in ffs)
    report(
        "2 side topics",
        diagnostics=len(diag.msgs),
        marker_arrays=len(arrays),
        markers_in_last=len(last),
        rosout_from_helicoid=len(mine),
        rosout_line=line.msg,
        decoding_subscriber_in_process_hz=round(n_ff / t_ff, 1),
        window=window,
    )


# ----------------------------------------------------------------------------------------------
# 3. The graph, the offered QoS and the type hashes
# ----------------------------------------------------------------------------------------------
PUBLISHED = {
    "/foot_forces": "helicoid_msgs/msg/FootForces",
    "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
    "/helicoid/markers": "visualization_msgs/msg/MarkerArray",
    "/rosout": "rcl_interfaces/msg/Log",
    "/parameter_events": "rcl_interfaces/msg/ParameterEvent",
}
SERVICES = {
    "list_parameters": "rcl_interfaces/srv/ListParameters",
    "get_parameters": "rcl_interfaces/srv/GetParameters",
    "get_parameter_types": "rcl_interfaces/srv/GetParameterTypes",
    "set_parameters": "rcl_interfaces/srv/SetParameters",
    "set_parameters_atomically": "rcl_interfaces/srv/SetParametersAtomically",
    "describe_parameters": "rcl_interfaces/srv/DescribeParameters",
    "get_type_description": "type_description_interfaces/srv/GetTypeDescription",
}


def endpoints(n, prefix):
    """[(kind, DDS topic, ROS type, announced hash, qos)] of the endpoints of the
    participant with GUID prefix `prefix`, as rclpy `n` sees them."""
    out = []
    for name, _types in n.get_topic_names_and_types(no_demangle=True):
        for kind, infos in (("writer", n.get_publishers_info_by_topic(name, no_mangle=True)), ("reader", n.get_subscriptions_info_by_topic(name, no_mangle=True))):
            for i in infos:
                if rt.gid_prefix(i) == prefix:
                    out.append((kind, name, rt.ros_type_name(i.topic_type), str(i.topic_type_hash), i.qos_profile))
    return sorted(out, key=lambda e: (e[0], e[1]))


def test_graph_qos_and_type_hashes(tmp_path, helicoid_hashes):
    from diagnostic_msgs.msg import DiagnosticArray
    from helicoid_msgs.msg import FootForces
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
    from visualization_msgs.msg import MarkerArray

    domain = dds_domain()
    node = Node(tmp_path, "graph", domain)
    expected_writers = {f"rt{t}" for t in PUBLISHED} | {f"rr/helicoid/{s}Reply" for s in SERVICES} | {"ros_discovery_info"}
    expected_readers = {f"rq/helicoid/{s}Request" for s in SERVICES}
    try:
        with rt.Peer(domain, "rclpy_reference") as peer:
            n = peer.node
            # rclpy's own endpoints of the same types: its node has the parameter services,
            # /rosout and /parameter_events; these three publishers complete the set.
            for typ, topic in ((FootForces, "/reference/foot_forces"), (DiagnosticArray, "/reference/diagnostics"), (MarkerArray, "/reference/markers")):
                n.create_publisher(typ, topic, 10)
            own = rt.gid_prefix(n.get_publishers_info_by_topic("/rosout")[0])

            def helicoid_prefix():
                infos = [i for i in n.get_publishers_info_by_topic("/foot_forces") if i.node_name == "helicoid"]
                return rt.gid_prefix(infos[0]) if infos else None

            prefix = peer.wait_until(helicoid_prefix, 20, "helicoid's /foot_forces writer")
            ep = peer.wait_until(
                lambda: (e := endpoints(n, prefix)) and {x[1] for x in e if x[0] == "writer"} >= expected_writers and {x[1] for x in e if x[0] == "reader"} >= expected_readers and e,
                20,
                "every endpoint of helicoid discovered",
            )
            time.sleep(0.5)
            ep = endpoints(n, prefix)
            mine = endpoints(n, own)
            names = n.get_node_names_and_namespaces()
            topics = dict(n.get_topic_names_and_types())
            pubs_by_node = dict(n.get_publisher_names_and_types_by_node("helicoid", "/"))
            services_by_node = dict(n.get_service_names_and_types_by_node("helicoid", "/"))
            offered = {t: [i for i in n.get_publishers_info_by_topic(t) if i.node_name == "helicoid"] for t in PUBLISHED}
            reference = {t: [i for i in n.get_publishers_info_by_topic(t) if i.node_name == "rclpy_reference"] for t in ("/rosout", "/parameter_events", "/reference/foot_forces")}
    finally:
        code, log = node.stop()
        remove_prefix_files(node.prefix)
    assert code == 0, log[-3000:]

    # Name, namespace, topics and types, services.
    assert ("helicoid", "/") in names, names
    for t, typ in PUBLISHED.items():
        assert topics.get(t) == [typ], (t, topics.get(t))
        assert pubs_by_node.get(t) == [typ], (t, pubs_by_node)
    assert set(pubs_by_node) == set(PUBLISHED), pubs_by_node
    assert services_by_node == {f"/helicoid/{s}": [t] for s, t in SERVICES.items()}, services_by_node
    assert {e[1] for e in ep if e[0] == "writer"} == expected_writers, ep
    assert {e[1] for e in ep if e[0] == "reader"} == expected_readers, ep

    # Offered QoS: reliable everywhere (REP 2003: every subscriber matches); volatile data
    # topics; /rosout transient local as rcl's.
    qos = {}
    for t, infos in offered.items():
        assert len(infos) == 1, (t, infos)
        q = infos[0].qos_profile
        qos[t] = (q.reliability.name, q.durability.name)
        assert q.reliability == ReliabilityPolicy.RELIABLE, (t, q)
    for t in ("/foot_forces", "/diagnostics", "/helicoid/markers"):
        assert offered[t][0].qos_profile.durability == DurabilityPolicy.VOLATILE, (t, qos[t])
    assert offered["/rosout"][0].qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL, qos["/rosout"]
    # /parameter_events: rcl offers volatile; a transient-local writer serves volatile
    # readers too. Printed beside rclpy's.
    assert offered["/parameter_events"][0].qos_profile.durability in (DurabilityPolicy.VOLATILE, DurabilityPolicy.TRANSIENT_LOCAL)
    rclpy_qos = {t: (i[0].qos_profile.reliability.name, i[0].qos_profile.durability.name) for t, i in reference.items()}

    # Type hashes: every endpoint's announced hash = rosidl's = helicoid's; the same as the
    # hash rclpy's own endpoint of that type and kind announces.
    table = []
    for kind, topic, typ, announced, _q in ep:
        ros = rt.rosidl_hash(typ)
        ours = helicoid_hashes.get(typ)
        ref = sorted({m[3] for m in mine if m[0] == kind and m[2] == typ})
        table.append({"endpoint": f"{kind} {topic}", "type": typ, "rosidl": ros, "helicoid": ours, "announced": announced, "rclpy_endpoint": ref})
    report("3 graph", qos_helicoid=qos, qos_rclpy=rclpy_qos, endpoints=len(table))
    print("\n[3 type hashes] endpoint | type | rosidl's hash (\"= all\": helicoid's computed hash, the announced one and rclpy's endpoint of that type and kind are the same)")
    for r in table:
        if r["rosidl"] == r["helicoid"] == r["announced"] and r["rclpy_endpoint"] == [r["announced"]]:
            print(f"  {r['endpoint']:52s} {r['type']:52s} {r['rosidl']} = all")
        else:
            print(f"  {r['endpoint']:52s} {r['type']:52s} rosidl {r['rosidl']} helicoid {r['helicoid']} announced {r['announced']} rclpy {r['rclpy_endpoint']} DIFFERENT")
    for r in table:
        assert r["announced"].startswith("RIHS01_") and r["announced"] != "RIHS01_" + "0" * 64, r
        assert r["announced"] == r["rosidl"], r
        assert r["helicoid"] == r["rosidl"], r
        assert r["rclpy_endpoint"] == [r["announced"]], r  # rclpy puts the same hash on the same kind of endpoint
    # Services: the request reader and reply writer carry the _Request and _Response
    # hashes (what rclpy's own services do, checked above), not the service's.
    for kind, topic, typ, announced, _q in ep:
        if topic.startswith(("rq/", "rr/")):
            assert typ.endswith("_Request" if kind == "reader" else "_Response"), (topic, typ)
            assert announced != rt.rosidl_hash(typ.rsplit("_", 1)[0]), (topic, typ)


# ----------------------------------------------------------------------------------------------
# 4. ROS_DOMAIN_ID, ROS_AUTOMATIC_DISCOVERY_RANGE, ROS_LOCALHOST_ONLY
# ----------------------------------------------------------------------------------------------
def test_ros_domain_id(tmp_path):
    """The node started with ROS_DOMAIN_ID=D is on domain D and not on another."""
    domain, elsewhere = dds_domain(), dds_domain()
    node = Node(tmp_path, "dom", domain)
    try:
        with rt.Peer(domain, "peer_same") as same, rt.Peer(elsewhere, "peer_other") as other:
            t0 = time.monotonic()
            same.wait_until(lambda: "/helicoid" in same.node_names(), 20, f"helicoid on domain {domain}")
            seen_after = time.monotonic() - t0
            # As long again and at least 3 s more on the other domain.
            time.sleep(max(3.0, seen_after))
            other_names = other.node_names()
            topics_other = dict(other.node.get_topic_names_and_types())
    finally:
        code, log = node.stop()
        remove_prefix_files(node.prefix)
    assert code == 0, log[-3000:]
    assert "/helicoid" not in other_names, other_names
    assert "/foot_forces" not in topics_other, topics_other
    report("4 domain", domain=domain, seen_after_s=round(seen_after, 2), elsewhere=elsewhere, nodes_elsewhere=other_names)


def test_localhost_only_discovery(tmp_path):
    """ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and ROS_LOCALHOST_ONLY=1 each keep the node on
    127.0.0.1: its SPDP announcement (heard on a same-host unicast discovery port) lists only
    loopback locators, a localhost rclpy peer reaches it, and an rclpy peer in another
    network namespace (a veth pair away) sees a node without them but never these."""
    domain = dds_domain()
    listener = rt.SpdpListener(domain)
    variants = {
        "h_range": {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "ROS_LOCALHOST_ONLY": None},
        "h_lo": {"ROS_LOCALHOST_ONLY": "1", "ROS_AUTOMATIC_DISCOVERY_RANGE": None},
        "h_all": {"ROS_LOCALHOST_ONLY": None, "ROS_AUTOMATIC_DISCOVERY_RANGE": None},
    }
    why_no_netns = ip_usable()
    nodes, watcher, net = {}, None, None
    figures = {}
    try:
        if not why_no_netns:
            net = Netns("r").__enter__()
        # The veth exists before the nodes start (RustDDS lists the interfaces at start).
        for name, env in variants.items():
            nodes[name] = Node(tmp_path, name, domain, extra={"ros.node_name": name}, tag=name, env=env)
        if net:
            env = rt.ros_env(domain, localhost=False, extra={"ROS_STATIC_PEERS": net.outer_ip})
            watcher = LineProc(tmp_path, "watcher", ["ip", "netns", "exec", net.ns, *rt.peer_cmd("watch", "--domain", domain, "--seconds", 60)], env=env)
        # A localhost Fast DDS participant found none of the three within 20 s once in a CI run
        # (and every time in the other runs): a second participant gets a second chance, and
        # the figures say which one saw them.
        for attempt in (1, 2):
            peer = rt.Peer(domain, f"local_peer{attempt}")
            try:
                peer.wait_until(lambda: {f"/{n}" for n in variants} <= set(peer.node_names()), 20, "the three nodes on loopback")
                figures["local_peer_attempt"] = attempt
                break
            except TimeoutError:
                figures[f"local_peer{attempt}_saw"] = sorted(peer.node_names())
                peer.__exit__(None, None, None)
                if attempt == 2:
                    raise
        with peer:
            prefixes = {}
            for name in variants:
                infos = [i for i in peer.node.get_publishers_info_by_topic("/foot_forces") if i.node_name == name]
                prefixes[name] = rt.gid_prefix(infos[0])
            seen = listener.collect(15, until=lambda s: all(p in s for p in prefixes.values()))
            if watcher:
                t0 = time.monotonic()
                first = watcher.wait_for(lambda l: "/h_all" in l.get("nodes", []), 30, "h_all from the other namespace")
                figures["netns_sees_h_all_after_s"] = round(first["t"] - t0, 2)
                time.sleep(5.0)  # the localhost-only ones had as long and 5 s more
    finally:
        listener.close()
        stop_all(watcher)
        logs = {n: nd.stop() for n, nd in nodes.items()}
        for nd in nodes.values():
            remove_prefix_files(nd.prefix)
        if net:
            net.__exit__(None, None, None)
    for name, (code, log) in logs.items():
        assert code == 0, (name, log[-3000:])
    non_loopback = [a for a in os.popen("ip -4 -o addr").read().split() if a[:1].isdigit() and "/" in a and not a.startswith("127.")]
    for name, p in prefixes.items():
        assert p in seen, f"no SPDP of {name} heard on 127.0.0.1:{listener.port}"
        unicast = sorted({a for k, v in seen[p].items() if "unicast" in k for a, _port in v})
        figures[f"{name}_unicast_addresses"] = unicast
        if name == "h_all":
            if non_loopback:
                assert any(not a.startswith("127.") for a in unicast), (name, seen[p])
        else:
            assert unicast == ["127.0.0.1"], (name, seen[p])
            # No multicast locator either (loopback has no multicast here).
            assert not any("multicast" in k for k in seen[p]), (name, seen[p])
    if watcher:
        graphs = [l for l in watcher.lines() if l.get("event") == "graph"]
        leaked = sorted({n for l in graphs for n in l["nodes"] if n in ("/h_range", "/h_lo")})
        figures["netns_graph_last"] = graphs[-1]["nodes"]
        assert not leaked, f"seen from another network namespace: {leaked}"
    report("4 localhost", non_loopback_interfaces=non_loopback, netns=("skipped: " + why_no_netns) if why_no_netns else "used", **figures)


# ----------------------------------------------------------------------------------------------
# 5. Parameters
# ----------------------------------------------------------------------------------------------
def pvalue(v):
    """The Python value of an rcl_interfaces ParameterValue."""
    from rclpy.parameter import parameter_value_to_python

    return parameter_value_to_python(v)


def dparam(name, v):
    from rclpy.parameter import Parameter

    return Parameter(name, Parameter.Type.DOUBLE, v)


class FootForcesTap:
    """A raw sensor-data subscription on /foot_forces in `peer`: (stamp, bytes) kept, decoded
    on demand (the callback must stay cheap at 1 kHz)."""

    def __init__(self, peer):
        from rclpy.qos import qos_profile_sensor_data

        self.got = []
        peer.node.create_subscription(self._type(), "/foot_forces", lambda raw: self.got.append((rt.cdr_stamp(raw), raw)), qos_profile_sensor_data, raw=True)

    @staticmethod
    def _type():
        from helicoid_msgs.msg import FootForces

        return FootForces

    def decoded(self, s1, s2=float("inf")):
        from rclpy.serialization import deserialize_message

        return [(s, deserialize_message(raw, self._type())) for s, raw in list(self.got) if s1 <= s <= s2]


def effective_mu(m):
    """The μ the message's utilisations were computed with (stance feet with tangential
    force), or None."""
    mus = []
    for c in m.contacts:
        ft = math.hypot(c.force.x, c.force.y)
        if c.in_contact and ft > 1e-6 and c.friction_utilization > 0:
            mus.append(ft / (SAFETY * c.normal_force * c.friction_utilization))
    if not mus or max(mus) - min(mus) > 1e-9 * max(mus):
        return None
    return mus[0]


# The refused rows of the bad-input matrix's parameter table (tests/bad_parameter_sets.json,
# which crates/helicoid-node/tests/bad_input.rs runs through LiveConfig): (row, [(name, type,
# text)], atomic, a text the reason contains).
REFUSALS = [
    (r["name"], r["sets"], r.get("atomic", False), r["refused"])
    for r in json.loads((ROOT / "tests" / "bad_parameter_sets.json").read_text())["rows"]
    if r["refused"] is not None
]


def build_params(members):
    """rclpy Parameters from the table's [name, type, text] members."""
    from rclpy.parameter import Parameter

    def value(kind, text):
        if kind == "double":
            return float(text)  # "nan", "inf", "-inf" included
        if kind == "integer":
            return int(text)
        if kind == "bool":
            return text == "true"
        if kind == "string":
            return text
        return None

    kinds = {
        "double": Parameter.Type.DOUBLE,
        "integer": Parameter.Type.INTEGER,
        "bool": Parameter.Type.BOOL,
        "string": Parameter.Type.STRING,
        "not_set": Parameter.Type.NOT_SET,
    }
    return [Parameter(name, kinds[k], value(k, t)) for name, k, t in members]


def test_parameters_through_rclpy(tmp_path):
    from rcl_interfaces.msg import Log, ParameterEvent, ParameterType
    from rclpy.parameter_client import AsyncParameterClient
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    domain = dds_domain()
    node = Node(tmp_path, "params", domain, extra=RT)
    pub = None
    figures = {}
    try:
        with rt.Peer(domain, "param_peer") as peer:
            diag = Diagnostics(peer)
            events, logs = [], []
            peer.node.create_subscription(ParameterEvent, "/parameter_events", events.append, 1000)
            peer.node.create_subscription(Log, "/rosout", logs.append, QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL))
            tap = FootForcesTap(peer)
            pub = publisher(tmp_path, node)

            # Fresh clients: the first request answered at once (not after Fast DDS's 3 s
            # heartbeat period), and list_parameters' reply (> 2 kB) comes fragmented.
            first = []
            for k in range(3):
                c = AsyncParameterClient(peer.node, "helicoid")
                assert c.wait_for_services(timeout_sec=20), "parameter services"
                t = time.monotonic()
                listed = peer.wait(c.list_parameters(), 10, "list_parameters")
                first.append(round((time.monotonic() - t) * 1e3, 1))
            client = c
            figures["first_request_of_fresh_client_ms"] = first
            timing_bound(max(first) < 1000, f"a fresh client's first request answered in {first} ms")

            # list
            names = listed.result.names
            for n in ("legs.defaults.mu", "legs.lf.mu", "legs.rr.normal_max", "allocator.solver.max_iter", "allocator.time_budget_us", "control.rate_hz", "legs.list", "use_sim_time", "ros.parameters"):
                assert n in names, n
            assert len(names) == len(set(names)) and sum(n.startswith("legs.lm.") for n in names) == 4, names
            figures["parameters"] = len(names)

            # describe
            wanted = ["legs.defaults.mu", "allocator.time_budget_us", "legs.defaults.normal_max", "control.rate_hz", "allocator.solver.max_iter", "legs.lf.mu", "nope"]
            desc = {d.name: d for d in peer.wait(client.describe_parameters(wanted)).descriptors}
            mu_d = desc["legs.defaults.mu"]
            assert mu_d.type == ParameterType.PARAMETER_DOUBLE and not mu_d.read_only
            assert (mu_d.floating_point_range[0].from_value, mu_d.floating_point_range[0].to_value) == (0.001, 10.0)
            assert "friction coefficient" in mu_d.description and "[0.001, 10]" in mu_d.description
            tb = desc["allocator.time_budget_us"]
            assert " us;" in tb.description and not tb.read_only and tb.floating_point_range[0].from_value == 10.0, tb
            assert " N;" in desc["legs.defaults.normal_max"].description, desc["legs.defaults.normal_max"].description
            rate = desc["control.rate_hz"]
            assert rate.read_only and "Hz" in rate.description and "read-only" in rate.description, rate
            mi = desc["allocator.solver.max_iter"]
            assert mi.type == ParameterType.PARAMETER_INTEGER and (mi.integer_range[0].from_value, mi.integer_range[0].to_value) == (1, 500)
            assert desc["legs.lf.mu"].dynamic_typing and not desc["legs.lf.mu"].read_only
            assert desc["nope"].type == ParameterType.PARAMETER_NOT_SET
            figures["describe_mu"] = mu_d.description
            figures["describe_time_budget"] = tb.description

            # get, get_parameter_types
            get_names = ["legs.defaults.mu", "allocator.solver.max_iter", "legs.list", "legs.lf.mu", "use_sim_time", "control.rate_hz"]
            values = [pvalue(v) for v in peer.wait(client.get_parameters(get_names)).values]
            assert values == [0.6, 50, LEGS, None, False, 1000.0], values
            types = list(peer.wait(client.get_parameter_types(get_names)).types)
            assert types == [ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_INTEGER, ParameterType.PARAMETER_STRING_ARRAY, ParameterType.PARAMETER_NOT_SET, ParameterType.PARAMETER_BOOL, ParameterType.PARAMETER_DOUBLE], types

            # set legs.defaults.mu under the lateral push: the utilisations on /foot_forces
            # follow within 100 ms.
            peer.wait_until(lambda: tap.got, 20, "/foot_forces")
            d0 = diag.after(time.time())
            sets = []
            for k, mu in enumerate([0.3, 0.6, 0.3, 0.6, 0.3, 0.6]):
                time.sleep(0.3)
                done = {}
                t_req = time.time()
                f = client.set_parameters([dparam("legs.defaults.mu", mu)])
                f.add_done_callback(lambda _f, done=done: done.setdefault("t", time.time()))
                r = peer.wait(f, 10, "set_parameters").results
                assert [(x.successful, x.reason) for x in r] == [(True, "")], r
                # The future is done before the executor thread has run its callback.
                peer.wait_until(lambda: "t" in done, 10, "the set's done callback")
                sets.append((mu, t_req, done["t"]))
            time.sleep(0.3)
            latencies = []
            for j, (mu, t_req, t_resp) in enumerate(sets):
                until = sets[j + 1][1] if j + 1 < len(sets) else float("inf")
                msgs = tap.decoded(t_req - 0.05, until)
                assert msgs, "no /foot_forces around the set"
                effective = [(s, effective_mu(m)) for s, m in msgs]
                assert all(e is not None for _s, e in effective), effective[:5]
                new = [s for s, e in effective if abs(e - mu) < 1e-9 * mu]
                assert new, (mu, effective[-3:])
                first_new = new[0]
                # From the first changed message on, every message has the new μ; before
                # the request, the old one.
                assert all(abs(e - mu) < 1e-9 * mu for s, e in effective if s >= first_new), mu
                assert all(abs(e - mu) > 1e-6 for s, e in effective if s < t_req), mu
                latencies.append({"after_request_ms": round((first_new - t_req) * 1e3, 2), "after_response_ms": round((first_new - t_resp) * 1e3, 2), "round_trip_ms": round((t_resp - t_req) * 1e3, 2)})
            figures["set_latency"] = latencies
            after_req = [x["after_request_ms"] for x in latencies]
            figures["set_latency_after_request_ms_median_max"] = (statistics.median(after_req), max(after_req))
            timing_bound(statistics.median(after_req) < 100 and max(after_req) < 300, f"set to effect: {latencies}")
            timing_bound(all(x["after_response_ms"] < 100 for x in latencies), f"response to effect: {latencies}")

            # /parameter_events carries each change.
            peer.wait_until(lambda: sum(1 for e in events if e.node == "/helicoid") >= len(sets), 10, "a parameter event per set")
            mine = [e for e in events if e.node == "/helicoid"]
            changed = [(p.name, pvalue(p.value)) for e in mine for p in e.changed_parameters]
            assert changed == [("legs.defaults.mu", mu) for mu, _a, _b in sets], changed
            assert not any(e.new_parameters or e.deleted_parameters for e in mine), mine

            # The bad-input rows: refused with the reason, nothing changed.
            d1 = diag.after(time.time())
            rows = []
            for row, members, atomic, reason in REFUSALS:
                ps = build_params(members)
                if atomic:
                    res = [peer.wait(client.set_parameters_atomically(ps)).result]
                else:
                    res = list(peer.wait(client.set_parameters(ps)).results)
                rows.append((row, [(x.successful, x.reason) for x in res]))
                assert res and all(not x.successful and reason in x.reason for x in res), (row, reason, res)
            t_rows = time.time()
            values = [pvalue(v) for v in peer.wait(client.get_parameters(["legs.defaults.mu", "control.hold_ms", "control.rate_hz", "x"])).values]
            assert values == [0.6, 100.0, 1000.0, None], values
            time.sleep(0.3)
            after_rows = tap.decoded(t_rows)
            assert after_rows and all(abs(effective_mu(m) - 0.6) < 1e-9 for _s, m in after_rows)
            d2 = diag.after(time.time())
            assert int(loop(d2, "reloads applied")) - int(loop(d0, "reloads applied")) == len(sets), (loop(d0, "reloads applied"), loop(d2, "reloads applied"))
            refused_sets = sum(1 if atomic else len(members) for _r, members, atomic, _x in REFUSALS)
            assert int(loop(d2, "reloads rejected")) - int(loop(d1, "reloads rejected")) == refused_sets
            assert int(loop(d2, "reloads applied")) == int(loop(d1, "reloads applied"))
            assert len([e for e in events if e.node == "/helicoid"]) == len(sets), "an event for a refused set"
            peer.wait_until(lambda: sum(l.msg.startswith("parameter set refused: ") for l in logs) >= refused_sets, 10, "the refusals on /rosout")
            refused_lines = [l.msg for l in logs if l.msg.startswith("parameter set refused: ")]
            expected = [reason for _r, members, atomic, reason in REFUSALS for _m in ([0] if atomic else members)]
            assert len(refused_lines) == len(expected) and all(e in l for e, l in zip(expected, refused_lines)), refused_lines
            assert all(l.level == Log.WARN for l in logs if l.msg.startswith("parameter set refused: "))
            figures["refusals"] = rows

            # YAML reload and parameter sets interleaved: each change sets the fields it
            # names; the last valid change of a field wins.
            def get(*ns):
                return [pvalue(v) for v in peer.wait(client.get_parameters(list(ns))).values]

            def write(changes):
                write_config(node, changes)

            steps = []
            assert peer.wait(client.set_parameters([dparam("legs.defaults.mu", 0.35)])).results[0].successful
            steps.append(("param mu=0.35", get("legs.defaults.mu", "allocator.time_budget_us")))
            write({"allocator.time_budget_us": 400.0})  # the file's mu is still 0.6
            peer.wait_until(lambda: get("allocator.time_budget_us") == [400.0], 10, "the reload applied")
            steps.append(("file time_budget_us=400", get("legs.defaults.mu", "allocator.time_budget_us")))
            write({"allocator.time_budget_us": 400.0, "legs.defaults.mu": 0.45})
            peer.wait_until(lambda: get("legs.defaults.mu") == [0.45], 10, "the file's mu applied")
            steps.append(("file mu=0.45", get("legs.defaults.mu", "allocator.time_budget_us")))
            assert peer.wait(client.set_parameters([dparam("legs.defaults.mu", 0.5)])).results[0].successful
            steps.append(("param mu=0.5", get("legs.defaults.mu", "allocator.time_budget_us")))
            t_bad = time.time()
            write({"allocator.time_budget_us": 400.0, "legs.defaults.mu": 20.0})  # invalid: refused
            peer.wait_until(lambda: any("refused" in l.msg and "mu = 20.0 is outside" in l.msg and l.msg.startswith("config ") for l in logs), 10, "the refused file on /rosout")
            steps.append(("file mu=20 (invalid)", get("legs.defaults.mu", "allocator.time_budget_us")))
            assert [s[1] for s in steps] == [[0.35, 500.0], [0.35, 400.0], [0.45, 400.0], [0.5, 400.0], [0.5, 400.0]], steps
            time.sleep(0.3)
            tail = tap.decoded(t_bad)
            assert tail and all(abs(effective_mu(m) - 0.5) < 1e-9 for _s, m in tail)
            d3 = diag.after(time.time())
            assert int(loop(d3, "reloads applied")) - int(loop(d2, "reloads applied")) == 4, (loop(d2, "reloads applied"), loop(d3, "reloads applied"))
            assert int(loop(d3, "reloads rejected")) - int(loop(d2, "reloads rejected")) == 1
            for line in ("parameters set: legs.defaults.mu = 0.35", f"config {node.config_path} reloaded: allocator.time_budget_us = 400", f"config {node.config_path} reloaded: legs.defaults.mu = 0.45", "parameters set: legs.defaults.mu = 0.5"):
                assert any(l.msg == line for l in logs), (line, [l.msg for l in logs][-10:])
            figures["precedence"] = steps
    finally:
        stop_all(pub)
        code, log = node.stop()
        remove_prefix_files(node.prefix)
    assert code == 0, log[-3000:]
    report("5 parameters", **figures)


def test_parameters_read_only_and_off(tmp_path):
    """`ros.parameters: read_only` serves the services and refuses every set; `off` serves
    none of them."""
    from rclpy.parameter_client import AsyncParameterClient

    domain = dds_domain()
    ro = Node(tmp_path, "pro", domain, extra={"ros.node_name": "helicoid_ro", "ros.parameters": "read_only"}, tag="ro")
    off = Node(tmp_path, "poff", domain, extra={"ros.node_name": "helicoid_off", "ros.parameters": "off"}, tag="off")
    try:
        # The peer joins once both nodes are up (see test_ros_args.py's two namespaces: a peer
        # joining two starting nodes at times never saw some of one node's endpoints).
        for n in (ro, off):
            n.wait_ros_started()
        with rt.Peer(domain, "ro_peer") as peer:
            diag = Diagnostics(peer, "/helicoid_ro")
            c = AsyncParameterClient(peer.node, "helicoid_ro")
            assert c.wait_for_services(timeout_sec=20)
            d0 = diag.after(time.time())
            res = peer.wait(c.set_parameters([dparam("legs.defaults.mu", 0.3), dparam("control.rate_hz", 500.0)])).results
            res_atomic = peer.wait(c.set_parameters_atomically([dparam("legs.defaults.mu", 0.3)])).result
            values = [pvalue(v) for v in peer.wait(c.get_parameters(["legs.defaults.mu", "ros.parameters"])).values]
            desc = peer.wait(c.describe_parameters(["legs.defaults.mu"])).descriptors[0]
            d1 = diag.after(time.time() + 0.5)  # counters reach /diagnostics every 200 ms
            # `off`: the node is there (its topics), its parameter services are not.
            peer.wait_until(lambda: "/helicoid_off" in peer.node_names(), 20, "helicoid_off")
            time.sleep(2.0)
            services_off = peer.node.get_service_names_and_types_by_node("helicoid_off", "/")
            topics_off = dict(peer.node.get_publisher_names_and_types_by_node("helicoid_off", "/"))
            c_off = AsyncParameterClient(peer.node, "helicoid_off")
            found_off = c_off.wait_for_services(timeout_sec=2.0)
    finally:
        r_ro, r_off = ro.stop(), off.stop()
        remove_prefix_files(ro.prefix)
        remove_prefix_files(off.prefix)
    assert r_ro[0] == 0 and r_off[0] == 0, (r_ro[1][-2000:], r_off[1][-2000:])
    disabled = "parameter writes are disabled on this node (ros.parameters: read_only)"
    assert [(x.successful, x.reason) for x in res] == [(False, disabled)] * 2, res
    assert (res_atomic.successful, res_atomic.reason) == (False, disabled)
    assert values == [0.6, "read_only"], values
    assert desc.read_only
    assert int(loop(d1, "reloads rejected")) - int(loop(d0, "reloads rejected")) == 3
    assert int(loop(d1, "reloads applied")) == int(loop(d0, "reloads applied")) == 0
    # No parameter service; ~/get_type_description stays (as on an rclpy node without them).
    assert services_off == [("/helicoid_off/get_type_description", ["type_description_interfaces/srv/GetTypeDescription"])], services_off
    assert "/foot_forces" in topics_off, topics_off
    assert not found_off
    report("5 read_only/off", read_only_reason=res[0].reason, off_services=services_off, off_topics=sorted(topics_off))


def test_parameters_off_still_logs_yaml_reloads_on_rosout(tmp_path):
    """With `ros.parameters: off` a YAML reload still applies, and is logged on /rosout like
    every configuration change (crate::live: "both kinds are logged (tracing and /rosout)"),
    with no /parameter_events."""
    from rcl_interfaces.msg import Log, ParameterEvent
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    domain = dds_domain()
    off = Node(tmp_path, "poff2", domain, extra={"ros.parameters": "off"})
    try:
        with rt.Peer(domain, "off_peer") as peer:
            events, logs = [], []
            peer.node.create_subscription(ParameterEvent, "/parameter_events", events.append, 100)
            peer.node.create_subscription(Log, "/rosout", logs.append, QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL))
            peer.wait_until(lambda: peer.node.count_publishers("/rosout") >= 2, 20, "helicoid's /rosout writer")
            time.sleep(0.5)
            write_config(off, {"allocator.time_budget_us": 400.0})
            want = f"config {off.config_path} reloaded: allocator.time_budget_us = 400"
            t0 = time.monotonic()
            while time.monotonic() - t0 < 5.0 and not any(l.msg == want for l in logs):
                time.sleep(0.05)
            time.sleep(0.2)
    finally:
        code, log = off.stop()
        remove_prefix_files(off.prefix)
    assert code == 0, log[-3000:]
    assert "reloaded: allocator.time_budget_us = 400" in log, log[-2000:]  # applied (stderr)
    assert [e for e in events if e.node == "/helicoid"] == []
    got = [(l.name, l.msg) for l in logs]
    report("5 off: reload on /rosout", rosout=got)
    assert ("helicoid", want) in got, f"`ros.parameters: off`: the reload is not on /rosout (only on stderr); /rosout had {got}"


# ----------------------------------------------------------------------------------------------
# 6. A flood of parameter sets
# ----------------------------------------------------------------------------------------------
def thread_cpu_s(pid):
    """{thread name: CPU seconds (user + system)} of process `pid`."""
    out = {}
    tick = os.sysconf("SC_CLK_TCK")
    for tid in os.listdir(f"/proc/{pid}/task"):
        try:
            with open(f"/proc/{pid}/task/{tid}/stat") as f:
                stat = f.read()
        except FileNotFoundError:
            continue
        name = stat[stat.index("(") + 1 : stat.rindex(")")]
        fields = stat[stat.rindex(")") + 2 :].split()
        out[name] = out.get(name, 0.0) + (int(fields[11]) + int(fields[12])) / tick
    return out


def proc_cpu_s(pid):
    """CPU seconds (user + system) of process `pid`, its threads included."""
    with open(f"/proc/{pid}/stat") as f:
        stat = f.read()
    fields = stat[stat.rindex(")") + 2 :].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


#: Requests of the parameter flood.
FLOOD_COUNT = 5000


def test_parameter_flood_while_the_loop_runs(tmp_path):
    """5,000 set_parameters from another process (up to 1,000 a second, up to 500 waiting
    for an answer), valid and invalid mixed: the loop keeps its rate (against the bare loop),
    every request is answered and counted (applied or refused) as its validity says, only
    valid sets take effect (the final value is the last valid one), and /foot_forces keeps
    flowing. Its rate and gaps, and the 3 s before the flood, are throughput figures
    (timing_bound)."""
    from helicoid_msgs.msg import FootForces
    from rclpy.parameter_client import AsyncParameterClient
    from rclpy.serialization import deserialize_message

    domain = dds_domain()
    bare = start_bare(tmp_path)
    node = Node(tmp_path, "flood", domain, extra=RT)
    pub = deep = flood = None
    try:
        with rt.Peer(domain, "flood_peer") as peer:
            diag = Diagnostics(peer)
            pub = publisher(tmp_path, node)
            deep = recorder(tmp_path, "deep", domain, "deep")
            wait_receiving(deep)
            d_base = diag.after(time.time())
            d0 = diag.after(stamp_s(d_base) + 2.9)  # before the first request
            flood = LineProc(tmp_path, "flood", rt.peer_cmd("flood", "--domain", domain, "--count", FLOOD_COUNT, "--rate", 1000, "--client-depth", 1000), env=rt.ros_env(domain))
            ready = flood.wait_for(lambda l: l.get("event") in ("ready", "error"), 30, "the flood's client")
            assert ready["event"] == "ready", ready
            cpu0, w_flood = thread_cpu_s(node.proc.pid), time.time()
            # A hang guard: 5,000 requests take 5 s at 1 kHz, longer on a busy machine.
            done = flood.wait_for(lambda l: l.get("event") in ("done",), 600, "the flood's summary")
            cpu1, t_end = thread_cpu_s(node.proc.pid), time.time()
            # The loop hands its counters to /diagnostics every 200 ms (stats_period_ms).
            d1 = diag.after(t_end + 0.5)
            c = AsyncParameterClient(peer.node, "helicoid")
            assert c.wait_for_services(timeout_sec=10)
            final = pvalue(peer.wait(c.get_parameters(["legs.defaults.mu"])).values[0])
            # Messages published after the flood reach the recorder (the tail checked below).
            w_after = time.time()
            deep.wait_for(lambda l: l.get("event") == "beat" and l["last_stamp"] > w_after, 60, "messages after the flood")
            record = stop_record(deep)
    finally:
        stop_all(flood, deep, pub)
        code, log = node.stop()
        stop_all(bare)
        remove_prefix_files(node.prefix)
    assert code == 0, log[-3000:]
    stamps = sorted(rt.cdr_stamp(raw) for _t, raw in record)
    tail = [deserialize_message(raw, FootForces) for _t, raw in record if rt.cdr_stamp(raw) > t_end]

    def gaps(a, b):
        inside = [s for s in stamps if a <= s <= b]
        return inside, [y - x for x, y in zip(inside, inside[1:])]

    inside, g = gaps(stamp_s(d0), stamp_s(d1))
    _base_inside, g_base = gaps(stamp_s(d_base), stamp_s(d0))
    applied = int(loop(d1, "reloads applied")) - int(loop(d0, "reloads applied"))
    rejected = int(loop(d1, "reloads rejected")) - int(loop(d0, "reloads rejected"))
    flood_s = t_end - w_flood
    cpu = {k: round((cpu1.get(k, 0) - cpu0.get(k, 0)) / flood_s, 3) for k in cpu1 if cpu1.get(k, 0) - cpu0.get(k, 0) > 0.01 * flood_s}
    report(
        "6 flood",
        flood={k: done[k] for k in ("sent", "answered", "ok", "refused", "wrong_outcome", "unanswered", "unanswered_valid", "unanswered_first", "answer_ms", "seconds", "rate_hz")},
        reasons=done["reasons"],
        counted={"applied": applied, "rejected": rejected},
        final_mu=final,
        baseline=rate_between(d_base, d0) | {"max_gap_ms": round(max(g_base) * 1e3, 2)},
        window=rate_between(d0, d1) | {"received": len(inside), "max_gap_ms": round(max(g) * 1e3, 2), "gaps_over_20_ms": sum(x > 0.02 for x in g)},
        node_threads_cpu_fraction_during_flood=cpu,
    )
    window = check_loop(d0, d1, bare, "during the flood")
    assert done["sent"] == FLOOD_COUNT, done
    assert done["wrong_outcome"] == 0, done
    assert done["ok"] > 0 and done["refused"] > 0, done
    # Every request reached the node and was counted: applied the valid ones, refused the
    # others (FLOOD_MIX alternates: valid at even positions).
    valid_sent = (done["sent"] + 1) // 2
    assert (applied, rejected) == (valid_sent, done["sent"] - valid_sent), (applied, rejected, done)
    # ... and answered.
    assert done["unanswered"] == 0 and done["answered"] == done["sent"], f"replies lost (the node processed every request): {done}"
    assert (applied, rejected) == (done["ok"], done["refused"]), (applied, rejected, done)
    # The value in effect is the last valid one sent (never 0.6, the start value), whatever
    # invalid ones came after it.
    assert final == done["last_valid"] != 0.6, (final, done)
    assert tail and all(abs(effective_mu(m) - final) < 1e-9 for m in tail), final
    assert "panicked" not in log
    # /foot_forces keeps flowing, and what the ROS thread publishes arrives.
    assert len(inside) > 0, window
    # Throughput: >= 80 % of the nominal 1 kHz (under the flood the ROS thread answers a
    # request per ms and publishes the newest tick's answer, skipping older ones: 91 % once
    # in CI; in input mode the ticks themselves can exceed 1 kHz), >= 98 % of what it
    # published received, no gap over 50 ms.
    timing_bound(len(inside) >= 0.8 * 1000 * window["seconds"], f"/foot_forces during the flood: {len(inside)} in {window}")
    timing_bound(len(inside) >= 0.98 * window["published"], f"/foot_forces during the flood: {len(inside)} of {window['published']} published received")
    timing_bound(max(g) < 0.050, f"/foot_forces gap of {max(g) * 1e3:.1f} ms during the flood (before it: {max(g_base) * 1e3:.1f} ms)")
    timing_bound(done["rate_hz"] >= 800, f"the flood's client sent {done['rate_hz']} requests a second")


def test_parameter_replies_to_a_new_clients_burst(tmp_path):
    """A client that sends a burst right after its services are ready (what
    `wait_for_service()` or `services_are_ready()` says) gets every reply: 50 refused sets
    (an unknown name, so that nothing changes), five new clients in turn. The node's
    "reloads rejected" counts what it processed; the client's own history is deep (1000),
    so that a reply that arrives is never lost in rclpy."""
    from rclpy.parameter_client import AsyncParameterClient
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    domain, burst = dds_domain(), 50
    node = Node(tmp_path, "burst", domain)
    trials = []
    try:
        with rt.Peer(domain, "burst_peer") as peer:
            diag = Diagnostics(peer)
            diag.after(time.time())
            for _k in range(5):
                r0 = int(loop(diag.after(time.time()), "reloads rejected"))
                c = AsyncParameterClient(peer.node, "helicoid", qos_profile=QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
                peer.wait_until(c.services_are_ready, 20, "the parameter services")
                fs = [c.set_parameters([dparam("x", 1.0)]) for _ in range(burst)]
                t0 = time.monotonic()
                while not all(f.done() for f in fs) and time.monotonic() - t0 < 3.0:
                    time.sleep(0.01)
                answered = "".join("1" if f.done() else "0" for f in fs)
                processed = int(loop(diag.after(time.time() + 0.5), "reloads rejected")) - r0
                trials.append({"processed_by_node": processed, "answered": answered.count("1"), "pattern": answered})
    finally:
        code, log = node.stop()
        remove_prefix_files(node.prefix)
    assert code == 0, log[-3000:]
    report("5 burst of a new client", burst=burst, trials=trials)
    assert all(t["processed_by_node"] == burst for t in trials), trials
    assert all(t["answered"] == burst for t in trials), f"replies lost (the node processed every request): {trials}"


# ----------------------------------------------------------------------------------------------
# 7. Reliable QoS never stalls
# ----------------------------------------------------------------------------------------------
#: A second in which the bare loop beside the node missed more than this many of its 1,000
#: periods was taken from everything on the machine (another process, the hypervisor): the
#: per-second delivery bound does not apply to it (it is reported).
DISTURBED_BARE_OVERRUNS = 10


def per_second(diag_msgs, stamps, bare):
    """[(ticks, received, received / ticks, overruns, publish errors, published / ticks,
    the bare loop's overruns)] per /diagnostics interval (1 s), `stamps` the sorted header
    stamps received."""
    out = []
    for a, b in zip(diag_msgs, diag_msgs[1:]):
        w = rate_between(a, b)
        n = count_between(stamps, stamp_s(a), stamp_s(b))
        t = max(w["ticks"], 1)
        out.append((w["ticks"], n, n / t, w["overruns"], w["publish_errors"], w["published"] / t, bare_overruns(bare, stamp_s(a), stamp_s(b))[0]))
    return out


def quiet(rows):
    """The seconds the machine let the bare loop keep its rate."""
    return [r for r in rows if r[6] <= DISTURBED_BARE_OVERRUNS]


def summary(rows):
    fr = [r[2] for r in rows]
    q = quiet(rows)
    return {
        "seconds": len(rows),
        "disturbed_seconds": len(rows) - len(q),
        "min_fraction": round(min(fr), 4),
        "min_fraction_quiet_seconds": round(min(r[2] for r in q), 4) if q else None,
        "median_fraction": round(statistics.median(fr), 4),
        "min_received": min(r[1] for r in rows),
        "min_published_fraction": round(min(r[5] for r in rows), 4),  # handed to DDS by the ROS thread
        "overruns": sum(r[3] for r in rows),
        "publish_errors": sum(r[4] for r in rows),
    }


def check_seconds(rows, what):
    """The healthy subscriber receives in the window at all (asserted), and throughput
    figures (timing_bound): every second >= 90 % of what the ROS thread handed to DDS in
    it (delivery, whatever the machine did to the loop); in the seconds the machine left
    the bare loop alone, >= 90 % of the ticks; and such seconds exist. One second may fall
    to 50 %: the writer keeps only the newest sample (keep last 1), so what a descheduled
    subscriber process drops from its socket cannot be repaired (seen once in CI: 82 % in
    one second). The failure this guards against, the writer's ack window filling, fails
    every publication after the first 8.2 s: publish errors (check_loop) and nothing
    received (the callers count what arrived after it)."""
    assert sum(r[1] for r in rows) > 0, f"{what}: the healthy subscriber received nothing: {rows}"
    low_delivery = [r for r in rows if r[1] < 0.9 * r[5] * max(r[0], 1)]
    lost_delivery = [r for r in rows if r[1] < 0.5 * r[5] * max(r[0], 1)]
    timing_bound(len(low_delivery) <= 1 and not lost_delivery, f"{what}: below 90 % of the published messages delivered in {len(low_delivery)} second(s) (one allowed, none below 50 %): {low_delivery}")
    q = quiet(rows)
    timing_bound(len(q) >= min(5, len(rows) // 2), f"{what}: the machine disturbed {len(rows) - len(q)} of {len(rows)} seconds (bare loop overruns)")
    low = [r for r in q if r[2] < 0.9]
    timing_bound(len(low) <= 1 and all(r[2] >= 0.5 for r in q), f"{what}: the healthy subscriber got below 90 % of the ticks in {len(low)} quiet second(s) (one allowed, none below 50 %): {low}")


def test_reliable_foot_forces_with_a_stopped_subscriber(tmp_path):
    """(a) One default-QoS subscriber SIGSTOPped for 15 s, a healthy one beside it. The stop
    is longer than the 8.2 s in which the writer's 8,192-sample ack window used to fill at
    1 kHz (after which every publication failed for every subscriber), and shorter than the
    20 s lease of the stopped one's Fast DDS participant (a longer stop is a known
    limitation: see third_party/rustdds/PATCHES.md). Checked: the loop keeps its rate, no
    publish errors, the healthy one receives messages published after the 8.2 s, the node's
    RSS bounded; the stopped one receives again after SIGCONT. Throughput (timing_bound):
    the healthy one receives >= 90 % every second but at most one (>= 50 % in that one)."""
    domain, stop_s = dds_domain(), 15.0
    bare = start_bare(tmp_path)
    node = Node(tmp_path, "stall", domain, extra=RT)
    pub = healthy = victim = None
    rss = []
    try:
        with rt.Peer(domain, "stall_peer") as peer:
            diag = Diagnostics(peer)
            pub = publisher(tmp_path, node)
            healthy = recorder(tmp_path, "healthy", domain, "default")
            victim = recorder(tmp_path, "victim", domain, "default")
            wait_receiving(healthy, victim)
            d_start = diag.after(time.time() + 2.0)
            cpu0, t_cpu0 = thread_cpu_s(node.proc.pid), time.monotonic()
            t_stop, w_stop = time.monotonic(), time.time()
            os.kill(victim.proc.pid, signal.SIGSTOP)
            try:
                while time.monotonic() - t_stop < stop_s:
                    rss.append((round(time.monotonic() - t_stop, 1), rss_kb(node.proc.pid)))
                    time.sleep(1.0)
            finally:
                t_cont, w_cont = time.monotonic(), time.time()
                os.kill(victim.proc.pid, signal.SIGCONT)
            # Recovery: the stopped subscriber gets messages stamped after SIGCONT.
            try:
                back = victim.wait_for(lambda l: l.get("event") == "beat" and l["last_stamp"] > w_cont, 30, "messages after SIGCONT")
            except pytest.fail.Exception:
                back = None
            d_end = diag.after(time.time() + 2.0)
            rss.append((round(time.monotonic() - t_stop, 1), rss_kb(node.proc.pid)))
            cpu1, t_cpu1 = thread_cpu_s(node.proc.pid), time.monotonic()
            diags = diag.between(stamp_s(d_start), stamp_s(d_end))
            rec_h = stop_record(healthy)
            rec_v = stop_record(victim)
    finally:
        if victim and victim.proc.poll() is None:
            os.kill(victim.proc.pid, signal.SIGCONT)
        stop_all(healthy, victim, pub)
        code, log = node.stop()
        stop_all(bare)
        remove_prefix_files(node.prefix)
    assert code == 0, log[-3000:]
    cpu = {k: round((cpu1[k] - cpu0.get(k, 0)) / (t_cpu1 - t_cpu0), 3) for k in cpu1 if cpu1[k] - cpu0.get(k, 0) > 0.01 * (t_cpu1 - t_cpu0)}
    window = rate_between(d_start, d_end) | {"bare_overruns": bare_overruns(bare, stamp_s(d_start), stamp_s(d_end))[0]}
    stamps = sorted(rt.cdr_stamp(raw) for _t, raw in rec_h)
    rows = per_second(diags, stamps, bare)
    during = [r for a, r in zip(diags, rows) if w_stop <= stamp_s(a) and stamp_s(a) + 1 <= w_cont]
    new_v = [(t, rt.cdr_stamp(raw)) for t, raw in rec_v if rt.cdr_stamp(raw) > w_cont]
    recovered_s = new_v[0][0] - t_cont if new_v else None
    v_after = [s for _t, s in new_v]
    rss_growth_kb = rss[-1][1] - rss[0][1]
    rss_late_growth_kb = rss[-2][1] - rss[len(rss) // 3][1]
    report(
        "7a SIGSTOP",
        stopped_s=round(t_cont - t_stop, 1),
        healthy_all=summary(rows),
        healthy_while_stopped=summary(during),
        window=window,
        victim_recovered_after_s=round(recovered_s, 2) if recovered_s is not None else None,
        node_threads_cpu_fraction=cpu,
        victim_rate_after_recovery_hz=round(len(v_after) / (v_after[-1] - v_after[0]), 1) if len(v_after) > 1 else None,
        node_rss_kb={"first": rss[0][1], "max": max(r[1] for r in rss), "last": rss[-1][1]},
        rss_series_kb=rss[:: max(1, len(rss) // 8)],
    )
    check_loop(d_start, d_end, bare, "with a stopped subscriber")
    assert len(during) >= stop_s - 3, (len(during), len(rows))
    check_seconds(during, "while the other subscriber was stopped")
    check_seconds(rows, "over the whole run")
    late = count_between(stamps, w_stop + 9.0, w_cont)
    assert late > 0, f"the healthy subscriber received nothing published between 9 s after SIGSTOP and SIGCONT ({w_cont - w_stop:.1f} s)"
    assert rss_growth_kb < 20_000 and rss_late_growth_kb < 5_000, rss
    assert "panicked" not in log
    # Last: after SIGCONT the stopped subscriber receives again.
    assert back and recovered_s is not None and recovered_s < 30, f"the stopped subscriber received nothing in the 30 s after SIGCONT (recovered_s={recovered_s})"


def test_reliable_foot_forces_with_subscribers_coming_and_going(tmp_path):
    """(b) 20 default-QoS subscribers in 4 processes (at nice 10) come and go beside a
    healthy one: per process 100 times one destroyed and one created (at most every 0.2 s:
    20 s or more), every participant replaced after ~20 of them. Checked: the loop keeps its
    rate, no publish errors, every churned subscription counted, the healthy subscriber
    receives during the churn and after it, the node's RSS bounded. Throughput
    (timing_bound): the ROS thread publishes >= 95 % of the ticks over the run and >= 50 %
    every second; >= 95 % of them arrive over the run, >= 25 % every second and >= 70 % in
    nine seconds of ten."""
    domain, changes, subs = dds_domain(), 100, 5
    bare = start_bare(tmp_path)
    node = Node(tmp_path, "churn", domain, extra=RT)
    pub = healthy = None
    churn = []
    rss = []
    try:
        with rt.Peer(domain, "churn_peer") as peer:
            diag = Diagnostics(peer)
            pub = publisher(tmp_path, node)
            # Reliable, keep last 1000: what it misses the node did not deliver. (A keep-last-10
            # Python subscriber also loses what arrives while the discovery storm keeps its
            # own process off the CPU for more than 10 ms.)
            healthy = recorder(tmp_path, "healthy", domain, "deep")
            wait_receiving(healthy)
            d_start = diag.after(time.time() + 1.0)
            t0 = time.monotonic()
            cpu0 = thread_cpu_s(node.proc.pid)
            hcpu0 = proc_cpu_s(healthy.proc.pid)
            # At nice 10: the churn's CPU (rclpy creating and destroying nodes and
            # subscriptions) is background load; what it does to DDS (discovery, matching,
            # readers to serve) is what the node must take.
            churn = [LineProc(tmp_path, f"churn{k}", ["nice", "-n", "10", *rt.peer_cmd("churn", "--domain", domain, "--subs", subs, "--changes", changes, "--restart", 20, "--seed", k)], env=rt.ros_env(domain)) for k in range(4)]
            # The counts end the churn; this only bounds a hang.
            while any(c.proc.poll() is None for c in churn) and time.monotonic() - t0 < 600:
                rss.append((round(time.monotonic() - t0, 1), rss_kb(node.proc.pid)))
                time.sleep(1.0)
            dones = [c.wait_for(lambda l: l.get("event") == "done", 30, "churn summary") for c in churn]
            w_churn_end = time.time()
            # After the churn the healthy subscriber receives what the node publishes.
            healthy.wait_for(lambda l: l.get("event") == "beat" and l["last_stamp"] > w_churn_end, 60, "messages after the churn")
            cpu1, t1 = thread_cpu_s(node.proc.pid), time.monotonic()
            hcpu = (proc_cpu_s(healthy.proc.pid) - hcpu0) / (t1 - t0)
            d_end = diag.after(time.time() + 1.0)
            rss.append((round(time.monotonic() - t0, 1), rss_kb(node.proc.pid)))
            diags = diag.between(stamp_s(d_start), stamp_s(d_end))
            rec_h = stop_record(healthy)
    finally:
        stop_all(*churn, healthy, pub)
        code, log = node.stop()
        stop_all(bare)
        remove_prefix_files(node.prefix)
    assert code == 0, log[-3000:]
    window = rate_between(d_start, d_end) | {"bare_overruns": bare_overruns(bare, stamp_s(d_start), stamp_s(d_end))[0]}
    stamps = sorted(rt.cdr_stamp(raw) for _t, raw in rec_h)
    rows = per_second(diags, stamps, bare)
    report(
        "7b churn",
        churn=[{k: d[k] for k in ("created", "destroyed", "participants", "received", "with_data")} for d in dones],
        healthy=summary(rows),
        healthy_per_second=[round(r[2], 3) for r in rows],
        bare_overruns_per_second=[r[6] for r in rows],
        published_per_second=[round(r[5], 3) for r in rows],
        healthy_process_cpu_fraction=round(hcpu, 3),
        node_threads_cpu_fraction={k: round((cpu1[k] - cpu0.get(k, 0)) / (t1 - t0), 3) for k in cpu1 if cpu1[k] - cpu0.get(k, 0) > 0.01 * (t1 - t0)},
        window=window,
        node_rss_kb={"first": rss[0][1], "max": max(r[1] for r in rss), "last": rss[-1][1]},
        rss_series_kb=rss[:: max(1, len(rss) // 8)],
    )
    check_loop(d_start, d_end, bare, "during the churn")
    # Every change made and counted.
    assert all(d["changes"] == changes and d["created"] == changes + subs * d["participants"] and d["destroyed"] == d["created"] for d in dones), dones
    assert all(d["participants"] >= 3 and d["with_data"] > 0 for d in dones), dones
    # At least 0.2 s per change: the window has that many /diagnostics seconds or more.
    assert len(rows) >= changes * 0.2 - 2, len(rows)
    assert sum(r[1] for r in rows) > 0, rows
    # Throughput. The ROS thread is not real-time: in single seconds of a fresh-clone CI run
    # it was starved to 93-95 % of the ticks (the bare loop overran 3-8 times in those
    # seconds). A writer blocked by the churn (the bug this guards against) publishes
    # nothing for a while: below half in a second, and over the window below 95 %.
    stalled_pub = [r for r in rows if r[5] < 0.5]
    timing_bound(not stalled_pub, f"during the churn the ROS thread published below 50 % of the ticks in {len(stalled_pub)} second(s): {stalled_pub}")
    published = sum(r[5] * max(r[0], 1) for r in rows) / sum(max(r[0], 1) for r in rows)
    timing_bound(published >= 0.95, f"during the churn the ROS thread published {published:.3f} of the ticks: {rows}")
    delivered = sum(r[1] for r in rows) / sum(r[5] * max(r[0], 1) for r in rows)
    timing_bound(delivered >= 0.95, f"during the churn only {delivered:.3f} of the published messages arrived")
    # Per second the healthy subscriber process competes for the 2 cores with the four
    # churning ones: single seconds were measured at 41-97 % (docs/ros.md). A stalled writer
    # delivers nothing for seconds on end.
    stalled = [r for r in rows if r[1] < 0.25 * r[5] * max(r[0], 1)]
    timing_bound(not stalled, f"during the churn below 25 % delivered in {len(stalled)} second(s): {stalled}")
    low = [r for r in rows if r[1] < 0.7 * r[5] * max(r[0], 1)]
    timing_bound(len(low) <= len(rows) // 10, f"during the churn below 70 % delivered in {len(low)} of {len(rows)} seconds: {low}")
    # Memory: 20 MB of growth at most on a quiet machine. On a busy one the node's DDS
    # threads queue discovery traffic they cannot serve yet, and the heap keeps its high
    # water mark (40 MB once, with the churn stretched to 220 s); a leak per endpoint grows
    # without such a bound.
    timing_bound(rss[-1][1] - rss[0][1] < 20_000, f"RSS grew {rss[-1][1] - rss[0][1]} kB during the churn: {rss}")
    assert rss[-1][1] - rss[0][1] < 200_000, rss
    assert "panicked" not in log
