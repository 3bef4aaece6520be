"""Process fixtures shared by the cross-process tests of the node (test_node_e2e.py,
test_faults.py): the real `helicoid run` binary with its own iceoryx2 prefix and DDS domain
(`Node`, on helicoid_ros.node's launcher, the simulator's and the soak's too),
the Cyclone DDS subscriber CLI, helper processes (an iceoryx2 ContactState publisher and a
reader of the node's iceoryx2 ForceSetpoints mirror, both this file run as a script), a view
of a prefix's iceoryx2 nodes and files, and a network namespace joined to the root one by a
veth pair.

Run as a script (the helper processes; one JSON object per stdout line, flushed):

    python tests/helicoid_testing.py bareloop [--rate 1000] [--priority 50] [--seconds 600]
        a bare loop like the node's: {"event": "beat", "t", "wall", "ticks", "overruns"} once a
        second, and "done" with the totals on SIGTERM/SIGINT

    python tests/helicoid_testing.py publish --prefix P [--rate 500] [--seconds 600]
            [--lateral N] [--swing I,J] [--record PATH]
        {"event": "ready", "t": ...} after the first sample, and on SIGTERM/SIGINT or the end
        {"event": "done", "sent": n, "errors": n, "max_gap_ms": x, "seconds": s}
        `state(seq, lateral, swing)` each period; --record writes {"sequence": [first, last],
        "stamp_ns": [...]} (the stamp of every sequence number sent) to PATH before "done"
    python tests/helicoid_testing.py mirror --prefix P [--seconds 600]
        {"event": "ready"} once subscribed, then a line per status change, per gap of more than
        50 ms between the node's output stamps, and once a second:
        {"event": "status"|"gap"|"beat", "t": monotonic s, "status": name, "seq": input sequence,
         "stamp": node stamp (monotonic s), "gap_ms": x, "n": samples, "fmax": largest normal force}

Times are CLOCK_MONOTONIC seconds (`time.monotonic()`), comparable between processes.
"""

import argparse
import itertools
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import helicoid_ipc as hi
from helicoid_ros.node import BINARY, NodeProcess

ROOT = Path(__file__).resolve().parent.parent

BIN = BINARY
CONFIG = (ROOT / "config" / "hexapod.yaml").read_text()
ANSWERED = ("fast_path", "solved", "degraded")

#: Throughput bounds (rates, gaps, delivered fractions of processes that are not real-time)
#: measure how the machine schedules, not helicoid's logic: the test command reports them
#: and asserts only order, counts and events. `HELICOID_TIMING=1` (launch_scripts/timing.sh,
#: on a quiet machine) asserts them too: the figures in docs/reliability.md come from it.
TIMING = os.environ.get("HELICOID_TIMING") == "1"


#: The DDS domains of the Python tests (the Rust tests use 40-99). pytest-xdist's workers
#: (the test command runs the files on several, launch_scripts/test_all.sh) each take a share
#: of their own and hand it out in turn: no two tests running at once share a domain, and one
#: worker runs its tests one after another, so that reusing its share is safe.
DOMAINS = range(100, 230)


def _worker_domains():
    count = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT") or 1)
    worker = int((os.environ.get("PYTEST_XDIST_WORKER") or "gw0").removeprefix("gw"))
    share = len(DOMAINS) // count
    return DOMAINS[worker * share:(worker + 1) * share]


_domains = itertools.cycle(_worker_domains())


def dds_domain():
    """A DDS domain (ROS_DOMAIN_ID) of its own for one test or one node: no test that may run
    at the same time has it."""
    return next(_domains)


def report(test, **figures):
    """Prints one test's measured figures as a JSON line (pytest -s shows them)."""
    print(f"\n[{test}] " + json.dumps(figures, default=str))


def timing_bound(ok, message):
    """A throughput bound: asserted under HELICOID_TIMING=1; otherwise printed (a figure)."""
    if TIMING:
        assert ok, message
    elif not ok:
        print(f"\n[timing bound missed; asserted only under HELICOID_TIMING=1] {message}")


