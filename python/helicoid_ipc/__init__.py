"""Python side of helicoid's iceoryx2 shared-memory interface.

* ``contact_state``: ctypes structures ``ContactSample``, ``ContactState``, ``ContactSampleV2``,
  ``ContactStateV2`` (payload version 2: per-tick normal ranges, leg Jacobians and joint-torque
  limits), ``ForceSetpoints`` with the exact layout and iceoryx2 type names of ``crates/helicoid-ipc``, and the service
  settings (``ServiceConfig``) every opener must use.
* ``transport``: ``ContactStatePublisher`` / ``ContactStateSubscriber`` /
  ``ContactStateV2Publisher`` / ``ContactStateV2Subscriber`` /
  ``ForceSetpointsPublisher`` / ``ForceSetpointsSubscriber`` over the PyPI ``iceoryx2``
  binding (imported lazily, so the structures work without it).
* ``files``: ``prefix_files`` / ``remove_prefix_files``, what an iceoryx2 prefix left on the
  machine.

Example::

    from helicoid_ipc import ContactState, ContactStatePublisher, ServiceConfig
    pub = ContactStatePublisher(ServiceConfig.contact_state())
    s = ContactState.standing_hexapod(4.4)
    s.sequence = 1
    s.stamp_now()
    pub.publish(s)

Version 2 (its own service, ``helicoid/contact_state_v2``)::

    from helicoid_ipc import ContactStateV2, ContactStateV2Publisher
    pub = ContactStateV2Publisher()  # ServiceConfig.contact_state_v2()
    s = ContactStateV2.standing_hexapod(4.4)
    s.set_normal_range(2, (0.0, 5.0))  # N, this tick only
    s.set_leg(2, [[0.0, 0.1, 0.0], [0.1, 0.0, 0.0], [0.0, 0.0, 0.1]], [5.0, 5.0, 5.0])
    s.sequence = 1
    s.stamp_now()
    pub.publish(s)
"""

from . import contact_state as _contact_state
from .contact_state import *  # noqa: F401,F403
from .files import prefix_files, remove_prefix_files

__all__ = list(_contact_state.__all__) + ["prefix_files", "remove_prefix_files"]

_TRANSPORT = (
    "ContactStatePublisher",
    "ContactStateSubscriber",
    "ContactStateV2Publisher",
    "ContactStateV2Subscriber",
    "ForceSetpointsPublisher",
    "ForceSetpointsSubscriber",
    "SamplePublisher",
    "LatestSubscriber",
)
__all__ += list(_TRANSPORT)


def __getattr__(name):
    if name in _TRANSPORT:
        from . import transport

        return getattr(transport, name)
    raise AttributeError(f"module 'helicoid_ipc' has no attribute {name!r}")
