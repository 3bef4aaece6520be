"""Publishes a standing hexapod ContactState at a fixed rate.

    python -m helicoid_ipc.example_publisher --rate 1000 --seconds 5 \
        [--mass 4.4] [--service helicoid/contact_state] [--prefix IOX2_PREFIX]

(or `helicoid-example-publisher ...`; the venv's python, where launch_scripts/setup_venv.sh
installed python/ editable.)

Six feet at (±0.25, ±0.15, −0.12) and (0, ±0.2, −0.12) m, normals +z, wrench (0, 0, m g);
``sequence`` counts from 1, ``stamp_ns`` is ``time.monotonic_ns()``. Ctrl-C stops it.
"""

from __future__ import annotations

import argparse
import sys
import time

from .contact_state import DEFAULT_CONTACT_STATE_SERVICE, ContactState, ServiceConfig
from .transport import ContactStatePublisher


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rate", type=float, default=1000.0, help="Hz")
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--mass", type=float, default=4.4, help="kg")
    ap.add_argument("--service", default=DEFAULT_CONTACT_STATE_SERVICE)
    ap.add_argument("--prefix", default=None, help="iceoryx2 global prefix")
    args = ap.parse_args(argv)
    if not args.rate > 0:
        ap.error("--rate must be > 0")

    cfg = ServiceConfig(service_name=args.service, prefix=args.prefix)
    state = ContactState.standing_hexapod(args.mass)
    period_ns = int(1e9 / args.rate)
    sent = 0
    with ContactStatePublisher(cfg) as pub:
        start = time.monotonic_ns()
        end = start + int(args.seconds * 1e9)
        next_ns = start
        try:
            while time.monotonic_ns() < end:
                state.sequence += 1
                state.stamp_ns = time.monotonic_ns()
                pub.publish(state)
                sent += 1
                next_ns += period_ns
                delay = next_ns - time.monotonic_ns()
                if delay > 0:
                    time.sleep(delay / 1e9)
        except KeyboardInterrupt:
            pass
        elapsed = (time.monotonic_ns() - start) / 1e9
    print(f"example_publisher: sent {sent} samples in {elapsed:.3f} s on {args.service!r}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
