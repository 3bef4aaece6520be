"""Closed loop with the reference simulator (sim/): MuJoCo hexapod <-> helicoid node, lockstep.

The simulator publishes contact state over iceoryx2 and reads the forces from ROS 2
``/foot_forces`` as a real ROS 2 node (rclpy on Fast DDS, node ``helicoid_sim``, a
default-QoS subscription: reliable, keep last 10), the case of a user's ROS 2 simulator;
one physics step per answer, and the node's allocator on a budget in interior-point
iterations (the simulator's lockstep default), so the runs repeat bit for bit
(tests/test_sim_repeatable.py). One short run reads the same topic over Cyclone DDS instead (the independent DDS
stack the simulator used before, ``--transport dds``) and one through the rclpy
executor's ``spin_once`` (the waiter the simulator falls back to), so that every way in
stays tested. Each run starts its own node (``target/release/helicoid``, built by
``launch_scripts/test_all.sh``) with a copy of config/hexapod.yaml: a unique iceoryx2
prefix, the DDS domain of the test, loopback-only DDS; the node is always stopped at the
end (SIGINT, then SIGKILL).

Stated thresholds (``sim/helicoid_sim/checks.py``, friction-cone stage on):

* standing on the 20 deg slope (mu 0.45), 3 s: no fall, no missed answer, total slip of
  the six feet <= 1 mm and of the worst foot <= 0.5 mm, realised (MuJoCo) minus commanded
  contact force <= 0.05 N on average and <= 0.5 N at the 99th percentile;
* tripod walking on flat ground, 3 s (gait from 0.5 s): no fall, no missed answer, total
  slip <= 1 mm per simulated second (3 mm), worst foot <= 0.3 mm/s (0.9 mm), force error
  <= 0.25 N mean and <= 1.5 N at the 99th percentile;
* the detector itself: the same slope with the equilibrating forces alone
  (``allocator.friction_cones: false``) must slip more than 1 mm; otherwise the slip check
  above would prove nothing;
* over Cyclone DDS and with the executor waiter: the standing-on-the-slope criteria, 1 s;
* load transfer (issue 14): tripod walking on flat ground, 2 s, with the gait's normal-force
  ramps (``ramp_s`` 0.2 s, payload v2): the largest per-foot commanded force step within
  0.15 s of a touchdown or lift-off <= 2 N and the realised-minus-commanded force error
  around touchdowns <= 3 N; the same run without ramps must step by more than 2 N (the
  whole share at once), or the check proves nothing;
* joint-torque limits (issue 14): standing with a 20 kg payload on a 1.2x wide stance
  (``heavy_wide``), 1.5 s: with the legs' Jacobians and motor limits sent (payload v2) no
  motor of a stance leg saturates and the robot stands; without them the allocation asks
  for more than the motors have (commanded torque utilisation > 1) and they saturate for
  more than 100 ms.

Every run also asserts that its answers came through the transport it names (the reader's
message count grew, the answers' sequence numbers reached the run's last step). Every run is
on simulated time: the simulator publishes ``/clock`` and the node runs with ``use_sim_time``
(the shipped 50 ms input timeout, no workaround): over DDS every answer's stamp is a
``/clock`` time of the run, never later than the state it answers, and at least one equals
it.

Needs the packages of sim/requirements.txt (mujoco, cyclonedds) and ROS 2 (rclpy,
helicoid_msgs) in the test venv: ``launch_scripts/setup_venv.sh sim/requirements.txt``,
pytest run by that venv's python (``launch_scripts/test_all.sh``).
"""

import os
import time

import pytest

try:
    import mujoco  # noqa: F401
except ImportError:  # a clear failure, not a skip: the simulator is part of the project
    pytest.fail("mujoco is not installed in this venv: run "
                "`launch_scripts/setup_venv.sh sim/requirements.txt`", pytrace=False)

try:
    import rclpy  # noqa: F401
    from helicoid_msgs.msg import FootForces  # noqa: F401
except ImportError as e:
    pytest.fail(f"rclpy / helicoid_msgs not importable ({e}): run pytest with the venv of "
                "`launch_scripts/setup_venv.sh` (launch_scripts/test_all.sh does)", pytrace=False)

