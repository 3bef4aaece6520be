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
    "MAX_CONTACTS", "CONTACT_STATE_VERSION", "CONTACT_STATE_V2_VERSION", "FORCE_SETPOINTS_VERSION",
    "CONTACT_STATE_TYPE_NAME", "CONTACT_STATE_V2_TYPE_NAME", "FORCE_SETPOINTS_TYPE_NAME",
    "FORCE_LIMIT", "JACOBIAN_LIMIT", "JOINT_TORQUE_LIMIT",
    "STATUS_FAST_PATH", "STATUS_SOLVED", "STATUS_DEGRADED", "STATUS_TIMEOUT",
    "STATUS_INPUT_TIMEOUT", "STATUS_NO_INPUT", "STATUS_REJECTED_INPUT", "STATUS_SOLVER_FAILED", "STATUS_NAMES",
    "DEFAULT_CONTACT_STATE_SERVICE", "DEFAULT_CONTACT_STATE_V2_SERVICE", "DEFAULT_FOOT_FORCES_SERVICE", "DEFAULT_HISTORY_SIZE",
    "DEFAULT_SUBSCRIBER_MAX_BUFFER_SIZE", "DEFAULT_MAX_PUBLISHERS", "DEFAULT_MAX_SUBSCRIBERS",
    "ENABLE_SAFE_OVERFLOW", "SUBSCRIBER_MAX_BORROWED_SAMPLES", "MAX_NODES",
    "ServiceConfig", "ContactSample", "ContactState", "ContactSampleV2", "ContactStateV2", "ForceSetpoints",
    "CONTACT_SAMPLE_LAYOUT", "CONTACT_STATE_LAYOUT", "CONTACT_SAMPLE_V2_LAYOUT", "CONTACT_STATE_V2_LAYOUT",
    "FORCE_SETPOINTS_LAYOUT",
]

MAX_CONTACTS = 8
CONTACT_STATE_VERSION = 1
CONTACT_STATE_V2_VERSION = 2
FORCE_SETPOINTS_VERSION = 1

CONTACT_STATE_TYPE_NAME = "helicoid::ContactState"
CONTACT_STATE_V2_TYPE_NAME = "helicoid::ContactStateV2"
FORCE_SETPOINTS_TYPE_NAME = "helicoid::ForceSetpoints"

# Limits of the v2 per-contact fields (the core crate's helicoid::FORCE_LIMIT, JACOBIAN_LIMIT,
# JOINT_TORQUE_LIMIT): normal range 0 <= min <= max <= FORCE_LIMIT N, |J entry| <= JACOBIAN_LIMIT
# m, 0 < torque_max <= JOINT_TORQUE_LIMIT N·m.
FORCE_LIMIT = 1.0e8
JACOBIAN_LIMIT = 100.0
JOINT_TORQUE_LIMIT = 1.0e6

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
DEFAULT_CONTACT_STATE_V2_SERVICE = "helicoid/contact_state_v2"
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
    def contact_state_v2(cls, prefix: Optional[str] = None) -> "ServiceConfig":
        """The version-2 input service (``ContactStateV2``), same settings as every other."""
        return cls(service_name=DEFAULT_CONTACT_STATE_V2_SERVICE, prefix=prefix)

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
        return _validate_state(self, CONTACT_STATE_VERSION, "ContactState", ())


def _finite(values) -> bool:
    return all(math.isfinite(x) for x in values)


def _validate_state(s, version: int, type_label: str, extra_flags) -> Optional[str]:
    """The checks of Rust ``validate.rs`` shared by both versions (header, flags, position,
    normal, mu); ``extra_flags`` are the further 0/1 flags of the version (checked after
    ``in_contact`` and ``has_mu``); v2's own checks follow per contact (``_check_v2``)."""
    if s.version != version:
        return f"unknown {type_label} version {s.version} (expected {version})"
    if s.contact_count > MAX_CONTACTS:
        return f"contact_count {s.contact_count} exceeds MAX_CONTACTS = {MAX_CONTACTS}"
    for name in ("wrench_force", "wrench_torque"):
        if not _finite(getattr(s, name)):
            return f"non-finite value in {name}"
    for i in range(s.contact_count):
        c = s.contacts[i]
        for flag in ("in_contact", "has_mu") + tuple(extra_flags):
            v = getattr(c, flag)
            if v > 1:
                return f"contacts[{i}].{flag} = {v}, expected 0 or 1"
        for name in ("position", "normal"):
            if not _finite(getattr(c, name)):
                return f"non-finite value in contacts[{i}].{name}"
        if c.in_contact == 1 and not (sum(x * x for x in c.normal) >= 1e-12):
            return f"contacts[{i}].normal is (near) zero for a contact in stance"
        if c.has_mu == 1:
            if not math.isfinite(c.mu):
                return f"non-finite value in contacts[{i}].mu"
            if c.mu < 0.0:
                return f"contacts[{i}].mu is negative"
        if extra_flags:
            err = _check_v2(i, c)
            if err is not None:
                return err
    return None


