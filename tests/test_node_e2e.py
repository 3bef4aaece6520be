"""The product end to end, as a new user runs it: a Python iceoryx2 publisher (PyPI
iceoryx2, ctypes payload) -> `helicoid run` (the real binary) -> a Cyclone DDS
subscriber (PyPI cyclonedds, an independent DDS stack) decoding /foot_forces.

Each test isolates itself: its own iceoryx2 prefix, DDS domain and loopback-only
discovery; every process is stopped at the end."""

import json
import os
import sys
import time

import pytest

from helicoid_dds.subscribe_foot_forces import default_domain
from helicoid_testing import (  # noqa: F401 (built: autouse fixture)
    ANSWERED,
    FEET,
    LineProc,
    Node,
    built,
    dds_domain,
    hi,
    state,
    stop_all,
    subscriber,
    timing_bound,
    with_prefix,
)

WAITING = "node up, waiting for its first input (status no_input"


def test_python_publisher_node_cyclone_subscriber(tmp_path):
    domain = dds_domain()
    node = Node(tmp_path, "e2e", domain)
    sub = None
    pub = None
    try:
        sub = subscriber(domain, 20, 40)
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
    domain = dds_domain()
    node = Node(tmp_path, "diag", domain)
    try:
        sub = subscriber(domain, 1, 30, extra=("--type", "diagnostics", "--topic", "/diagnostics"))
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


def _wait_for_text(proc, text, timeout):
    deadline = time.monotonic() + timeout
    while text not in proc.text():
        if proc.proc.poll() is not None or time.monotonic() > deadline:
            pytest.fail(f"{proc.name}: no {text!r} within {timeout} s (exit {proc.proc.poll()}): {proc.text()[-1500:]}")
        time.sleep(0.05)


def _readme_subscriber(tmp_path, name, domain, *args):
    """`python -m helicoid_dds.subscribe_foot_forces ARGS` as README's "Try it" runs it: no
    --domain, the domain from ROS_DOMAIN_ID."""
    cmd = [sys.executable, "-m", "helicoid_dds.subscribe_foot_forces", *map(str, args)]
    return LineProc(tmp_path, name, cmd, env=dict(os.environ, ROS_DOMAIN_ID=str(domain)))


def test_first_run_subscriber_says_the_node_waits_then_prints_answers(tmp_path):
    """The subscriber started before any publisher, on the node's ROS_DOMAIN_ID: one line says
    the node is up and waiting for its first input, no zero-force no_input sample is printed,
    and once a publisher runs it prints --count answers and exits 0."""
    domain = dds_domain()
    node = Node(tmp_path, "first", domain)
    sub = pub = None
    try:
        sub = _readme_subscriber(tmp_path, "first_sub", domain, "--count", 5, "--timeout", 90)
        _wait_for_text(sub, WAITING, 60)
        time.sleep(0.5)  # more no_input samples arrive meanwhile (1 kHz): none may be printed
        assert sub.lines() == [], sub.text()[-1500:]
        assert sub.proc.poll() is None
        pub = hi.ContactStatePublisher(with_prefix(hi.ServiceConfig.contact_state(), node.prefix))
        seq = 0
        deadline = time.monotonic() + 60
        while sub.proc.poll() is None and time.monotonic() < deadline:
            seq += 1
            pub.publish(state(seq))
            time.sleep(0.002)
        assert sub.stop() == 0, sub.text()[-2000:]
        text = sub.text()
        msgs = sub.lines()
        assert len(msgs) == 5, text[-2000:]
        assert all(m["status_name"] in ANSWERED for m in msgs), [m["status_name"] for m in msgs]
        assert sum(c["force"]["z"] for c in msgs[-1]["contacts"]) == pytest.approx(196.2, abs=1e-3)
        assert text.count(WAITING) == 1, text
        assert f"listening to /foot_forces on DDS domain {domain} (loopback only)" in text
    finally:
        stop_all(sub)
        if pub:
            pub.close()
        code, err = node.stop()
    assert code == 0, err[-3000:]


