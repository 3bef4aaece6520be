"""Cross-language tests of helicoid's iceoryx2 interface (crates/helicoid-ipc <-> python/helicoid_ipc).

Each test uses its own iceoryx2 global prefix and service names, so it sees no other iceoryx2
program on the machine. The Rust examples are built with cargo if missing or older than the
crate's sources. Every wait is bounded; spawned processes are stopped (SIGTERM, then SIGKILL).

Run: .venv/bin/python -m pytest -q tests/test_ipc_python.py
"""

from __future__ import annotations

import ctypes
import json
import math
import os
import queue
import random
import signal
import subprocess
import sys
import threading
import time
import uuid
from pathlib import Path

import pytest

import iceoryx2 as iox2

import helicoid_ipc as hi

REPO = Path(__file__).resolve().parents[1]

CRATE = REPO / "crates" / "helicoid-ipc"
EXAMPLES_DIR = Path(
    os.environ.get("HELICOID_IPC_EXAMPLES_DIR", REPO / "target" / "release" / "examples")
)
BUILD_TIMEOUT_S = 1800


def _newest_source_mtime() -> float:
    files = [CRATE / "Cargo.toml"]
    for sub in ("src", "examples"):
        # src/tests.rs only builds into the unit-test binary, not into the examples.
        files += [p for p in (CRATE / sub).rglob("*.rs") if p.name != "tests.rs"]
    return max(p.stat().st_mtime for p in files)


@pytest.fixture(scope="session")
def examples() -> dict:
    """Paths of the Rust example binaries, built (release) if missing or stale."""
    bins = {n: EXAMPLES_DIR / n for n in ("echo_contact_state", "publish_contact_state")}
    newest = _newest_source_mtime()
    if any(not b.exists() or b.stat().st_mtime < newest for b in bins.values()):
        subprocess.run(
            ["cargo", "build", "--release", "-p", "helicoid-ipc", "--examples"],
            cwd=REPO,
            check=True,
            timeout=BUILD_TIMEOUT_S,
        )
    for b in bins.values():
        assert b.exists(), f"{b} was not built"
    return {n: str(b) for n, b in bins.items()}


@pytest.fixture
def names():
    """A unique iceoryx2 prefix and service names for one test.

    Teardown (after every process of the test was stopped and its Python ports closed): the
    prefix's 16-byte persistent node counter `<prefix>…node.0_10_0.global_mgmt`, which iceoryx2
    creates per prefix and never removes, is deleted; anything else left over is a resource leak
    (a process that did not shut down cleanly) and fails the test.
    """
    import gc

    tag = uuid.uuid4().hex[:10]
    n = {
        "prefix": f"hxpy_{os.getpid()}_{tag}_",
        "state": f"helicoid/test/{tag}/contact_state",
        "forces": f"helicoid/test/{tag}/foot_forces",
    }
    yield n
    gc.collect()  # drop Python iceoryx2 nodes that are only referenced from cycles/tracebacks
    left = []
    for f in hi.prefix_files(n["prefix"]):
        if f.startswith("/dev/shm/") and f.endswith(".global_mgmt"):
            os.unlink(f)
        else:
            left.append(f)
    assert not left, f"iceoryx2 resources left behind: {left}"


class Proc:
    """A child process whose stdout JSON lines are read by a thread (so reads can time out)."""

    def __init__(self, args, env=None):
        self.args = args
        self.p = subprocess.Popen(
            args,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            bufsize=1,
            env=env,
            cwd=REPO,
        )
        self.lines: "queue.Queue[str | None]" = queue.Queue()
        self.stderr: list[str] = []
        threading.Thread(target=self._pump_out, daemon=True).start()
        threading.Thread(target=self._pump_err, daemon=True).start()

    def _pump_out(self):
        for line in self.p.stdout:
            self.lines.put(line)
        self.lines.put(None)

    def _pump_err(self):
        for line in self.p.stderr:
            self.stderr.append(line)

    def _context(self) -> str:
        return f"{self.args[0]} (rc={self.p.poll()}) stderr:\n{''.join(self.stderr)[-3000:]}"

    def event(self, timeout: float) -> dict:
        try:
            line = self.lines.get(timeout=timeout)
        except queue.Empty:
            raise AssertionError(f"no output within {timeout} s from {self._context()}") from None
        if line is None:
            raise AssertionError(f"output ended early: {self._context()}")
        return json.loads(line)

    def wait_event(self, pred, timeout: float) -> dict:
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise AssertionError(f"expected event not seen within {timeout} s: {self._context()}")
            ev = self.event(left)
            if pred(ev):
                return ev

    def wait_exit(self, timeout: float) -> int:
        try:
            return self.p.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            raise AssertionError(f"did not exit within {timeout} s: {self._context()}") from None

    def stop(self):
        if self.p.poll() is None:
            self.p.send_signal(signal.SIGTERM)  # the examples handle it and clean up
            try:
                self.p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.p.kill()
                self.p.wait(timeout=5)


