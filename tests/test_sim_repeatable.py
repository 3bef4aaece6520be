"""Lockstep runs of the reference simulator repeat bit for bit when the node's allocator
has a budget in interior-point iterations (``allocator.iteration_budget``, which the
simulator sets in lockstep: ``helicoid_sim.runner.LOCKSTEP_ITERATION_BUDGET``).

Two runs of one scenario (the lateral push with the middle feet on mu 0.2, 2 s: the push
from 1 s needs the solver), each against its own fresh node, the second with a busy
process competing for the CPU: the commanded forces recorded at every physics step must
be identical to the last bit, and so must the statuses. The node's exact path is off, so
that Clarabel (the part a clock used to bound) answers every solver tick, and the budget
is 8 iterations, so that some ticks run out of it and take the fallbacks (measured: 768
solved, 68 timeouts). The same pair of runs with a 60 us time budget instead differed on
all 836 solver steps (by up to 0.86 N): that is what this test guards against, but a
test cannot assert it without depending on the machine's speed.

What else could make two runs differ, and why it does not:

* a sample answered on a later tick, or twice (the simulator re-sends the same state with
  a new sequence number when an answer is late): the node allocates only samples whose
  sequence advances, and with an iteration budget the allocator returns its previous
  answer for a repeated input, so its warm starts (exact path, warm fallback) follow the
  sequence of distinct states only;
* input timeouts: the simulator is slow to read an answer on a loaded machine (measured,
  before simulated time: the second run once took a message of the node's 50 ms
  input-timeout hold, status ``input_timeout``, as the answer to its state: same forces,
  another status; past the 100 ms hold the ramped forces would differ too). The simulator
  publishes ``/clock`` and runs the node with ``use_sim_time``: its input timeout, hold and
  ramp run on simulated time, which stands still while the simulator computes, so a slow
  step is no timeout however loaded the machine (lockstep runs used to raise
  ``control.input_timeout_ms`` to 2000 ms for that);
* an answer that never comes (0.5 s): counted as a miss, which this test refuses.

Needs the venv of ``launch_scripts/setup_venv.sh sim/requirements.txt`` (mujoco, rclpy).
"""

import os
import subprocess
import sys

import numpy as np
import pytest

try:
    import mujoco  # noqa: F401
    import rclpy  # noqa: F401
except ImportError as e:
    pytest.fail(f"{e}: run pytest with the venv of `launch_scripts/setup_venv.sh sim/requirements.txt`",
                pytrace=False)

from helicoid_ipc import STATUS_FAST_PATH, STATUS_SOLVED, STATUS_TIMEOUT
from helicoid_sim.node import DEFAULT_BINARY
from helicoid_sim.runner import LOCKSTEP_ITERATION_BUDGET, RunSettings, Session
from helicoid_sim.scenarios import all_scenarios, shortened
from helicoid_testing import dds_domain

# A DDS domain of our own (`dds_domain()`).
DOMAIN = dds_domain()
pytestmark = pytest.mark.filterwarnings("ignore:module 'sre_:DeprecationWarning")


def test_two_lockstep_runs_give_bit_identical_forces(tmp_path):
    if not os.path.exists(DEFAULT_BINARY):
        pytest.fail(f"{DEFAULT_BINARY} missing: cargo build --release -p helicoid-node", pytrace=False)
    default = RunSettings(mode="lockstep")
    assert default.node_values()["allocator.iteration_budget"] == LOCKSTEP_ITERATION_BUDGET > 0
    # simulated time in both modes, and the shipped 50 ms input timeout
    assert default.node_values()["ros.use_sim_time"] is True
    assert "control.input_timeout_ms" not in default.node_values()
    realtime = RunSettings(mode="realtime").node_values()
    assert realtime["allocator.iteration_budget"] == 0 and realtime["ros.use_sim_time"] is True
    settings = RunSettings(mode="lockstep", domain_id=DOMAIN, out_dir=str(tmp_path), plots=False,
                           iteration_budget=8, node_extra={"allocator.exact.enabled": False})
    sc = shortened(all_scenarios()["patch"], 2.0)
    session = Session(settings)
    burner = None
    try:
        first = session.run(sc)
        # The second run competes with a busy process for the CPU.
        burner = subprocess.Popen([sys.executable, "-c", "while True: pass"])
        second = session.run(sc)
    finally:
        if burner is not None:
            burner.kill()
            burner.wait()
        session.close()
    a, b = first.recorder, second.recorder
    for r in (first, second):
        assert r.metrics["misses"] == 0 and not r.metrics["fell"], r.metrics
        # answered on simulated time: every answer stamped with a /clock time of the run,
        # never later than the state it answers
        rec = r.recorder
        assert set(rec.stamp_ns.tolist()) <= set(rec.clock_ns.tolist()), "a stamp that is no /clock time"
        assert (rec.stamp_ns <= rec.clock_ns).all()
    assert len(a.t) == len(b.t) == 2000
    statuses = {int(s): int((a.status == s).sum()) for s in np.unique(a.status)}
    print(f"statuses {statuses}; late answers re-asked {first.metrics['refreshes']} / "
          f"{second.metrics['refreshes']}; wall {first.metrics['wall_s']:.1f} / {second.metrics['wall_s']:.1f} s")
    # the push made the node solve, and some solves ran out of their budget
    assert statuses.get(STATUS_SOLVED, 0) > 100 and statuses.get(STATUS_TIMEOUT, 0) > 0, statuses
    assert statuses.get(STATUS_FAST_PATH, 0) > 0, statuses
    assert np.array_equal(a.status, b.status)
    assert a.f_cmd.tobytes() == b.f_cmd.tobytes(), (
        f"{int((a.f_cmd != b.f_cmd).any(axis=(1, 2)).sum())} steps differ, "
        f"largest difference {np.abs(a.f_cmd - b.f_cmd).max():.3g} N")
    assert a.normal_cmd.tobytes() == b.normal_cmd.tobytes()