FEET = [(0.25, 0.15, -0.12), (0.0, 0.2, -0.12), (-0.25, 0.15, -0.12), (0.25, -0.15, -0.12), (0.0, -0.2, -0.12), (-0.25, -0.15, -0.12)]


def state(seq, lateral=0.0, swing=(), mu=None):
    """A hexapod ContactState: the feet of config/hexapod.yaml, 4.4 kg standing, optional
    lateral push (N), swing legs and μ overrides {leg: μ}."""
    s = hi.ContactState.new()
    s.contact_count = 6
    for i, p in enumerate(FEET):
        s.set_contact(i, p, (0.0, 0.0, 1.0), in_contact=i not in swing, mu=(mu or {}).get(i))
    s.sequence = seq
    s.stamp_ns = time.monotonic_ns()
    s.wrench_force[:] = [0.0, lateral, 196.2]
    return s


def with_prefix(cfg, prefix):
    import dataclasses

    return dataclasses.replace(cfg, prefix=prefix)


# ----------------------------------------------------------------------------------------------
# The node and the DDS subscriber
# ----------------------------------------------------------------------------------------------
if __name__ == "__main__":
    pytest = None  # a helper process: no pytest to import (it costs a loaded machine CPU)
else:
    import pytest

    @pytest.fixture(scope="module", autouse=True)
    def built():
        """Builds the binary once if it is missing (import this fixture into a test module)."""
        if not BIN.exists():
            subprocess.run(["cargo", "build", "--release", "-p", "helicoid-node"], cwd=ROOT, check=True)


def yaml_set(text, dotted, value):
    """`text` (config/hexapod.yaml's layout) with the first `key:` line of section
    `dotted`'s first part set to `value` (its comment kept); a missing top-level key is added."""
    section, key = dotted.split(".")[0], dotted.split(".")[-1]
    lines = text.split("\n")
    start = next(i for i, l in enumerate(lines) if l.startswith(f"{section}:"))
    end = next((i for i in range(start + 1, len(lines)) if lines[i][:1] not in ("", " ", "#")), len(lines))
    for i in range(start + 1, end):
        stripped = lines[i].lstrip()
        if stripped.startswith(f"{key}:"):
            indent = lines[i][: len(lines[i]) - len(stripped)]
            comment = stripped.find("#")
            lines[i] = f"{indent}{key}: {value}" + ("   " + stripped[comment:] if comment != -1 else "")
            return "\n".join(lines)
    assert dotted.count(".") == 1, f"{dotted} not in the config"
    lines.insert(start + 1, f"  {key}: {value}")
    return "\n".join(lines)


class Node(NodeProcess):
    """The test suite's node: `helicoid run --config tmp_path/node{tag}.yaml` (a copy of
    config/hexapod.yaml, which tests may edit: `config_text` is its first content), started at
    once, ROS_DOMAIN_ID `domain`, and the {dotted key: value} of `extra` as `--set` overrides;
    log and summary in tmp_path (`stderr{tag}.log`, `summary{tag}.json`). The rest is
    helicoid_ros.node.NodeProcess, the one launcher of the Python side (`prefix`, `args`,
    `ros_args`, `localhost_only`, `env` as there)."""

    def __init__(self, tmp_path, name, domain, *, prefix=None, extra=None, localhost_only=True, tag="", env=None, args=(), ros_args=()):
        config = tmp_path / f"node{tag}.yaml"
        config.write_text(CONFIG)
        self.config_text = CONFIG
        super().__init__(config, binary=BIN, workdir=tmp_path, tag=tag, prefix=prefix or f"hlcpy{name}{os.getpid()}_",
                         sets=extra, args=args, ros_args=ros_args, domain_id=domain, localhost_only=localhost_only, env=env)
        self.domain = domain
        self.start()

    def wait_ros_started(self, timeout=30):
        """`wait_started`: until the node's DDS participant, node and endpoints exist."""
        self.wait_started(timeout)

    def stop(self, timeout=15.0):
        """SIGTERM, then (code, log). Fails the test when the node does not stop in `timeout` s."""
        code = super().stop(timeout)
        if self.killed:
            pytest.fail(f"node did not stop on SIGTERM: {self.log_text()[-2000:]}")
        return code, self.log_text()

    def final_stats(self):
        """(ticks, overruns) of the stopped node's summary."""
        s = self.summary()
        return s["ticks"], s["overruns"]


