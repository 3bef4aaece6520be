"""ctypes mirrors of helicoid's iceoryx2 payloads and service settings.

These must match ``crates/helicoid-ipc/src/payload.rs`` and ``config.rs`` byte for byte and
value for value; the layout is checked when this module is imported.

Units: SI (m, N, N·m), one body-fixed frame. ``stamp_ns`` fields are ``CLOCK_MONOTONIC``
nanoseconds of the publishing process (``time.monotonic_ns()`` on Linux), so any process on the
same machine can compute a sample's age.
"""

from __future__ import annotations

import ctypes
import math
import time
from dataclasses import dataclass
from typing import Optional, Sequence

__all__ = [
    "MAX_CONTACTS", "CONTACT_STATE_VERSION", "FORCE_SETPOINTS_VERSION",
    "CONTACT_STATE_TYPE_NAME", "FORCE_SETPOINTS_TYPE_NAME",
    "STATUS_FAST_PATH", "STATUS_SOLVED", "STATUS_DEGRADED", "STATUS_TIMEOUT",
    "STATUS_INPUT_TIMEOUT", "STATUS_NO_INPUT", "STATUS_REJECTED_INPUT", "STATUS_SOLVER_FAILED", "STATUS_NAMES",
    "DEFAULT_CONTACT_STATE_SERVICE", "DEFAULT_FOOT_FORCES_SERVICE", "DEFAULT_HISTORY_SIZE",
    "DEFAULT_SUBSCRIBER_MAX_BUFFER_SIZE", "DEFAULT_MAX_PUBLISHERS", "DEFAULT_MAX_SUBSCRIBERS",
    "ENABLE_SAFE_OVERFLOW", "SUBSCRIBER_MAX_BORROWED_SAMPLES", "MAX_NODES",
    "ServiceConfig", "ContactSample", "ContactState", "ForceSetpoints",
    "CONTACT_SAMPLE_LAYOUT", "CONTACT_STATE_LAYOUT", "FORCE_SETPOINTS_LAYOUT",
]

MAX_CONTACTS = 8
CONTACT_STATE_VERSION = 1
FORCE_SETPOINTS_VERSION = 1

CONTACT_STATE_TYPE_NAME = "helicoid::ContactState"
FORCE_SETPOINTS_TYPE_NAME = "helicoid::ForceSetpoints"

# ForceSetpoints.status codes (crate enum SetpointStatus).
STATUS_FAST_PATH = 0
STATUS_SOLVED = 1
STATUS_DEGRADED = 2
STATUS_TIMEOUT = 3
STATUS_INPUT_TIMEOUT = 4
STATUS_NO_INPUT = 5
STATUS_REJECTED_INPUT = 6
STATUS_SOLVER_FAILED = 7
STATUS_NAMES = {
    STATUS_FAST_PATH: "fast_path",
    STATUS_SOLVED: "solved",
    STATUS_DEGRADED: "degraded",
    STATUS_TIMEOUT: "timeout",
    STATUS_INPUT_TIMEOUT: "input_timeout",
    STATUS_NO_INPUT: "no_input",
    STATUS_REJECTED_INPUT: "rejected_input",
    STATUS_SOLVER_FAILED: "solver_failed",
}

# ----------------------------------------------------------------------------------------------
# Service settings: identical to crates/helicoid-ipc/src/config.rs. Every opener must ask for the
# same values, otherwise iceoryx2 refuses to open a service another process created.
# Beside each publish-subscribe service there is an iceoryx2 event service of the same name (the
# publishers signal every sample on it): max_notifiers = max_publishers, max_listeners =
# max_subscribers, max_nodes = MAX_NODES, every other event setting iceoryx2's default.
# ----------------------------------------------------------------------------------------------
DEFAULT_CONTACT_STATE_SERVICE = "helicoid/contact_state"
DEFAULT_FOOT_FORCES_SERVICE = "helicoid/foot_forces"
DEFAULT_HISTORY_SIZE = 1
DEFAULT_SUBSCRIBER_MAX_BUFFER_SIZE = 4
DEFAULT_MAX_PUBLISHERS = 2
DEFAULT_MAX_SUBSCRIBERS = 8
ENABLE_SAFE_OVERFLOW = True
SUBSCRIBER_MAX_BORROWED_SAMPLES = 2
MAX_NODES = 20


