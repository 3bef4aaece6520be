"""The helicoid node as a process: the one launcher of the Python tests (tests/), the
simulator (sim/) and the soak (helicoid_soak).

``NodeProcess`` runs ``helicoid run --config CONFIG`` with its own iceoryx2 prefix
(``--set ipc.prefix=...``), further ``--set`` overrides, ROS_DOMAIN_ID and loopback-only DDS
(ROS_LOCALHOST_ONLY=1) unless told otherwise, its log (stderr) in a file and its final
statistics in the JSON it writes at exit (``--summary``): ``summary()`` reads them, never the
log. It stops the node with SIGTERM, and SIGKILL when that does not stop it in time.

    from helicoid_ros.node import NodeProcess

    with NodeProcess(workdir="/tmp/run", domain_id=42, sets={"control.rate_hz": 500}) as node:
        node.wait_started()          # its ROS 2 output is up (or NodeError with the log's tail)
        ...                          # publish on node.prefix's iceoryx2 services
    print(node.summary()["ticks"])   # the node stopped on leaving the block
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import tempfile
import time
import uuid
from pathlib import Path

from . import overlay

ROOT = Path(__file__).resolve().parents[2]
BINARY = ROOT / "target" / "release" / "helicoid"
CONFIG = ROOT / "config" / "hexapod.yaml"
#: The log line of a node whose DDS participant, ROS node and endpoints exist.
STARTED = "ROS 2 output started"

__all__ = ["NodeProcess", "NodeError", "unique_prefix", "set_value", "BINARY", "CONFIG"]


class NodeError(RuntimeError):
    """The node could not be started, did not start, did not stop, or left no summary; the
    message carries the tail of its log."""


def unique_prefix(tag: str) -> str:
    """An iceoryx2 prefix no other run uses: `tag`, this process's id and a random part."""
    return f"hlc{tag}{os.getpid()}_{uuid.uuid4().hex[:6]}_"


def set_value(value) -> str:
    """`value` as the right-hand side of `--set key=value` (YAML): booleans as true/false,
    everything else as written (a string is YAML text: `[1, 2]` is a list)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


class NodeProcess:
    """One node process. `config`: the YAML file of `--config`; `workdir`: where its log and
    summary go (a temporary folder, removed by `close()`, when none is given); `tag` names
    them (`stderr{tag}.log`, `summary{tag}.json`); `prefix`: its iceoryx2 prefix (else one of
    its own); `sets`: {dotted key: value} as `--set` overrides (they beat the file and hold
    across its reloads); `args`: further `helicoid run` arguments (a `--summary PATH` there
    replaces the default one); `ros_args`: arguments after `--ros-args`; `domain_id`:
    ROS_DOMAIN_ID (None: the caller's); `localhost_only`: ROS_LOCALHOST_ONLY=1, else DDS on
    every interface; `env`: further variables, a value of None removes one (applied last)."""

    def __init__(self, config=CONFIG, *, binary=BINARY, workdir=None, tag="", prefix=None, sets=None, args=(),
                 ros_args=(), domain_id=None, localhost_only=True, env=None, log_path=None):
        self.binary = Path(binary)
        if not self.binary.exists():
            raise NodeError(f"{self.binary} not found: build it with `cargo build --release -p helicoid-node`")
        self.config_path = Path(config)
        self._own_workdir = workdir is None
        self.workdir = Path(workdir or tempfile.mkdtemp(prefix="helicoid_node_"))
        self.prefix = prefix or unique_prefix("node")
        self.domain_id = domain_id
        self.log_path = Path(log_path) if log_path else self.workdir / f"stderr{tag}.log"
        args = [str(a) for a in args]
        if "--summary" not in args:
            args += ["--summary", str(self.workdir / f"summary{tag}.json")]
        self.summary_path = Path(args[args.index("--summary") + 1])
        sets = {"ipc.prefix": self.prefix, **(sets or {})}
        self.command = [str(self.binary), "run", "--config", str(self.config_path),
                        *[a for k, v in sets.items() for a in ("--set", f"{k}={set_value(v)}")], *args,
                        *(["--ros-args", *map(str, ros_args)] if ros_args else [])]
        e = dict(os.environ)
        if domain_id is not None:
            e["ROS_DOMAIN_ID"] = str(domain_id)
        if localhost_only:
            e["ROS_LOCALHOST_ONLY"] = "1"
        else:
            e.pop("ROS_LOCALHOST_ONLY", None)
            e.pop("ROS_AUTOMATIC_DISCOVERY_RANGE", None)
        self.env = overlay(e, env)
        self.proc = None
        self.killed = False
        self.started = self.started_wall = self.stopped = self.stopped_wall = None

    # -- running ---------------------------------------------------------------------------
    def start(self, wait=False, timeout=30.0) -> "NodeProcess":
        """Starts the process (a summary left by an earlier run is removed first); with
        `wait`, also `wait_started(timeout)`."""
        self.summary_path.unlink(missing_ok=True)
        # stderr to a file: an unread pipe could fill up and stall the node's logging.
        self._log = open(self.log_path, "w")
        self.started, self.started_wall = time.monotonic(), time.time()
        self.proc = subprocess.Popen(self.command, env=self.env, stdin=subprocess.DEVNULL,
                                     stdout=subprocess.DEVNULL, stderr=self._log)
        if wait:
            self.wait_started(timeout)
        return self

    def wait_started(self, timeout=30.0) -> None:
        """Until the node logs that its ROS 2 output started; NodeError (the node stopped) when
        it exits first or does not within `timeout` s (a hang guard)."""
        deadline = time.monotonic() + timeout
        while STARTED not in self.log_text():
            if self.proc.poll() is not None or time.monotonic() > deadline:
                code = self.proc.poll()
                self.stop()
                raise NodeError(f"helicoid did not start (exit code {code}): {self.tail(20)}")
            time.sleep(0.02)

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    @property
    def pid(self) -> int:
        return self.proc.pid

    @property
    def returncode(self):
        return None if self.proc is None else self.proc.poll()

    def stop(self, timeout=15.0):
        """SIGTERM, and SIGKILL when the node has not stopped `timeout` s later (`killed`
        says so); returns the exit code (None when it never started). Idempotent."""
        if self.proc is None:
            return None
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
                self.killed = True
        if self.stopped is None:
            self.stopped, self.stopped_wall = time.monotonic(), time.time()
        self._log.close()
        return self.proc.returncode

    def kill(self) -> None:
        """SIGKILL: no destructor, no cleanup (a crash)."""
        self.proc.kill()
        self.proc.wait()
        self.stopped, self.stopped_wall = time.monotonic(), time.time()
        self._log.close()

    def close(self) -> None:
        """`stop()`, and the temporary work folder removed (one of its own only)."""
        self.stop()
        if self._own_workdir:
            import shutil

            shutil.rmtree(self.workdir, ignore_errors=True)

    def __enter__(self) -> "NodeProcess":
        return self if self.proc is not None else self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    # -- what it wrote ---------------------------------------------------------------------
    def log_text(self) -> str:
        try:
            return self.log_path.read_text(errors="replace")
        except OSError:
            return ""

    def tail(self, n=5) -> str:
        return " | ".join(self.log_text().strip().splitlines()[-n:])

    def summary(self) -> dict:
        """The `--summary` JSON the node wrote when it stopped (`stop()` first; a killed node
        writes none): NodeError with the log's tail when there is none."""
        try:
            return json.loads(self.summary_path.read_text())
        except (OSError, ValueError) as e:
            raise NodeError(f"no --summary at {self.summary_path} ({e}; exit code {self.returncode}): "
                            f"{self.tail(20)}") from e
