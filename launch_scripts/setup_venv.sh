#!/usr/bin/env bash
# Creates (once) the Python virtual environment used by the cross-process tests
# and the reference simulator: .venv at the repository root.
# Re-running is cheap: it only installs what tests/requirements.txt lists and is missing.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${HELICOID_VENV:-$ROOT/.venv}"
PY="${PYTHON:-python3}"
if [ ! -x "$VENV/bin/python" ]; then
    echo "setup_venv: creating $VENV" >&2
    "$PY" -m venv "$VENV"
    "$VENV/bin/python" -m pip install --quiet --upgrade pip
fi
REQS=("$ROOT/tests/requirements.txt")
for extra in "$@"; do REQS+=("$extra"); done
STAMP="$VENV/.helicoid-reqs"
WANT="$(cat "${REQS[@]}" | sha256sum | cut -d' ' -f1)"
if [ ! -f "$STAMP" ] || [ "$(cat "$STAMP")" != "$WANT" ]; then
    args=()
    for r in "${REQS[@]}"; do args+=(-r "$r"); done
    "$VENV/bin/python" -m pip install --quiet "${args[@]}"
    echo "$WANT" > "$STAMP"
fi
echo "$VENV"
