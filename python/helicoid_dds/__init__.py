"""Cyclone DDS (Python, PyPI `cyclonedds` 11) definitions of the messages helicoid publishes
over ROS 2 DDS, for subscribers that have no ROS installation, and tests.

RustDDS (the DDS under helicoid's ros2-client) sends no XTypes type information, so the
types must be known statically: each class below is the ROS 2 type's DDS mapping, fields in
`.msg` order, `@annotate.final` (plain CDR, no DHEADER) dataclass, with the ROS 2 DDS type name
(`pkg::msg::dds_::Name_`). A ROS topic `/foot_forces` is the DDS topic `rt/foot_forces`.

    from helicoid_dds import FootForces, participant, dds_topic_name
    dp = participant(0)                                 # loopback-only, see LOOPBACK_XML
    topic = Topic(dp, dds_topic_name('/foot_forces'), FootForces)

`python -m helicoid_dds.subscribe_foot_forces --count 10` prints messages as JSON (domain: ROS_DOMAIN_ID).
"""

import math
import os
from dataclasses import dataclass
import tempfile
import typing

import cyclonedds.idl.annotations as annotate
import cyclonedds.idl.types as types
from cyclonedds.idl import IdlStruct

__all__ = [
    'Time', 'Duration', 'Header', 'ColorRGBA', 'Point', 'Vector3', 'Quaternion', 'Pose',
    'Wrench', 'ContactForce', 'FootForces', 'KeyValue', 'DiagnosticStatus', 'DiagnosticArray',
    'CompressedImage', 'UVCoordinate', 'MeshFile', 'Marker', 'MarkerArray', 'Log', 'Clock',
    'MESSAGE_TYPES', 'STATUS_NAMES', 'LOOPBACK_XML', 'loopback_config_file', 'participant',
    'dds_topic_name', 'to_dict', 'from_dict',
]


# builtin_interfaces
@dataclass
@annotate.final
class Time(IdlStruct, typename='builtin_interfaces::msg::dds_::Time_'):
    sec: types.int32
    nanosec: types.uint32


@dataclass
@annotate.final
class Duration(IdlStruct, typename='builtin_interfaces::msg::dds_::Duration_'):
    sec: types.int32
    nanosec: types.uint32


# std_msgs
@dataclass
@annotate.final
class Header(IdlStruct, typename='std_msgs::msg::dds_::Header_'):
    stamp: Time
    frame_id: str


@dataclass
@annotate.final
class ColorRGBA(IdlStruct, typename='std_msgs::msg::dds_::ColorRGBA_'):
    r: types.float32
    g: types.float32
    b: types.float32
    a: types.float32


# geometry_msgs
@dataclass
@annotate.final
class Point(IdlStruct, typename='geometry_msgs::msg::dds_::Point_'):
    x: types.float64
    y: types.float64
    z: types.float64


@dataclass
@annotate.final
class Vector3(IdlStruct, typename='geometry_msgs::msg::dds_::Vector3_'):
    x: types.float64
    y: types.float64
    z: types.float64


@dataclass
@annotate.final
class Quaternion(IdlStruct, typename='geometry_msgs::msg::dds_::Quaternion_'):
    x: types.float64
    y: types.float64
    z: types.float64
    w: types.float64


@dataclass
@annotate.final
class Pose(IdlStruct, typename='geometry_msgs::msg::dds_::Pose_'):
    position: Point
    orientation: Quaternion


@dataclass
@annotate.final
class Wrench(IdlStruct, typename='geometry_msgs::msg::dds_::Wrench_'):
    force: Vector3
    torque: Vector3


# helicoid_msgs (ros/helicoid_msgs/msg/*.msg)
@dataclass
@annotate.final
class ContactForce(IdlStruct, typename='helicoid_msgs::msg::dds_::ContactForce_'):
    name: str
    position: Point
    force: Vector3
    equilibrating: Vector3
    interaction: Vector3
    in_contact: bool
    normal_force: types.float64
    friction_utilization: types.float64
    has_leg: bool
    joint_torques: types.array[types.float64, 3]
    torque_utilization: types.float64
    torque_limited: bool


@dataclass
@annotate.final
class FootForces(IdlStruct, typename='helicoid_msgs::msg::dds_::FootForces_'):
    header: Header
    input_sequence: types.uint64
    input_stamp: Time
    status: types.uint8
    fallback: types.uint8
    contacts: types.sequence[ContactForce]
    residual: Wrench
    iterations: types.uint32
    solve_time_us: types.float64
    screw_axis_direction: Vector3
    screw_axis_point: Point
    screw_pitch: types.float64
    screw_magnitude: types.float64
    screw_translation: bool


#: FootForces.status values (the STATUS_* constants of FootForces.msg), by code.
STATUS_NAMES = {
    0: 'fast_path',
    1: 'solved',
    2: 'degraded',
    3: 'timeout',
    4: 'input_timeout',
    5: 'no_input',
    6: 'rejected_input',
    7: 'solver_failed',
}

#: FootForces.fallback values (the FALLBACK_* constants of FootForces.msg), by code.
FALLBACK_NAMES = {
    0: 'none',
    1: 'last_iterate',
    2: 'warm',
    3: 'cold',
}


# diagnostic_msgs
@dataclass
@annotate.final
class KeyValue(IdlStruct, typename='diagnostic_msgs::msg::dds_::KeyValue_'):
    key: str
    value: str


@dataclass
@annotate.final
class DiagnosticStatus(IdlStruct, typename='diagnostic_msgs::msg::dds_::DiagnosticStatus_'):
    level: types.uint8  # byte: OK 0, WARN 1, ERROR 2, STALE 3
    name: str
    message: str
    hardware_id: str
    values: types.sequence[KeyValue]


