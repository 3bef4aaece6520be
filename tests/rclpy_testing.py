"""rclpy peers for the cross-process tests of the node against real ROS 2 Jazzy
(tests/test_ros_rclpy.py): rclpy on Fast DDS from the project venv (python/helicoid_ros).

Imported by the tests (the pytest process runs the venv's python, so rclpy is importable):
`Peer`, an rclpy node of its own context on a given domain, spun by a background thread;
`peer_cmd`, this file run as a script in a helper mode; `localhost_discovery`, an autouse
fixture keeping discovery on the host; `read_record`, a `record` helper's
messages; `SpdpListener`, the SPDP announcements participants send to a same-host
unicast discovery port; `rosidl_hash`, the REP-2011 hash rosidl generated for a type.

Run as a script with the venv's python and `helicoid_ros.env()` (one JSON object per stdout
line, flushed; times are CLOCK_MONOTONIC seconds, comparable between processes):

    python tests/rclpy_testing.py record --domain D --qos default|sensor|deep --out PATH
            [--seconds 600] [--decode]
        one subscription on /foot_forces, rclpy's `create_subscription(FootForces,
        '/foot_forces', cb, QOS)` with QOS 10 (default: reliable, volatile, keep last 10),
        `qos_profile_sensor_data` (best effort, keep last 5) or reliable keep last 1000
        (deep: a slow Python never loses a sample to its own history). With --decode the
        callback gets FootForces messages (as a stock subscriber does) and they are
        serialised back with rclpy.serialization for the record; without it the
        subscription is raw (serialised CDR, no decoding at 1 kHz) and the record holds
        the bytes as received. {"event": "ready"} once subscribed, {"event": "beat", "t",
        "n": messages so far, "last_stamp": header stamp of the newest (wall s)} once a
        second, and on SIGTERM/SIGINT or the end the record is written to PATH (see
        `read_record`) and {"event": "done", "n": ...} printed.
    python tests/rclpy_testing.py churn --domain D [--subs 5] [--changes 100] [--seed 0]
            [--restart 20] [--seconds 600]
        `subs` default-QoS subscriptions on /foot_forces that come and go: every 0.2 s (or
        later, on a busy machine) one is destroyed and a new one created, `--changes` times
        in all; after every `--restart` changes (+-25 %) the whole context (the DDS
        participant) is shut down and a new one created. The counts, not the clock, end it
        (`--seconds` only bounds a hang). Messages are taken at a bounded rate (they cost
        CPU the healthy subscriber needs), so most subscriptions also fall behind, as a slow
        consumer does. {"event": "beat", "t", "created", "destroyed", "participants",
        "received", "with_data": subscriptions that received at least one message} once a
        second, "done" at the end.
    python tests/rclpy_testing.py flood --domain D --node /helicoid [--count 5000]
            [--rate 1000] [--final MU] [--client-depth N] [--seconds 600]
        `count` set_parameters requests through one AsyncParameterClient, at most `rate`
        per second and at most MAX_IN_FLIGHT unanswered at once (fewer than the client's
        reply history, so that a client the machine deschedules never overwrites a reply
        it has not taken), a mix of valid and invalid sets of legs.defaults.mu (see
        FLOOD_MIX); then every answer is awaited (`--seconds` only bounds a hang), then
        (--final) one valid set to MU. "ready" once the services answered a first
        request, "done" with {"sent", "answered", "ok", "refused", "wrong_outcome",
        "unanswered", "unanswered_valid", "answer_ms", "reasons": {reason: n}, "seconds",
        "rate_hz", "last_valid"}. --client-depth: the history depth of the client's
        endpoints (default rclpy's 10).
    python tests/rclpy_testing.py watch --domain D [--seconds 20]
        {"event": "graph", "t", "nodes": ["/ns/name", ...]} twice a second.
"""

import argparse
import itertools
import os
import socket
import struct
import sys
import threading
import time
from pathlib import Path

