"""helicoid's ROS 2 publisher thread (crates/helicoid-node/src/ros) against Cyclone DDS, an
independent DDS implementation (PyPI cyclonedds, python/helicoid_dds).

The Rust side is `target/release/examples/ros_publish_fixture`: RosOutput alone, fed
synthetic TickResults through its triple buffer, on a loopback-only participant. Its values
are a formula of the tick (see the example's doc comment), recomputed here. Each test uses
its own DDS domain (helicoid_testing.dds_domain) and the loopback Cyclone
configuration. Every wait is bounded; spawned processes are always stopped (SIGTERM, then
SIGKILL).

Run: .venv/bin/python -m pytest -q tests/test_ros_cyclone.py
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import helicoid_dds as hd
from cyclonedds.internal import InvalidSample
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from helicoid_dds.subscribe_foot_forces import reader_qos
from helicoid_testing import dds_domain, timing_bound

REPO = Path(__file__).resolve().parents[1]

EXAMPLES = REPO / 'target' / 'release' / 'examples'
FIXTURE = EXAMPLES / 'ros_publish_fixture'
DUMP = EXAMPLES / 'dump_cdr'
BUILD_TIMEOUT_S = 3600

LEGS = ['left_front', 'rf', 'lh_leg', 'right_hind']
STATUS_SOLVED = 1
STATUS_INPUT_TIMEOUT = 4



def _stale(binary: Path, sources: list[Path]) -> bool:
    if not binary.exists():
        return True
    built = binary.stat().st_mtime
    return any(p.stat().st_mtime > built for p in sources if p.exists())


def _sources(*crates: str) -> list[Path]:
    files: list[Path] = []
    for c in crates:
        d = REPO / 'crates' / c
        files.append(d / 'Cargo.toml')
        for sub in ('src', 'examples'):
            files += list((d / sub).rglob('*.rs'))
    return files


def _cargo_build(*args: str) -> None:
    cargo = shutil.which('cargo')
    if cargo is None:
        pytest.fail('a Rust example is missing or stale and cargo is not on PATH')
    subprocess.run([cargo, 'build', '--release', *args], cwd=REPO, check=True,
                   timeout=BUILD_TIMEOUT_S)


@pytest.fixture(scope='session')
def fixture_bin() -> str:
    """The ros_publish_fixture example, (re)built when missing or older than its sources."""
    if _stale(FIXTURE, _sources('helicoid-node', 'helicoid-msgs')):
        _cargo_build('-p', 'helicoid-node', '--example', 'ros_publish_fixture')
    assert FIXTURE.exists()
    return str(FIXTURE)


@pytest.fixture(scope='session')
def dump_json() -> dict:
    if _stale(DUMP, _sources('helicoid-msgs')):
        _cargo_build('-p', 'helicoid-msgs', '--example', 'dump_cdr')
    out = subprocess.run([str(DUMP)], check=True, capture_output=True, timeout=60).stdout
    return json.loads(out)


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=5)


@contextlib.contextmanager
def spawn(args: list[str], **kw):
    """A child process (stdout and stderr piped unless given), always stopped on exit."""
    kw.setdefault('stdout', subprocess.PIPE)
    kw.setdefault('stderr', subprocess.PIPE)
    proc = subprocess.Popen(args, text=True, **kw)
    try:
        yield proc
    finally:
        _stop(proc)


# The fixture's synthetic values (crates/helicoid-node/examples/ros_publish_fixture.rs).
def expected_contact(k: int, i: int) -> dict:
    fi = float(i)
    stance = (k + i) % 4 != 0
    zero = {'x': 0.0, 'y': 0.0, 'z': 0.0}
    c = {
        'name': LEGS[i],
        'position': {'x': 0.3 - 0.2 * fi, 'y': 0.15 * fi, 'z': -0.4},
        'force': dict(zero),
        'equilibrating': dict(zero),
        'interaction': dict(zero),
        'in_contact': stance,
        'normal_force': 0.0,
        'friction_utilization': 0.0,
        'has_leg': i % 2 == 0,
        'joint_torques': [0.0, 0.0, 0.0],
        'torque_utilization': 0.0,
        'torque_limited': False,
    }
    if stance:
        f = {'x': 0.5 + fi, 'y': -0.25 * fi, 'z': 20.0 + fi + k / 1000.0}
        e = {'x': 0.5, 'y': 0.0, 'z': 20.0 + fi}
        c.update(
            force=f,
            equilibrating=e,
            interaction={a: f[a] - e[a] for a in 'xyz'},
            normal_force=f['z'],
            friction_utilization=0.01 * fi,
        )
        if c['has_leg']:  # J = 0.1 I: tau = -0.1 F; limits 5 N m (leg 0), 2 N m (leg 2)
            tau = [-0.1 * f[a] for a in 'xyz']
            util = max(abs(t) for t in tau) / (5.0 if i == 0 else 2.0)
            c.update(joint_torques=tau, torque_utilization=util, torque_limited=util >= 1.0 - 1e-6)
    return c


def expected_foot_forces(k: int) -> dict:
    wall = 1_700_000_000_000_000_000 + k * 1_000_000
    stamp = k * 1_000_000 + 7
    return {
        'header': {'stamp': {'sec': wall // 10**9, 'nanosec': wall % 10**9},
                   'frame_id': 'base_link'},
        'input_sequence': k,
        'input_stamp': {'sec': stamp // 10**9, 'nanosec': stamp % 10**9},
        'status': STATUS_SOLVED,
        'fallback': 0,
        'contacts': [expected_contact(k, i) for i in range(len(LEGS))],
        'residual': {'force': {'x': 0.0, 'y': 0.0, 'z': 1e-9},
                     'torque': {'x': 0.0, 'y': 0.0, 'z': -1e-9}},
        'iterations': k % 50,
        'solve_time_us': k / 100.0,
        'screw_axis_direction': {'x': 0.0, 'y': 0.0, 'z': 1.0},
        'screw_axis_point': {'x': 0.05, 'y': 0.0, 'z': 0.0},
        'screw_pitch': 0.01,
        'screw_magnitude': 2.0,
        'screw_translation': False,
    }


def expected_final(k: int) -> dict:
    """The last message: tick k = N + 1, input_timeout, forces zero, a translation."""
    m = expected_foot_forces(k)
    m['status'] = STATUS_INPUT_TIMEOUT
    for c in m['contacts']:
        for f in ('force', 'equilibrating', 'interaction'):
            c[f] = {'x': 0.0, 'y': 0.0, 'z': 0.0}
        c['normal_force'] = 0.0
        c['friction_utilization'] = 0.0
        c.update(joint_torques=[0.0, 0.0, 0.0], torque_utilization=0.0, torque_limited=False)
    m.update(screw_axis_point={'x': 0.0, 'y': 0.0, 'z': 0.0}, screw_pitch=0.0,
             screw_magnitude=0.0, screw_translation=True)
    return m


def fixture_args(binary: str, domain: int, *, rate: float, seconds: float, wait: float,
                 qos: str = 'best_effort', log: str = '') -> list[str]:
    args = [binary, '--domain', str(domain), '--rate', str(rate), '--seconds', str(seconds),
            '--wait-seconds', str(wait), '--qos', qos]
    if log:
        args += ['--log', log]
    return args


def _json_lines(text: str) -> list[dict]:
    return [json.loads(line) for line in text.splitlines() if line.startswith('{')]


def test_cyclone_decodes_foot_forces_diagnostics_markers_and_rosout(fixture_bin):
    """Best-effort /foot_forces at 500 Hz plus the side topics, read in this process."""
    domain = dds_domain()
    dp = hd.participant(domain)
    readers = {}
    for kind, ros_topic in [('foot_forces', '/foot_forces'), ('diagnostics', '/diagnostics'),
                            ('markers', '/helicoid/markers'), ('rosout', '/rosout')]:
        typ = hd.MESSAGE_TYPES[kind]
        topic = Topic(dp, hd.dds_topic_name(ros_topic), typ)
        qos = reader_qos(reliable=kind == 'rosout', transient_local=kind == 'rosout',
                         depth=1000 if kind == 'foot_forces' else 100)
        readers[kind] = DataReader(dp, topic, qos=qos)
    got: dict[str, list] = {k: [] for k in readers}

    def drain():
        for kind, r in readers.items():
            for s in r.take(N=1000):
                if not isinstance(s, InvalidSample):
                    got[kind].append(hd.to_dict(s))

    rate, seconds = 500.0, 3.0
    ticks = int(rate * seconds)
    start = time.monotonic()
    with spawn(fixture_args(fixture_bin, domain, rate=rate, seconds=seconds, wait=1.0,
                            log='hello from the fixture')) as proc:
        deadline = start + 30
        while proc.poll() is None and time.monotonic() < deadline:
            drain()
            time.sleep(0.002)
        assert proc.poll() is not None, 'the fixture did not finish within 30 s'
        out, err = proc.communicate(timeout=10)
        assert proc.returncode == 0, err[-4000:]
    end = time.monotonic() + 1.0
    while time.monotonic() < end:
        drain()
        time.sleep(0.01)
    events = _json_lines(out)
    assert events[0]['event'] == 'started' and events[-1]['event'] == 'done', out
    done = events[-1]
    assert done['publish_errors'] == 0
    assert done['ticks'] == ticks

    ff = got['foot_forces']
    # Discovery takes well under the fixture's 1 s head start, so on a quiet machine nearly
    # every tick is published (the thread polls at ~1 kHz) and received (Python may drop a
    # few); on a busy one the publisher thread skips ticks (the triple buffer keeps the newest):
    # a throughput figure. What arrives is asserted below, whatever its number.
    timing_bound(len(ff) >= 0.5 * ticks, f'{len(ff)} FootForces of {ticks} ticks')
    assert len(ff) >= 2, f'{len(ff)} FootForces of {ticks} ticks'
    seqs = [m['input_sequence'] for m in ff]
    assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs)
    for m in ff:
        k = m['input_sequence']
        want = expected_final(k) if k == ticks + 1 else expected_foot_forces(k)
        assert m == want, f'tick {k}'
        # Swing contacts carry nothing.
        for c in m['contacts']:
            if not c['in_contact']:
                assert c['force'] == {'x': 0.0, 'y': 0.0, 'z': 0.0}

    diags = got['diagnostics']
    assert diags, 'no DiagnosticArray on /diagnostics'
    last = diags[-1]
    assert [s['name'] for s in last['status']] == ['helicoid: loop', 'helicoid: allocator']
    loop = {kv['key']: kv['value'] for kv in last['status'][0]['values']}
    for key in ('ticks', 'overruns', 'wakeup latency p50 (µs)', 'wakeup latency p99.9 (µs)',
                'compute time max (µs)', 'rate (Hz)', 'SCHED_FIFO', 'publish errors'):
        assert key in loop, key
    assert loop['rate (Hz)'] == '500.000'
    assert all(s['level'] in (0, 1, 2) for d in diags for s in d['status'])
    assert all(s['hardware_id'] == '/helicoid' for s in last['status'])
    # While the loop ticks and solves, the loop status is OK; after the final answer
    # (input_timeout) it is WARN.
    running = [d for d in diags if int({kv['key']: kv['value']
                                         for kv in d['status'][0]['values']}['ticks']) > 0]
    ok = [d for d in running if d['status'][0]['level'] == 0]
    assert ok, [d['status'][0]['message'] for d in running]
    for d in running:
        if d['status'][0]['level'] != 0:
            assert 'input_timeout' in d['status'][0]['message'], d['status'][0]
    alloc = {kv['key']: kv['value'] for kv in ok[-1]['status'][1]['values']}
    assert int(alloc['solved']) > 0 and alloc['last status'] == 'solved'

    markers = got['markers']
    assert markers, 'no MarkerArray on the markers topic'
    for arr in markers:
        for mk in arr['markers']:
            assert mk['header']['frame_id'] == 'base_link'
    # Arrays drawn from a solved tick (the final answer is a translation: no axis).
    full = [a for a in markers
            if any(m['ns'] == 'helicoid/screw_axis' and m['action'] == 0 for m in a['markers'])]
    assert full, 'no marker array with a screw axis'
    arr = full[-1]['markers']
    arrows = [m for m in arr if m['ns'] == 'helicoid/forces' and m['action'] == 0]
    cones = [m for m in arr if m['ns'] == 'helicoid/friction_cones' and m['action'] == 0]
    axis = [m for m in arr if m['ns'] == 'helicoid/screw_axis' and m['action'] == 0]
    assert len(arrows) == 3 and all(m['type'] == 0 and len(m['points']) == 2 for m in arrows)
    assert len(cones) == 3 and all(m['type'] == 11 and len(m['points']) % 3 == 0
                                   for m in cones)
    assert len(axis) == 1 and axis[0]['type'] == 5 and len(axis[0]['points']) == 2
    # Stance rotates between ticks, so some contact went to swing: its markers are DELETEd.
    assert any(m['action'] == 2 for a in markers for m in a['markers'])

    logs = [entry for entry in got['rosout'] if entry['msg'].startswith('hello from the fixture')]
    assert logs, f'no /rosout record of ours among {len(got["rosout"])}'
    assert logs[-1]['level'] == 20 and logs[-1]['name'] == 'helicoid'
    assert logs[-1]['file'].endswith('ros_publish_fixture.rs')


def test_reliable_foot_forces_through_the_cli_subscriber(fixture_bin, tmp_path):
    """Reliable /foot_forces: every message after the first arrives in order, the last is
    the final input_timeout answer; read by `python -m helicoid_dds.subscribe_foot_forces`."""
    domain = dds_domain()
    rate, seconds = 200.0, 2.0
    ticks = int(rate * seconds)
    cli = [sys.executable, '-m', 'helicoid_dds.subscribe_foot_forces', '--domain', str(domain),
           '--count', '100000', '--timeout', '30', '--reliable', '--until-status',
           'input_timeout']
    # The subscriber writes to a file: a full pipe would stall it, and its reader's
    # history (keep last 100) would then drop samples.
    sub_out_path = tmp_path / 'subscriber.jsonl'
    sub_err_path = tmp_path / 'subscriber.err'
    with open(sub_out_path, 'w') as sub_out_f, open(sub_err_path, 'w') as sub_err_f, \
            spawn(cli, stdout=sub_out_f, stderr=sub_err_f) as sub:
        time.sleep(1.0)  # the subscriber's participant exists before the publisher starts
        with spawn(fixture_args(fixture_bin, domain, rate=rate, seconds=seconds, wait=1.0,
                                qos='reliable')) as pub:
            out, err = pub.communicate(timeout=30)
            assert pub.returncode == 0, err[-4000:]
        sub.wait(timeout=30)
        assert sub.returncode == 0, sub_err_path.read_text()[-4000:]
    sub_out = sub_out_path.read_text()
    done = _json_lines(out)[-1]
    assert done['publish_errors'] == 0
    msgs = _json_lines(sub_out)
    # How many ticks the publisher thread sent is a throughput figure (it skips ticks on a
    # busy machine: 114 of 400 beside two CPU hogs); that every one it sent after the match
    # arrived, in order, is asserted below.
    timing_bound(len(msgs) >= 0.5 * ticks, f'{len(msgs)} of {ticks} ticks sent and received')
    assert len(msgs) >= 2, f'{len(msgs)} of {ticks}'
    seqs = [m['input_sequence'] for m in msgs]
    assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs), 'reordered or duplicated'
    assert seqs[-1] == ticks + 1
    # The publisher thread sends the newest result when it wakes, so on a busy machine it
    # may skip ticks (the triple buffer keeps only the newest); what it sends after the
    # match must all arrive. With the fixture's 1 s head start the first tick is matched.
    if seqs[0] == 1:
        assert len(msgs) == done['foot_forces'], 'a reliable sample was lost'
    for m in msgs[:-1]:
        assert m['status_name'] == 'solved'
        del m['status_name']
        assert m == expected_foot_forces(m['input_sequence'])
    final = msgs[-1]
    assert final['status_name'] == 'input_timeout'
    del final['status_name']
    assert final == expected_final(ticks + 1)


def test_python_types_serialise_like_the_rust_structs(dump_json):
    """helicoid_dds's IdlStructs give the same CDR bytes as helicoid-msgs (dump_cdr) and
    decode them back to the same values: no wrong field, order or type."""
    types = {
        'helicoid_msgs/msg/FootForces': hd.FootForces,
        'diagnostic_msgs/msg/DiagnosticArray': hd.DiagnosticArray,
        'visualization_msgs/msg/MarkerArray': hd.MarkerArray,
    }
    seen = set()
    for sample in dump_json['samples']:
        cls = types[sample['ros_type']]
        seen.add(sample['ros_type'])
        rust = bytes.fromhex(sample['cdr_hex'])
        ours = hd.from_dict(cls, sample['value']).serialize()
        assert ours == rust, sample['name']
        assert hd.to_dict(cls.deserialize(rust)) == sample['value'], sample['name']
    assert seen == set(types)
    names = {n: v for n, v in dump_json['constants']['helicoid_msgs/msg/FootForces'].items()}
    for prefix, table in (('STATUS_', hd.STATUS_NAMES), ('FALLBACK_', hd.FALLBACK_NAMES)):
        got = {v: n[len(prefix):].lower() for n, v in names.items() if n.startswith(prefix)}
        assert got == table, prefix
    assert len(names) == len(hd.STATUS_NAMES) + len(hd.FALLBACK_NAMES)


def test_cli_rejects_bad_arguments():
    for bad in (['--count', '0'], ['--domain', '300'], ['--type', 'diagnostics',
                                                        '--until-status', 'solved']):
        r = subprocess.run([sys.executable, '-m', 'helicoid_dds.subscribe_foot_forces', *bad],
                           capture_output=True, text=True, timeout=30)
        assert r.returncode == 2, (bad, r.stderr)
    # Without --domain the domain is ROS_DOMAIN_ID's, checked the same way.
    for bad in ('300', 'x'):
        r = subprocess.run([sys.executable, '-m', 'helicoid_dds.subscribe_foot_forces'],
                           env=dict(os.environ, ROS_DOMAIN_ID=bad),
                           capture_output=True, text=True, timeout=30)
        assert r.returncode == 2 and 'ROS_DOMAIN_ID' in r.stderr, (bad, r.stderr)


def test_loopback_config_file_holds_the_xml(tmp_path):
    uri = hd.loopback_config_file(str(tmp_path))
    assert uri.startswith('file://')
    assert Path(uri[len('file://'):]).read_text() == hd.LOOPBACK_XML
    assert hd.dds_topic_name('/foot_forces') == 'rt/foot_forces'
    with pytest.raises(ValueError):
        hd.dds_topic_name('foot_forces')
