"""The simulator's two links to the node, each one small class.

* ``ContactStateOut``: publishes ``ContactState`` (contacts and desired body wrench, body
  frame) on the iceoryx2 service ``helicoid/contact_state``.
* ``ForcesIn``: where the answers come from, normalised to :class:`Answer`:
  ``DdsForcesIn`` (default) reads ROS 2 ``/foot_forces`` (helicoid_msgs/FootForces) with
  Cyclone DDS, an independent DDS stack; ``IoxForcesIn`` reads the node's iceoryx2 mirror
  ``helicoid/foot_forces`` (ForceSetpoints, same numbers, lower latency).

Both ``ForcesIn`` classes offer ``latest()`` (non-blocking: the newest answer since the last
call, or None) and ``wait_for(seq, timeout_s)`` (the newest answer to an input sequence
>= seq, or None after the timeout).
"""

from __future__ import annotations

import ctypes
import os
import sys
import time
from dataclasses import dataclass, field
from typing import Optional, Sequence

import numpy as np

_ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
_PY = os.path.join(_ROOT, "python")
if _PY not in sys.path:
    sys.path.insert(0, _PY)

from helicoid_ipc import ContactState, ServiceConfig  # noqa: E402
from helicoid_ipc.contact_state import (  # noqa: E402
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

    @staticmethod
    def zeros(n: int) -> "Answer":
        return Answer(0, 5, np.zeros((n, 3)), np.zeros(n), np.zeros(n), np.zeros(n, bool),
                      np.zeros(3), np.zeros(3))


class ContactStateOut:
    """Publishes contact state + desired wrench (body frame) on iceoryx2."""

    def __init__(self, n_contacts: int, prefix: Optional[str] = None,
                 service: str = DEFAULT_CONTACT_STATE_SERVICE):
        from helicoid_ipc import ContactStatePublisher

        self.n = n_contacts
        self._pub = ContactStatePublisher(ServiceConfig(service_name=service, prefix=prefix))
        self._msg = ContactState.new()
        self._msg.contact_count = n_contacts

    def publish(self, seq: int, force: Sequence[float], torque: Sequence[float],
                positions: np.ndarray, normals: np.ndarray, in_contact: Sequence[bool],
                mu: Optional[Sequence[Optional[float]]] = None) -> None:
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
    """ForceSetpoints from the node's iceoryx2 mirror ``helicoid/foot_forces``."""

    name = "iceoryx2"

    def __init__(self, n_contacts: int, prefix: Optional[str] = None,
                 service: str = DEFAULT_FOOT_FORCES_SERVICE):
        from helicoid_ipc import ForceSetpointsSubscriber

        self.n = n_contacts
        self._sub = ForceSetpointsSubscriber(ServiceConfig(service_name=service, prefix=prefix))

    def _take_newest(self) -> Optional[Answer]:
        s = self._sub.latest()
        if s is None:
            return None
        n = self.n
        forces = np.array([[s.forces[i][k] for k in range(3)] for i in range(n)])
        return Answer(
            seq=int(s.input_sequence), status=int(s.status), forces=forces,
            normal=np.array(s.normal_force[:n]), util=np.array(s.utilization[:n]),
            in_contact=np.array([bool(x) for x in s.in_contact[:n]]),
            residual_force=np.array(s.residual_force[:]),
            residual_torque=np.array(s.residual_torque[:]),
            solve_time_us=float(s.solve_time_us), iterations=int(s.iterations))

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
        if self._order is None:
            got = [c.name for c in msg.contacts]
            self._order = [got.index(nm) for nm in self.names]
        cs = [msg.contacts[j] for j in self._order]
        forces = np.array([[c.force.x, c.force.y, c.force.z] for c in cs])
        r = msg.residual
        return Answer(
            seq=int(msg.input_sequence), status=int(msg.status), forces=forces,
            normal=np.array([c.normal_force for c in cs]),
            util=np.array([c.friction_utilization for c in cs]),
            in_contact=np.array([bool(c.in_contact) for c in cs]),
            residual_force=np.array([r.force.x, r.force.y, r.force.z]),
            residual_torque=np.array([r.torque.x, r.torque.y, r.torque.z]),
            solve_time_us=float(msg.solve_time_us), iterations=int(msg.iterations))

    def _wait(self, s: float) -> None:
        self._ws.wait(max(int(s * 1e9), 1000))

    poll_s = 5e-3  # the waitset wakes on arrival; this only bounds one wait

    def close(self) -> None:
        try:
            self._ws.detach(self._cond)
        except Exception:
            pass


def make_forces_in(kind: str, names: Sequence[str], prefix: Optional[str], domain_id: int,
                   topic: str = "/foot_forces", loopback: bool = True) -> ForcesIn:
    if kind == "dds":
        return DdsForcesIn(names, domain_id, topic, loopback)
    if kind == "iceoryx2":
        return IoxForcesIn(len(names), prefix)
    raise ValueError(f"unknown transport {kind!r} (dds or iceoryx2)")