import pytest

import helicoid_ros

# ----------------------------------------------------------------------------------------------
# Helpers for the tests
# ----------------------------------------------------------------------------------------------


@pytest.fixture(scope="module", autouse=True)
def localhost_discovery():
    """ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST for this process's rclpy (read at each
    rclpy.init) and the nodes it starts (Node copies os.environ, and sets
    ROS_LOCALHOST_ONLY=1). Import it into a test module to apply it there."""
    mp = pytest.MonkeyPatch()
    mp.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    mp.delenv("ROS_LOCALHOST_ONLY", raising=False)
    helicoid_ros.check()
    yield
    mp.undo()


def ros_env(domain, localhost=True, extra=None):
    """The environment of an rclpy subprocess on `domain` (ROS_AUTOMATIC_DISCOVERY_RANGE=
    LOCALHOST unless localhost is False), plus `extra` (None values remove a variable)."""
    e = helicoid_ros.env(domain_id=domain, localhost=localhost)
    e.pop("ROS_LOCALHOST_ONLY", None)
    return helicoid_ros.overlay(e, extra)


def peer_cmd(mode, *args):
    return [str(helicoid_ros.python()), str(Path(__file__).resolve()), mode, *map(str, args)]


class Peer:
    """An rclpy node `name` in a context of its own on `domain`, spun by a daemon thread
    (callbacks run there; the GIL makes list appends safe). Use as a context manager.
    `wait(future, timeout)` waits for a future the executor completes."""

    def __init__(self, domain, name="helicoid_test_peer"):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node

        self.rclpy = rclpy
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = Node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._stop = False
        self._thread = threading.Thread(target=self._spin, name=f"spin-{name}", daemon=True)
        self._thread.start()

    def _spin(self):
        while not self._stop and self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:  # noqa: BLE001 - shutting down
                if self._stop:
                    return
                raise

    def wait(self, future, timeout=10.0, what="a response"):
        deadline = time.monotonic() + timeout
        while not future.done():
            if time.monotonic() > deadline:
                raise TimeoutError(f"no {what} within {timeout} s")
            time.sleep(0.001)
        return future.result()

    def wait_until(self, cond, timeout, what):
        deadline = time.monotonic() + timeout
        while True:
            v = cond()
            if v:
                return v
            if time.monotonic() > deadline:
                raise TimeoutError(f"not within {timeout} s: {what}")
            time.sleep(0.02)

    def node_names(self):
        return sorted(f"{ns.rstrip('/')}/{n}" for n, ns in self.node.get_node_names_and_namespaces())

    def close(self):
        self._stop = True
        self._thread.join(timeout=5)
        self.executor.shutdown(timeout_sec=1)
        self.node.destroy_node()
        self.rclpy.shutdown(context=self.context)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def read_record(path):
    """[(receive time (monotonic s), CDR bytes)] of a `record` helper's file."""
    out = []
    with open(path, "rb") as f:
        data = f.read()
    i = 0
    while i < len(data):
        t, n = struct.unpack_from("<dI", data, i)
        i += 12
        out.append((t, data[i : i + n]))
        i += n
    return out


def cdr_stamp(raw):
    """header.stamp (wall s) of a serialised FootForces (CDR: 4-byte encapsulation, then
    the header's sec int32 and nanosec uint32, little endian)."""
    sec, nsec = struct.unpack_from("<iI", raw, 4)
    return sec + nsec * 1e-9


def rosidl_hash(type_name):
    """The RIHS01 hash rosidl generated for "pkg/msg/Type", "pkg/srv/Type" or a service's
    "pkg/srv/Type_Request" / "_Response" / "_Event" (found in the service's JSON)."""
    pkg, kind, name = type_name.split("/")
    base = name
    for suffix in ("_Request", "_Response", "_Event"):
        if kind == "srv" and name.endswith(suffix):
            base = name[: -len(suffix)]
    return helicoid_ros.type_hashes(f"{pkg}/{kind}/{base}")[type_name]