@dataclass
@annotate.final
class DiagnosticArray(IdlStruct, typename='diagnostic_msgs::msg::dds_::DiagnosticArray_'):
    header: Header
    status: types.sequence[DiagnosticStatus]


# sensor_msgs / visualization_msgs (Jazzy)
@dataclass
@annotate.final
class CompressedImage(IdlStruct, typename='sensor_msgs::msg::dds_::CompressedImage_'):
    header: Header
    format: str
    data: types.sequence[types.uint8]


@dataclass
@annotate.final
class UVCoordinate(IdlStruct, typename='visualization_msgs::msg::dds_::UVCoordinate_'):
    u: types.float32
    v: types.float32


@dataclass
@annotate.final
class MeshFile(IdlStruct, typename='visualization_msgs::msg::dds_::MeshFile_'):
    filename: str
    data: types.sequence[types.uint8]


@dataclass
@annotate.final
class Marker(IdlStruct, typename='visualization_msgs::msg::dds_::Marker_'):
    header: Header
    ns: str
    id: types.int32
    type: types.int32
    action: types.int32
    pose: Pose
    scale: Vector3
    color: ColorRGBA
    lifetime: Duration
    frame_locked: bool
    points: types.sequence[Point]
    colors: types.sequence[ColorRGBA]
    texture_resource: str
    texture: CompressedImage
    uv_coordinates: types.sequence[UVCoordinate]
    text: str
    mesh_resource: str
    mesh_file: MeshFile
    mesh_use_embedded_materials: bool


@dataclass
@annotate.final
class MarkerArray(IdlStruct, typename='visualization_msgs::msg::dds_::MarkerArray_'):
    markers: types.sequence[Marker]


# rcl_interfaces
@dataclass
@annotate.final
class Log(IdlStruct, typename='rcl_interfaces::msg::dds_::Log_'):
    stamp: Time
    level: types.uint8  # DEBUG 10, INFO 20, WARN 30, ERROR 40, FATAL 50
    name: str
    msg: str
    file: str
    function: str
    line: types.uint32


# rosgraph_msgs: simulated time, the ROS topic /clock (the reference simulator publishes it)
@dataclass
@annotate.final
class Clock(IdlStruct, typename='rosgraph_msgs::msg::dds_::Clock_'):
    clock: Time


#: Short names of the message types, for command lines.
MESSAGE_TYPES = {
    'foot_forces': FootForces,
    'diagnostics': DiagnosticArray,
    'markers': MarkerArray,
    'rosout': Log,
}

#: Cyclone DDS configuration keeping a participant on the loopback interface, unicast
#: discovery to 127.0.0.1 (works with RustDDS participants on the same host).
LOOPBACK_XML = (
    '<CycloneDDS xmlns="https://cdds.io/config"><Domain id="any"><General><Interfaces>'
    '<NetworkInterface name="lo"/></Interfaces><AllowMulticast>false</AllowMulticast>'
    '</General><Discovery><ParticipantIndex>auto</ParticipantIndex><Peers>'
    '<Peer address="127.0.0.1"/></Peers></Discovery></Domain></CycloneDDS>'
)


def loopback_config_file(directory: typing.Optional[str] = None) -> str:
    """Writes LOOPBACK_XML to a new file and returns its CYCLONEDDS_URI (`file://...`).

    Set `os.environ['CYCLONEDDS_URI']` to it before the process creates its first
    participant (or pass it in the environment of a child process)."""
    fd, path = tempfile.mkstemp(prefix='helicoid_cyclonedds_', suffix='.xml', dir=directory)
    with os.fdopen(fd, 'w') as f:
        f.write(LOOPBACK_XML)
    return 'file://' + path


_domains: dict = {}


def participant(domain_id: int, loopback: bool = True):
    """A DomainParticipant on `domain_id`; with `loopback`, its domain is created first with
    LOOPBACK_XML (kept alive for the life of the process)."""
    from cyclonedds.domain import Domain, DomainParticipant

    if loopback and domain_id not in _domains:
        _domains[domain_id] = Domain(domain_id, config=LOOPBACK_XML)
    return DomainParticipant(domain_id)


def dds_topic_name(ros_topic: str) -> str:
    """The DDS topic of an absolute ROS 2 topic: `/foot_forces` -> `rt/foot_forces`."""
    if not ros_topic.startswith('/'):
        raise ValueError(f'{ros_topic!r}: give an absolute ROS topic name')
    return 'rt' + ros_topic


def to_dict(value):
    """A decoded sample as plain JSON-able data: structs as dicts (fields in .msg order),
    sequences as lists; non-finite floats as strings ('nan', 'inf', '-inf')."""
    if isinstance(value, IdlStruct):
        return {name: to_dict(getattr(value, name)) for name in type(value).__annotations__}
    if isinstance(value, (list, tuple)):
        return [to_dict(v) for v in value]
    if isinstance(value, (bytes, bytearray)):
        return list(value)
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return value


def from_dict(cls, value):
    """The message of type `cls` (a class above) holding the plain data `value`, as
    `to_dict` gives it (structs as dicts by field name, sequences as lists)."""
    hints = typing.get_type_hints(cls, include_extras=True)
    return cls(**{name: _from_plain(hints[name], value[name]) for name in cls.__annotations__})


def _from_plain(hint, value):
    if isinstance(hint, type) and issubclass(hint, IdlStruct):
        return from_dict(hint, value)
    if typing.get_origin(hint) is typing.Annotated:
        meta = typing.get_args(hint)[1]
        if isinstance(meta, types.sequence):
            return [_from_plain(meta.subtype, v) for v in value]
        if isinstance(meta, str) and meta.startswith('float'):
            return float(value)
    return value
