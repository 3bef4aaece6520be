"""The simulator's two links to the node, each one small class.

* ``ContactStateOut``: publishes ``ContactState`` (contacts and desired body wrench, body
  frame) on the iceoryx2 service ``helicoid/contact_state``.
* ``ForcesIn``: where the answers come from, normalised to :class:`Answer`:

  - ``RclpyForcesIn`` ("ros2", the default): a real ROS 2 node (rclpy, ROS 2 Jazzy with
    Fast DDS, ``helicoid_sim``) subscribing to ``/foot_forces`` (helicoid_msgs/FootForces)
    with the default QoS (reliable, keep last 10, volatile), the way a user's ROS 2
    simulator does;
  - ``DdsForcesIn`` ("dds"): the same topic read with Cyclone DDS (Python, no ROS), a
    second, independent DDS stack (best effort, keep last 1);
  - ``IoxForcesIn`` ("iceoryx2"): the node's iceoryx2 mirror ``helicoid/foot_forces``
    (ForceSetpoints, same numbers, lower latency); waits on the signal the node gives on
    the event service of the same name with every answer.

* ``ClockOut``: the simulated time on ROS 2 ``/clock`` (rosgraph_msgs/Clock), for a node
  with ``use_sim_time``: ``RclpyClockOut`` (an rclpy node ``helicoid_sim_clock``; with
  the "ros2" and "iceoryx2" transports) or ``DdsClockOut`` (Cyclone DDS, with "dds").

Every ``ForcesIn`` offers ``latest()`` (non-blocking: the newest answer since the last
call, or None) and ``wait_for(seq, timeout_s)`` (the newest answer to an input sequence
>= seq, or None after the timeout).
"""

from __future__ import annotations

import ctypes
import os
import time
from dataclasses import dataclass, field
from typing import Optional, Sequence

import numpy as np

from helicoid_ipc import ContactState, ServiceConfig
from helicoid_ipc.contact_state import (
    DEFAULT_CONTACT_STATE_SERVICE, DEFAULT_FOOT_FORCES_SERVICE,
)


def set_timer_slack(ns: int = 1) -> None:
    """Short sleeps in the polling loops: timer slack of this thread (Linux prctl)."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(29, ctypes.c_ulong(ns), 0, 0, 0)  # PR_SET_TIMERSLACK
    except Exception:  # pragma: no cover - non-Linux
        pass


@dataclass
class Answer:
    """One answer of the node, whatever the transport. Forces: ground on robot, body frame."""

    seq: int
    status: int
    forces: np.ndarray  # (n, 3) N
    normal: np.ndarray  # (n,) N
    util: np.ndarray  # (n,) friction utilisation (of mu * s)
    in_contact: np.ndarray  # (n,) bool
    residual_force: np.ndarray  # (3,) N, w - G F
    residual_torque: np.ndarray  # (3,) N m
    solve_time_us: float = 0.0
    iterations: int = 0
    recv_ns: int = field(default_factory=time.monotonic_ns)
    #: the ROS header stamp, ns (FootForces over ros2 / dds: ROS time, the simulator's
    #: /clock under use_sim_time); -1 when the transport has none (iceoryx2)
    stamp_ns: int = -1

    @staticmethod
    def zeros(n: int) -> "Answer":
        return Answer(0, 5, np.zeros((n, 3)), np.zeros(n), np.zeros(n), np.zeros(n, bool),
                      np.zeros(3), np.zeros(3))


def answer_from_foot_forces(msg, order: Sequence[int]) -> Answer:
    """A helicoid_msgs/FootForces message (rclpy or Cyclone DDS class: same field names) as
    an :class:`Answer`, contacts in the simulator's order (``order[i]``: the index in
    ``msg.contacts`` of the simulator's contact i)."""
    cs = [msg.contacts[j] for j in order]
    forces = np.array([[c.force.x, c.force.y, c.force.z] for c in cs])
    r = msg.residual
    return Answer(
        seq=int(msg.input_sequence), status=int(msg.status), forces=forces,
        normal=np.array([c.normal_force for c in cs]),
        util=np.array([c.friction_utilization for c in cs]),
        in_contact=np.array([bool(c.in_contact) for c in cs]),
        residual_force=np.array([r.force.x, r.force.y, r.force.z]),
        residual_torque=np.array([r.torque.x, r.torque.y, r.torque.z]),
        solve_time_us=float(msg.solve_time_us), iterations=int(msg.iterations),
        stamp_ns=int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec))