from helicoid_sim import checks
from helicoid_sim.model import LEGS
from helicoid_sim.node import DEFAULT_BINARY
from helicoid_sim.runner import RunSettings, Session
from helicoid_sim.scenarios import all_scenarios, shortened
from helicoid_sim.simulator import SimOptions
from helicoid_sim.transport import DdsForcesIn, ForcesIn, IoxForcesIn, RclpyForcesIn
from helicoid_testing import dds_domain, timing_bound

# DDS domains of our own (`dds_domain()`): one for the rclpy node (one rclpy context per
# process, so every rclpy run here shares it) and one for Cyclone DDS.
ROS_DOMAIN, DDS_DOMAIN = dds_domain(), dds_domain()
# rclpy's Node() imports lark 0.12, which imports the deprecated sre_parse / sre_constants.
pytestmark = pytest.mark.filterwarnings("ignore:module 'sre_:DeprecationWarning")


def _need_binary():
    if not os.path.exists(DEFAULT_BINARY):
        pytest.fail(f"{DEFAULT_BINARY} missing: cargo build --release -p helicoid-node", pytrace=False)


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    """The default: the rclpy transport."""
    _need_binary()
    out = tmp_path_factory.mktemp("sim")
    s = Session(RunSettings(mode="lockstep", domain_id=ROS_DOMAIN, out_dir=str(out), plots=False))
    assert s.s.transport == "ros2", "the simulator's default transport is the rclpy node"
    yield s
    s.close()


def _run(session, name, duration, variant="cones", **options):
    """One run; ``options``: SimOptions fields for it (ramp_s, torque_limits)."""
    sc = shortened(all_scenarios()[name], duration)
    fin = session.forces_in
    before = getattr(fin, "received", 0)
    r = session.run(sc, variant, options=SimOptions(**options))
    fin = session.forces_in
    m = r.metrics
    print(f"{variant} {name} {options} over {fin.name}: " + ", ".join(f"{k} {m[k]:.4g}" for k in (
        "slip_mm", "slip_foot_mm", "ferr_mean_N", "ferr_p99_N", "ferr_max_N", "util_cmd",
        "step_tr_N", "td_err_N", "lo_err_N", "tau_util", "sat_ms",
        "pos_err_mm", "ori_err_deg", "misses", "fell", "wall_s", "wait_ms")))
    # the answers came through this reader, at least one per physics step
    assert fin.name == session.s.transport
    if not m["fell"]:  # a fall ends the run
        assert m["sim_s"] == pytest.approx(duration)
    assert fin.received - before >= len(r.recorder.t), f"fewer answers over {fin.name} than steps"
    assert "control.input_timeout_ms" not in session.s.node_values() and session.s.use_sim_time
    check_sim_time(r.recorder, fin.name)
    return m


def check_sim_time(rec, transport):
    """The answers' stamps are the simulator's /clock (ros2, dds: FootForces.header.stamp;
    the iceoryx2 mirror carries CLOCK_MONOTONIC stamps, as every iceoryx2 payload)."""
    if transport == "iceoryx2":
        return
    stamps, clocks = rec.stamp_ns, rec.clock_ns
    assert set(stamps.tolist()) <= set(clocks.tolist()), "an answer stamped with no /clock time"
    assert (stamps <= clocks).all(), "an answer stamped after the state it answers"
    exact = int((stamps == clocks).sum())
    assert exact > 0, "no answer stamped with its own state's time"
    print(f"  stamps: {exact} of {len(stamps)} answers stamped with their own state's /clock time")


def test_slope_standing_does_not_slip(session):
    m = _run(session, "slope", 3.0)
    assert isinstance(session.forces_in, RclpyForcesIn) and session.forces_in.waiter == "waitset"
    assert checks.failures("slope", m) == []


