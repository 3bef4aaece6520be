"""Cross-checks helicoid-msgs' CDR against rosbags, an independent CDR implementation.

`target/release/examples/dump_cdr` (crate helicoid-msgs) prints fixed message samples as
JSON: each sample's values (keys in Rust struct field order) and its serialized payload as
RustDDS writes it (4-byte encapsulation header + little-endian CDR). Here the msg files of
ros/helicoid_msgs are registered into rosbags' ROS 2 Jazzy typestore (which brings the
std_msgs, geometry_msgs, diagnostic_msgs and visualization_msgs definitions independently of
the Rust code), the same messages are built from the values, serialised with rosbags and
compared byte for byte; the Rust bytes are also deserialised by rosbags and checked. The
field names and order (JSON keys) and the primitive type of every field (the sample's
`field_types`) are compared with the msg definitions too, since equal bytes alone cannot
tell, e.g., a small uint32 before padding from a uint16.

The same bytes are also decoded by rclpy (`rclpy.serialization.deserialize_message`) with the
helicoid_msgs type support that launch_scripts/setup_ros.sh built from these msg files into
the venv, i.e. as a ROS 2 subscriber decodes them, and helicoid's computed RIHS01 type hashes
are compared with the ones rosidl generated for that build.
"""

from __future__ import annotations

import json
import math
import shutil
import subprocess
from pathlib import Path
from typing import Any

import numpy
import pytest
from rosbags.interfaces import Nodetype
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

ROOT = Path(__file__).resolve().parents[1]
CRATE = ROOT / 'crates' / 'helicoid-msgs'
MSG_DIR = ROOT / 'ros' / 'helicoid_msgs' / 'msg'
DUMP = ROOT / 'target' / 'release' / 'examples' / 'dump_cdr'
STORE = Stores.ROS2_JAZZY

NUMPY_DTYPES = {
    'bool': numpy.bool_,
    'byte': numpy.uint8,
    'char': numpy.uint8,
    'int8': numpy.int8,
    'uint8': numpy.uint8,
    'int16': numpy.int16,
    'uint16': numpy.uint16,
    'int32': numpy.int32,
    'uint32': numpy.uint32,
    'int64': numpy.int64,
    'uint64': numpy.uint64,
    'float32': numpy.float32,
    'float64': numpy.float64,
}


def _dump_is_stale() -> bool:
    if not DUMP.exists():
        return True
    built = DUMP.stat().st_mtime
    sources = [CRATE / 'Cargo.toml', *CRATE.rglob('*.rs')]
    return any(p.stat().st_mtime > built for p in sources)


@pytest.fixture(scope='module')
def dump() -> dict[str, Any]:
    """Output of dump_cdr; (re)builds the example when missing or older than its sources."""
    if _dump_is_stale():
        cargo = shutil.which('cargo')
        if cargo is None:
            pytest.fail(f'{DUMP} is missing or stale and cargo is not on PATH')
        subprocess.run(
            [cargo, 'build', '--release', '-p', 'helicoid-msgs', '--examples'],
            cwd=ROOT,
            check=True,
            timeout=3600,
        )
    out = subprocess.run([str(DUMP)], check=True, capture_output=True, timeout=60).stdout
    return json.loads(out)


def msg_texts() -> dict[str, str]:
    """helicoid_msgs type name -> msg file text."""
    texts = {f'helicoid_msgs/msg/{p.stem}': p.read_text() for p in sorted(MSG_DIR.glob('*.msg'))}
    assert texts, f'no msg files in {MSG_DIR}'
    return texts


def make_typestore(texts: dict[str, str] | None = None):
    """A Jazzy typestore with the helicoid_msgs types (from `texts` or the msg files)."""
    store = get_typestore(STORE)
    types: dict[str, Any] = {}
    for name, text in (texts or msg_texts()).items():
        types.update(get_types_from_msg(text, name))
    store.register(types)
    return store


@pytest.fixture(scope='module')
def store():
    return make_typestore()


def build(store, typename: str, value: dict, *, seen: set[str] | None = None, check_order=True):
    """The rosbags message of type `typename` holding the JSON `value` of the Rust sample.

    With `check_order`, asserts that the JSON keys (the Rust struct fields, in declaration
    order) are the fields of the msg definition in the same order, for every nested type.
    """
    if seen is not None:
        seen.add(typename)
    fields = store.fielddefs[typename][1]
    if check_order:
        assert list(value) == [name for name, _ in fields], f'field order of {typename}'
    kwargs = {
        name: build_field(store, desc, value[name], seen=seen, check_order=check_order)
        for name, desc in fields
    }
    return store.types[typename](**kwargs)