def contact_order(msg, names: Sequence[str]) -> list:
    """Index in ``msg.contacts`` of each of ``names`` (the node publishes its configured
    order; the simulator matches by name, not by position)."""
    got = [c.name for c in msg.contacts]
    missing = [nm for nm in names if nm not in got]
    if missing:
        raise RuntimeError(f"/foot_forces has no contact named {', '.join(missing)} "
                           f"(it has {', '.join(got)})")
    return [got.index(nm) for nm in names]


class ContactStateOut:
    """Publishes contact state + desired wrench (body frame) on iceoryx2: ``ContactState``
    (payload v1, ``helicoid/contact_state``) or, with ``version=2``, ``ContactStateV2`` on
    ``helicoid/contact_state_v2`` (per contact also an optional per-tick normal-force range
    and an optional leg: Jacobian and joint-torque limits). The definitions are
    ``helicoid_ipc``'s."""

    def __init__(self, n_contacts: int, prefix: Optional[str] = None,
                 service: Optional[str] = None, version: int = 1):
        if version not in (1, 2):
            raise ValueError(f"payload version must be 1 or 2, got {version}")
        self.n = n_contacts
        self.version = version
        if version == 1:
            from helicoid_ipc import ContactStatePublisher

            self._pub = ContactStatePublisher(ServiceConfig(
                service_name=service or DEFAULT_CONTACT_STATE_SERVICE, prefix=prefix))
            self._msg = ContactState.new()
        else:
            from helicoid_ipc import ContactStateV2, ContactStateV2Publisher
            from helicoid_ipc.contact_state import DEFAULT_CONTACT_STATE_V2_SERVICE

            self._pub = ContactStateV2Publisher(ServiceConfig(
                service_name=service or DEFAULT_CONTACT_STATE_V2_SERVICE, prefix=prefix))
            self._msg = ContactStateV2.new()
        self._msg.contact_count = n_contacts

    def publish(self, seq: int, force: Sequence[float], torque: Sequence[float],
                positions: np.ndarray, normals: np.ndarray, in_contact: Sequence[bool],
                mu: Optional[Sequence[Optional[float]]] = None,
                normal_ranges: Optional[Sequence[Optional[Sequence[float]]]] = None,
                legs: Optional[Sequence[Optional[tuple]]] = None) -> None:
        """``normal_ranges[i]``: (min, max) N for this tick or None; ``legs[i]``: (J 3x3 body
        frame, foot velocity = J qdot; torque_max (3,) N m) or None. Both need version 2."""
        if self.version == 1 and (any(x is not None for x in (normal_ranges or ()))
                                  or any(x is not None for x in (legs or ()))):
            raise ValueError("normal ranges and legs need payload version 2")
        m = self._msg
        m.sequence = seq
        m.wrench_force[:] = [float(x) for x in force]
        m.wrench_torque[:] = [float(x) for x in torque]
        for i in range(self.n):
            c = m.contacts[i]
            c.position[:] = positions[i].tolist()
            c.normal[:] = normals[i].tolist()
            c.in_contact = 1 if in_contact[i] else 0
            mi = None if mu is None else mu[i]
            c.has_mu = 0 if mi is None else 1
            c.mu = 0.0 if mi is None else float(mi)
            if self.version == 2:
                r = None if normal_ranges is None else normal_ranges[i]
                c.has_normal_range = 0 if r is None else 1
                c.normal_min, c.normal_max = (0.0, 0.0) if r is None else (float(r[0]), float(r[1]))
                leg = None if legs is None else legs[i]
                c.has_leg = 0 if leg is None else 1
                if leg is None:
                    c.jacobian[:] = [0.0] * 9
                    c.torque_max[:] = [0.0] * 3
                else:
                    c.jacobian[:] = np.asarray(leg[0], dtype=float).reshape(9).tolist()  # row-major
                    c.torque_max[:] = np.asarray(leg[1], dtype=float).reshape(3).tolist()
        m.stamp_ns = time.monotonic_ns()
        self._pub.publish(m)

    def republish(self, seq: int) -> None:
        """The last state again under a new sequence number and a fresh stamp (lockstep: keeps
        the node's input fresh while it is late, so a stall never makes it stale)."""
        self._msg.sequence = seq
        self._msg.stamp_ns = time.monotonic_ns()
        self._pub.publish(self._msg)

    def close(self) -> None:
        self._pub.close()


