"""python -m helicoid_ros [check|prefix|hashes TYPE...] (see __init__.py)."""
import sys

from helicoid_ros import _main

try:
    sys.exit(_main(sys.argv[1:]))
except RuntimeError as e:
    print(f"helicoid_ros: {e}", file=sys.stderr)
    sys.exit(1)
