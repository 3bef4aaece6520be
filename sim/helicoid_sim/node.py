"""Starting and stopping the helicoid node for one run, isolated.

``NodeProcess`` starts ``helicoid run --config CONFIG`` with ``--set`` overrides of the
run's iceoryx2 prefix, DDS domain, loopback-only DDS and (for the comparison baseline) the
friction-cone stage off, and stops it with SIGINT (then SIGKILL) on exit, always. The node's
log goes to a file; its final statistics (ticks, overruns, counters, latencies) are read from
the JSON it writes at exit (``--summary``).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import tempfile
import time
import uuid
from typing import Dict, Optional

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DEFAULT_BINARY = os.path.join(ROOT, "target", "release", "helicoid")
DEFAULT_CONFIG = os.path.join(ROOT, "config", "hexapod.yaml")

def _yaml_scalar(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    return '"' + str(v).replace('"', '\\"') + '"'


def unique_prefix(tag: str = "sim") -> str:
    return f"hsim_{tag}_{os.getpid()}_{uuid.uuid4().hex[:8]}_"


class NodeError(RuntimeError):
    pass


class NodeProcess:
    """The node for one run. Use as a context manager."""

    def __init__(self, binary: str = DEFAULT_BINARY, config: str = DEFAULT_CONFIG,
                 domain_id: int = 0, prefix: Optional[str] = None, friction_cones: bool = True,
                 extra: Optional[Dict[str, object]] = None, log_path: Optional[str] = None,
                 workdir: Optional[str] = None):
        if not os.path.exists(binary):
            raise NodeError(f"{binary} not found: build it with `cargo build --release -p helicoid-node`")
        self.binary = binary
        self.domain_id = domain_id
        self.prefix = prefix or unique_prefix()
        self.friction_cones = friction_cones
        self._own_workdir = workdir is None
        self.workdir = workdir or tempfile.mkdtemp(prefix="helicoid_sim_")
        values = {
            "ipc.prefix": self.prefix,
            "ros.domain_id": int(domain_id),
            "ros.localhost_only": True,
            "allocator.friction_cones": bool(friction_cones),
        }
        values.update(extra or {})
        self.config_path = config
        self.overrides = [f"{k}={_yaml_scalar(v)}" for k, v in values.items()]
        tag = "cones" if friction_cones else "eq"
        self.log_path = log_path or os.path.join(self.workdir, f"node_{tag}.log")
        # What the node writes at exit (`helicoid run --summary`): the run's final statistics.
        self.summary_path = os.path.join(self.workdir, f"summary_{tag}.json")
        self.proc: Optional[subprocess.Popen] = None
        self.stats: Dict[str, float] = {}

    def start(self) -> "NodeProcess":
        # The node's own log filter and colour rule apply (no colour codes in a file).
        env = dict(os.environ)
        self._log = open(self.log_path, "w")
        sets = [a for o in self.overrides for a in ("--set", o)]
        if os.path.exists(self.summary_path):
            os.remove(self.summary_path)
        self.proc = subprocess.Popen([self.binary, "run", "--config", self.config_path, *sets,
                                      "--summary", self.summary_path],
                                     stdout=self._log, stderr=subprocess.STDOUT, env=env,
                                     stdin=subprocess.DEVNULL)
        # The node is up once its ROS output started (or it died).
        deadline = time.monotonic() + 20.0
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                rc, tail = self.proc.returncode, self.tail()
                self.stop()
                raise NodeError(f"helicoid exited with {rc}: {tail}")
            if "ROS 2 output started" in self._read_log():
                return self
            time.sleep(0.02)
        tail = self.tail()
        self.stop()
        raise NodeError(f"helicoid did not start within 20 s: {tail}")

    def _read_log(self) -> str:
        try:
            with open(self.log_path, errors="replace") as f:
                return f.read()
        except OSError:
            return ""

    def tail(self, n: int = 5) -> str:
        return " | ".join(self._read_log().strip().splitlines()[-n:])

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def stop(self, timeout: float = 5.0) -> Dict[str, float]:
        if self.proc is None:
            return self.stats
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)
        self._log.close()
        # The summary is written only by a node that stopped normally (not one killed).
        try:
            with open(self.summary_path) as f:
                s = json.load(f)
        except (OSError, ValueError):
            s = None
        if s is not None:
            self.stats = {"ticks": s["ticks"], "overruns": s["overruns"],
                          "rejected": s["rejected_samples"], "stale": s["stale_samples"],
                          "wakeup_p99_us": round(s["wakeup_us"][1], 1), "compute_p99_us": round(s["compute_us"][1], 1),
                          "compute_p50_us": round(s["compute_us"][0], 1), "exact_answers": s["exact_answers"],
                          "solved_ticks": s["status"]["solved"]}
        self.proc = None
        if self._own_workdir:
            import shutil

            shutil.rmtree(self.workdir, ignore_errors=True)
        return self.stats

    def __enter__(self) -> "NodeProcess":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()
