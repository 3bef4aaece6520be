#!/usr/bin/env python3
"""Entry point of the reference simulator: `python sim/run.py --help`."""
import os
import sys

_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, _HERE)
sys.path.insert(0, os.path.join(os.path.dirname(_HERE), "python"))

from helicoid_sim.cli import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
