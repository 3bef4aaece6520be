"""Prints helicoid's ROS 2 messages as JSON lines, with Cyclone DDS and no ROS installation.

    python -m helicoid_dds.subscribe_foot_forces --domain 0 --count 10
    python -m helicoid_dds.subscribe_foot_forces --type diagnostics --topic /diagnostics

One line per received sample: the decoded message (fields in .msg order); FootForces lines
also carry "status_name". Exits 0 after --count samples (or, with --until-status, after the
first FootForces with that status), 1 when --timeout seconds pass first (the samples received
so far are printed), 2 on bad arguments. Run from the repository's
`python/` directory or with it on PYTHONPATH.
"""

import argparse
import json
import sys
import time

from cyclonedds.core import Policy, Qos
from cyclonedds.internal import InvalidSample
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

from . import MESSAGE_TYPES, STATUS_NAMES, dds_topic_name, participant, to_dict

DEFAULT_TOPICS = {
    'foot_forces': '/foot_forces',
    'diagnostics': '/diagnostics',
    'markers': '/helicoid/markers',
    'rosout': '/rosout',
}


def reader_qos(reliable: bool, transient_local: bool = False, depth: int = 1000) -> Qos:
    """Reader QoS: best effort (matches every writer) or reliable; keep last `depth`."""
    policies = [
        Policy.Reliability.Reliable(duration(seconds=1))
        if reliable
        else Policy.Reliability.BestEffort,
        Policy.History.KeepLast(depth),
        Policy.Durability.TransientLocal if transient_local else Policy.Durability.Volatile,
    ]
    return Qos(*policies)


def receive(domain: int, kind: str = 'foot_forces', topic: str = None, count: int = 10,
            timeout: float = 30.0, reliable: bool = False, loopback: bool = True,
            until_status: str = None):
    """Yields up to `count` decoded samples (dicts) of `kind` from `topic`, for at most
    `timeout` seconds; with `until_status` (a FootForces status name such as
    'input_timeout'), stops after the first sample with that status."""
    typ = MESSAGE_TYPES[kind]
    dp = participant(domain, loopback=loopback)
    t = Topic(dp, dds_topic_name(topic or DEFAULT_TOPICS[kind]), typ)
    # /rosout is transient local (late joiners get the newest record).
    reader = DataReader(dp, t, qos=reader_qos(reliable or kind == 'rosout',
                                              transient_local=kind == 'rosout'))
    deadline = time.monotonic() + timeout
    got = 0
    while got < count and time.monotonic() < deadline:
        samples = reader.take(N=64)
        if not samples:
            time.sleep(0.002)
            continue
        for s in samples:
            if isinstance(s, InvalidSample):  # a writer went away (unregister/dispose)
                continue
            d = to_dict(s)
            if kind == 'foot_forces':
                d['status_name'] = STATUS_NAMES.get(d['status'], 'unknown')
            yield d
            got += 1
            if got >= count or (until_status and d.get('status_name') == until_status):
                return


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog='python -m helicoid_dds.subscribe_foot_forces',
                                description=__doc__.splitlines()[0])
    p.add_argument('--domain', type=int, default=0, help='DDS domain id (default 0)')
    p.add_argument('--count', type=int, default=10, help='samples to print (default 10)')
    p.add_argument('--type', dest='kind', choices=sorted(MESSAGE_TYPES), default='foot_forces',
                   help='message type (default foot_forces)')
    p.add_argument('--topic', default=None,
                   help='absolute ROS topic (default: /foot_forces, /diagnostics, '
                        '/helicoid/markers or /rosout by --type)')
    p.add_argument('--timeout', type=float, default=30.0, help='give up after this many s')
    p.add_argument('--reliable', action='store_true',
                   help='reliable reader (matches reliable writers only)')
    p.add_argument('--until-status', choices=sorted(STATUS_NAMES.values()), default=None,
                   help='exit 0 after the first FootForces with this status')
    p.add_argument('--no-loopback', action='store_true',
                   help='use the default Cyclone configuration (CYCLONEDDS_URI) instead of '
                        'loopback-only')
    a = p.parse_args(argv)
    if a.count < 1 or a.timeout <= 0 or not 0 <= a.domain <= 232:
        p.error('--count >= 1, --timeout > 0, --domain in 0..232')
    if a.until_status and a.kind != 'foot_forces':
        p.error('--until-status needs --type foot_forces')
    got = 0
    done = False
    for d in receive(a.domain, a.kind, a.topic, a.count, a.timeout, a.reliable,
                     loopback=not a.no_loopback, until_status=a.until_status):
        print(json.dumps(d), flush=True)
        got += 1
        done = a.until_status is not None and d.get('status_name') == a.until_status
    if got < a.count and not done:
        print(f'subscribe_foot_forces: {got} of {a.count} samples within {a.timeout} s',
              file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
