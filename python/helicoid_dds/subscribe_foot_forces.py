"""Prints helicoid's ROS 2 messages as JSON lines, with Cyclone DDS and no ROS installation.

    python -m helicoid_dds.subscribe_foot_forces --count 10        # or: helicoid-subscribe
    python -m helicoid_dds.subscribe_foot_forces --type diagnostics --topic /diagnostics

One stdout line per received sample: the decoded message (fields in .msg order); FootForces
lines also carry "status_name". The DDS domain is --domain, else ROS_DOMAIN_ID, else 0 (as
the node's). A node that has had no input yet answers every tick with status no_input and
zero forces: those samples are not printed (nor counted) unless --all is given; instead one
line on stderr says that the node is up and waiting for its first input. Exits 0 after
--count samples (or, with --until-status, after the first FootForces with that status), 1
when --timeout seconds pass first (the samples received so far are printed, and stderr says
whether anything arrived), 2 on bad arguments. Run it with the venv's python, where
launch_scripts/setup_venv.sh installed python/ (editable).
"""

import argparse
import json
import os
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


NO_INPUT = 'no_input'


def default_domain(environ=None) -> int:
    """The DDS domain the node uses when its config sets none: ROS_DOMAIN_ID, else 0.
    Raises ValueError when ROS_DOMAIN_ID is set but not an integer."""
    value = (os.environ if environ is None else environ).get('ROS_DOMAIN_ID', '').strip()
    return int(value) if value else 0


def receive(domain: int, kind: str = 'foot_forces', topic: str = None, count: int = 10,
            timeout: float = 30.0, reliable: bool = False, loopback: bool = True,
            until_status: str = None, skip_no_input: bool = False, on_no_input=None):
    """Yields up to `count` decoded samples (dicts) of `kind` from `topic`, for at most
    `timeout` seconds; with `until_status` (a FootForces status name such as
    'input_timeout'), stops after the first sample with that status. With `skip_no_input`,
    FootForces samples of status no_input are neither yielded nor counted: each goes to
    `on_no_input(sample)` instead, when given."""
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
                if skip_no_input and d['status_name'] == NO_INPUT:
                    if on_no_input is not None:
                        on_no_input(d)
                    continue
            yield d
            got += 1
            if got >= count or (until_status and d.get('status_name') == until_status):
                return


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog='python -m helicoid_dds.subscribe_foot_forces',
                                description=__doc__.splitlines()[0])
    p.add_argument('--domain', type=int, default=None,
                   help='DDS domain id (default: ROS_DOMAIN_ID, else 0, like the node)')
    p.add_argument('--count', type=int, default=10, help='samples to print (default 10)')
    p.add_argument('--all', action='store_true',
                   help='also print (and count) the no_input FootForces a node sends before '
                        'its first input (zero forces); by default one stderr line says the '
                        'node is up and waiting')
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
    if a.domain is None:
        try:
            a.domain = default_domain()
        except ValueError:
            p.error(f'ROS_DOMAIN_ID={os.environ["ROS_DOMAIN_ID"]!r} is not a domain id: '
                    'set it to 0..232 or give --domain')
    if a.count < 1 or a.timeout <= 0 or not 0 <= a.domain <= 232:
        p.error('--count >= 1, --timeout > 0, --domain in 0..232 (ROS_DOMAIN_ID without --domain)')
    if a.until_status and a.kind != 'foot_forces':
        p.error('--until-status needs --type foot_forces')
    topic = a.topic or DEFAULT_TOPICS[a.kind]
    where = f'{topic} on DDS domain {a.domain}' + ('' if a.no_loopback else ' (loopback only)')
    print(f'subscribe_foot_forces: listening to {where}', file=sys.stderr, flush=True)
    skip = a.kind == 'foot_forces' and not a.all and a.until_status != NO_INPUT
    waiting = False  # in a run of no_input samples (said once per run)
    no_input = 0  # no_input samples skipped

    def on_no_input(_sample):
        nonlocal waiting, no_input
        no_input += 1
        if not waiting:
            waiting = True
            print(f'subscribe_foot_forces: node up, waiting for its first input (status '
                  f'{NO_INPUT}, zero forces; --all prints these)', file=sys.stderr, flush=True)

    got = 0
    done = False
    for d in receive(a.domain, a.kind, a.topic, a.count, a.timeout, a.reliable,
                     loopback=not a.no_loopback, until_status=a.until_status,
                     skip_no_input=skip, on_no_input=on_no_input):
        waiting = False
        print(json.dumps(d), flush=True)
        got += 1
        done = a.until_status is not None and d.get('status_name') == a.until_status
    if got < a.count and not done:
        if no_input and not got:
            why = (f'; the node answered {no_input} times with {NO_INPUT} only: nothing '
                   'publishes its contact state (ipc.prefix / service name)?')
        elif not got:
            why = f'; nothing arrived on {where}: is the node running, on this domain?'
        else:
            why = ''
        print(f'subscribe_foot_forces: {got} of {a.count} samples within {a.timeout} s{why}',
              file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