@pytest.fixture
def procs():
    started: list[Proc] = []

    def start(args, env=None) -> Proc:
        pr = Proc(args, env)
        started.append(pr)
        return pr

    yield start
    for pr in started:
        pr.stop()


def poll(fn, timeout: float, interval: float = 0.001):
    """Calls fn() until it returns something other than None."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        v = fn()
        if v is not None:
            return v
        time.sleep(interval)
    raise AssertionError(f"nothing received within {timeout} s")


def jnum(x: float):
    """How the Rust echo prints a float (non-finite -> null)."""
    return x if math.isfinite(x) else None


# ----------------------------------------------------------------------------------------------
# Samples and the echo fixture's reply rule (mirror of reply_for() in echo_contact_state.rs).
# ----------------------------------------------------------------------------------------------
def make_samples() -> list:
    rng = random.Random(20240611)
    samples = []
    counts = [6, 4, 8, 3, 1, 0, 6, 5]
    for k, n in enumerate(counts):
        s = hi.ContactState.new()
        s.contact_count = n
        s.sequence = 1000 + 7 * k
        s.wrench_force[:] = [rng.uniform(-20, 20), rng.uniform(-20, 20), rng.uniform(20, 80)]
        s.wrench_torque[:] = [rng.uniform(-5, 5) for _ in range(3)]
        for i in range(n):
            s.set_contact(
                i,
                position=[rng.uniform(-0.4, 0.4), rng.uniform(-0.3, 0.3), rng.uniform(-0.2, -0.05)],
                normal=[rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), rng.uniform(0.8, 1.5)],
                in_contact=(i == 0) or rng.random() < 0.7,
                mu=rng.uniform(0.2, 1.0) if rng.random() < 0.5 else None,
            )
        # Garbage past contact_count must be ignored by the reader.
        for i in range(n, hi.MAX_CONTACTS):
            c = s.contacts[i]
            c.position[:] = [float("nan")] * 3
            c.in_contact = 7
        samples.append(s)
    # A u64 sequence above 2**63.
    big = hi.ContactState.standing_hexapod(3.3)
    big.sequence = 2**63 + 5
    big.contacts[4].has_mu = 1
    big.contacts[4].mu = 0.125
    samples.append(big)

    # Invalid inputs: the reader must decode them and report the same error as Python's check.
    def bad(mutate):
        s = hi.ContactState.standing_hexapod(4.4)
        s.sequence = 5000 + len(samples)
        mutate(s)
        samples.append(s)

    bad(lambda s: s.wrench_torque.__setitem__(1, float("nan")))
    bad(lambda s: (setattr(s.contacts[2], "has_mu", 1), setattr(s.contacts[2], "mu", -0.1)))
    bad(lambda s: setattr(s.contacts[0], "in_contact", 2))
    bad(lambda s: setattr(s.contacts[5], "normal", (ctypes.c_double * 3)(0.0, 0.0, 0.0)))
    bad(lambda s: s.contacts[3].position.__setitem__(0, float("inf")))
    bad(lambda s: setattr(s, "version", 2))
    bad(lambda s: setattr(s, "contact_count", 9))
    return samples


def expected_reply(s) -> dict:
    n = min(s.contact_count, hi.MAX_CONTACTS)
    out = {
        "contact_count": n,
        "input_sequence": s.sequence,
        "input_stamp_ns": s.stamp_ns,
        "iterations": s.sequence % 65536,
        "solve_time_us": s.sequence / 4.0,
        "forces": [[0.0] * 3 for _ in range(8)],
        "normal_force": [0.0] * 8,
        "utilization": [0.0] * 8,
        "in_contact": [0] * 8,
        "residual_force": [0.0] * 3,
        "residual_torque": [0.0] * 3,
    }
    if s.validate() is not None:
        out["status"] = hi.STATUS_REJECTED_INPUT
        return out
    out["status"] = hi.STATUS_FAST_PATH
    active = [s.contacts[i] for i in range(n)]
    n_in = sum(1 for c in active if c.in_contact)
    q = list(s.wrench_force)
    tf, tt = [0.0] * 3, [0.0] * 3
    for i, c in enumerate(active):
        out["in_contact"][i] = c.in_contact
        if not c.in_contact or n_in == 0:
            continue
        f = [x / n_in for x in q]
        nv = list(c.normal)
        norm = math.sqrt(nv[0] * nv[0] + nv[1] * nv[1] + nv[2] * nv[2])
        nh = [x / norm for x in nv]
        fn = f[0] * nh[0] + f[1] * nh[1] + f[2] * nh[2]
        ft = [f[k] - fn * nh[k] for k in range(3)]
        mu = c.mu if c.has_mu else 1.0
        out["forces"][i] = f
        out["normal_force"][i] = fn
        out["utilization"][i] = math.sqrt(ft[0] * ft[0] + ft[1] * ft[1] + ft[2] * ft[2]) / (mu * fn)
        r = list(c.position)
        t = [r[1] * f[2] - r[2] * f[1], r[2] * f[0] - r[0] * f[2], r[0] * f[1] - r[1] * f[0]]
        for k in range(3):
            tf[k] += f[k]
            tt[k] += t[k]
    out["residual_force"] = [tf[k] - q[k] for k in range(3)]
    out["residual_torque"] = [tt[k] - s.wrench_torque[k] for k in range(3)]
    return out


def assert_echo_matches(ev: dict, s) -> None:
    assert ev["event"] == "sample"
    assert ev["version"] == s.version
    assert ev["contact_count"] == s.contact_count
    assert ev["sequence"] == s.sequence
    assert ev["stamp_ns"] == s.stamp_ns
    assert ev["wrench_force"] == [jnum(x) for x in s.wrench_force]
    assert ev["wrench_torque"] == [jnum(x) for x in s.wrench_torque]
    n = min(s.contact_count, hi.MAX_CONTACTS)
    assert len(ev["contacts"]) == n
    for i, got in enumerate(ev["contacts"]):
        c = s.contacts[i]
        assert got["position"] == [jnum(x) for x in c.position], i
        assert got["normal"] == [jnum(x) for x in c.normal], i
        assert got["in_contact"] == c.in_contact, i
        assert got["has_mu"] == c.has_mu, i
        assert got["mu"] == jnum(c.mu), i
    err = s.validate()
    assert ev["valid"] == (err is None)
    assert ev["error"] == err


def assert_reply_matches(r, s, exp: dict, sent_after_ns: int) -> None:
    assert r.version == hi.FORCE_SETPOINTS_VERSION
    assert r.status == exp["status"], r.status_name
    assert r._pad0 == 0 and r._pad1 == 0
    for key in ("contact_count", "input_sequence", "input_stamp_ns", "iterations"):
        assert getattr(r, key) == exp[key], key
    assert r.solve_time_us == exp["solve_time_us"]
    # Same CLOCK_MONOTONIC in both processes.
    assert s.stamp_ns <= r.stamp_ns <= time.monotonic_ns()
    assert r.stamp_ns >= sent_after_ns
    assert list(r.in_contact) == exp["in_contact"]
    for i in range(hi.MAX_CONTACTS):
        assert list(r.forces[i]) == pytest.approx(exp["forces"][i], rel=1e-12, abs=1e-12), i
    assert list(r.normal_force) == pytest.approx(exp["normal_force"], rel=1e-12, abs=1e-12)
    assert list(r.utilization) == pytest.approx(exp["utilization"], rel=1e-12, abs=1e-12)
    assert list(r.residual_force) == pytest.approx(exp["residual_force"], abs=1e-9)
    assert list(r.residual_torque) == pytest.approx(exp["residual_torque"], abs=1e-9)


# ----------------------------------------------------------------------------------------------
# Tests
# ----------------------------------------------------------------------------------------------
def test_layout_and_type_names():
    assert ctypes.sizeof(hi.ContactSample) == 64
    assert ctypes.sizeof(hi.ContactState) == 584
    assert ctypes.sizeof(hi.ForceSetpoints) == 432
    assert hi.ContactState.contacts.offset == 72
    assert hi.ContactSample.mu.offset == 56
    assert hi.ForceSetpoints.in_contact.offset == 360
    assert hi.ForceSetpoints.solve_time_us.offset == 424
    assert iox2.get_type_name(hi.ContactState) == "helicoid::ContactState"
    assert iox2.get_type_name(hi.ForceSetpoints) == "helicoid::ForceSetpoints"
    cfg = hi.ServiceConfig()
    assert (cfg.service_name, cfg.prefix, cfg.history_size, cfg.subscriber_max_buffer_size,
            cfg.max_publishers, cfg.max_subscribers) == ("helicoid/contact_state", None, 1, 4, 2, 8)
    assert hi.ServiceConfig.foot_forces().service_name == "helicoid/foot_forces"


def test_python_mirrors_rust_constants_and_layout_tables():
    """Reads the Rust sources so that a change on one side only is caught without running Rust."""
    import re

    config_rs = (CRATE / "src" / "config.rs").read_text()
    rust_consts = dict(re.findall(r"pub const (\w+): (?:usize|bool|&str) = ([^;]+);", config_rs))
    assert len(rust_consts) >= 9, rust_consts
    for name, value in rust_consts.items():
        py = getattr(hi, name)
        assert json.loads(value) == py, (name, value, py)

    payload_rs = (CRATE / "src" / "payload.rs").read_text()
    for m in ("CONTACT_STATE_VERSION", "CONTACT_STATE_V2_VERSION", "FORCE_SETPOINTS_VERSION"):
        assert int(re.search(rf"pub const {m}: \w+ = (\d+);", payload_rs).group(1)) == getattr(hi, m)
    # The capacity is the core crate's, fixed by the layout with a compile-time assertion.
    assert int(re.search(r"const _: \(\) = assert!\(MAX_CONTACTS == (\d+)\);", payload_rs).group(1)) == hi.MAX_CONTACTS
    for m in ("CONTACT_STATE_TYPE_NAME", "CONTACT_STATE_V2_TYPE_NAME", "FORCE_SETPOINTS_TYPE_NAME"):
        assert re.search(rf'pub const {m}: &str = "([^"]+)";', payload_rs).group(1) == getattr(hi, m)
    blocks = dict(re.findall(r"assert_layout!\((\w+), size = \d+, align = 8, \{(.*?)\}\);", payload_rs, re.S))
    tables = {
        "ContactSample": hi.CONTACT_SAMPLE_LAYOUT,
        "ContactState": hi.CONTACT_STATE_LAYOUT,
        "ContactSampleV2": hi.CONTACT_SAMPLE_V2_LAYOUT,
        "ContactStateV2": hi.CONTACT_STATE_V2_LAYOUT,
        "ForceSetpoints": hi.FORCE_SETPOINTS_LAYOUT,
    }
    assert set(blocks) == set(tables)
    for struct, body in blocks.items():
        rust_fields = [(f, int(off)) for f, off in re.findall(r"(\w+): [^=]+= (\d+),", body)]
        py_fields = [(f, off) for f, (off, _size) in tables[struct].items()]
        assert rust_fields == py_fields, struct
        assert [f for f, _ in getattr(hi, struct)._fields_] == [f for f, _ in rust_fields], struct


def test_v2_layout_type_names_and_limits():
    assert ctypes.sizeof(hi.ContactSampleV2) == 176
    assert ctypes.sizeof(hi.ContactStateV2) == 1480
    assert hi.ContactSampleV2.jacobian.offset == 80
    assert hi.ContactSampleV2.torque_max.offset == 152
    assert hi.ContactStateV2.contacts.offset == 72
    assert iox2.get_type_name(hi.ContactStateV2) == "helicoid::ContactStateV2"
    assert hi.ServiceConfig.contact_state_v2().service_name == "helicoid/contact_state_v2"
    # The limits are the core crate's.
    import re

    contact_rs = (REPO / "crates" / "helicoid" / "src" / "contact.rs").read_text()
    for name in ("FORCE_LIMIT", "JACOBIAN_LIMIT", "JOINT_TORQUE_LIMIT"):
        value = float(re.search(rf"pub const {name}: f64 = ([^;]+);", contact_rs).group(1))
        assert value == getattr(hi, name), name


def test_python_status_table_mirrors_rust():
    """The status codes and names of python/helicoid_ipc are the table of crates/helicoid/src/status.rs."""
    import re

    status_rs = (REPO / "crates" / "helicoid" / "src" / "status.rs").read_text()
    codes = dict(re.findall(r"^    (\w+) = (\d+),$", status_rs, re.M))
    names = dict(re.findall(r'^            Status::(\w+) => "(\w+)",$', status_rs, re.M))
    assert len(codes) == 8 and set(codes) == set(names), (codes, names)
    rust = {int(codes[v]): names[v] for v in codes}
    assert hi.STATUS_NAMES == rust
    for code, name in rust.items():
        assert getattr(hi, "STATUS_" + name.upper()) == code


def test_python_to_rust_every_field_and_rust_to_python_reply(examples, names, procs):
    samples = make_samples()
    echo = procs([
        examples["echo_contact_state"],
        "--prefix", names["prefix"],
        "--service", names["state"],
        "--reply-service", names["forces"],
        "--count", str(len(samples)),
        "--seconds", "60",
    ])
    ready = echo.wait_event(lambda e: e["event"] == "ready", timeout=15)
    assert ready["prefix"] == names["prefix"]

    state_cfg = hi.ServiceConfig(service_name=names["state"], prefix=names["prefix"])
    forces_cfg = hi.ServiceConfig(service_name=names["forces"], prefix=names["prefix"])
    with hi.ForceSetpointsSubscriber(forces_cfg) as replies, hi.ContactStatePublisher(state_cfg) as pub:
        for s in samples:
            before = time.monotonic_ns()
            s.stamp_ns = before
            assert pub.publish(s) == 1, "the Rust subscriber must be connected"
            ev = echo.wait_event(lambda e: e["event"] == "sample", timeout=10)
            assert_echo_matches(ev, s)
            r = poll(replies.next_sample, timeout=10)
            assert_reply_matches(r, s, expected_reply(s), before)
        assert replies.next_sample() is None

    done = echo.wait_event(lambda e: e["event"] == "done", timeout=10)
    assert done["reason"] == "count"
    assert done["printed"] == len(samples)
    assert done["received"] == len(samples)
    assert echo.wait_exit(timeout=10) == 0


def test_rust_publisher_to_python_latest(examples, names, procs):
    cfg = hi.ServiceConfig(service_name=names["state"], prefix=names["prefix"])
    with hi.ContactStateSubscriber(cfg) as sub:
        pub = procs([
            examples["publish_contact_state"],
            "--prefix", names["prefix"],
            "--service", names["state"],
            "--rate", "500",
            "--seconds", "1.5",
            "--mass", "4.4",
        ])
        got = []
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            s = sub.latest()
            if s is not None:
                got.append(s)
            if pub.p.poll() is not None and s is None:
                break
            time.sleep(0.02)  # 50 Hz reader against a 500 Hz publisher: latest() must skip
        assert pub.wait_exit(timeout=10) == 0
        s = sub.latest()
        if s is not None:
            got.append(s)

    assert len(got) >= 10, len(got)
    seqs = [s.sequence for s in got]
    assert seqs == sorted(set(seqs)), "latest() returns strictly newer samples"
    assert seqs[-1] >= 600, "the last sample of ~750 must arrive"
    assert sub.skipped > 0 and sub.received > len(got)
    for s in got:
        expect = hi.ContactState.standing_hexapod(4.4)
        expect.sequence, expect.stamp_ns = s.sequence, s.stamp_ns
        assert bytes(s) == bytes(expect), "every byte, padding included"
        assert 0 < s.stamp_ns <= time.monotonic_ns()


def test_python_example_publisher_to_rust(examples, names, procs):
    count = 40
    echo = procs([
        examples["echo_contact_state"],
        "--prefix", names["prefix"],
        "--service", names["state"],
        "--count", str(count),
        "--seconds", "60",
    ])
    echo.wait_event(lambda e: e["event"] == "ready", timeout=15)
    pub = procs([
        sys.executable, "-m", "helicoid_ipc.example_publisher",
        "--rate", "200", "--seconds", "1",
        "--prefix", names["prefix"], "--service", names["state"],
    ])
    events = [echo.wait_event(lambda e: e["event"] == "sample", timeout=15) for _ in range(count)]
    assert pub.wait_exit(timeout=20) == 0
    seqs = [e["sequence"] for e in events]
    assert seqs == sorted(set(seqs)) and seqs[0] >= 1
    hexapod = hi.ContactState.standing_hexapod(4.4)
    for e in events:
        assert e["valid"] is True
        assert e["contact_count"] == 6
        assert e["wrench_force"] == list(hexapod.wrench_force)
        assert [c["position"] for c in e["contacts"]] == [list(hexapod.contacts[i].position) for i in range(6)]
        assert all(c["normal"] == [0.0, 0.0, 1.0] and c["in_contact"] == 1 for c in e["contacts"])
    assert echo.wait_exit(timeout=10) == 0


def test_mismatched_settings_and_types_are_refused(examples, names, procs):
    echo = procs([
        examples["echo_contact_state"],
        "--prefix", names["prefix"],
        "--service", names["state"],
        "--seconds", "30",
    ])
    echo.wait_event(lambda e: e["event"] == "ready", timeout=15)
    cfg = hi.ServiceConfig(service_name=names["state"], prefix=names["prefix"])
    bigger = hi.ServiceConfig(service_name=names["state"], prefix=names["prefix"],
                              subscriber_max_buffer_size=16)
    with pytest.raises(iox2.PublishSubscribeOpenOrCreateError):
        hi.ContactStateSubscriber(bigger)
    with pytest.raises(iox2.PublishSubscribeOpenOrCreateError):
        hi.ForceSetpointsSubscriber(cfg)  # other payload type on the same service
    # Same settings on another prefix: a separate, empty world.
    other = hi.ServiceConfig(service_name=names["state"], prefix=names["prefix"] + "x_")
    with hi.ContactStatePublisher(other) as p:
        assert p.publish(hi.ContactState.standing_hexapod()) == 0
    with hi.ContactStatePublisher(cfg) as p:
        assert p.publish(hi.ContactState.standing_hexapod()) == 1


# ----------------------------------------------------------------------------------------------
# Signals: every publish is signalled on the event service of the same name; a subscriber's
# wait_for_signal sleeps until one comes (the Rust client's semantics).
# ----------------------------------------------------------------------------------------------
def test_python_publish_wakes_a_waiting_python_subscriber(names):
    cfg = hi.ServiceConfig(service_name=names["state"], prefix=names["prefix"])
    with hi.ContactStateSubscriber(cfg) as sub, hi.ContactStatePublisher(cfg) as pub:
        # Nothing published: the wait runs to its timeout and reports no signal.
        t = time.monotonic()
        assert sub.wait_for_signal(0.05) is False
        assert time.monotonic() - t >= 0.045
        assert sub.wait_for_signal(0) is False
        assert sub.wait_for_signal(-1.0) is False
        assert sub.wait_for_signal(float("nan")) is False
        # To the sub-millisecond (ppoll on the listener's socket), not rounded up to scheduler
        # ticks as the listener's own timed_wait is (SO_RCVTIMEO: a 1 ms wait took 8 ms).
        assert sub.uses_ppoll
        waits = []
        for _ in range(7):
            t = time.monotonic()
            assert sub.wait_for_signal(0.001) is False
            waits.append(time.monotonic() - t)
        assert min(waits) >= 0.0009 and sorted(waits)[3] < 0.004, waits

        # A signal given before the wait is kept: the wait returns at once and consumes it
        # (two publishes, one wake-up).
        for seq in (1, 2):
            s = hi.ContactState.standing_hexapod()
            s.sequence = seq
            assert pub.publish(s) == 1
        t = time.monotonic()
        assert sub.wait_for_signal(5.0) is True
        assert time.monotonic() - t < 4.0
        assert sub.latest().sequence == 2
        assert sub.wait_for_signal(0) is False, "both signals consumed"

        # Another thread publishes while this one sleeps (the wait releases the GIL): the wait
        # wakes long before its timeout.
        def later():
            time.sleep(0.05)
            s = hi.ContactState.standing_hexapod()
            s.sequence = 3
            pub.publish(s)

        th = threading.Thread(target=later)
        t = time.monotonic()
        th.start()
        try:
            assert sub.wait_for_signal(math.inf) is True
            waited = time.monotonic() - t
        finally:
            th.join(timeout=10)
        assert 0.04 <= waited < 9.0, waited
        assert sub.latest().sequence == 3

        # The event service has the Rust crate's settings (an opener asking for others fails).
        ev = sub._events.static_config
        assert (ev.max_notifiers, ev.max_listeners, ev.max_nodes) == (
            hi.DEFAULT_MAX_PUBLISHERS, hi.DEFAULT_MAX_SUBSCRIBERS, hi.MAX_NODES)

    # Closed ports refuse (the binding would abort the process on a released port).
    with pytest.raises(RuntimeError):
        sub.wait_for_signal(0.01)
    with pytest.raises(RuntimeError):
        pub.publish(hi.ContactState.standing_hexapod())
    sub.close()  # idempotent


def test_a_signal_to_the_process_ends_the_wait_early(names):
    cfg = hi.ServiceConfig(service_name=names["state"], prefix=names["prefix"])
    hits = []
    old = signal.signal(signal.SIGALRM, lambda *a: hits.append(1))
    try:
        with hi.ContactStateSubscriber(cfg) as sub:
            signal.setitimer(signal.ITIMER_REAL, 0.05)
            t = time.monotonic()
            assert sub.wait_for_signal(5.0) is False
            assert time.monotonic() - t < 4.0
        assert hits == [1], "Python ran the handler"
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def test_rust_publisher_wakes_a_waiting_python_subscriber(examples, names, procs):
    cfg = hi.ServiceConfig(service_name=names["state"], prefix=names["prefix"])
    with hi.ContactStateSubscriber(cfg) as sub:
        pub = procs([
            examples["publish_contact_state"],
            "--prefix", names["prefix"],
            "--service", names["state"],
            "--rate", "50",
            "--seconds", "1",
        ])
        # Only signals drive this reader: every wake-up must find a new sample (a wake-up
        # may find the sample an earlier one already took, but at 50 Hz, with the wait
        # entered right after each take, not more than once or twice).
        wakes, got, empty = 0, [], 0
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and len(got) < 20:
            if sub.wait_for_signal(5.0):
                wakes += 1
                s = sub.latest()
                if s is None:
                    empty += 1
                else:
                    got.append(s.sequence)
            elif pub.p.poll() is not None:
                break
        assert pub.wait_exit(timeout=10) == 0
    assert len(got) >= 20, (got, wakes)
    assert got == sorted(set(got))
    assert empty <= 2, (empty, wakes)


def test_rust_echo_reply_wakes_python_and_python_publish_reaches_rust(examples, names, procs):
    """A Python publisher -> the Rust echo (its reply, published with the Rust client,
    signals) -> the Python reply subscriber, which only waits for signals."""
    samples = make_samples()[:5]
    echo = procs([
        examples["echo_contact_state"],
        "--prefix", names["prefix"],
        "--service", names["state"],
        "--reply-service", names["forces"],
        "--count", str(len(samples)),
        "--seconds", "60",
    ])
    echo.wait_event(lambda e: e["event"] == "ready", timeout=15)
    state_cfg = hi.ServiceConfig(service_name=names["state"], prefix=names["prefix"])
    forces_cfg = hi.ServiceConfig(service_name=names["forces"], prefix=names["prefix"])
    with hi.ForceSetpointsSubscriber(forces_cfg) as replies, hi.ContactStatePublisher(state_cfg) as pub:
        for s in samples:
            before = time.monotonic_ns()
            s.stamp_ns = before
            assert pub.publish(s) == 1
            r = None
            deadline = time.monotonic() + 10
            while r is None and time.monotonic() < deadline:
                if replies.wait_for_signal(deadline - time.monotonic()):
                    r = replies.next_sample()
            assert r is not None, "no signalled reply within 10 s"
            assert_reply_matches(r, s, expected_reply(s), before)
    assert echo.wait_exit(timeout=10) == 0


def make_v2_samples() -> list:
    """Valid v2 samples with ranges and legs on some contacts, then every v2 rejection."""
    rng = random.Random(20261216)
    samples = []
    for k in range(6):
        s = hi.ContactStateV2.new()
        s.contact_count = 6
        s.sequence = 100 + k
        s.wrench_force[:] = [rng.uniform(-20, 20), rng.uniform(-20, 20), rng.uniform(20, 80)]
        s.wrench_torque[:] = [rng.uniform(-5, 5) for _ in range(3)]
        for i in range(6):
            lo = rng.uniform(0, 20)
            s.set_contact(
                i,
                position=[rng.uniform(-0.4, 0.4), rng.uniform(-0.3, 0.3), rng.uniform(-0.2, -0.05)],
                normal=[rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), rng.uniform(0.8, 1.5)],
                in_contact=(i == 0) or rng.random() < 0.7,
                mu=rng.uniform(0.2, 1.0) if rng.random() < 0.5 else None,
                normal_range=(lo, lo + rng.uniform(0, 100)) if rng.random() < 0.5 else None,
                jacobian=[[rng.uniform(-0.3, 0.3) for _ in range(3)] for _ in range(3)] if i % 2 == k % 2 else None,
                torque_max=[rng.uniform(0.5, 10) for _ in range(3)] if i % 2 == k % 2 else None,
            )
        # Garbage behind zero flags and past contact_count is ignored.
        s.contacts[5].has_leg = 0
        s.contacts[5].jacobian[3] = float("nan")
        s.contacts[7].has_normal_range = 5
        samples.append(s)

    def bad(mutate):
        s = hi.ContactStateV2.standing_hexapod(4.4)
        s.set_leg(2, [[0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.1]], [5, 5, 5])
        s.set_normal_range(3, (1.0, 50.0))
        s.sequence = 5000 + len(samples)
        mutate(s)
        samples.append(s)

    bad(lambda s: s.contacts[2].jacobian.__setitem__(4, float("nan")))
    bad(lambda s: s.contacts[2].jacobian.__setitem__(0, 100.5))
    bad(lambda s: s.contacts[2].torque_max.__setitem__(1, 0.0))
    bad(lambda s: s.contacts[2].torque_max.__setitem__(2, float("inf")))
    bad(lambda s: s.set_normal_range(3, (60.0, 50.0)))
    bad(lambda s: s.set_normal_range(3, (0.0, 2e8)))
    bad(lambda s: s.set_normal_range(3, (float("nan"), 5.0)))
    bad(lambda s: setattr(s.contacts[4], "has_leg", 2))
    bad(lambda s: setattr(s.contacts[1], "has_normal_range", 3))
    bad(lambda s: setattr(s, "version", 1))
    return samples


def test_python_v2_to_rust_every_field_and_the_same_validation(examples, names, procs):
    """Python ContactStateV2 → the Rust echo (--v2): every field of every contact arrives at
    its place (same layout), Rust's ContactStateV2::validate agrees with Python's message for
    message, and the echo's reply comes back."""
    samples = make_v2_samples()
    assert sum(s.validate() is None for s in samples) == 6
    echo = procs([
        examples["echo_contact_state"],
        "--v2",
        "--prefix", names["prefix"],
        "--service", names["state"],
        "--reply-service", names["forces"],
        "--count", str(len(samples)),
        "--seconds", "60",
    ])
    echo.wait_event(lambda e: e["event"] == "ready", timeout=15)
    state_cfg = hi.ServiceConfig(service_name=names["state"], prefix=names["prefix"])
    forces_cfg = hi.ServiceConfig(service_name=names["forces"], prefix=names["prefix"])
    with hi.ForceSetpointsSubscriber(forces_cfg) as replies, hi.ContactStateV2Publisher(state_cfg) as pub:
        # A v1 publisher on the v2 service is refused (another payload type).
        with pytest.raises(Exception):
            hi.ContactStatePublisher(state_cfg)
        for s in samples:
            s.stamp_ns = time.monotonic_ns()
            assert pub.publish(s) == 1
            ev = echo.wait_event(lambda e: e["event"] == "sample", timeout=10)
            assert ev["version"] == s.version and ev["sequence"] == s.sequence
            assert ev["wrench_force"] == [jnum(x) for x in s.wrench_force]
            assert len(ev["contacts"]) == s.contact_count
            for i, got in enumerate(ev["contacts"]):
                c = s.contacts[i]
                for f in ("position", "normal", "jacobian", "torque_max"):
                    assert got[f] == [jnum(x) for x in getattr(c, f)], (i, f)
                for f in ("in_contact", "has_mu", "has_normal_range", "has_leg"):
                    assert got[f] == getattr(c, f), (i, f)
                for f in ("mu", "normal_min", "normal_max"):
                    assert got[f] == jnum(getattr(c, f)), (i, f)
            err = s.validate()
            assert ev["valid"] == (err is None), (ev["error"], err)
            assert ev["error"] == err
            r = poll(replies.next_sample, timeout=10)
            assert r.input_sequence == s.sequence
            assert r.status == (hi.STATUS_FAST_PATH if err is None else hi.STATUS_REJECTED_INPUT)
    done = echo.wait_event(lambda e: e["event"] == "done", timeout=10)
    assert done["printed"] == len(samples)
    assert echo.wait_exit(timeout=10) == 0