def build_field(store, desc, value, *, seen, check_order):
    kind, detail = desc
    if kind == Nodetype.BASE:
        return value
    if kind == Nodetype.NAME:
        return build(store, detail, value, seen=seen, check_order=check_order)
    if kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
        sub, _ = detail
        if sub[0] == Nodetype.BASE and sub[1][0] != 'string':
            return numpy.array(value, dtype=NUMPY_DTYPES[sub[1][0]])
        return [build_field(store, sub, v, seen=seen, check_order=check_order) for v in value]
    raise AssertionError(f'unexpected field kind {desc!r}')


def same_float(a: float, b: float) -> bool:
    return a == b and math.copysign(1.0, a) == math.copysign(1.0, b)


def check_value(store, desc, got, want, path: str) -> None:
    """Asserts that the rosbags-decoded `got` equals the JSON `want`, exactly."""
    kind, detail = desc
    if kind == Nodetype.NAME:
        for name, sub in store.fielddefs[detail][1]:
            check_value(store, sub, getattr(got, name), want[name], f'{path}.{name}')
    elif kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
        sub, _ = detail
        assert len(got) == len(want), path
        for i, (g, w) in enumerate(zip(got, want)):
            check_value(store, sub, g, w, f'{path}[{i}]')
    else:
        typ = detail[0]
        if typ.startswith('float'):
            assert same_float(float(got), float(want)), f'{path}: {got!r} != {want!r}'
        elif typ == 'bool':
            assert bool(got) is want, f'{path}: {got!r} != {want!r}'
        elif typ == 'string':
            assert got == want, f'{path}: {got!r} != {want!r}'
        else:
            assert int(got) == want, f'{path}: {got!r} != {want!r}'


# ROS base types that are another name of a primitive (ROS 2: byte = octet, char = uint8).
BASE_ALIASES = {'byte': 'uint8', 'char': 'uint8'}


def check_types(store, typename: str, tree: dict, checked: set[tuple[str, str]]) -> None:
    """Asserts that the primitive types the Rust struct serialises (`tree`, from the sample's
    `field_types`) are the msg definition's, and records each (type, field) verified. A field
    of sequence type is verified once some sample has an element in it."""
    fields = store.fielddefs[typename][1]
    assert sorted(tree) == sorted(name for name, _ in fields), f'fields of {typename}'
    for name, desc in fields:
        if check_field_type(store, desc, tree[name], checked, f'{typename}.{name}'):
            checked.add((typename, name))


def check_field_type(store, desc, tree, checked, path: str) -> bool:
    kind, detail = desc
    if kind == Nodetype.BASE:
        want = BASE_ALIASES.get(detail[0], detail[0])
        assert tree == want, f'{path}: Rust serialises {tree!r}, the msg file says {want!r}'
        return True
    if kind == Nodetype.NAME:
        check_types(store, detail, tree, checked)
        return True
    assert isinstance(tree, list), f'{path}: Rust has no sequence here'
    sub, size = detail
    if kind == Nodetype.ARRAY:
        assert len(tree) == size, f'{path}: array of {len(tree)}, not {size}'
    for i, element in enumerate(tree):
        check_field_type(store, sub, element, checked, f'{path}[{i}]')
    return bool(tree)


def all_fields(store, typenames) -> set[tuple[str, str]]:
    return {(t, name) for t in typenames for name, _ in store.fielddefs[t][1]}


def sample_ids(dump_json) -> list[str]:
    return [s['name'] for s in dump_json['samples']]


def samples(dump_json) -> dict[str, dict]:
    return {s['name']: s for s in dump_json['samples']}


EXPECTED_SAMPLES = ['foot_forces', 'foot_forces_no_input', 'diagnostic_array', 'marker_array']


def test_dump_has_the_expected_samples(dump):
    assert sample_ids(dump) == EXPECTED_SAMPLES
    ff = samples(dump)['foot_forces']['value']
    assert len(ff['contacts']) == 3
    assert len({len(c['name']) for c in ff['contacts']}) == 3, 'names of different lengths'
    markers = samples(dump)['marker_array']['value']['markers']
    assert any(m['points'] and m['colors'] for m in markers)