@dataclass
class ServiceConfig:
    """Mirror of the Rust ``ServiceConfig`` (same fields, same defaults).

    One config names two iceoryx2 services of the same name: the publish-subscribe service of
    the samples (``history_size``, ``subscriber_max_buffer_size``, ``max_publishers``,
    ``max_subscribers``, ``ENABLE_SAFE_OVERFLOW``, ``SUBSCRIBER_MAX_BORROWED_SAMPLES``,
    ``MAX_NODES``) and, beside it, the event service on which every publisher signals each
    sample it sends (``max_notifiers`` = ``max_publishers``, ``max_listeners`` =
    ``max_subscribers``, ``max_nodes`` = ``MAX_NODES``, nothing else set), which
    ``LatestSubscriber.wait_for_signal`` waits on. Every opener, Python or Rust, asks for both
    with these values.
    """

    service_name: str = DEFAULT_CONTACT_STATE_SERVICE
    #: iceoryx2 global prefix (default of iceoryx2: "iox2_"); a unique one isolates tests.
    prefix: Optional[str] = None
    history_size: int = DEFAULT_HISTORY_SIZE
    subscriber_max_buffer_size: int = DEFAULT_SUBSCRIBER_MAX_BUFFER_SIZE
    max_publishers: int = DEFAULT_MAX_PUBLISHERS
    max_subscribers: int = DEFAULT_MAX_SUBSCRIBERS
    #: False: the node installs no SIGINT/SIGTERM handler, so Ctrl-C raises KeyboardInterrupt
    #: as usual. Not a service setting.
    handle_signals: bool = False

    @classmethod
    def contact_state(cls, prefix: Optional[str] = None) -> "ServiceConfig":
        return cls(service_name=DEFAULT_CONTACT_STATE_SERVICE, prefix=prefix)

    @classmethod
    def foot_forces(cls, prefix: Optional[str] = None) -> "ServiceConfig":
        return cls(service_name=DEFAULT_FOOT_FORCES_SERVICE, prefix=prefix)


Vec3 = ctypes.c_double * 3


class ContactSample(ctypes.Structure):
    """One contact, 64 bytes (Rust ``ContactSample``)."""

    _fields_ = [
        ("position", Vec3),  # m, body frame
        ("normal", Vec3),  # outward surface normal, body frame
        ("in_contact", ctypes.c_uint8),  # 1 stance, 0 swing
        ("has_mu", ctypes.c_uint8),  # 1: mu overrides the configured friction coefficient
        ("_pad", ctypes.c_uint8 * 6),
        ("mu", ctypes.c_double),
    ]

    @staticmethod
    def type_name() -> str:
        return "helicoid::ContactSample"


class ContactState(ctypes.Structure):
    """Allocator input, 584 bytes (Rust ``ContactState``)."""

    _fields_ = [
        ("version", ctypes.c_uint32),
        ("contact_count", ctypes.c_uint32),
        ("sequence", ctypes.c_uint64),
        ("stamp_ns", ctypes.c_uint64),  # publisher's CLOCK_MONOTONIC, ns
        ("wrench_force", Vec3),  # N, body frame
        ("wrench_torque", Vec3),  # N·m about the body-frame origin
        ("contacts", ContactSample * MAX_CONTACTS),
    ]

    @staticmethod
    def type_name() -> str:
        return CONTACT_STATE_TYPE_NAME

    @classmethod
    def new(cls) -> "ContactState":
        s = cls()  # ctypes zero-initialises
        s.version = CONTACT_STATE_VERSION
        return s

    def set_contact(
        self,
        index: int,
        position: Sequence[float],
        normal: Sequence[float] = (0.0, 0.0, 1.0),
        in_contact: bool = True,
        mu: Optional[float] = None,
    ) -> None:
        """Writes contact ``index`` (``mu=None``: no friction override)."""
        if not 0 <= index < MAX_CONTACTS:
            raise IndexError(f"contact index {index} outside 0..{MAX_CONTACTS - 1}")
        c = self.contacts[index]
        c.position[:] = list(position)
        c.normal[:] = list(normal)
        c.in_contact = 1 if in_contact else 0
        c.has_mu = 0 if mu is None else 1
        c.mu = 0.0 if mu is None else float(mu)

    @classmethod
    def standing_hexapod(cls, mass_kg: float = 4.4) -> "ContactState":
        """Same as Rust ``ContactState::standing_hexapod``: feet lf, lm, lr, rf, rm, rr as in config/hexapod.yaml."""
        s = cls.new()
        feet = [
            (0.25, 0.15, -0.12),
            (0.0, 0.2, -0.12),
            (-0.25, 0.15, -0.12),
            (0.25, -0.15, -0.12),
            (0.0, -0.2, -0.12),
            (-0.25, -0.15, -0.12),
        ]
        for i, p in enumerate(feet):
            s.set_contact(i, p)
        s.contact_count = len(feet)
        s.wrench_force[:] = [0.0, 0.0, mass_kg * 9.81]
        return s

    def stamp_now(self) -> None:
        self.stamp_ns = time.monotonic_ns()

    def validate(self) -> Optional[str]:
        """The checks of Rust ``ContactState::validate``, in the same order.

        Returns None if valid, else the same message as the Rust error's ``Display``.
        """
        if self.version != CONTACT_STATE_VERSION:
            return f"unknown ContactState version {self.version} (expected {CONTACT_STATE_VERSION})"
        if self.contact_count > MAX_CONTACTS:
            return f"contact_count {self.contact_count} exceeds MAX_CONTACTS = {MAX_CONTACTS}"
        for name in ("wrench_force", "wrench_torque"):
            if not all(math.isfinite(x) for x in getattr(self, name)):
                return f"non-finite value in {name}"
        for i in range(self.contact_count):
            c = self.contacts[i]
            if c.in_contact > 1:
                return f"contacts[{i}].in_contact = {c.in_contact}, expected 0 or 1"
            if c.has_mu > 1:
                return f"contacts[{i}].has_mu = {c.has_mu}, expected 0 or 1"
            for name in ("position", "normal"):
                if not all(math.isfinite(x) for x in getattr(c, name)):
                    return f"non-finite value in contacts[{i}].{name}"
            if c.in_contact == 1 and not (sum(x * x for x in c.normal) >= 1e-12):
                return f"contacts[{i}].normal is (near) zero for a contact in stance"
            if c.has_mu == 1:
                if not math.isfinite(c.mu):
                    return f"non-finite value in contacts[{i}].mu"
                if c.mu < 0.0:
                    return f"contacts[{i}].mu is negative"
        return None