def test_python_v2_publish_wakes_a_python_v2_subscriber(names):
    cfg = hi.ServiceConfig(service_name=names["state"] + "_v2", prefix=names["prefix"])
    with hi.ContactStateV2Subscriber(cfg) as sub, hi.ContactStateV2Publisher(cfg) as pub:
        s = hi.ContactStateV2.standing_hexapod(4.4)
        s.set_normal_range(1, (0.0, 0.0))
        s.set_leg(0, [[0, 0.1, 0], [0.1, 0, 0], [0, 0, 0.1]], [5, 5, 5])
        s.sequence = 7
        s.stamp_now()
        assert not sub.wait_for_signal(0)
        pub.publish(s)
        assert sub.wait_for_signal(5.0)
        got = sub.latest()
        assert bytes(got) == bytes(s)
        assert got.contacts[0].jacobian_rows() == [[0, 0.1, 0], [0.1, 0, 0], [0, 0, 0.1]]
        assert got.validate() is None
    v1 = hi.ContactState.standing_hexapod(3.0)
    v1.contacts[2].has_mu, v1.contacts[2].mu = 1, 0.4
    v2 = hi.ContactStateV2.from_v1(v1)
    assert v2.version == 2 and v2.contacts[2].mu == 0.4 and v2.contacts[2].has_leg == 0
    with pytest.raises(ValueError):
        v2.set_contact(0, (0, 0, 0), jacobian=[[1, 0, 0]] * 3)