@pytest.mark.parametrize('name', EXPECTED_SAMPLES)
def test_rust_bytes_equal_rosbags_bytes(dump, store, name):
    sample = samples(dump)[name]
    typename = sample['ros_type']
    rust = bytes.fromhex(sample['cdr_hex'])
    # Values are taken by field name; the field order is checked separately, so a different
    # order shows up here as different bytes.
    msg = build(store, typename, sample['value'], check_order=False)
    ours = bytes(store.serialize_cdr(msg, typename, little_endian=True))
    assert ours[:4] == bytes.fromhex(dump['encapsulation_header']) == b'\x00\x01\x00\x00'
    if ours != rust:
        first = next(
            (i for i, (a, b) in enumerate(zip(ours, rust)) if a != b), min(len(ours), len(rust))
        )
        pytest.fail(
            f'{typename}: rosbags {len(ours)} bytes, Rust {len(rust)} bytes, first difference '
            f'at offset {first}:\n rosbags {ours[first:first + 16].hex()}\n rust    '
            f'{rust[first:first + 16].hex()}'
        )


@pytest.mark.parametrize('name', EXPECTED_SAMPLES)
def test_rosbags_decodes_rust_bytes(dump, store, name):
    sample = samples(dump)[name]
    typename = sample['ros_type']
    rust = bytes.fromhex(sample['cdr_hex'])
    decoded = store.deserialize_cdr(rust, typename)
    check_value(store, (Nodetype.NAME, typename), decoded, sample['value'], typename)
    assert bytes(store.serialize_cdr(decoded, typename, little_endian=True)) == rust


def test_every_rust_type_is_a_ros_type_with_the_same_fields(dump, store):
    """Each Rust type exists in the typestore, has the DDS name ros2-client derives, and
    occurs in a sample; `build` checks that its fields are the msg file's, in order."""
    seen: set[str] = set()
    for sample in dump['samples']:
        build(store, sample['ros_type'], sample['value'], seen=seen)
    for entry in dump['types']:
        ros_type = entry['ros_type']
        assert ros_type in store.fielddefs, ros_type
        pkg, kind, name = ros_type.split('/')
        assert kind == 'msg'
        assert entry['dds_type'] == f'{pkg}::msg::dds_::{name}_'
        assert ros_type in seen, f'{ros_type} is in no sample'
    rust_types = {entry['ros_type'] for entry in dump['types']}
    assert seen <= rust_types, f'sample types without a Rust type: {seen - rust_types}'
    assert {f'helicoid_msgs/msg/{p.stem}' for p in MSG_DIR.glob('*.msg')} <= rust_types


def test_rust_field_types_match_the_msg_files(dump, store):
    """Equal bytes do not prove equal types (a small uint32 before padding encodes like a
    uint16), so the primitive type of every field of every type is compared as well."""
    checked: set[tuple[str, str]] = set()
    for sample in dump['samples']:
        check_types(store, sample['ros_type'], sample['field_types'], checked)
    missing = all_fields(store, [e['ros_type'] for e in dump['types']]) - checked
    assert not missing, f'fields no sample exercises: {sorted(missing)}'


def test_constants_match(dump, store):
    for typename, consts in dump['constants'].items():
        want = [(name, value) for name, _, value in store.fielddefs[typename][0]]
        assert list(consts.items()) == want, typename


def test_foot_forces_status_and_fallback_constants_are_uint8(store):
    consts = store.fielddefs['helicoid_msgs/msg/FootForces'][0]
    assert [(n, t) for n, t, _ in consts] == [
        (n, 'uint8')
        for n in (
            'STATUS_FAST_PATH',
            'STATUS_SOLVED',
            'STATUS_DEGRADED',
            'STATUS_TIMEOUT',
            'STATUS_INPUT_TIMEOUT',
            'STATUS_NO_INPUT',
            'STATUS_REJECTED_INPUT',
            'STATUS_SOLVER_FAILED',
            'FALLBACK_NONE',
            'FALLBACK_LAST_ITERATE',
            'FALLBACK_WARM',
            'FALLBACK_COLD',
        )
    ]