def test_the_simulator_is_a_ros2_node_with_the_default_qos(session):
    """What the runs above went through: an rclpy node named helicoid_sim on the test's
    domain, subscribed to /foot_forces with rclpy's default QoS (reliable, keep last 10,
    volatile), which matches the node's reliable writer."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, ReliabilityPolicy

    if session.forces_in is None:
        _run(session, "slope", 0.2)
    fin = session.forces_in
    node, sub = fin._node, fin._sub
    assert node.get_name() == "helicoid_sim"
    assert node.context.get_domain_id() == ROS_DOMAIN
    assert sub.topic_name == "/foot_forces"
    q = sub.qos_profile
    assert (q.reliability, q.history, q.depth, q.durability) == (
        ReliabilityPolicy.RELIABLE, HistoryPolicy.KEEP_LAST, 10, DurabilityPolicy.VOLATILE)
    assert ("helicoid_sim", "/") in node.get_node_names_and_namespaces()
    assert fin.received > 0


def test_tripod_walk_tracks_forces_without_slipping(session):
    m = _run(session, "walk_flat", 3.0)
    assert checks.failures("walk_flat", m) == []
    # it walked: the reference moved ~0.2 m and the body followed it within 2 cm
    assert m["pos_err_mm"] < 20.0


def test_equilibrating_forces_alone_slip_on_the_slope(session):
    m = _run(session, "slope", 2.0, variant="eq")
    assert m["misses"] == 0
    assert m["slip_mm"] > checks.SLIP_TOTAL_MM["stand"], "the slip detector saw nothing"
    assert checks.failures("slope", m, variant="cones") != []


def test_cyclone_dds_reader_closes_the_loop_too(tmp_path):
    """The same topic over the other DDS stack (Cyclone DDS, best effort keep last 1)."""
    _need_binary()
    s = Session(RunSettings(transport="dds", mode="lockstep", domain_id=DDS_DOMAIN,
                            out_dir=str(tmp_path), plots=False))
    try:
        m = _run(s, "slope", 1.0)
        assert isinstance(s.forces_in, DdsForcesIn)
    finally:
        s.close()
    assert checks.failures("slope", m) == []


def test_rclpy_executor_waiter_closes_the_loop_too(session, tmp_path):
    """The fallback way of waiting (SingleThreadedExecutor.spin_once), a second rclpy node
    of this process on the same domain."""
    _need_binary()
    fin = RclpyForcesIn(LEGS, ROS_DOMAIN, node_name="helicoid_sim_executor", waiter="executor")
    s = Session(RunSettings(transport="ros2", ros2_waiter="executor", mode="lockstep",
                            domain_id=ROS_DOMAIN, out_dir=str(tmp_path), plots=False), forces_in=fin)
    try:
        assert fin.waiter == "executor"
        m = _run(s, "slope", 1.0)
    finally:
        s.close()
    assert checks.failures("slope", m) == []


def test_iceoryx2_reader_sleeps_until_the_nodes_signal(tmp_path, monkeypatch):
    """--transport iceoryx2: the answers from the node's mirror helicoid/foot_forces, every
    wait a sleep in the subscriber's listener until the node signals an answer (no sleep
    polling: the base class's sleeping wait must not run)."""
    from helicoid_ipc import LatestSubscriber

    _need_binary()
    calls = {"waits": 0, "woken": 0}
    wait = LatestSubscriber.wait_for_signal

    def counting(self, timeout_s):
        woken = wait(self, timeout_s)
        calls["waits"] += 1
        calls["woken"] += bool(woken)
        return woken

    def polled(self, s):
        raise AssertionError(f"{type(self).__name__} slept {s} s instead of waiting for a signal")

    monkeypatch.setattr(LatestSubscriber, "wait_for_signal", counting)
    monkeypatch.setattr(ForcesIn, "_wait", polled)
    assert IoxForcesIn._wait is not ForcesIn._wait
    # (the domain of this process's rclpy context: the simulator's /clock goes through it)
    s = Session(RunSettings(transport="iceoryx2", mode="lockstep", out_dir=str(tmp_path),
                            plots=False, domain_id=ROS_DOMAIN))
    try:
        r = s.run(shortened(all_scenarios()["slope"], 1.0))
    finally:
        s.close()
    m = r.metrics
    steps = len(r.recorder.t)
    print(f"iceoryx2: {steps} steps, {calls['waits']} waits, {calls['woken']} ended by a signal")
    assert m["sim_s"] == pytest.approx(1.0)
    assert m["misses"] == 0
    assert checks.failures("slope", m) == []
    # the simulator waited (an answer that is already there when the simulator asks for it,
    # often with control.trigger input, needs no wait), and the node's signal, not the end of
    # the wait, ended (nearly) every wait
    assert calls["waits"] > 0 and calls["woken"] > 0, (calls, steps)
    # How many waits a signal ended rather than their end depends on how fast the node
    # answered on this machine: a figure (0.897 seen under a background build).
    timing_bound(calls["woken"] >= 0.9 * calls["waits"], f"waits ended by the node's signal: {calls}, {steps} steps")