def ros_type_name(dds_or_ros_type):
    """"pkg/msg/Type" for a ROS type name or a DDS one ("pkg::msg::dds_::Type_")."""
    if "::" not in dds_or_ros_type:
        return dds_or_ros_type
    pkg, kind, _dds, name = dds_or_ros_type.split("::")
    return f"{pkg}/{kind}/{name.rstrip('_')}"


# SPDP (RTPS 2.x, 9.6.1): ports and the parameters of a participant announcement.
PID_SENTINEL = 0x0001
PID_PARTICIPANT_GUID = 0x0050
LOCATOR_PIDS = {0x0031: "default_unicast", 0x0032: "metatraffic_unicast", 0x0033: "metatraffic_multicast", 0x0048: "default_multicast"}
ENTITYID_SPDP_WRITER = bytes([0, 1, 0, 0xC2])


def spdp_unicast_port(domain, participant_id):
    return 7400 + 250 * domain + 10 + 2 * participant_id


def parse_spdp(datagram):
    """(guid prefix hex, {locator kind: sorted [(address, port)]}) of an RTPS datagram that
    carries an SPDP participant DATA, else None."""
    if datagram[:4] != b"RTPS" or len(datagram) < 20:
        return None
    prefix = datagram[8:20].hex()
    i = 20
    while i + 4 <= len(datagram):
        sid, flags = datagram[i], datagram[i + 1]
        e = "<" if flags & 1 else ">"
        (length,) = struct.unpack_from(e + "H", datagram, i + 2)
        body = datagram[i + 4 : i + 4 + length] if length else datagram[i + 4 :]
        if sid == 0x15 and body[8:12] == ENTITYID_SPDP_WRITER:  # DATA from the SPDP writer
            (to_inline_qos,) = struct.unpack_from(e + "H", body, 2)
            p = 4 + to_inline_qos
            if flags & 2:  # inline QoS present: skip it
                while True:
                    pid, plen = struct.unpack_from(e + "HH", body, p)
                    p += 4 + plen
                    if pid == PID_SENTINEL:
                        break
            encapsulation = body[p : p + 2]
            p += 4
            pe = "<" if encapsulation in (b"\x00\x03", b"\x00\x01") else ">"
            locators = {}
            while p + 4 <= len(body):
                pid, plen = struct.unpack_from(pe + "HH", body, p)
                value = body[p + 4 : p + 4 + plen]
                p += 4 + plen
                if pid == PID_SENTINEL:
                    break
                if pid in LOCATOR_PIDS:
                    _kind, port = struct.unpack_from(pe + "iI", value, 0)
                    locators.setdefault(LOCATOR_PIDS[pid], set()).add((socket.inet_ntoa(value[20:24]), port))
            return prefix, {k: sorted(v) for k, v in locators.items()}
        if length == 0:
            break
        i += 4 + length
    return None


class SpdpListener:
    """A UDP socket on 127.0.0.1 at the SPDP unicast port of participant index
    `participant_id` of `domain` (an index no participant of the test takes): same-host
    participants that announce themselves to the unicast discovery ports (RustDDS sends
    SPDP to 127.0.0.1 for the first 12 indices) are heard here. `collect(seconds)` returns
    {guid prefix: locators}; `for_prefix` the announcement of one participant."""

    def __init__(self, domain, participant_id=11):
        self.port = spdp_unicast_port(domain, participant_id)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", self.port))
        self.sock.settimeout(0.1)
        self.seen = {}

    def collect(self, seconds, until=None):
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            try:
                data, _ = self.sock.recvfrom(65536)
            except socket.timeout:
                continue
            r = parse_spdp(data)
            if r:
                self.seen[r[0]] = r[1]
                if until and until(self.seen):
                    break
        return self.seen

    def close(self):
        self.sock.close()