class ForceSetpoints(ctypes.Structure):
    """Allocator output, 432 bytes (Rust ``ForceSetpoints``)."""

    _fields_ = [
        ("version", ctypes.c_uint32),
        ("status", ctypes.c_uint32),
        ("contact_count", ctypes.c_uint32),
        ("_pad0", ctypes.c_uint32),
        ("input_sequence", ctypes.c_uint64),
        ("input_stamp_ns", ctypes.c_uint64),
        ("stamp_ns", ctypes.c_uint64),
        ("forces", Vec3 * MAX_CONTACTS),  # N, force of the ground on the robot
        ("normal_force", ctypes.c_double * MAX_CONTACTS),
        ("utilization", ctypes.c_double * MAX_CONTACTS),
        ("in_contact", ctypes.c_uint8 * MAX_CONTACTS),
        ("residual_force", Vec3),
        ("residual_torque", Vec3),
        ("iterations", ctypes.c_uint32),
        ("_pad1", ctypes.c_uint32),
        ("solve_time_us", ctypes.c_double),
    ]

    @staticmethod
    def type_name() -> str:
        return FORCE_SETPOINTS_TYPE_NAME

    @classmethod
    def new(cls) -> "ForceSetpoints":
        s = cls()
        s.version = FORCE_SETPOINTS_VERSION
        s.status = STATUS_NO_INPUT
        return s

    @property
    def status_name(self) -> str:
        return STATUS_NAMES.get(self.status, f"unknown({self.status})")


# ----------------------------------------------------------------------------------------------
# Layout checks (same numbers as the const assertions in payload.rs).
# ----------------------------------------------------------------------------------------------
CONTACT_SAMPLE_LAYOUT = {
    "position": (0, 24), "normal": (24, 24), "in_contact": (48, 1), "has_mu": (49, 1),
    "_pad": (50, 6), "mu": (56, 8),
}
CONTACT_STATE_LAYOUT = {
    "version": (0, 4), "contact_count": (4, 4), "sequence": (8, 8), "stamp_ns": (16, 8),
    "wrench_force": (24, 24), "wrench_torque": (48, 24), "contacts": (72, 512),
}
FORCE_SETPOINTS_LAYOUT = {
    "version": (0, 4), "status": (4, 4), "contact_count": (8, 4), "_pad0": (12, 4),
    "input_sequence": (16, 8), "input_stamp_ns": (24, 8), "stamp_ns": (32, 8),
    "forces": (40, 192), "normal_force": (232, 64), "utilization": (296, 64),
    "in_contact": (360, 8), "residual_force": (368, 24), "residual_torque": (392, 24),
    "iterations": (416, 4), "_pad1": (420, 4), "solve_time_us": (424, 8),
}


def _check_layout(cls, layout, size):
    assert ctypes.sizeof(cls) == size, (cls.__name__, ctypes.sizeof(cls))
    assert ctypes.alignment(cls) == 8, (cls.__name__, ctypes.alignment(cls))
    for name, (off, sz) in layout.items():
        f = getattr(cls, name)
        assert (f.offset, f.size) == (off, sz), (cls.__name__, name, f.offset, f.size)
    assert sum(sz for _, sz in layout.values()) == size, cls.__name__  # no implicit padding


_check_layout(ContactSample, CONTACT_SAMPLE_LAYOUT, 64)
_check_layout(ContactState, CONTACT_STATE_LAYOUT, 584)
_check_layout(ForceSetpoints, FORCE_SETPOINTS_LAYOUT, 432)