def _subscriber_cmd(domain, count, timeout, extra):
    return [sys.executable, "-m", "helicoid_dds.subscribe_foot_forces", "--domain", str(domain), "--count", str(count), "--timeout", str(timeout), *extra]


def subscriber(domain, count, timeout, extra=()):
    """The Cyclone DDS subscriber CLI (python -m helicoid_dds.subscribe_foot_forces), stdout and
    stderr piped (read them with communicate())."""
    return subprocess.Popen(_subscriber_cmd(domain, count, timeout, extra), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


class LineProc:
    """A child process writing JSON lines to tmp_path/<name>.out (stderr too), read while it runs."""

    def __init__(self, tmp_path, name, cmd, env=None):
        self.name = name
        self.path = tmp_path / f"{name}.out"
        self._f = open(self.path, "w")
        self._read = 0  # bytes of the file parsed so far (complete lines only)
        self._lines = []
        self.started = time.monotonic()
        self.proc = subprocess.Popen(cmd, stdout=self._f, stderr=subprocess.STDOUT, env=env, text=True)

    def text(self):
        return self.path.read_text(errors="replace")

    def lines(self):
        """The JSON lines written so far, parsed once each."""
        with open(self.path, "rb") as f:
            f.seek(self._read)
            chunk = f.read()
        end = chunk.rfind(b"\n") + 1
        self._read += end
        for line in chunk[:end].splitlines():
            if line.startswith(b"{"):
                try:
                    self._lines.append(json.loads(line))
                except json.JSONDecodeError:
                    pass
        return self._lines

    def wait_for(self, pred, timeout, what="a matching line"):
        """The first line with pred(line), waiting up to `timeout` s; fails the test otherwise."""
        deadline = time.monotonic() + timeout
        while True:
            for line in self.lines():
                if pred(line):
                    return line
            if time.monotonic() > deadline:
                pytest.fail(f"{self.name}: no {what} within {timeout} s (exit {self.proc.poll()}): {self.text()[-1500:]}")
            time.sleep(0.02)

    def stop(self, sig=signal.SIGTERM, timeout=10):
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._f.close()
        return self.proc.returncode


def dds_subscriber(tmp_path, name, domain, count, timeout, extra=(), netns=None, env=None):
    """The Cyclone DDS subscriber CLI as a LineProc, inside network namespace `netns` if given
    (`ip netns exec` keeps the environment), with the extra environment `env`."""
    cmd = _subscriber_cmd(domain, count, timeout, extra)
    if netns:
        cmd = ["ip", "netns", "exec", netns, *cmd]
    return LineProc(tmp_path, name, cmd, env=dict(os.environ, **(env or {})))


def helper(tmp_path, name, mode, *args):
    """This file run as a script in `mode` (publish / mirror / bareloop), as a LineProc."""
    return LineProc(tmp_path, name, [sys.executable, str(Path(__file__).resolve()), mode, *map(str, args)])


def stop_all(*procs):
    """Stops every LineProc / Node / Popen given (None skipped): SIGTERM, then SIGKILL."""
    for p in procs:
        if p is None:
            continue
        if isinstance(p, (LineProc, Node)):
            p.stop()
        elif p.poll() is None:
            p.terminate()
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def loop_values(diag):
    """{key: value} of the "loop" status of a /diagnostics message (a dict from the CLI)."""
    for s in diag["status"]:
        if "loop" in s["name"]:
            return {kv["key"]: kv["value"] for kv in s["values"]}
    raise AssertionError([s["name"] for s in diag["status"]])


def stamp_s(msg):
    """A message's header stamp (wall clock, s)."""
    return msg["header"]["stamp"]["sec"] + msg["header"]["stamp"]["nanosec"] * 1e-9


def rate_between(d1, d2):
    """Loop figures between two /diagnostics messages: (seconds, ticks, ticks per s, overruns,
    foot_forces published, publish errors)."""
    a, b = loop_values(d1), loop_values(d2)
    dt = stamp_s(d2) - stamp_s(d1)
    ticks = int(b["last tick"]) - int(a["last tick"])
    return {
        "seconds": round(dt, 3),
        "ticks": ticks,
        "rate_hz": round(ticks / dt, 1) if dt > 0 else 0.0,
        "overruns": int(b["overruns"]) - int(a["overruns"]),
        "published": int(b["foot_forces published"]) - int(a["foot_forces published"]),
        "publish_errors": int(b["publish errors"]) - int(a["publish errors"]),
    }


# ----------------------------------------------------------------------------------------------
# iceoryx2 nodes and files of a prefix
# ----------------------------------------------------------------------------------------------
def iox_nodes(prefix):
    """[(state, name, pid)] of the iceoryx2 nodes under `prefix` (state "alive", "dead", ...).
    Only lists: creates no node, so it cleans nothing up itself."""
    import iceoryx2 as iox2

    config = iox2.config.global_config()
    config.global_cfg.prefix = iox2.FileName.new(prefix)
    out = []
    for s in iox2.Node.list(iox2.ServiceType.Ipc, config):
        kind = type(s).__name__.lower()
        name, pid = "", 0
        if kind in ("alive", "dead"):
            d = s[0].details
            if d is not None:
                name, pid = d.name.as_str(), int(d.process_id)
        out.append((kind, name, pid))
    return out


#: Sorted paths of the files of a prefix under /tmp/iceoryx2 and /dev/shm.
iox_files = hi.prefix_files
#: Removes what a prefix left (once no process uses it).
remove_prefix_files = hi.remove_prefix_files


# ----------------------------------------------------------------------------------------------
# A network namespace joined by a veth pair
# ----------------------------------------------------------------------------------------------
def ip_usable():
    """None when `ip netns` can be used here, else why not (for pytest.skip)."""
    import shutil

    if os.geteuid() != 0:
        return "network namespaces need root"
    if shutil.which("ip") is None:
        return "iproute2 (`ip`) is not installed"
    return None


def _ip(*args, check=True):
    return subprocess.run(["ip", *args], check=check, capture_output=True, text=True, timeout=20)


class Netns:
    """A network namespace `ns` with interface `inner` (address `inner_ip`/24) joined by a veth
    pair to `outer` (address `outer_ip`/24) in the root namespace. Use as a context manager:
    everything is removed on exit, also after a failure."""

    def __init__(self, tag):
        pid = os.getpid()
        self.ns = f"hlcf{tag}{pid}"
        self.outer = f"hf{tag}{pid % 100000}a"[:15]
        self.inner = f"hf{tag}{pid % 100000}b"[:15]
        used = _ip("-4", "-o", "addr").stdout
        third = pid % 200 + 20
        while f"10.231.{third}." in used:
            third = third % 250 + 1
        self.outer_ip = f"10.231.{third}.1"
        self.inner_ip = f"10.231.{third}.2"

    def __enter__(self):
        try:
            _ip("netns", "add", self.ns)
            _ip("link", "add", self.outer, "type", "veth", "peer", "name", self.inner)
            _ip("link", "set", self.inner, "netns", self.ns)
            _ip("addr", "add", f"{self.outer_ip}/24", "dev", self.outer)
            _ip("link", "set", self.outer, "up")
            self.exec("ip", "addr", "add", f"{self.inner_ip}/24", "dev", self.inner)
            self.exec("ip", "link", "set", self.inner, "up")
            self.exec("ip", "link", "set", "lo", "up")
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def exec(self, *cmd):
        return _ip("netns", "exec", self.ns, *cmd)

    def link(self, up):
        """Sets the root-namespace end up or down."""
        _ip("link", "set", self.outer, "up" if up else "down")

    def cyclone_config(self, path):
        """A Cyclone DDS configuration for a process inside the namespace: DDS on `inner`,
        multicast allowed, the node's address as a unicast discovery peer. Returns the
        CYCLONEDDS_URI."""
        path.write_text(
            '<CycloneDDS xmlns="https://cdds.io/config"><Domain id="any"><General><Interfaces>'
            f'<NetworkInterface name="{self.inner}"/></Interfaces><AllowMulticast>true</AllowMulticast>'
            "</General><Discovery><ParticipantIndex>auto</ParticipantIndex><Peers>"
            f'<Peer address="{self.outer_ip}"/></Peers></Discovery></Domain></CycloneDDS>'
        )
        return f"file://{path}"

    def __exit__(self, *exc):
        # Processes still inside (there should be none: the tests stop theirs first).
        pids = _ip("netns", "pids", self.ns, check=False).stdout.split()
        for p in pids:
            try:
                os.kill(int(p), signal.SIGKILL)
            except (ProcessLookupError, ValueError):
                pass
        _ip("netns", "del", self.ns, check=False)  # also removes `inner`, hence the pair
        _ip("link", "del", self.outer, check=False)
        left = [n for n in (self.outer,) if _ip("link", "show", n, check=False).returncode == 0]
        left += [self.ns] if self.ns in _ip("netns", "list", check=False).stdout.split() else []
        assert not left, f"could not remove {left}"


# ----------------------------------------------------------------------------------------------
# Helper processes (this file run as a script)
# ----------------------------------------------------------------------------------------------
def _emit(**kv):
    print(json.dumps(kv), flush=True)


def _stop_flag():
    flag = {"stop": False}

    def handler(*_):
        flag["stop"] = True

    signal.signal(signal.SIGTERM, handler)
    signal.signal(signal.SIGINT, handler)
    return flag


def _publish(a):
    flag = _stop_flag()
    pub = hi.ContactStatePublisher(with_prefix(hi.ServiceConfig.contact_state(), a.prefix))
    period = 1.0 / a.rate
    start = time.monotonic()
    next_t = start
    last = None
    sent = errors = 0
    max_gap = 0.0
    seq = 0
    swing = tuple(int(i) for i in a.swing.split(",") if i != "") if a.swing else ()
    stamps = []
    while not flag["stop"] and time.monotonic() - start < a.seconds:
        seq += 1
        try:
            s = state(seq, lateral=a.lateral, swing=swing)
            if a.record:
                stamps.append(s.stamp_ns)
            pub.publish(s)
            sent += 1
        except Exception as e:  # noqa: BLE001 - counted and reported
            errors += 1
            if errors == 1:
                _emit(event="error", error=repr(e))
        now = time.monotonic()
        if last is not None:
            max_gap = max(max_gap, now - last)
        last = now
        if seq == 1:
            _emit(event="ready", t=now, pid=os.getpid())
        next_t += period
        delay = next_t - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        elif delay < -0.1:
            next_t = time.monotonic()
    if a.record:
        tmp = a.record + ".tmp"
        with open(tmp, "w") as f:
            json.dump({"sequence": [1, seq], "stamp_ns": stamps}, f)
        os.replace(tmp, a.record)
    _emit(event="done", sent=sent, errors=errors, max_gap_ms=round(max_gap * 1e3, 1), seconds=round(time.monotonic() - start, 3))
    pub.close()


def _mirror(a):
    flag = _stop_flag()
    sub = hi.ForceSetpointsSubscriber(with_prefix(hi.ServiceConfig.foot_forces(), a.prefix))
    _emit(event="ready", t=time.monotonic())
    start = time.monotonic()
    last_status = None
    last_stamp = None
    next_beat = start + 1.0
    n = 0
    while not flag["stop"] and time.monotonic() - start < a.seconds:
        s = sub.latest()
        now = time.monotonic()
        if s is not None:
            n += 1
            stamp = s.stamp_ns * 1e-9
            gap = (stamp - last_stamp) if last_stamp is not None else 0.0
            fmax = max((s.normal_force[i] for i in range(s.contact_count)), default=0.0)
            line = dict(t=now, status=s.status_name, seq=s.input_sequence, stamp=stamp, gap_ms=round(gap * 1e3, 1), n=n, fmax=fmax)
            if s.status_name != last_status:
                _emit(event="status", **line)
            elif gap > 0.05:
                _emit(event="gap", **line)
            elif now >= next_beat:
                _emit(event="beat", **line)
            if now >= next_beat:
                next_beat = now + 1.0
            last_status, last_stamp = s.status_name, stamp
        time.sleep(0.002)  # the node's buffer holds 4 samples: latest() sees every status
    sub.close()


def _bareloop(a):
    """A bare 1 kHz loop like the node's (SCHED_FIFO when allowed, timer slack 1 ns,
    clock_nanosleep(TIMER_ABSTIME), missed periods skipped and counted): the machine's own
    share of the overruns, measured beside the node."""
    import ctypes

    flag = _stop_flag()
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(a.priority))
        fifo = True
    except (PermissionError, OSError):
        fifo = False
    libc = ctypes.CDLL(None, use_errno=True)
    libc.prctl(29, 1, 0, 0, 0)  # PR_SET_TIMERSLACK, 1 ns

    class Timespec(ctypes.Structure):
        _fields_ = [("tv_sec", ctypes.c_long), ("tv_nsec", ctypes.c_long)]

    ts = Timespec()
    period = int(1e9 / a.rate)
    start = time.monotonic_ns()
    deadline = start + period
    next_beat = start + 1_000_000_000
    ticks = overruns = 0
    _emit(event="ready", t=start * 1e-9, wall=time.time(), fifo=fifo)
    while not flag["stop"] and time.monotonic_ns() - start < a.seconds * 1e9:
        ts.tv_sec, ts.tv_nsec = divmod(deadline, 1_000_000_000)
        libc.clock_nanosleep(1, 1, ctypes.byref(ts), None)  # CLOCK_MONOTONIC, TIMER_ABSTIME
        ticks += 1
        deadline += period
        now = time.monotonic_ns()
        if now > deadline:
            missed = (now - deadline) // period + 1
            overruns += missed
            deadline += missed * period
        if now >= next_beat:
            _emit(event="beat", t=now * 1e-9, wall=time.time(), ticks=ticks, overruns=overruns)
            next_beat += 1_000_000_000
    _emit(event="done", t=time.monotonic(), wall=time.time(), ticks=ticks, overruns=overruns, fifo=fifo)


