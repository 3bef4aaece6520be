"""Simulated time (issue 20, item 3): the real node with ``ros.use_sim_time`` (the ROS parameter
``use_sim_time``) beside a real rclpy peer that publishes ``/clock`` (``rosgraph_msgs/msg/Clock``,
best effort keep last 1: rclcpp's ``ClockQoS``) and feeds the node's iceoryx2 input, as a
simulator does.

* the node's stamps are the simulator's time: before the first ``/clock`` it uses no input
  (``no_input``, stamp 0, "waiting for /clock" on ``/diagnostics``); then every answer to a
  sample sent after a ``/clock`` T is stamped T exactly, and ``/diagnostics``, the markers
  and ``/rosout`` carry ROS time too;
* a 2 s pause of ``/clock`` and of the input causes no ``input_timeout`` (``/diagnostics``
  says "simulation paused", not a stall); advancing ``/clock`` alone then does time the
  input out, after ``control.input_timeout_ms`` of ROS time;
* a stopped simulator (a helper process publishing ``/clock`` and the input, SIGKILLed) does
  not make the node time out while ``/diagnostics`` reports the ``/clock`` older than 2 s;
* ``/clock`` jumping backwards (a reset) is logged and counted, and restarts the timeout.

Every wait is for an event (a message with a given stamp, status or text); no assertion is
on a wall-clock duration. A DDS domain of its own for each test (`dds_domain()`). Run as a script, this file
is the helper ``simulate``: ``python tests/test_sim_time.py simulate --domain D --prefix P``
publishes ``/clock`` (1 ms of simulated time a step) and a sample every step until killed.
"""

import argparse
import os
import signal
import subprocess
import sys
import time

import helicoid_ipc as hi

if __name__ != "__main__":
    import pytest

    import helicoid_ros
    import rclpy_testing as rt
    from helicoid_testing import Node, built, dds_domain, remove_prefix_files, state, with_prefix  # noqa: F401

    # rclpy's Node() imports lark 0.12, which imports the deprecated sre_parse / sre_constants.
    pytestmark = pytest.mark.filterwarnings("ignore:module 'sre_:DeprecationWarning")

FAST_PATH, INPUT_TIMEOUT, NO_INPUT = 0, 4, 5
SEC = 1_000_000_000
MS = 1_000_000
#: The node on simulated time; /diagnostics at 10 Hz and statistics every 10 ms, so that
#: the events below come soon.
SIM = {"ros.use_sim_time": "true", "ros.diagnostics_rate_hz": 10.0, "control.stats_period_ms": 10.0}
TIMEOUT_MS = 50  # control.input_timeout_ms of config/hexapod.yaml


if __name__ != "__main__":

    from rclpy_testing import localhost_discovery  # noqa: E402,F401 (autouse: LOCALHOST discovery for this module)


def ns_of(t):
    """A builtin_interfaces/Time as ns."""
    return int(t.sec) * SEC + int(t.nanosec)


