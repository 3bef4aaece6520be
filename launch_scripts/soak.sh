#!/usr/bin/env bash
# Soak test of the node (not part of CI; tests/test_soak.py is the 60-second CI version):
# builds helicoid and the soak_publisher example, makes the venv, then runs
#   python -m helicoid_soak --duration 600 --out out/soak [options]
# Any option of `python -m helicoid_soak --help` may be given, e.g.
#   ./launch_scripts/soak.sh --duration 1800 --out out/soak30
# Exits 0 when every check passed, 1 when one failed (reasons printed), 2 on a setup error.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
cargo build --release --locked -p helicoid-node --bin helicoid --example soak_publisher
VENV="$("$ROOT/launch_scripts/setup_venv.sh")"
exec "$VENV/bin/python" -m helicoid_soak "$@"   # helicoid_soak: installed (editable) in the venv