def bare_overruns(bare, wall_from, wall_to):
    """(overruns, ticks) of a `bareloop` helper between its once-a-second lines nearest to the
    wall-clock times given."""
    beats = [l for l in bare.lines() if l.get("event") in ("ready", "beat", "done")]
    for l in beats:
        l.setdefault("ticks", 0)
        l.setdefault("overruns", 0)
    a = min(beats, key=lambda l: abs(l["wall"] - wall_from))
    b = min(beats, key=lambda l: abs(l["wall"] - wall_to))
    return b["overruns"] - a["overruns"], b["ticks"] - a["ticks"]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mode", choices=("publish", "mirror", "bareloop"))
    ap.add_argument("--prefix", default=None, help="publish, mirror: iceoryx2 prefix")
    ap.add_argument("--rate", type=float, default=500.0, help="publish, bareloop: Hz")
    ap.add_argument("--priority", type=int, default=50, help="bareloop: SCHED_FIFO priority")
    ap.add_argument("--seconds", type=float, default=600.0)
    ap.add_argument("--lateral", type=float, default=0.0, help="publish: lateral push (N, +y)")
    ap.add_argument("--swing", default="", help="publish: swing legs, comma-separated indices")
    ap.add_argument("--record", default=None, help="publish: write the stamp of every sequence here")
    a = ap.parse_args(argv)
    {"publish": _publish, "mirror": _mirror, "bareloop": _bareloop}[a.mode](a)
    return 0


if __name__ == "__main__":
    sys.exit(main())