def test_first_run_subscriber_without_input_all_and_timeout(tmp_path):
    """No publisher at all: with --all the no_input samples (zero forces) are printed and
    counted; without it the subscriber times out with exit 1 and says that the node answered
    no_input only. A subscriber on another domain (231, which no test uses; --domain over
    ROS_DOMAIN_ID) says that nothing arrived."""
    domain = dds_domain()
    node = Node(tmp_path, "noinput", domain)
    procs = []
    try:
        everything = _readme_subscriber(tmp_path, "all", domain, "--all", "--count", 3, "--timeout", 60)
        quiet = _readme_subscriber(tmp_path, "quiet", domain, "--count", 1, "--timeout", 20)
        elsewhere = _readme_subscriber(tmp_path, "elsewhere", 0, "--domain", 231, "--count", 1, "--timeout", 3)
        procs = [everything, quiet, elsewhere]
        for p in procs:
            p.proc.wait(timeout=90)
        msgs = everything.lines()
        assert everything.proc.returncode == 0, everything.text()[-2000:]
        assert len(msgs) == 3 and all(m["status_name"] == "no_input" for m in msgs), everything.text()[-2000:]
        assert all(c["force"] == {"x": 0.0, "y": 0.0, "z": 0.0} for m in msgs for c in m["contacts"])
        assert WAITING not in everything.text()
        assert quiet.proc.returncode == 1, quiet.text()[-2000:]
        assert quiet.lines() == [] and WAITING in quiet.text(), quiet.text()[-2000:]
        assert "0 of 1 samples within 20.0 s; the node answered" in quiet.text()
        assert "no_input only" in quiet.text()
        assert elsewhere.proc.returncode == 1, elsewhere.text()[-2000:]
        assert "nothing arrived on /foot_forces on DDS domain 231" in elsewhere.text()
    finally:
        stop_all(*procs)
        code, err = node.stop()
    assert code == 0, err[-3000:]


def test_subscriber_domain_follows_ros_domain_id():
    assert default_domain({}) == 0
    assert default_domain({"ROS_DOMAIN_ID": ""}) == 0
    assert default_domain({"ROS_DOMAIN_ID": " 42 "}) == 42
    with pytest.raises(ValueError):
        default_domain({"ROS_DOMAIN_ID": "forty-two"})


def test_a_cyclone_peer_joining_the_running_node_reports_no_malformed_packet(tmp_path):
    """The README's Try it: a Cyclone DDS subscriber started beside the running node prints no
    "malformed packet received from vendor 1.18" (RustDDS's pre-emptive ACKNACKs to it have a
    valid base: third_party/rustdds/PATCHES.md, change 7)."""
    domain = dds_domain()
    node = Node(tmp_path, "malformed", domain)
    try:
        node.wait_ros_started()
        time.sleep(0.5)
        sub = subscriber(domain, 20, 30, extra=("--all",))  # no publisher: the node's no_input answers
        out, err = sub.communicate(timeout=60)
        assert sub.returncode == 0, err[-2000:]
        assert len([l for l in out.splitlines() if l.startswith("{")]) == 20
        assert "malformed packet" not in err, err[-3000:]
    finally:
        code, log = node.stop()
    assert code == 0, log[-3000:]


def test_python_signal_wakes_the_node_and_its_answer_wakes_python(tmp_path):
    """iceoryx2 signals across languages: the Python publisher's signal wakes the node
    (control.trigger input, its loop at only 5 Hz otherwise), and the node's signal on
    helicoid/foot_forces wakes the Python subscriber, which does nothing but
    wait_for_signal: every answer within a few ms of its input, not on the 200 ms grid."""
    import statistics

    node = Node(tmp_path, "signal", dds_domain(), extra={"control.trigger": "input", "control.rate_hz": 5})
    sub = pub = None
    try:
        sub = hi.ForceSetpointsSubscriber(with_prefix(hi.ServiceConfig.foot_forces(), node.prefix))
        pub = hi.ContactStatePublisher(with_prefix(hi.ServiceConfig.contact_state(), node.prefix))

        def answer(seq, timeout):
            deadline = time.monotonic() + timeout
            while True:
                a = sub.latest()
                if a is not None and a.input_sequence >= seq:
                    return a
                left = deadline - time.monotonic()
                if left <= 0 or node.proc.poll() is not None:
                    return None
                sub.wait_for_signal(left)

        seq, a = 0, None
        deadline = time.monotonic() + 30
        while a is None and time.monotonic() < deadline:  # the node starting up
            seq += 1
            pub.publish(state(seq))
            a = answer(seq, 0.5)
        assert a is not None, node.log_text()[-2000:]
        lags = []
        t0 = time.monotonic()
        for _ in range(40):
            seq += 1
            t = time.monotonic()
            pub.publish(state(seq))
            a = answer(seq, 5.0)
            assert a is not None, f"no answer to {seq}: {node.log_text()[-2000:]}"
            lags.append(time.monotonic() - t)
            assert a.input_sequence == seq and a.status_name in ANSWERED, (a.input_sequence, a.status_name)
            time.sleep(0.003)
        # On the 5 Hz grid the median would be ~100 ms (a figure).
        timing_bound(statistics.median(lags) < 0.02, f"answer lags {sorted(lags)}")
        elapsed = time.monotonic() - t0
    finally:
        for port in (pub, sub):
            if port is not None:
                port.close()
        code, log = node.stop()
    assert code == 0, log[-2000:]
    # The events: each of the 40 samples had its own answer, and the node counts the ticks its
    # input woke (not its 5 Hz deadlines): at least one per sample.
    woken = node.summary()["input_ticks"]
    assert woken >= 40, f"{woken} ticks woken by input for 40 answered samples ({elapsed:.2f} s)"