def _check_v2(i: int, c: "ContactSampleV2") -> Optional[str]:
    """Rust ``check_range_and_leg``: the per-tick normal range and the leg of a v2 contact."""
    if c.has_normal_range == 1:
        for name in ("normal_min", "normal_max"):
            if not math.isfinite(getattr(c, name)):
                return f"non-finite value in contacts[{i}].{name}"
        for name in ("normal_min", "normal_max"):
            if not 0.0 <= getattr(c, name) <= FORCE_LIMIT:
                return f"contacts[{i}].{name} outside [0, 1e8] N"
        if c.normal_min > c.normal_max:
            return f"contacts[{i}].normal_min exceeds normal_max"
    if c.has_leg == 1:
        if not _finite(c.jacobian):
            return f"non-finite value in contacts[{i}].jacobian"
        if any(abs(x) > JACOBIAN_LIMIT for x in c.jacobian):
            return f"contacts[{i}].jacobian has an entry beyond ±100 m (JACOBIAN_LIMIT)"
        if not _finite(c.torque_max):
            return f"non-finite value in contacts[{i}].torque_max"
        if not all(0.0 < x <= JOINT_TORQUE_LIMIT for x in c.torque_max):
            return f"contacts[{i}].torque_max outside (0, 1e6] N·m"
    return None


class ContactSampleV2(ctypes.Structure):
    """One contact of payload version 2, 176 bytes (Rust ``ContactSampleV2``): v1's fields, an
    optional per-tick normal-force range and an optional leg (Jacobian and joint-torque limits).

    ``jacobian`` is J in the body frame, row-major: J[r][c] = ``jacobian[3 * r + c]`` (rows x, y,
    z of the foot velocity, one column per joint), so the joint torques that hold a ground
    reaction F are tau = -J^T F."""

    _fields_ = [
        ("position", Vec3),  # m, body frame
        ("normal", Vec3),  # outward surface normal, body frame
        ("in_contact", ctypes.c_uint8),  # 1 stance, 0 swing
        ("has_mu", ctypes.c_uint8),  # 1: mu overrides the configured friction coefficient
        ("has_normal_range", ctypes.c_uint8),  # 1: normal_min/normal_max replace the configured range this tick
        ("has_leg", ctypes.c_uint8),  # 1: jacobian/torque_max are the leg this tick (0: no torque limit)
        ("_pad", ctypes.c_uint8 * 4),
        ("mu", ctypes.c_double),
        ("normal_min", ctypes.c_double),  # N, 0 <= normal_min <= normal_max <= 1e8
        ("normal_max", ctypes.c_double),  # N
        ("jacobian", ctypes.c_double * 9),  # m, row-major, |entry| <= 100
        ("torque_max", Vec3),  # N·m per joint, in (0, 1e6]
    ]

    @staticmethod
    def type_name() -> str:
        return "helicoid::ContactSampleV2"

    def jacobian_rows(self) -> list:
        """J as three rows of three."""
        return [list(self.jacobian[3 * r:3 * r + 3]) for r in range(3)]