def gid_prefix(info):
    """The 12-byte GUID prefix (hex) of an endpoint's gid (rclpy TopicEndpointInfo)."""
    return bytes(info.endpoint_gid[:12]).hex()


# ----------------------------------------------------------------------------------------------
# Helper processes (this file run as a script)
# ----------------------------------------------------------------------------------------------
from helicoid_testing import _emit, _stop_flag  # noqa: E402 (one JSON-line and signal helper)


def _init(domain):
    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions

    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain, signal_handler_options=SignalHandlerOptions.NO)
    return rclpy, ctx


def _qos(kind):
    from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

    if kind == "default":
        return 10
    if kind == "sensor":
        return qos_profile_sensor_data
    if kind == "deep":
        return QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    raise ValueError(kind)


def _record(a):
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.serialization import serialize_message

    from helicoid_msgs.msg import FootForces

    flag = _stop_flag()
    rclpy, ctx = _init(a.domain)
    node = Node(f"record_{a.qos}_{os.getpid()}", context=ctx)
    got = []  # (monotonic s, message or bytes)
    last = [0.0]
    if a.decode:

        def cb(m):
            got.append((time.monotonic(), m))

    else:

        def cb(raw):
            got.append((time.monotonic(), raw))

    node.create_subscription(FootForces, "/foot_forces", cb, _qos(a.qos), raw=not a.decode)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    _emit(event="ready", t=time.monotonic(), pid=os.getpid())
    start = time.monotonic()
    next_beat = start + 1.0
    while not flag["stop"] and time.monotonic() - start < a.seconds:
        ex.spin_once(timeout_sec=0.05)
        now = time.monotonic()
        if now >= next_beat:
            if got:
                m = got[-1][1]
                last[0] = (m.header.stamp.sec + m.header.stamp.nanosec * 1e-9) if a.decode else cdr_stamp(m)
            _emit(event="beat", t=now, n=len(got), last_stamp=last[0])
            next_beat = now + 1.0
    tmp = a.out + ".tmp"
    with open(tmp, "wb") as f:
        for t, m in got:
            b = serialize_message(m) if a.decode else m
            f.write(struct.pack("<dI", t, len(b)))
            f.write(b)
    os.replace(tmp, a.out)
    _emit(event="done", t=time.monotonic(), n=len(got))
    ex.shutdown(timeout_sec=1)
    node.destroy_node()
    rclpy.shutdown(context=ctx)