class ForcesIn:
    """Base class: normalised answers, newest first."""

    name = "?"
    poll_s = 50e-6
    # answers received (ros2: every message; dds and iceoryx2 keep only the newest sample
    # and count the ones taken)
    received = 0

    def _take_newest(self) -> Optional[Answer]:
        raise NotImplementedError

    def latest(self) -> Optional[Answer]:
        return self._take_newest()

    def wait_for(self, seq: int, timeout_s: float) -> Optional[Answer]:
        deadline = time.monotonic() + timeout_s
        while True:
            a = self._take_newest()
            if a is not None and a.seq >= seq:
                return a
            if time.monotonic() >= deadline:
                return None
            self._wait(min(self.poll_s, max(deadline - time.monotonic(), 0.0)))

    def _wait(self, s: float) -> None:
        time.sleep(s)

    def close(self) -> None:
        pass


class IoxForcesIn(ForcesIn):
    """ForceSetpoints from the node's iceoryx2 mirror ``helicoid/foot_forces``. Waiting
    never polls: the node signals every answer it publishes on the iceoryx2 event service
    of the same name, and ``_wait`` sleeps in the subscriber's listener
    (``wait_for_signal``) until that signal or the end of the wait. A signal given while
    the simulator was busy is kept, so an answer that arrives between the take and the wait
    ends the wait at once."""

    name = "iceoryx2"
    poll_s = 5e-3  # a wait returns on the node's signal; this only bounds one wait

    def __init__(self, n_contacts: int, prefix: Optional[str] = None,
                 service: str = DEFAULT_FOOT_FORCES_SERVICE):
        from helicoid_ipc import ForceSetpointsSubscriber

        self.n = n_contacts
        self._sub = ForceSetpointsSubscriber(ServiceConfig(service_name=service, prefix=prefix))

    def _take_newest(self) -> Optional[Answer]:
        s = self._sub.latest()
        if s is None:
            return None
        self.received += 1
        n = self.n
        forces = np.array([[s.forces[i][k] for k in range(3)] for i in range(n)])
        return Answer(
            seq=int(s.input_sequence), status=int(s.status), forces=forces,
            normal=np.array(s.normal_force[:n]), util=np.array(s.utilization[:n]),
            in_contact=np.array([bool(x) for x in s.in_contact[:n]]),
            residual_force=np.array(s.residual_force[:]),
            residual_torque=np.array(s.residual_torque[:]),
            solve_time_us=float(s.solve_time_us), iterations=int(s.iterations))

    def _wait(self, s: float) -> None:
        self._sub.wait_for_signal(s)

    def close(self) -> None:
        self._sub.close()


class DdsForcesIn(ForcesIn):
    """helicoid_msgs/FootForces from ROS 2 ``/foot_forces`` over Cyclone DDS (loopback only
    unless ``loopback=False``). The reader keeps only the newest sample (best effort,
    keep last 1, matching the node's default QoS)."""

    name = "dds"

    def __init__(self, names: Sequence[str], domain_id: int, topic: str = "/foot_forces",
                 loopback: bool = True):
        from cyclonedds.core import InstanceState, Policy, Qos, ReadCondition, SampleState, ViewState, WaitSet
        from cyclonedds.sub import DataReader
        from cyclonedds.topic import Topic
        from helicoid_dds import FootForces, dds_topic_name, participant

        self.names = list(names)
        self.n = len(self.names)
        self._dp = participant(domain_id, loopback=loopback)
        self._topic = Topic(self._dp, dds_topic_name(topic), FootForces)
        qos = Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(1), Policy.Durability.Volatile)
        self._reader = DataReader(self._dp, self._topic, qos=qos)
        self._cond = ReadCondition(self._reader, SampleState.Any | ViewState.Any | InstanceState.Any)
        self._ws = WaitSet(self._dp)
        self._ws.attach(self._cond)
        self._order = None

    def _take_newest(self) -> Optional[Answer]:
        from cyclonedds.internal import InvalidSample

        samples = self._reader.take(N=4)
        msg = None
        for s in samples:
            if not isinstance(s, InvalidSample):
                msg = s
        if msg is None:
            return None
        self.received += 1
        if self._order is None:
            self._order = contact_order(msg, self.names)
        return answer_from_foot_forces(msg, self._order)

    def _wait(self, s: float) -> None:
        self._ws.wait(max(int(s * 1e9), 1000))

    poll_s = 5e-3  # the waitset wakes on arrival; this only bounds one wait

    def close(self) -> None:
        try:
            self._ws.detach(self._cond)
        except Exception:
            pass