class ContactStateV2(ctypes.Structure):
    """Allocator input, payload version 2, 1480 bytes (Rust ``ContactStateV2``): the v1 header
    (``version`` = 2) and eight ``ContactSampleV2``. Published on its own service
    (``ServiceConfig.contact_state_v2()``, ``helicoid/contact_state_v2``)."""

    _fields_ = [
        ("version", ctypes.c_uint32),
        ("contact_count", ctypes.c_uint32),
        ("sequence", ctypes.c_uint64),
        ("stamp_ns", ctypes.c_uint64),  # publisher's CLOCK_MONOTONIC, ns
        ("wrench_force", Vec3),  # N, body frame
        ("wrench_torque", Vec3),  # N·m about the body-frame origin
        ("contacts", ContactSampleV2 * MAX_CONTACTS),
    ]

    @staticmethod
    def type_name() -> str:
        return CONTACT_STATE_V2_TYPE_NAME

    @classmethod
    def new(cls) -> "ContactStateV2":
        s = cls()  # ctypes zero-initialises
        s.version = CONTACT_STATE_V2_VERSION
        return s

    def set_contact(
        self,
        index: int,
        position: Sequence[float],
        normal: Sequence[float] = (0.0, 0.0, 1.0),
        in_contact: bool = True,
        mu: Optional[float] = None,
        normal_range: Optional[Sequence[float]] = None,
        jacobian: Optional[Sequence] = None,
        torque_max: Optional[Sequence[float]] = None,
    ) -> None:
        """Writes contact ``index``. ``mu=None``: no friction override; ``normal_range=(min,
        max)`` N: the range for this tick (None: the configured one); ``jacobian`` (3 x 3 rows,
        or 9 numbers row-major, m) with ``torque_max`` (3 numbers, N·m): the leg (both or
        neither; None: no torque limit)."""
        if not 0 <= index < MAX_CONTACTS:
            raise IndexError(f"contact index {index} outside 0..{MAX_CONTACTS - 1}")
        if (jacobian is None) != (torque_max is None):
            raise ValueError("give jacobian and torque_max together (or neither)")
        c = self.contacts[index]
        c.position[:] = list(position)
        c.normal[:] = list(normal)
        c.in_contact = 1 if in_contact else 0
        c.has_mu = 0 if mu is None else 1
        c.mu = 0.0 if mu is None else float(mu)
        self.set_normal_range(index, normal_range)
        self.set_leg(index, jacobian, torque_max)

    def set_normal_range(self, index: int, normal_range: Optional[Sequence[float]]) -> None:
        """Sets (``(normal_min, normal_max)`` N) or clears (None) contact ``index``'s range."""
        c = self.contacts[index]
        if normal_range is None:
            c.has_normal_range, c.normal_min, c.normal_max = 0, 0.0, 0.0
        else:
            lo, hi = normal_range
            c.has_normal_range, c.normal_min, c.normal_max = 1, float(lo), float(hi)

    def set_leg(self, index: int, jacobian: Optional[Sequence], torque_max: Optional[Sequence[float]]) -> None:
        """Sets (J as 3 rows or 9 numbers row-major, m; limits N·m) or clears (None) the leg."""
        c = self.contacts[index]
        if jacobian is None:
            c.has_leg = 0
            c.jacobian[:] = [0.0] * 9
            c.torque_max[:] = [0.0] * 3
            return
        flat = [float(x) for row in jacobian for x in row] if len(jacobian) == 3 else [float(x) for x in jacobian]
        if len(flat) != 9:
            raise ValueError(f"jacobian needs 3 x 3 entries, got {len(flat)}")
        c.has_leg = 1
        c.jacobian[:] = flat
        c.torque_max[:] = [float(x) for x in torque_max]

    @classmethod
    def from_v1(cls, v1: ContactState) -> "ContactStateV2":
        """The same state as version 2 (no ranges, no legs)."""
        s = cls.new()
        for name in ("contact_count", "sequence", "stamp_ns"):
            setattr(s, name, getattr(v1, name))
        s.wrench_force[:] = list(v1.wrench_force)
        s.wrench_torque[:] = list(v1.wrench_torque)
        for i in range(MAX_CONTACTS):
            a, b = v1.contacts[i], s.contacts[i]
            b.position[:] = list(a.position)
            b.normal[:] = list(a.normal)
            b.in_contact, b.has_mu, b.mu = a.in_contact, a.has_mu, a.mu
        return s

    @classmethod
    def standing_hexapod(cls, mass_kg: float = 4.4) -> "ContactStateV2":
        """Rust ``ContactStateV2::standing_hexapod``: ``ContactState.standing_hexapod`` as v2."""
        return cls.from_v1(ContactState.standing_hexapod(mass_kg))

    def stamp_now(self) -> None:
        self.stamp_ns = time.monotonic_ns()

    def validate(self) -> Optional[str]:
        """The checks of Rust ``ContactStateV2::validate``, in the same order: those of v1,
        with the flags ``has_normal_range`` and ``has_leg`` after ``has_mu``, then per contact
        the range (finite, within [0, 1e8] N, min <= max) and the leg (finite, |J entry| <=
        100 m, 0 < torque_max <= 1e6 N·m). None if valid, else the Rust error's ``Display``."""
        return _validate_state(self, CONTACT_STATE_V2_VERSION, "ContactStateV2", ("has_normal_range", "has_leg"))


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
CONTACT_SAMPLE_V2_LAYOUT = {
    "position": (0, 24), "normal": (24, 24), "in_contact": (48, 1), "has_mu": (49, 1),
    "has_normal_range": (50, 1), "has_leg": (51, 1), "_pad": (52, 4), "mu": (56, 8),
    "normal_min": (64, 8), "normal_max": (72, 8), "jacobian": (80, 72), "torque_max": (152, 24),
}
CONTACT_STATE_V2_LAYOUT = {
    "version": (0, 4), "contact_count": (4, 4), "sequence": (8, 8), "stamp_ns": (16, 8),
    "wrench_force": (24, 24), "wrench_torque": (48, 24), "contacts": (72, 1408),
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
_check_layout(ContactSampleV2, CONTACT_SAMPLE_V2_LAYOUT, 176)
_check_layout(ContactStateV2, CONTACT_STATE_V2_LAYOUT, 1480)
_check_layout(ForceSetpoints, FORCE_SETPOINTS_LAYOUT, 432)
