"""Publishers and subscribers of helicoid's payloads over the PyPI ``iceoryx2`` binding (0.10).

Same service settings as the Rust crate (see ``contact_state.ServiceConfig``). ``publish`` is
``loan_uninit`` → ``write_payload`` (one memmove of the ctypes structure into shared memory) →
``send``; no serialisation. Receiving copies the payload out of shared memory and releases the
sample at once.
"""

from __future__ import annotations

import ctypes
from typing import Generic, Optional, Type, TypeVar

import iceoryx2 as iox2

from .contact_state import (
    ENABLE_SAFE_OVERFLOW,
    MAX_NODES,
    SUBSCRIBER_MAX_BORROWED_SAMPLES,
    ContactState,
    ForceSetpoints,
    ServiceConfig,
)

T = TypeVar("T", bound=ctypes.Structure)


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


class _Port:
    def __init__(self, payload: Type[T], cfg: ServiceConfig, node_name: str):
        self.payload_type = payload
        self.config = cfg
        self._node = _make_node(cfg, node_name)
        self._service = _open_service(self._node, cfg, payload)
        self._port = None

    def close(self) -> None:
        """Releases the port (also done when the object is garbage collected)."""
        if self._port is not None:
            self._port.delete()
            self._port = None

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class SamplePublisher(_Port, Generic[T]):
    def __init__(self, payload: Type[T], cfg: ServiceConfig, node_name: str):
        super().__init__(payload, cfg, node_name)
        self._port = self._service.publisher_builder().create()

    def publish(self, value: T) -> int:
        """Publishes a copy of ``value``; returns the number of subscribers reached."""
        if not isinstance(value, self.payload_type):
            raise TypeError(f"expected {self.payload_type.__name__}, got {type(value).__name__}")
        sample = self._port.loan_uninit()
        sample = sample.write_payload(value)
        return sample.send()


class LatestSubscriber(_Port, Generic[T]):
    def __init__(self, payload: Type[T], cfg: ServiceConfig, node_name: str):
        super().__init__(payload, cfg, node_name)
        self._port = self._service.subscriber_builder().create()
        self.received = 0
        self.skipped = 0
        self.last_skipped = 0

    def _take(self) -> Optional[T]:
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


class ForceSetpointsPublisher(SamplePublisher[ForceSetpoints]):
    def __init__(self, cfg: Optional[ServiceConfig] = None):
        super().__init__(ForceSetpoints, cfg or ServiceConfig.foot_forces(), "helicoid-py-foot-forces-pub")


class ForceSetpointsSubscriber(LatestSubscriber[ForceSetpoints]):
    def __init__(self, cfg: Optional[ServiceConfig] = None):
        super().__init__(ForceSetpoints, cfg or ServiceConfig.foot_forces(), "helicoid-py-foot-forces-sub")