# s, the load-transfer window in the tests below. The ramped foot's cap moves by 150 N * 1 ms
# / RAMP_S a step, and the other feet follow it amplified by the moment balance (the middle
# foot of the other tripod by ~1.8x): measured 2.73 N at 0.1 s, 1.84 N at 0.15 s, 1.40 N at
# 0.2 s (tripod, flat ground)
RAMP_S = 0.2
FORCE_STEP_N = 2.0  # issue 14's target: largest per-foot force step at a gait transition
TOUCHDOWN_ERR_N = 3.0  # issue 14's target: realised-vs-commanded error at touchdown


def test_load_transfer_ramps_bound_the_force_step(session):
    """Tripod walking, 2 s (gait from 0.5 s: four lift-offs and touchdowns of each tripod's
    feet), with and without the gait's normal-force ramps."""
    on = _run(session, "walk_flat", 2.0, ramp_s=RAMP_S)
    off = _run(session, "walk_flat", 2.0, ramp_s=0.0)
    assert on["payload_version"] == 2 and off["payload_version"] == 1
    assert on["touchdowns"] >= 6 and off["touchdowns"] >= 6, "no gait transitions to measure"
    assert off["step_tr_N"] > FORCE_STEP_N, "without ramps a foot's share should jump at once"
    assert on["step_tr_N"] <= FORCE_STEP_N, on["step_tr_N"]
    assert on["td_err_N"] <= TOUCHDOWN_ERR_N, on["td_err_N"]
    for m in (on, off):
        assert m["fell"] == 0 and m["misses"] == 0
    assert checks.failures("walk_flat", on) == []


def test_torque_limits_keep_the_motors_unsaturated(session):
    """A 20 kg payload on a wide stance: the equilibrating (and cone-only) forces need more
    than the 5 N m motors have; with the legs sent, the allocation stays inside them."""
    on = _run(session, "heavy_wide", 1.5, torque_limits=True)
    off = _run(session, "heavy_wide", 1.5, torque_limits=False)
    assert on["payload_version"] == 2 and off["payload_version"] == 1
    assert off["tau_util"] > 1.0, "the scenario no longer asks for more torque than the motors have"
    assert off["sat_ms"] > 100.0 or off["fell"], off["sat_ms"]
    assert on["sat_ms"] == 0.0, on["sat_ms"]
    assert on["tau_util"] <= 1.0, on["tau_util"]
    assert on["fell"] == 0 and on["misses"] == 0


def test_the_node_launcher_reads_the_nodes_summary(tmp_path):
    """The simulator's node (helicoid_ros.node's launcher) gives the run's final statistics
    from the JSON the node writes at exit (`--summary`), not from its log: after one tick
    seen on the node's iceoryx2 output, every figure is there and the ticks count it."""
    import dataclasses

    import helicoid_ipc as hi
    from helicoid_sim.node import run_stats, start_node

    _need_binary()
    node = start_node(domain_id=DDS_DOMAIN, workdir=str(tmp_path))
    sub = None
    try:
        sub = hi.ForceSetpointsSubscriber(dataclasses.replace(hi.ServiceConfig.foot_forces(), prefix=node.prefix))
        deadline = time.monotonic() + 20  # a hang guard
        while sub.latest() is None:
            assert time.monotonic() < deadline and node.alive(), f"no output from the node: {node.tail()}"
            sub.wait_for_signal(0.5)
    finally:
        if sub is not None:
            sub.close()
        node.stop(5.0)
    stats = run_stats(node)
    assert set(stats) == {"ticks", "overruns", "rejected", "stale", "wakeup_p99_us", "compute_p99_us",
                          "compute_p50_us", "exact_answers", "solved_ticks"}, stats
    assert stats["ticks"] >= 1 and stats["overruns"] >= 0 and stats["rejected"] == stats["stale"] == 0, stats