class _RclpyProcess:
    """rclpy for this process: the default context, initialised once by the first
    ``RclpyForcesIn`` (domain, discovery range) and shut down (``rclpy.try_shutdown``) when
    the last one closes, or at exit. A context someone else initialised (a user's own
    ``rclpy.init()``) is used as it is and left running."""

    users = 0
    owned = False
    key: Optional[tuple] = None
    _atexit = False

    @classmethod
    def acquire(cls, domain_id: int, localhost: bool) -> None:
        try:
            import rclpy
            from rclpy.signals import SignalHandlerOptions
            from helicoid_msgs.msg import FootForces  # noqa: F401
        except ImportError as e:
            raise RuntimeError(
                f"--transport ros2 needs rclpy and helicoid_msgs ({e}): run the simulator with "
                f"the project venv's python (launch_scripts/setup_venv.sh makes .venv; "
                f"launch_scripts/run_scenario.sh does both), or pick --transport dds") from None

        if cls.users == 0 and not rclpy.ok():
            # rcl reads the discovery range from the environment in rcl_init (rclpy has no
            # init option for it): set it for the init, then restore the caller's value
            # (so that the processes the simulator starts later do not inherit it).
            var = "ROS_AUTOMATIC_DISCOVERY_RANGE"
            saved = os.environ.get(var)
            if localhost:
                os.environ[var] = "LOCALHOST"
            try:
                # no rclpy signal handlers: Ctrl-C stays a KeyboardInterrupt, so that the
                # runner's cleanup (stopping the node) runs
                rclpy.init(args=[], domain_id=int(domain_id),
                           signal_handler_options=SignalHandlerOptions.NO)
            finally:
                if saved is None:
                    os.environ.pop(var, None)
                else:
                    os.environ[var] = saved
            cls.owned, cls.key = True, (int(domain_id), bool(localhost))
            if not cls._atexit:
                import atexit

                atexit.register(cls._at_exit)
                cls._atexit = True
        elif cls.users == 0:
            cls.owned, cls.key = False, None  # a context of the caller's: not ours to stop
        if cls.owned and cls.key != (int(domain_id), bool(localhost)):
            raise RuntimeError(f"rclpy is already initialised in this process for domain "
                               f"{cls.key[0]} (localhost only: {cls.key[1]}); asked for "
                               f"{domain_id} ({bool(localhost)})")
        if not cls.owned:
            have = rclpy.get_default_context().get_domain_id()
            if have != int(domain_id):
                raise RuntimeError(f"rclpy was initialised by the caller for ROS domain {have}, "
                                   f"the run asks for {domain_id}")
        cls.users += 1

    @classmethod
    def release(cls) -> None:
        cls.users = max(cls.users - 1, 0)
        if cls.users == 0 and cls.owned:
            import rclpy

            rclpy.try_shutdown()
            cls.owned, cls.key = False, None

    @classmethod
    def _at_exit(cls) -> None:
        if cls.owned:
            try:
                import rclpy

                rclpy.try_shutdown()
            except Exception:
                pass
            cls.owned = False


