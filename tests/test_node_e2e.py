"""The product end to end, as a new user runs it: a Python iceoryx2 publisher (PyPI
iceoryx2, ctypes payload) -> `helicoid run` (the real binary) -> a Cyclone DDS
subscriber (PyPI cyclonedds, an independent DDS stack) decoding /foot_forces.

Each test isolates itself: its own iceoryx2 prefix, DDS domain and loopback-only
discovery; every process is stopped at the end."""

import json
import time

import pytest

from helicoid_testing import FEET, Node, built, hi, state, subscriber, with_prefix  # noqa: F401 (built: autouse fixture)


def test_python_publisher_node_cyclone_subscriber(tmp_path):
    node = Node(tmp_path, "e2e", 141)
    sub = None
    pub = None
    try:
        sub = subscriber(141, 20, 40)
        pub = hi.ContactStatePublisher(with_prefix(hi.ServiceConfig.contact_state(), node.prefix))
        # Tripod stance, a lateral push and ice under leg 0: the node must read every
        # field the Python side wrote to give the answer checked below.
        seq = 0
        deadline = time.monotonic() + 40
        while sub.poll() is None and time.monotonic() < deadline:
            seq += 1
            pub.publish(state(seq, lateral=30.0, swing=(1, 3, 5), mu={0: 0.1}))
            time.sleep(0.002)
        out, err = sub.communicate(timeout=10)
        assert sub.returncode == 0, err[-2000:]
        msgs = [json.loads(l) for l in out.splitlines() if l.startswith("{")]
        answered = [m for m in msgs if m["status_name"] in ("solved", "degraded", "fast_path")]
        assert answered, [m["status_name"] for m in msgs]
        m = answered[-1]
        assert m["header"]["frame_id"] == "base_link"
        names = [c["name"] for c in m["contacts"]]
        assert names == ["lf", "lm", "lr", "rf", "rm", "rr"]
        for i, c in enumerate(m["contacts"]):
            assert c["in_contact"] == (i not in (1, 3, 5))
            assert c["position"]["x"] == pytest.approx(FEET[i][0])
            assert c["position"]["y"] == pytest.approx(FEET[i][1])
            if not c["in_contact"]:
                assert c["force"] == {"x": 0.0, "y": 0.0, "z": 0.0}
        total = [sum(c["force"][k] for c in m["contacts"]) for k in "xyz"]
        if m["status_name"] != "degraded":
            assert total[1] == pytest.approx(30.0, abs=1e-3)
            assert total[2] == pytest.approx(196.2, abs=1e-3)
        # The μ override on leg 0 (0.1, times the configured safety 0.9) is respected.
        c0 = m["contacts"][0]
        ft = (c0["force"]["x"] ** 2 + c0["force"]["y"] ** 2) ** 0.5
        assert ft <= 0.1 * 0.9 * c0["normal_force"] * (1 + 1e-5) + 1e-6
        assert m["input_sequence"] <= seq
    finally:
        if sub and sub.poll() is None:
            sub.kill()
        if pub:
            pub.close()
        code, err = node.stop()
    assert code == 0, err[-3000:]
    assert "panicked" not in err


def test_diagnostics_report_loop_statistics(tmp_path):
    node = Node(tmp_path, "diag", 142)
    try:
        sub = subscriber(142, 1, 30, extra=("--type", "diagnostics", "--topic", "/diagnostics"))
        out, err = sub.communicate(timeout=40)
        assert sub.returncode == 0, err[-2000:]
        msg = json.loads([l for l in out.splitlines() if l.startswith("{")][0])
        statuses = {s["name"]: s for s in msg["status"]}
        loop = [s for n, s in statuses.items() if "loop" in n]
        assert loop, list(statuses)
        keys = {kv["key"] for kv in loop[0]["values"]}
        assert any("ticks" in k for k in keys), keys
        assert any("wake" in k for k in keys), keys
    finally:
        code, err = node.stop()
    assert code == 0, err[-3000:]


def test_a_cyclone_peer_joining_the_running_node_reports_no_malformed_packet(tmp_path):
    """The README's Try it: a Cyclone DDS subscriber started beside the running node prints no
    "malformed packet received from vendor 1.18" (RustDDS's pre-emptive ACKNACKs to it have a
    valid base: third_party/rustdds/PATCHES.md, change 7)."""
    node = Node(tmp_path, "malformed", 149)
    try:
        deadline = time.monotonic() + 20
        while "ROS 2 output started" not in node.log_text() and time.monotonic() < deadline:
            time.sleep(0.05)
        assert "ROS 2 output started" in node.log_text(), node.log_text()[-2000:]
        time.sleep(0.5)
        sub = subscriber(149, 20, 30)
        out, err = sub.communicate(timeout=60)
        assert sub.returncode == 0, err[-2000:]
        assert len([l for l in out.splitlines() if l.startswith("{")]) == 20
        assert "malformed packet" not in err, err[-3000:]
    finally:
        code, log = node.stop()
    assert code == 0, log[-3000:]
