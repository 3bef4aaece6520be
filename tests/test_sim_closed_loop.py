"""Closed loop with the reference simulator (sim/): MuJoCo hexapod <-> helicoid node, lockstep.

The simulator publishes contact state over iceoryx2 and reads the forces from ROS 2
``/foot_forces`` over Cyclone DDS (an independent DDS stack), one physics step per answer, so
the runs are deterministic up to the node's solver time budget. Each run starts its own node
(``target/release/helicoid``, built by ``launch_scripts/test_all.sh``) with a copy of
config/hexapod.yaml: a unique iceoryx2 prefix, a DDS domain of its own, loopback-only DDS;
the node is always stopped at the end (SIGINT, then SIGKILL).

Stated thresholds (``sim/helicoid_sim/checks.py``, friction-cone stage on):

* standing on the 20 deg slope (mu 0.45), 3 s: no fall, no missed answer, total slip of
  the six feet <= 1 mm and of the worst foot <= 0.5 mm, realised (MuJoCo) minus commanded
  contact force <= 0.05 N on average and <= 0.5 N at the 99th percentile;
* tripod walking on flat ground, 3 s (gait from 0.5 s): no fall, no missed answer, total
  slip <= 1 mm per simulated second (3 mm), worst foot <= 0.3 mm/s (0.9 mm), force error
  <= 0.25 N mean and <= 1.5 N at the 99th percentile;
* the detector itself: the same slope with the equilibrating forces alone
  (``allocator.friction_cones: false``) must slip more than 1 mm; otherwise the slip check
  above would prove nothing.

Needs the packages of sim/requirements.txt (mujoco) in the test venv:
``launch_scripts/setup_venv.sh sim/requirements.txt``.
"""

import os
import random
import sys
import time

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "sim"))
sys.path.insert(0, os.path.join(ROOT, "python"))

try:
    import mujoco  # noqa: F401
except ImportError:  # a clear failure, not a skip: the simulator is part of the project
    pytest.fail("mujoco is not installed in this venv: run "
                "`launch_scripts/setup_venv.sh sim/requirements.txt`", pytrace=False)

from helicoid_sim import checks  # noqa: E402
from helicoid_sim.node import DEFAULT_BINARY  # noqa: E402
from helicoid_sim.runner import RunSettings, Session  # noqa: E402
from helicoid_sim.scenarios import all_scenarios, shortened  # noqa: E402

# A DDS domain of our own: random per session (other runs on the machine pick others).
DOMAIN = random.Random(os.getpid() ^ time.time_ns()).randrange(120, 230)


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    if not os.path.exists(DEFAULT_BINARY):
        pytest.fail(f"{DEFAULT_BINARY} missing: cargo build --release -p helicoid-node", pytrace=False)
    out = tmp_path_factory.mktemp("sim")
    s = Session(RunSettings(transport="dds", mode="lockstep", domain_id=DOMAIN,
                            out_dir=str(out), plots=False))
    yield s
    s.close()


def _run(session, name, duration, variant="cones"):
    sc = shortened(all_scenarios()[name], duration)
    r = session.run(sc, variant)
    m = r.metrics
    print(f"{variant} {name}: " + ", ".join(f"{k} {m[k]:.4g}" for k in (
        "slip_mm", "slip_foot_mm", "ferr_mean_N", "ferr_p99_N", "ferr_max_N", "util_cmd",
        "pos_err_mm", "ori_err_deg", "misses", "fell", "wall_s")))
    return m


def test_slope_standing_does_not_slip(session):
    m = _run(session, "slope", 3.0)
    assert checks.failures("slope", m) == []
    assert m["sim_s"] == pytest.approx(3.0)


def test_tripod_walk_tracks_forces_without_slipping(session):
    m = _run(session, "walk_flat", 3.0)
    assert checks.failures("walk_flat", m) == []
    assert m["sim_s"] == pytest.approx(3.0)
    # it walked: the reference moved ~0.2 m and the body followed it within 2 cm
    assert m["pos_err_mm"] < 20.0


def test_equilibrating_forces_alone_slip_on_the_slope(session):
    m = _run(session, "slope", 2.0, variant="eq")
    assert m["misses"] == 0
    assert m["slip_mm"] > checks.SLIP_TOTAL_MM["stand"], "the slip detector saw nothing"
    assert checks.failures("slope", m, variant="cones") != []