def _churn(a):
    import random

    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    from helicoid_msgs.msg import FootForces

    flag = _stop_flag()
    rng = random.Random(a.seed)
    created = destroyed = participants = received = 0
    with_data = set()
    serial = [0]
    start = time.monotonic()
    next_beat = start + 1.0

    def beat(event="beat"):
        _emit(event=event, t=time.monotonic(), created=created, destroyed=destroyed, participants=participants, changes=changes, received=received, with_data=len(with_data))

    changes = 0
    hang_guard = start + a.seconds
    while not flag["stop"] and changes < a.changes and time.monotonic() < hang_guard:
        rclpy, ctx = _init(a.domain)
        participants += 1
        node = Node(f"churn{a.seed}_{participants}", context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        subs = {}

        def add():
            nonlocal created
            serial[0] += 1
            k = serial[0]

            def cb(_m, k=k):
                nonlocal received
                received += 1
                with_data.add(k)

            subs[k] = node.create_subscription(FootForces, "/foot_forces", cb, 10)
            created += 1

        for _ in range(a.subs):
            add()
        life = min(a.changes - changes, max(1, round(a.restart * rng.uniform(0.75, 1.25))))
        next_change = time.monotonic() + 0.2
        while not flag["stop"] and life > 0 and time.monotonic() < hang_guard:
            # At most ~10 messages per 50 ms: a slow consumer, and CPU left for the others.
            for _ in range(10):
                ex.spin_once(timeout_sec=0)
            time.sleep(0.05)
            now = time.monotonic()
            if now >= next_change:
                k = rng.choice(list(subs))
                node.destroy_subscription(subs.pop(k))
                destroyed += 1
                add()
                changes += 1
                life -= 1
                next_change = now + 0.2
            if now >= next_beat:
                beat()
                next_beat = now + 1.0
        destroyed += len(subs)
        ex.shutdown(timeout_sec=1)
        node.destroy_node()
        rclpy.shutdown(context=ctx)
    beat("done")


#: The flood's requests, in turn: (value or None for a non-double, valid?). Values of
#: legs.defaults.mu; the valid ones stay in [0.4, 0.6] (the lateral push stays inside the
#: cones), the invalid ones are each a row of the bad-input matrix.
FLOOD_MIX = [
    (0.45, True),
    (float("nan"), False),
    (0.5, True),
    (-1.0, False),
    (0.55, True),
    ("int", False),
    (0.4, True),
    (float("inf"), False),
    (0.58, True),
    (20.0, False),
]


#: Requests waiting for an answer at most: below the client's reply history depth
#: (--client-depth), so that replies a descheduled client has not taken yet are never
#: overwritten by newer ones.
MAX_IN_FLIGHT = 500


def _flood(a):
    from rcl_interfaces.msg import Parameter as ParameterMsg
    from rcl_interfaces.msg import ParameterType, ParameterValue
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter_client import AsyncParameterClient

    flag = _stop_flag()
    rclpy, ctx = _init(a.domain)
    node = Node(f"flood_{os.getpid()}", context=ctx)
    if a.client_depth:
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        client = AsyncParameterClient(node, a.node, qos_profile=QoSProfile(depth=a.client_depth, reliability=ReliabilityPolicy.RELIABLE))
    else:
        client = AsyncParameterClient(node, a.node)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    deadline = time.monotonic() + 30
    while not client.services_are_ready():
        ex.spin_once(timeout_sec=0.05)
        if time.monotonic() > deadline:
            _emit(event="error", error="parameter services not found within 30 s")
            return
    # One answered request first, and a moment for the server to match this client's reply
    # reader: the flood measures a running client (a new client's first burst is another
    # test, test_parameter_replies_to_a_new_clients_burst).
    warm = client.get_parameters(["legs.defaults.mu"])
    while not warm.done() and time.monotonic() < deadline:
        ex.spin_once(timeout_sec=0.01)
    t_warm = time.monotonic() + 0.5
    while time.monotonic() < t_warm:
        ex.spin_once(timeout_sec=0.01)
    _emit(event="ready", t=time.monotonic(), warm_answered=warm.done())

    def msg(v):
        if v == "int":
            value = ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=1)
        else:
            value = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=v)
        return ParameterMsg(name="legs.defaults.mu", value=value)

    stats = {"sent": 0, "answered": 0, "ok": 0, "refused": 0, "wrong_outcome": 0}
    reasons = {}
    pending = {}  # k -> (future, sent at, valid)
    latencies = []
    last_valid = None
    hang_guard = time.monotonic() + a.seconds

    def sweep(now, ahead=64):
        # Answers come in order: the oldest `ahead` requests are looked at (a scan of all of
        # them would slow this client down as much as the answers it waits for).
        for k in [k for k, (f, _t, _v) in itertools.islice(pending.items(), ahead) if f.done()]:
            f, t_sent, valid = pending.pop(k)
            stats["answered"] += 1
            latencies.append(now - t_sent)
            r = f.result().results[0]
            stats["ok" if r.successful else "refused"] += 1
            if r.successful != valid:
                stats["wrong_outcome"] += 1
            if not r.successful:
                reasons[r.reason] = reasons.get(r.reason, 0) + 1

    def send(v, valid):
        k = stats["sent"]
        f = client.set_parameters([msg(v)])
        pending[k] = (f, time.monotonic(), valid)
        stats["sent"] += 1
        return f

    period = 1.0 / a.rate
    start = time.monotonic()
    next_t = start
    j = 0
    while not flag["stop"] and stats["sent"] < a.count and time.monotonic() < hang_guard:
        now = time.monotonic()
        if now >= next_t and len(pending) < MAX_IN_FLIGHT:
            v, valid = FLOOD_MIX[j % len(FLOOD_MIX)]
            j += 1
            send(v, valid)
            if valid:
                last_valid = v
            next_t = max(next_t + period, now - 0.1)
        ex.spin_once(timeout_sec=0)
        sweep(now)
        if now < next_t and not pending:
            time.sleep(min(next_t - now, 0.0005))
    seconds = time.monotonic() - start
    sent_flood = stats["sent"]
    # Every answer awaited (the node answers each request; a lost reply is the failure).
    while pending and not flag["stop"] and time.monotonic() < hang_guard:
        ex.spin_once(timeout_sec=0.01)
        sweep(time.monotonic(), MAX_IN_FLIGHT)
    if a.final is not None:
        f = send(a.final, True)
        last_valid = a.final
        while not f.done() and time.monotonic() < hang_guard:
            ex.spin_once(timeout_sec=0.01)
        sweep(time.monotonic(), MAX_IN_FLIGHT)
    lost = sorted(pending)
    latencies.sort()
    pct = (lambda q: round(latencies[min(len(latencies) - 1, int(q * len(latencies)))] * 1e3, 2)) if latencies else (lambda q: None)
    _emit(
        event="done",
        t=time.monotonic(),
        seconds=round(seconds, 3),
        rate_hz=round(sent_flood / seconds, 1),
        last_valid=last_valid,
        unanswered=len(lost),
        unanswered_valid=sum(1 for k in lost if pending[k][2]),
        unanswered_first=lost[:20],
        answer_ms={"p50": pct(0.5), "p99": pct(0.99), "max": pct(1.0)},
        reasons=reasons,
        **stats,
    )
    ex.shutdown(timeout_sec=1)
    node.destroy_node()
    rclpy.shutdown(context=ctx)