class RclpyForcesIn(ForcesIn):
    """helicoid_msgs/FootForces from ROS 2 ``/foot_forces``, read by a real ROS 2 node
    (rclpy, Fast DDS): node ``helicoid_sim``, one subscription with the ordinary default
    QoS, ``create_subscription(FootForces, '/foot_forces', cb, 10)`` (reliable, keep last
    10, volatile), what a user's ROS 2 simulator would write; with ``loopback`` the
    discovery stays on this machine (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``).

    The callback keeps the newest message; it becomes an :class:`Answer` (contacts matched
    by name) only when the simulator takes it. Waiting never spins the CPU; two ways:

    * ``waiter="waitset"`` (default): the subscription in an rcl wait set of its own
      (``WaitSet.wait(timeout)`` blocks in ``rcl_wait`` until a message is there; rclpy's
      binding, the way ``rclpy.wait_for_message`` waits), then every queued message is
      taken (``take_message``) and handed to the callback: one wake-up drains the queue.
    * ``waiter="executor"``: a ``SingleThreadedExecutor`` with the node,
      ``spin_once(timeout_sec=...)``, the documented API: it blocks the same way but runs
      one callback per call and builds its wait set, a task and (with a timeout) a timer
      on every call, ~0.2-0.3 ms more per message here (measured); with the node's ~1 kHz
      that made lockstep ~20 % slower than over Cyclone DDS (9.7 s against 8.0 s for 4 s
      of tripod walking, medians of 3; the wait set: 8.2 s). Used when rclpy has no wait
      set binding.
    """

    name = "ros2"
    poll_s = 5e-3  # a wait returns on arrival; this only bounds one wait

    def __init__(self, names: Sequence[str], domain_id: int, topic: str = "/foot_forces",
                 loopback: bool = True, node_name: str = "helicoid_sim",
                 waiter: str = "waitset"):
        if waiter not in ("waitset", "executor"):
            raise ValueError(f"waiter {waiter!r}: waitset or executor")
        _RclpyProcess.acquire(domain_id, loopback)
        self._released = False
        self._node = None
        self._exec = None
        self._ws = None
        try:
            import rclpy
            from helicoid_msgs.msg import FootForces

            self.names = list(names)
            self.n = len(self.names)
            self._order = None
            self._msg = None  # newest message received
            self._taken = None  # the message last handed out
            self.received = 0  # messages received
            self._node = rclpy.create_node(node_name)
            self._sub = self._node.create_subscription(FootForces, topic, self._on_message, 10)
            if waiter == "waitset":
                try:
                    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

                    self._ws = _rclpy.WaitSet(1, 0, 0, 0, 0, 0, self._node.context.handle)
                except (ImportError, AttributeError, TypeError):
                    waiter = "executor"
            if waiter == "executor":
                from rclpy.executors import SingleThreadedExecutor

                self._exec = SingleThreadedExecutor(context=self._node.context)
                self._exec.add_node(self._node)
            self.waiter = waiter
        except BaseException:
            self.close()
            raise

    def _on_message(self, msg) -> None:
        self._msg = msg
        self.received += 1

    # ------------------------------------------------------------ waiting
    def _take_all(self) -> None:
        """Every message queued in the subscription, to the callback (waitset waiter)."""
        sub = self._sub
        with sub.handle:
            while True:
                r = sub.handle.take_message(sub.msg_type, sub.raw)
                if r is None:
                    return
                sub.callback(r[0])

    def _wait(self, timeout_s: float) -> None:
        """Blocks until at least one message arrived or timeout_s passed, and runs the
        callback for what arrived (waitset: all of it; executor: one message)."""
        if self._ws is not None:
            ws = self._ws
            ws.clear_entities()
            ws.add_subscription(self._sub.handle)
            ws.wait(max(int(timeout_s * 1e9), 0))
            self._take_all()  # nothing when the wait timed out
        else:
            self._exec.spin_once(timeout_sec=timeout_s)

    def _drain(self) -> None:
        """Runs the callback for every message that has arrived, without waiting."""
        if self._ws is not None:
            self._take_all()
            return
        # spin_once(0) runs at most one callback; with unchanged arguments rclpy's executor
        # resumes its previous wait, and that call comes back empty although more may be
        # queued: stop only after two empty calls in a row.
        empty = 0
        while empty < 2:
            c = self.received
            self._exec.spin_once(timeout_sec=0.0)
            empty = empty + 1 if self.received == c else 0

    # ------------------------------------------------------------ ForcesIn
    def _take_newest(self) -> Optional[Answer]:
        msg = self._msg
        if msg is None or msg is self._taken:
            return None
        self._taken = msg
        if self._order is None:
            self._order = contact_order(msg, self.names)
        return answer_from_foot_forces(msg, self._order)

    def latest(self) -> Optional[Answer]:
        self._drain()
        return self._take_newest()

    def wait_for(self, seq: int, timeout_s: float) -> Optional[Answer]:
        deadline = time.monotonic() + timeout_s
        if self._ws is not None:
            self._take_all()  # what arrived meanwhile (older answers, or already this one)
        while True:
            msg = self._msg
            if msg is not None and msg is not self._taken and msg.input_sequence >= seq:
                return self._take_newest()
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            self._wait(min(left, self.poll_s))

    def close(self) -> None:
        """Destroys the node (and its executor); the last one out shuts rclpy down."""
        try:
            if self._exec is not None:
                self._exec.shutdown()
            if self._ws is not None:
                self._ws.destroy_when_not_in_use()
            if self._node is not None:
                self._node.destroy_node()
        finally:
            self._exec = None
            self._ws = None
            self._node = None
            if not self._released:
                self._released = True
                _RclpyProcess.release()