class Sim:
    """The simulator's side in this process: /clock and the input, and what the node sends
    back (/foot_forces, /diagnostics of /helicoid, /rosout, the markers), collected by an rclpy
    peer on `domain`."""

    def __init__(self, peer, prefix):
        from diagnostic_msgs.msg import DiagnosticArray
        from helicoid_msgs.msg import FootForces
        from rcl_interfaces.msg import Log
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock
        from visualization_msgs.msg import MarkerArray

        self.peer = peer
        self.ff, self.diag, self.logs, self.markers = [], [], [], []
        n = peer.node
        self._clock = n.create_publisher(Clock, "/clock", QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
        self._msg = Clock()
        n.create_subscription(FootForces, "/foot_forces", self.ff.append, 1000)
        n.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, 100)
        n.create_subscription(MarkerArray, "/helicoid/markers", self.markers.append, 100)
        n.create_subscription(Log, "/rosout", self.logs.append, QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self.pub = hi.ContactStatePublisher(with_prefix(hi.ServiceConfig.contact_state(), prefix))
        self.seq = 0
        self.published = set()

    def _on_diag(self, m):
        if m.status and m.status[0].hardware_id == "/helicoid":
            self.diag.append(m)

    def clock(self, t_ns):
        self._msg.clock.sec, self._msg.clock.nanosec = divmod(int(t_ns), SEC)
        self._clock.publish(self._msg)
        self.published.add(int(t_ns))

    def sample(self):
        self.seq += 1
        self.pub.publish(state(self.seq))
        return self.seq

    def wait_ff(self, pred, what, timeout=20.0, start=0):
        return self.peer.wait_until(lambda: next((m for m in self.ff[start:] if pred(m)), None), timeout, what)

    def answer(self, t_ns, tries=100):
        """/clock t_ns, then a sample, until the answer to a sample is stamped t_ns (a best-effort
        /clock may be lost, or come after the sample): that answer."""
        m = None
        for _ in range(tries):
            self.clock(t_ns)
            seq = self.sample()
            try:
                # (the first ones may go out before this peer's subscription is matched)
                m = self.wait_ff(lambda m, s=seq: m.input_sequence == s, f"the answer to sample {seq}", timeout=1.0)
            except TimeoutError:
                continue
            if ns_of(m.header.stamp) == t_ns:
                return m
        raise AssertionError(f"no answer stamped {t_ns} ns in {tries} tries (last {m and ns_of(m.header.stamp)})")

    def tick_at(self, t_ns, what, tries=100):
        """/clock t_ns alone (no sample), until a FootForces stamped t_ns arrives: the node's tick
        without a sample once ROS time advanced."""
        start = len(self.ff)
        for _ in range(tries):
            self.clock(t_ns)
            try:
                return self.wait_ff(lambda m: ns_of(m.header.stamp) == t_ns, what, timeout=0.5, start=start)
            except TimeoutError:
                continue
        raise AssertionError(f"no tick at {t_ns} ns: {what}")

    def loop(self, pred, what, timeout=20.0):
        """The first /diagnostics whose loop status ({"level", "message", "values"}) satisfies pred."""

        def find():
            for m in list(self.diag):
                s = m.status[0]
                d = {"level": s.level[0] if isinstance(s.level, bytes) else int(s.level), "message": s.message, "values": {kv.key: kv.value for kv in s.values}, "stamp": ns_of(m.header.stamp), "alloc": {kv.key: kv.value for kv in m.status[1].values}}
                if pred(d):
                    return d
            return None

        return self.peer.wait_until(find, timeout, what)

    def close(self):
        self.pub.close()


def run_node(tmp_path, name, domain):
    return Node(tmp_path, name, domain, extra=SIM)


def finish(node):
    code, log = node.stop()
    remove_prefix_files(node.prefix)
    assert code == 0, log[-3000:]
    return log


def test_stamps_are_the_simulators_clock(tmp_path):
    domain = dds_domain()
    node = run_node(tmp_path, "simstamp", domain)
    try:
        with rt.Peer(domain) as peer:
            sim = Sim(peer, node.prefix)
            # No /clock yet: the node uses no input, and says why.
            waiting = sim.loop(lambda d: "waiting for /clock" in d["message"], "waiting for /clock on /diagnostics")
            first = peer.wait_until(lambda: (sim.sample(), sim.ff[0] if sim.ff else None)[1], 30, "an answer before the first /clock")
            # Each answer to a sample sent after /clock T is stamped T.
            times = [1000 * SEC + i * 250 * MS for i in range(6)]
            answers = [sim.answer(t) for t in times]
            last_diag = sim.loop(lambda d: d["stamp"] == times[-1], "/diagnostics stamped with the last /clock")
            rosout_first = peer.wait_until(lambda: next((l for l in list(sim.logs) if "first /clock received" in l.msg), None), 10, "the first-/clock line on /rosout")
            peer.wait_until(lambda: any(mk.header.stamp.sec >= 1000 for a in list(sim.markers) for mk in a.markers), 10, "markers stamped in ROS time")
            ffs, markers, diag, published = list(sim.ff), list(sim.markers), list(sim.diag), set(sim.published)
            sim.close()
    finally:
        log = finish(node)

    assert waiting["level"] == 1, waiting  # WARN, not a stall
    assert waiting["values"]["clock"].startswith("ROS time"), waiting
    assert waiting["values"]["ROS time (s)"] == "-" and waiting["values"]["/clock received"] == "0"
    assert (first.status, first.input_sequence, ns_of(first.header.stamp)) == (NO_INPUT, 0, 0), first
    for t, m in zip(times, answers):
        assert ns_of(m.header.stamp) == t and m.status == FAST_PATH, (t, m.status)
    # Every stamp the node sent is a /clock time (or 0, before the first).
    allowed = published | {0}
    assert {ns_of(m.header.stamp) for m in ffs} <= allowed
    assert {ns_of(mk.header.stamp) for a in markers for mk in a.markers} <= allowed
    assert {ns_of(d.header.stamp) for d in diag} <= allowed
    assert ns_of(rosout_first.stamp) == times[0], rosout_first
    v = last_diag["values"]
    assert v["ROS time (s)"] == f"{times[-1] / SEC:.6f}", v
    assert float(v["last /clock age (s)"]) >= 0.0 and int(v["/clock received"]) >= len(times), v
    assert "waiting for /clock" in log


def test_a_paused_clock_causes_no_input_timeout(tmp_path):
    domain = dds_domain()
    node = run_node(tmp_path, "simpause", domain)
    try:
        with rt.Peer(domain) as peer:
            sim = Sim(peer, node.prefix)
            t = 2000 * SEC
            sim.answer(t)
            # 100 lockstep steps of 1 ms: a sample after each /clock, its answer awaited.
            for _ in range(100):
                t += MS
                sim.clock(t)
                seq = sim.sample()
                sim.wait_ff(lambda m, s=seq: m.input_sequence == s, f"the answer to {seq}")
            last_sample_t = t
            before = len(sim.ff)
            # The pause: neither /clock nor input, for at least 2 s and until /diagnostics
            # calls it a pause.
            paused_from = time.monotonic()
            paused = sim.loop(lambda d: "simulation paused" in d["message"], "a paused simulation on /diagnostics")
            while time.monotonic() - paused_from < 2.0:
                time.sleep(0.05)
            during = list(sim.ff[before:])
            # It resumes: answered at once, no timeout.
            t += MS
            resumed = sim.answer(t)
            # Then /clock runs on without input: the timeout comes after 50 ms of ROS time.
            late = []
            for k in range(1, 21):
                late.append(sim.tick_at(t + 10 * k * MS, f"a tick {10 * k} ms after the last sample"))
                if late[-1].status == INPUT_TIMEOUT:
                    break
            ffs = list(sim.ff)
            sim.close()
    finally:
        finish(node)

    assert paused["level"] == 0, paused  # OK: a pause is not a fault
    assert all(m.status != INPUT_TIMEOUT for m in during), [m.status for m in during]
    assert resumed.status == FAST_PATH
    assert all(m.status != INPUT_TIMEOUT for m in ffs[: ffs.index(late[0])]), "a timeout before /clock ran on"
    timed_out = [m for m in late if m.status == INPUT_TIMEOUT]
    assert timed_out, [m.status for m in late]
    age = ns_of(timed_out[0].header.stamp) - t
    assert age > TIMEOUT_MS * MS, age
    assert all(m.status == FAST_PATH for m in late if ns_of(m.header.stamp) - t <= TIMEOUT_MS * MS)
    print(f"\n[paused] answers during the 2 s pause: {len(during)}; last sample at {last_sample_t / SEC:.3f} s; "
          f"input_timeout {age / MS:.0f} ms of ROS time after the resumed sample")


def _simulate(a):
    """The helper: a simulator in real time that publishes /clock (1 ms a step, from 3000 s) and
    a sample every step until killed."""
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    rclpy.init(args=[], domain_id=a.domain)
    n = rclpy.create_node("helicoid_test_simulator")
    clock = n.create_publisher(Clock, "/clock", QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from helicoid_testing import state as make_state, with_prefix as prefixed

    pub = hi.ContactStatePublisher(prefixed(hi.ServiceConfig.contact_state(), a.prefix))

    msg, seq, t = Clock(), 0, 3000 * SEC
    while True:
        t += MS
        msg.clock.sec, msg.clock.nanosec = divmod(t, SEC)
        clock.publish(msg)
        seq += 1
        pub.publish(make_state(seq))
        if seq == 1:
            print("ready", flush=True)
        time.sleep(0.001)


def test_a_stopped_simulator_does_not_time_the_node_out(tmp_path):
    domain = dds_domain()
    node = run_node(tmp_path, "simstop", domain)
    helper = None
    try:
        with rt.Peer(domain) as peer:
            sim = Sim(peer, node.prefix)
            helper = subprocess.Popen([str(helicoid_ros.python()), __file__, "simulate", "--domain", str(domain), "--prefix", node.prefix],
                                      env=rt.ros_env(domain), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            running = sim.wait_ff(lambda m: m.status == FAST_PATH and ns_of(m.header.stamp) > 3000 * SEC, "an answer in the simulator's time", timeout=60)
            sim.loop(lambda d: d["stamp"] > 3000 * SEC and int(d["values"]["ticks"]) > 0, "/diagnostics in the simulator's time")
            helper.kill()  # SIGKILL: no goodbye, /clock and the input just stop
            helper.wait(10)
            killed_at = len(sim.ff)
            # The node's own report: no /clock for 2 s, a pause, not a fault.
            stale = sim.loop(lambda d: d["values"]["last /clock age (s)"] not in ("-",) and float(d["values"]["last /clock age (s)"]) >= 2.0, "/clock older than 2 s on /diagnostics", timeout=60)
            after = list(sim.ff[killed_at:])
            ffs = list(sim.ff)
            sim.close()
    finally:
        if helper is not None and helper.poll() is None:
            helper.kill()
            helper.wait(10)
        finish(node)

    assert running.status == FAST_PATH
    assert all(m.status != INPUT_TIMEOUT for m in ffs), sorted({m.status for m in ffs})
    assert all(m.status != INPUT_TIMEOUT for m in after)
    assert stale["level"] == 0 and "simulation paused" in stale["message"], stale
    assert stale["alloc"]["input_timeout"] == "0", stale["alloc"]
    print(f"\n[stopped] answers after the kill: {len(after)}; /clock age reported {stale['values']['last /clock age (s)']} s")


def test_a_backwards_jump_is_counted_and_restarts_the_timeout(tmp_path):
    domain = dds_domain()
    node = run_node(tmp_path, "simjump", domain)
    try:
        with rt.Peer(domain) as peer:
            sim = Sim(peer, node.prefix)
            sim.answer(50 * SEC)
            # A reset: /clock back to 1 s. A tick at once; the timeout restarts there.
            at_jump = sim.tick_at(1 * SEC, "the tick at the jump")
            line = peer.wait_until(lambda: next((l for l in list(sim.logs) if "jumped back" in l.msg), None), 10, "the jump on /rosout")
            within = sim.tick_at(1 * SEC + 40 * MS, "40 ms after the jump")
            beyond = sim.tick_at(1 * SEC + 60 * MS, "60 ms after the jump")
            counted = sim.loop(lambda d: d["values"].get("/clock jumps back") == "1", "the jump counted on /diagnostics")
            # The reset simulator's input: answered again.
            again = sim.answer(1 * SEC + 61 * MS)
            sim.close()
    finally:
        log = finish(node)

    assert at_jump.status == FAST_PATH and within.status == FAST_PATH, (at_jump.status, within.status)
    assert beyond.status == INPUT_TIMEOUT, beyond.status
    assert "from 50.000000 s to 1.000000 s" in line.msg and line.level == 30, line.msg  # WARN
    assert ns_of(line.stamp) == 1 * SEC
    assert counted["values"]["/clock jumps back"] == "1"
    assert again.status == FAST_PATH
    assert "jumped back from 50.000000 s to 1.000000 s" in log


if __name__ == "__main__":
    p = argparse.ArgumentParser()
    sub = p.add_subparsers(dest="mode", required=True)
    s = sub.add_parser("simulate")
    s.add_argument("--domain", type=int, required=True)
    s.add_argument("--prefix", required=True)
    args = p.parse_args()
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    _simulate(args)
