"""Publishers and subscribers of helicoid's payloads over the PyPI ``iceoryx2`` binding (0.10).

Same service settings as the Rust crate (see ``contact_state.ServiceConfig``). ``publish`` is
``loan_uninit`` → ``write_payload`` (one memmove of the ctypes structure into shared memory) →
``send``; no serialisation, then ``notify`` on the iceoryx2 *event* service of the same name
beside the sample service (as the Rust ``SamplePublisher``), which wakes every subscriber
sleeping in :meth:`LatestSubscriber.wait_for_signal`. Receiving copies the payload out of
shared memory and releases the sample at once.
"""

from __future__ import annotations

import ctypes
import errno
import os
import socket
from typing import Generic, Optional, Type, TypeVar

import iceoryx2 as iox2

from .contact_state import (
    ENABLE_SAFE_OVERFLOW,
    MAX_NODES,
    SUBSCRIBER_MAX_BORROWED_SAMPLES,
    ContactState,
    ContactStateV2,
    ForceSetpoints,
    ServiceConfig,
)

T = TypeVar("T", bound=ctypes.Structure)

#: The longest single wait of ``wait_for_signal`` (a longer timeout, ``inf`` included, waits
#: this long): about 31 years.
_MAX_WAIT_S = 1e9


_quiet_config_loaded = False


def _global_config():
    """iceoryx2's process-wide config (a copy). The first call loads it with iceoryx2's log
    at errors only, so that its "No config file was loaded, a config with default values will
    be used" (about iceoryx2's own iceoryx2.toml, which helicoid does not ship) is not printed;
    then iceoryx2's level comes from IOX2_LOG_LEVEL, default info (its own default). The same
    as the Rust side's helicoid_ipc::iceoryx2_config."""
    global _quiet_config_loaded
    if not _quiet_config_loaded:
        iox2.set_log_level(iox2.LogLevel.Error)
        try:
            config = iox2.config.global_config()
        finally:
            iox2.set_log_level_from_env_or(iox2.LogLevel.Info)
        _quiet_config_loaded = True
        return config
    return iox2.config.global_config()


def _make_node(cfg: ServiceConfig, name: str):
    config = _global_config()  # a copy: changing it does not affect other nodes
    if cfg.prefix is not None:
        config.global_cfg.prefix = iox2.FileName.new(cfg.prefix)
    mode = (
        iox2.SignalHandlingMode.HandleTerminationRequests
        if cfg.handle_signals
        else iox2.SignalHandlingMode.Disabled
    )
    return (
        iox2.NodeBuilder.new()
        .name(iox2.NodeName.new(name))
        .config(config)
        .signal_handling_mode(mode)
        .create(iox2.ServiceType.Ipc)
    )


def _open_service(node, cfg: ServiceConfig, payload: Type[T]):
    return (
        node.service_builder(iox2.ServiceName.new(cfg.service_name))
        .publish_subscribe(payload)
        .history_size(cfg.history_size)
        .subscriber_max_buffer_size(cfg.subscriber_max_buffer_size)
        .max_publishers(cfg.max_publishers)
        .max_subscribers(cfg.max_subscribers)
        .enable_safe_overflow(ENABLE_SAFE_OVERFLOW)
        .subscriber_max_borrowed_samples(SUBSCRIBER_MAX_BORROWED_SAMPLES)
        .max_nodes(MAX_NODES)
        .open_or_create()
    )


def _open_event_service(node, cfg: ServiceConfig):
    """The event service beside a sample service: the same name, the event messaging pattern,
    opened or created with exactly the Rust crate's settings (``open_event_service`` in
    ``client.rs``): ``max_notifiers`` = ``max_publishers``, ``max_listeners`` =
    ``max_subscribers``, ``max_nodes`` = ``MAX_NODES``, everything else iceoryx2's default
    (only the default event id is used)."""
    return (
        node.service_builder(iox2.ServiceName.new(cfg.service_name))
        .event()
        .max_notifiers(cfg.max_publishers)
        .max_listeners(cfg.max_subscribers)
        .max_nodes(MAX_NODES)
        .open_or_create()
    )


class _PollFd(ctypes.Structure):
    _fields_ = [("fd", ctypes.c_int), ("events", ctypes.c_short), ("revents", ctypes.c_short)]


class _Timespec(ctypes.Structure):
    _fields_ = [("tv_sec", ctypes.c_long), ("tv_nsec", ctypes.c_long)]


_POLLIN = 0x001
_libc_ppoll = None


def _ppoll():
    """libc's ``ppoll`` through ctypes (which releases the GIL for the call), or None."""
    global _libc_ppoll
    if _libc_ppoll is None:
        try:
            f = ctypes.CDLL(None, use_errno=True).ppoll
            f.argtypes = [ctypes.POINTER(_PollFd), ctypes.c_ulong, ctypes.POINTER(_Timespec),
                          ctypes.c_void_p]
            f.restype = ctypes.c_int
            _libc_ppoll = f
        except (OSError, AttributeError):  # pragma: no cover - not Linux
            _libc_ppoll = False
    return _libc_ppoll or None