def _watch(a):
    from rclpy.node import Node

    flag = _stop_flag()
    rclpy, ctx = _init(a.domain)
    node = Node(f"watch_{os.getpid()}", context=ctx)
    start = time.monotonic()
    while not flag["stop"] and time.monotonic() - start < a.seconds:
        names = sorted(f"{ns.rstrip('/')}/{n}" for n, ns in node.get_node_names_and_namespaces())
        _emit(event="graph", t=time.monotonic(), nodes=names)
        time.sleep(0.5)
    node.destroy_node()
    rclpy.shutdown(context=ctx)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mode", choices=("record", "churn", "flood", "watch"))
    ap.add_argument("--domain", type=int, required=True)
    ap.add_argument("--seconds", type=float, default=600.0)
    ap.add_argument("--qos", default="default", choices=("default", "sensor", "deep"))
    ap.add_argument("--out", default=None)
    ap.add_argument("--decode", action="store_true")
    ap.add_argument("--subs", type=int, default=5)
    ap.add_argument("--restart", type=int, default=20, help="churn: subscription changes per participant")
    ap.add_argument("--changes", type=int, default=100, help="churn: subscription changes in all")
    ap.add_argument("--count", type=int, default=5000, help="flood: requests in all")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--node", default="/helicoid")
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--final", type=float, default=None, help="flood: a last valid set after the others were answered")
    ap.add_argument("--client-depth", type=int, default=0, help="flood: history depth of the client's endpoints (0: rclpy's default, 10)")
    a = ap.parse_args(argv)
    {"record": _record, "churn": _churn, "flood": _flood, "watch": _watch}[a.mode](a)
    return 0


if __name__ == "__main__":
    sys.exit(main())