def clock_ns(t_s: float) -> int:
    """A simulated time in seconds (MuJoCo's ``data.time``) as whole nanoseconds."""
    return int(round(t_s * 1e9))


class ClockOut:
    """Publishes the simulated time on ROS 2 ``/clock`` (``rosgraph_msgs/msg/Clock``) for a
    node with ``use_sim_time``, with the QoS of rclcpp's ``ClockQoS`` (keep last 1, best
    effort, volatile), which rclcpp's and rclpy's time sources subscribe with. ``publish``
    returns the time published, ns."""

    name = "?"
    published = 0

    def publish(self, t_s: float) -> int:
        raise NotImplementedError

    def close(self) -> None:
        pass


class RclpyClockOut(ClockOut):
    """``/clock`` from an rclpy node ``helicoid_sim_clock`` (the process's rclpy context,
    shared with ``RclpyForcesIn``: same domain and discovery range; a second one alive at
    the same time in the process is ``helicoid_sim_clock_2``, ...: ROS node names are unique)."""

    name = "ros2"
    _alive = 0

    def __init__(self, domain_id: int, loopback: bool = True, node_name: Optional[str] = None):
        if node_name is None:
            n = RclpyClockOut._alive + 1
            node_name = "helicoid_sim_clock" if n == 1 else f"helicoid_sim_clock_{n}"
        _RclpyProcess.acquire(domain_id, loopback)
        RclpyClockOut._alive += 1
        self._released = False
        self._node = None
        try:
            import rclpy
            from rclpy.qos import QoSProfile, ReliabilityPolicy
            from rosgraph_msgs.msg import Clock

            self._node = rclpy.create_node(node_name)
            qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
            self._pub = self._node.create_publisher(Clock, "/clock", qos)
            self._msg = Clock()
        except BaseException:
            self.close()
            raise

    def publish(self, t_s: float) -> int:
        ns = clock_ns(t_s)
        self._msg.clock.sec, self._msg.clock.nanosec = divmod(ns, 1_000_000_000)
        self._pub.publish(self._msg)
        self.published += 1
        return ns

    def close(self) -> None:
        try:
            if self._node is not None:
                self._node.destroy_node()
        finally:
            self._node = None
            if not self._released:
                self._released = True
                RclpyClockOut._alive -= 1
                _RclpyProcess.release()


class DdsClockOut(ClockOut):
    """``/clock`` over Cyclone DDS (``rt/clock``, loopback only unless ``loopback=False``),
    best effort, keep last 1."""

    name = "dds"

    def __init__(self, domain_id: int, loopback: bool = True):
        from cyclonedds.core import Policy, Qos
        from cyclonedds.pub import DataWriter
        from cyclonedds.topic import Topic
        from helicoid_dds import Clock, Time, dds_topic_name, participant

        self._Clock, self._Time = Clock, Time
        self._dp = participant(domain_id, loopback=loopback)
        self._topic = Topic(self._dp, dds_topic_name("/clock"), Clock)
        qos = Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(1), Policy.Durability.Volatile)
        self._writer = DataWriter(self._dp, self._topic, qos=qos)

    def publish(self, t_s: float) -> int:
        ns = clock_ns(t_s)
        sec, nsec = divmod(ns, 1_000_000_000)
        self._writer.write(self._Clock(clock=self._Time(sec=sec, nanosec=nsec)))
        self.published += 1
        return ns


def make_clock_out(kind: str, domain_id: int, loopback: bool = True) -> ClockOut:
    """The ``/clock`` publisher that goes with the transport ``kind``: Cyclone DDS for
    "dds", rclpy otherwise (the project's ROS stack; "iceoryx2" answers need no DDS reader,
    but simulated time is ROS's)."""
    if kind == "dds":
        return DdsClockOut(domain_id, loopback)
    return RclpyClockOut(domain_id, loopback)


TRANSPORTS = ("ros2", "dds", "iceoryx2")


def make_forces_in(kind: str, names: Sequence[str], prefix: Optional[str], domain_id: int,
                   topic: str = "/foot_forces", loopback: bool = True,
                   ros2_waiter: str = "waitset") -> ForcesIn:
    if kind == "ros2":
        return RclpyForcesIn(names, domain_id, topic, loopback, waiter=ros2_waiter)
    if kind == "dds":
        return DdsForcesIn(names, domain_id, topic, loopback)
    if kind == "iceoryx2":
        return IoxForcesIn(len(names), prefix)
    raise ValueError(f"unknown transport {kind!r} ({', '.join(TRANSPORTS)})")