def _fds() -> set:
    try:
        return {int(x) for x in os.listdir("/proc/self/fd")}
    except OSError:  # pragma: no cover - no procfs
        return set()


def _listener_socket(new_fds) -> Optional[int]:
    """The listener's socket among the descriptors its creation opened: iceoryx2's event is
    a Unix datagram socket bound to ``<root>/<prefix><id>.event`` (the binding does not
    expose it). None unless exactly one such socket is found (then the wait falls back to
    the listener's own ``timed_wait``)."""
    found = []
    for fd in new_fds:
        try:
            if not os.readlink(f"/proc/self/fd/{fd}").startswith("socket:"):
                continue
            s = socket.socket(fileno=os.dup(fd))
        except OSError:
            continue
        try:
            name = s.getsockname()
            if (s.family == socket.AF_UNIX and s.type == socket.SOCK_DGRAM
                    and isinstance(name, str) and name.endswith(".event")):
                found.append(fd)
        except OSError:
            pass
        finally:
            s.close()
    return found[0] if len(found) == 1 else None


class _Port:
    def __init__(self, payload: Type[T], cfg: ServiceConfig, node_name: str):
        self.payload_type = payload
        self.config = cfg
        self._node = _make_node(cfg, node_name)
        self._service = _open_service(self._node, cfg, payload)
        self._events = _open_event_service(self._node, cfg)
        self._port = None
        self._event_port = None  # the notifier (publisher) or listener (subscriber)
        self._listener_fd = None  # the listener's socket (subscriber)

    def close(self) -> None:
        """Releases the ports, the sample port and its event port (also done when the object
        is garbage collected). Idempotent."""
        self._listener_fd = None  # closed with the listener
        if self._port is not None:
            self._port.delete()
            self._port = None
        if self._event_port is not None:
            self._event_port.delete()
            self._event_port = None

    def _check_open(self) -> None:
        # the binding aborts the process (a Rust panic) on a released port: refuse instead
        if self._port is None or self._event_port is None:
            raise RuntimeError(f"{type(self).__name__} is closed")

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class SamplePublisher(_Port, Generic[T]):
    def __init__(self, payload: Type[T], cfg: ServiceConfig, node_name: str):
        super().__init__(payload, cfg, node_name)
        self._port = self._service.publisher_builder().create()
        self._event_port = self._events.notifier_builder().create()

    def publish(self, value: T) -> int:
        """Publishes a copy of ``value`` and signals it: ``loan_uninit`` → ``write_payload`` →
        ``send``, then ``notify`` on the event service beside the sample service (wakes every
        subscriber waiting in :meth:`LatestSubscriber.wait_for_signal`, Python or Rust).
        Returns the number of subscribers the sample was delivered to (0 is not an error:
        with ``history_size`` 1 a subscriber that connects later still gets it)."""
        if not isinstance(value, self.payload_type):
            raise TypeError(f"expected {self.payload_type.__name__}, got {type(value).__name__}")
        self._check_open()
        sample = self._port.loan_uninit()
        sample = sample.write_payload(value)
        delivered = sample.send()
        self._event_port.notify()
        return delivered