def test_contact_force_torque_fields(store):
    """Interface 0.2.0: per contact has_leg, joint_torques (3 doubles), torque_utilization,
    torque_limited, after friction_utilization; FootForces.fallback after status."""
    fields = dict(store.fielddefs['helicoid_msgs/msg/ContactForce'][1])
    names = list(fields)
    assert names[-5:] == ['friction_utilization', 'has_leg', 'joint_torques', 'torque_utilization',
                          'torque_limited']
    assert fields['joint_torques'] == (Nodetype.ARRAY, ((Nodetype.BASE, ('float64', 0)), 3))
    ff = [name for name, _ in store.fielddefs['helicoid_msgs/msg/FootForces'][1]]
    assert ff[ff.index('status') + 1] == 'fallback'
    assert 'version' not in names + ff, 'the interface version is the package version'
    assert '<version>0.2.0</version>' in (MSG_DIR.parent / 'package.xml').read_text()


def _rclpy_type(ros_type: str):
    import importlib

    pkg, kind, name = ros_type.split('/')
    return getattr(importlib.import_module(f'{pkg}.{kind}'), name)


def _check_rclpy_value(got, want, path: str) -> None:
    """The rclpy message `got` holds exactly the JSON `want` of the Rust sample."""
    if isinstance(want, dict):
        for name, w in want.items():
            _check_rclpy_value(getattr(got, name), w, f'{path}.{name}')
    elif isinstance(want, list):
        assert len(got) == len(want), path
        for i, (g, w) in enumerate(zip(got, want)):
            _check_rclpy_value(g, w, f'{path}[{i}]')
    elif isinstance(want, bool):
        assert got is want, f'{path}: {got!r} != {want!r}'
    elif isinstance(want, float):
        assert same_float(float(got), want), f'{path}: {got!r} != {want!r}'
    elif isinstance(got, bytes) and len(got) == 1:  # rclpy gives a `byte` field as bytes
        assert got[0] == want, f'{path}: {got!r} != {want!r}'
    else:
        assert got == want, f'{path}: {got!r} != {want!r}'


@pytest.mark.parametrize('name', EXPECTED_SAMPLES)
def test_rclpy_decodes_rust_bytes(dump, store, name):
    """rclpy with the rebuilt helicoid_msgs decodes the bytes RustDDS sends into exactly the
    values, and serialises the message back to bytes that hold the same values."""
    from rclpy.serialization import deserialize_message, serialize_message

    sample = samples(dump)[name]
    cls = _rclpy_type(sample['ros_type'])
    rust = bytes.fromhex(sample['cdr_hex'])
    msg = deserialize_message(rust, cls)
    _check_rclpy_value(msg, sample['value'], sample['ros_type'])
    # rclpy's own bytes: the same length (Fast DDS may pad to 4, and leaves its alignment
    # padding unset, so the bytes are compared through rosbags' decoding of them).
    back = bytes(serialize_message(msg))
    assert len(rust) <= len(back) <= len(rust) + 3
    decoded = store.deserialize_cdr(back[:len(rust)], sample['ros_type'])
    check_value(store, (Nodetype.NAME, sample['ros_type']), decoded, sample['value'], sample['ros_type'])


def test_foot_forces_torques_through_rclpy(dump):
    """The torque fields as a ROS 2 user reads them: float64[3] is a numpy array of 3."""
    from rclpy.serialization import deserialize_message

    from helicoid_msgs.msg import FootForces

    sample = samples(dump)['foot_forces']
    m = deserialize_message(bytes.fromhex(sample['cdr_hex']), FootForces)
    assert m.fallback == FootForces.FALLBACK_WARM and m.status == FootForces.STATUS_TIMEOUT
    c = m.contacts[0]
    assert c.has_leg and c.torque_limited
    assert len(c.joint_torques) == 3 and list(c.joint_torques) == sample['value']['contacts'][0]['joint_torques']
    assert not m.contacts[2].has_leg and list(m.contacts[2].joint_torques) == [0.0, 0.0, 0.0]


