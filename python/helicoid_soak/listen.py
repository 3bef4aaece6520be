"""The soak test's DDS listener: Cyclone DDS (an independent DDS stack) on the node's
`/diagnostics` and `/foot_forces`, loopback only.

    python -m helicoid_soak.listen --domain D --out FILE

Writes JSON lines to FILE (flushed each): one per `/diagnostics` message,
`{"kind": "diag", "t": wall s, "stamp": header stamp s, "level": {...}, "values": {...}}`
with the key/value pairs of the loop and allocator statuses (numbers parsed), and one per
second for `/foot_forces`, `{"kind": "ff", "t": ..., "n": received in that second, "total": ...,
"by_status": {...}}`; on SIGTERM/SIGINT a last `{"kind": "end", ...}` line with the totals,
then exit 0.

At 1 kHz, decoding every FootForces into Python objects costs about 30 % of a core on the
2-core development machine, which would compete with the node under test. The listener
therefore takes the serialised samples (`cyclonedds._clayer.ddspy_take`, what
`DataReader.take` calls before it deserialises) and reads only the status byte from the CDR;
every 1000th sample is also fully decoded and its status compared ("decode_mismatches" in
the last line).
"""

import argparse
import json
import signal
import sys
import time

from cyclonedds.core import DDSException, InstanceState, Policy, Qos, SampleState, ViewState
from cyclonedds.internal import InvalidSample
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

from helicoid_dds import STATUS_NAMES, DiagnosticArray, FootForces, dds_topic_name, participant


def _number(v: str):
    """A diagnostic value: int, float, bool, or the string itself ("-" for not finite)."""
    for conv in (int, float):
        try:
            return conv(v)
        except ValueError:
            pass
    return {'true': True, 'false': False}.get(v, v)


try:  # private, but what DataReader.take itself calls
    from cyclonedds._clayer import ddspy_take
except ImportError:  # another cyclonedds version: decode everything instead
    ddspy_take = None

_ANY = SampleState.Any | ViewState.Any | InstanceState.Any


def take_serialized(reader, n: int) -> list:
    """Up to n valid samples of `reader`, still serialised (bytes, with the CDR header)."""
    ret = ddspy_take(reader._ref, _ANY, n)
    if isinstance(ret, int):
        raise DDSException(ret, 'ddspy_take')
    return [data for data, info in ret if info.valid_data]


def foot_forces_status(data: bytes) -> int:
    """The status byte of a serialised FootForces: after the 4-byte encapsulation header come
    header.stamp (8 bytes), header.frame_id (uint32 length incl. NUL, then the bytes), padding
    to 8, input_sequence (8), input_stamp (8), status (1); offsets relative to the data."""
    order = 'little' if data[1] & 1 else 'big'
    n = int.from_bytes(data[4 + 8:4 + 12], order)
    pos = (12 + n + 7) & ~7
    return data[4 + pos + 16]


def diag_record(msg) -> dict:
    """A DiagnosticArray as {"stamp", "level": {status name: level}, "values": {key: value}};
    keys of the allocator status are its status names, so they do not clash with the loop's."""
    values = {}
    levels = {}
    for st in msg.status:
        levels[st.name] = int(st.level)
        for kv in st.values:
            values[kv.key] = _number(kv.value)
    stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
    return {'stamp': stamp, 'level': levels, 'values': values}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog='python -m helicoid_soak.listen', description=__doc__.splitlines()[0])
    p.add_argument('--domain', type=int, required=True, help='DDS domain id')
    p.add_argument('--out', required=True, help='JSON lines file to write')
    a = p.parse_args(argv)
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))

    dp = participant(a.domain)
    qos = Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(1000), Policy.Durability.Volatile)
    diag = DataReader(dp, Topic(dp, dds_topic_name('/diagnostics'), DiagnosticArray), qos=qos)
    ff = DataReader(dp, Topic(dp, dds_topic_name('/foot_forces'), FootForces), qos=qos)
    total = 0
    per_second = 0
    by_status = {name: 0 for name in STATUS_NAMES.values()}
    diags = 0
    checked = mismatches = 0
    with open(a.out, 'w', buffering=1) as out:
        print(json.dumps({'kind': 'ready', 't': time.time()}), file=out)
        next_report = time.monotonic() + 1.0
        while not stop:
            got = 0
            if ddspy_take is not None:
                codes = []
                for data in take_serialized(ff, 256):
                    code = foot_forces_status(data)
                    if (total + len(codes)) % 1000 == 0:
                        checked += 1
                        mismatches += FootForces.deserialize(data).status != code
                    codes.append(code)
            else:
                codes = [s.status for s in ff.take(N=256) if not isinstance(s, InvalidSample)]
            for code in codes:
                name = STATUS_NAMES.get(code, 'unknown')
                by_status[name] = by_status.get(name, 0) + 1
            got = len(codes)
            total += got
            per_second += got
            for s in diag.take(N=16):
                if isinstance(s, InvalidSample):
                    continue
                diags += 1
                print(json.dumps({'kind': 'diag', 't': time.time(), **diag_record(s)}), file=out)
            now = time.monotonic()
            if now >= next_report:
                print(json.dumps({'kind': 'ff', 't': time.time(), 'n': per_second, 'total': total,
                                  'by_status': by_status}), file=out)
                per_second = 0
                next_report += 1.0
                if next_report < now:
                    next_report = now + 1.0
            if got == 0:
                time.sleep(0.005)
        print(json.dumps({'kind': 'end', 't': time.time(), 'total': total, 'by_status': by_status,
                          'diagnostics': diags, 'decode_checked': checked,
                          'decode_mismatches': mismatches, 'raw_take': ddspy_take is not None}), file=out)
    return 0


if __name__ == '__main__':
    sys.exit(main())