class LatestSubscriber(_Port, Generic[T]):
    def __init__(self, payload: Type[T], cfg: ServiceConfig, node_name: str):
        super().__init__(payload, cfg, node_name)
        self._port = self._service.subscriber_builder().create()
        before = _fds()
        self._event_port = self._events.listener_builder().create()
        self._listener_fd = _listener_socket(_fds() - before) if _ppoll() else None
        self.received = 0
        self.skipped = 0
        self.last_skipped = 0

    def wait_for_signal(self, timeout_s: float) -> bool:
        """Sleeps until a publisher signals a sample (:meth:`SamplePublisher.publish`, or the
        Rust ``publish``) or ``timeout_s`` seconds have passed; returns whether a signal came.
        The Rust ``wait_for_signal``'s semantics: every pending signal is consumed; a signal
        given before the call (a sample published since the last wait) returns at once, so a
        caller that drains with :meth:`latest` and waits only when it got nothing never misses
        a sample (a signal whose sample an earlier ``latest`` already took makes one wake-up
        that finds nothing); ``timeout_s`` <= 0 only looks (``try_wait``); ``math.inf`` waits
        without end (in practice). A signal to the process (EINTR) returns False early; Python runs its handler right after (Ctrl-C
        still raises KeyboardInterrupt). The wait blocks in the kernel with the GIL released
        (other threads run).

        As in Rust the wait is ``ppoll`` on the listener's socket with the timeout to the
        nanosecond, then a non-blocking drain of the listener (``try_wait``): the listener's
        own ``timed_wait`` sets ``SO_RCVTIMEO``, which Linux rounds up to whole scheduler
        ticks (a 0.1 ms or 1 ms wait took 8 ms here, 5 ms 12 ms). The binding does not expose
        the socket; it is found among the descriptors the listener's creation opened, and
        if that fails ``timed_wait`` is used (``uses_ppoll`` says which)."""
        self._check_open()
        try:
            timeout_s = float(timeout_s)
            if not timeout_s > 0:  # (NaN too)
                got = self._event_port.try_wait()
            elif self._listener_fd is not None:
                if not self._poll(min(timeout_s, _MAX_WAIT_S)):
                    return False
                got = self._event_port.try_wait()
            else:
                # the binding aborts the process on a duration it cannot convert (inf)
                timeout = iox2.Duration.from_secs_f64(min(timeout_s, _MAX_WAIT_S))
                got = self._event_port.timed_wait(timeout)
        except iox2.ListenerWaitError as e:
            if "InterruptSignal" in str(e):
                return False
            raise
        return len(got) > 0

    @property
    def uses_ppoll(self) -> bool:
        """Whether ``wait_for_signal`` polls the listener's socket (else ``timed_wait``)."""
        return self._listener_fd is not None

    def _poll(self, timeout_s: float) -> bool:
        """ppoll on the listener's socket: True when it is readable, False after the timeout
        or on a signal (EINTR)."""
        fds = _PollFd(self._listener_fd, _POLLIN, 0)
        sec = int(timeout_s)
        ts = _Timespec(sec, min(int((timeout_s - sec) * 1e9), 999_999_999))
        rc = _libc_ppoll(ctypes.byref(fds), 1, ctypes.byref(ts), None)
        if rc < 0:
            err = ctypes.get_errno()
            if err == errno.EINTR:
                return False
            raise OSError(err, f"ppoll on the listener's socket: {os.strerror(err)}")
        return rc > 0

    def _take(self) -> Optional[T]:
        if self._port is None:
            raise RuntimeError(f"{type(self).__name__} is closed")
        sample = self._port.receive()
        if sample is None:
            return None
        value = self.payload_type()
        ctypes.memmove(ctypes.addressof(value), sample.payload_ptr, ctypes.sizeof(value))
        sample.delete()
        self.received += 1
        return value

    def next_sample(self) -> Optional[T]:
        """The oldest queued sample (no skipping), or None."""
        return self._take()

    def latest(self) -> Optional[T]:
        """Drains the queue and returns the newest sample, or None if nothing new arrived."""
        newest, taken = None, 0
        while True:
            value = self._take()
            if value is None:
                break
            newest, taken = value, taken + 1
        self.last_skipped = max(taken - 1, 0)
        self.skipped += self.last_skipped
        return newest


class ContactStatePublisher(SamplePublisher[ContactState]):
    def __init__(self, cfg: Optional[ServiceConfig] = None):
        super().__init__(ContactState, cfg or ServiceConfig.contact_state(), "helicoid-py-contact-state-pub")


class ContactStateSubscriber(LatestSubscriber[ContactState]):
    def __init__(self, cfg: Optional[ServiceConfig] = None):
        super().__init__(ContactState, cfg or ServiceConfig.contact_state(), "helicoid-py-contact-state-sub")


class ContactStateV2Publisher(SamplePublisher[ContactStateV2]):
    """Publishes ``ContactStateV2`` (payload version 2: per-tick normal ranges and legs) on
    ``helicoid/contact_state_v2`` by default, with the same service settings and the same
    signal after every sample as :class:`ContactStatePublisher`."""

    def __init__(self, cfg: Optional[ServiceConfig] = None):
        super().__init__(ContactStateV2, cfg or ServiceConfig.contact_state_v2(), "helicoid-py-contact-state-v2-pub")


class ContactStateV2Subscriber(LatestSubscriber[ContactStateV2]):
    def __init__(self, cfg: Optional[ServiceConfig] = None):
        super().__init__(ContactStateV2, cfg or ServiceConfig.contact_state_v2(), "helicoid-py-contact-state-v2-sub")


class ForceSetpointsPublisher(SamplePublisher[ForceSetpoints]):
    def __init__(self, cfg: Optional[ServiceConfig] = None):
        super().__init__(ForceSetpoints, cfg or ServiceConfig.foot_forces(), "helicoid-py-foot-forces-pub")


class ForceSetpointsSubscriber(LatestSubscriber[ForceSetpoints]):
    def __init__(self, cfg: Optional[ServiceConfig] = None):
        super().__init__(ForceSetpoints, cfg or ServiceConfig.foot_forces(), "helicoid-py-foot-forces-sub")