def test_type_hashes_equal_rosidls(dump):
    """helicoid's RIHS01 hashes (type_description.rs) of helicoid_msgs and of every other
    type it describes equal the ones rosidl generated (the installed type descriptions)."""
    import helicoid_ros

    ours = dump['type_hashes']
    for t in ('helicoid_msgs/msg/FootForces', 'helicoid_msgs/msg/ContactForce'):
        rosidl = helicoid_ros.type_hashes(t)
        for ref, h in rosidl.items():
            assert ours[ref] == h, ref
    compared = 0
    for t, h in ours.items():
        pkg, kind, name = t.split('/')
        base = name.rsplit('_', 1)[0] if kind == 'srv' and name.endswith(('_Request', '_Response', '_Event')) else name
        try:
            rosidl = helicoid_ros.type_hashes(f'{pkg}/{kind}/{base}')
        except FileNotFoundError:
            continue
        assert rosidl[t] == h, t
        compared += 1
    assert compared == len(ours), f'only {compared} of {len(ours)} hashes have a rosidl description'
    # The interface bump changed both hashes (0.1.0: 89e15825..., 17c83b6e...).
    assert ours['helicoid_msgs/msg/FootForces'] != 'RIHS01_89e158250c00a813c253da7aeb7b6bdad7a14f2db5e205c0e40fbb259fafec60'
    assert ours['helicoid_msgs/msg/ContactForce'] != 'RIHS01_17c83b6e7e5da3e8ba2a909803542ecfb332d8e75b9b1f49f31246890a3c36d7'



def swap_lines(text: str, a: str, b: str) -> str:
    lines = text.splitlines()
    ia, ib = lines.index(a), lines.index(b)
    lines[ia], lines[ib] = lines[ib], lines[ia]
    return '\n'.join(lines) + '\n'


@pytest.mark.parametrize(
    ('typename', 'line_a', 'line_b'),
    [
        ('helicoid_msgs/msg/ContactForce', 'float64 normal_force', 'float64 friction_utilization'),
        (
            'helicoid_msgs/msg/ContactForce',
            'geometry_msgs/Vector3 equilibrating',
            'geometry_msgs/Vector3 interaction',
        ),
        ('helicoid_msgs/msg/FootForces', 'float64 screw_pitch', 'float64 screw_magnitude'),
        ('helicoid_msgs/msg/ContactForce', 'bool has_leg', 'bool torque_limited'),
        ('helicoid_msgs/msg/ContactForce', 'float64 friction_utilization', 'float64 torque_utilization'),
        ('helicoid_msgs/msg/FootForces', 'uint8 status', 'uint8 fallback'),
        (
            'helicoid_msgs/msg/FootForces',
            'uint64 input_sequence',
            'builtin_interfaces/Time input_stamp',
        ),
    ],
)
def test_a_swapped_field_order_is_detected(dump, typename, line_a, line_b):
    """The checks above can fail: with two fields of a msg file swapped (even two of the same
    type), both the field order check and the byte comparison reject the Rust sample."""
    texts = msg_texts()
    texts[typename] = swap_lines(texts[typename], line_a, line_b)
    swapped = make_typestore(texts)
    sample = samples(dump)['foot_forces']
    with pytest.raises(AssertionError, match='field order'):
        build(swapped, sample['ros_type'], sample['value'])
    msg = build(swapped, sample['ros_type'], sample['value'], check_order=False)
    ours = bytes(swapped.serialize_cdr(msg, sample['ros_type'], little_endian=True))
    assert ours != bytes.fromhex(sample['cdr_hex'])


@pytest.mark.parametrize(
    ('typename', 'old', 'new'),
    [
        ('helicoid_msgs/msg/FootForces', 'uint32 iterations', 'uint16 iterations'),
        ('helicoid_msgs/msg/FootForces', 'uint32 iterations', 'int32 iterations'),
        ('helicoid_msgs/msg/ContactForce', 'float64 normal_force', 'float32 normal_force'),
        ('helicoid_msgs/msg/ContactForce', 'float64[3] joint_torques', 'float32[3] joint_torques'),
        ('helicoid_msgs/msg/ContactForce', 'float64[3] joint_torques', 'float64[4] joint_torques'),
    ],
)
def test_a_changed_field_type_is_detected(dump, typename, old, new):
    """The type check fails for a changed field type, even where the bytes cannot tell
    (uint16 vs uint32 holding 17, followed by padding, encode identically)."""
    texts = msg_texts()
    assert old in texts[typename]
    texts[typename] = texts[typename].replace(old, new)
    changed = make_typestore(texts)
    sample = samples(dump)['foot_forces']
    with pytest.raises(AssertionError, match='the msg file says|array of 3, not 4'):
        check_types(changed, sample['ros_type'], sample['field_types'], set())
