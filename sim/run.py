#!/usr/bin/env python3
"""Entry point of the reference simulator: `python sim/run.py --help` (the same as
`helicoid-sim`). Run it with the venv's python: launch_scripts/setup_venv.sh
sim/requirements.txt installs helicoid_sim and the clients of python/ there (editable)."""
import sys

from helicoid_sim.cli import main

if __name__ == "__main__":
    sys.exit(main())
