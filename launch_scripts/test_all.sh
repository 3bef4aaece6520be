#!/usr/bin/env bash
# Runs every test of helicoid: rustfmt, clippy and rustdoc checks (a warning fails them), the
# Rust workspace (unit, property and integration tests, release profile) and the
# cross-process tests under tests/
# (Python: iceoryx2, Cyclone DDS and rclpy peers), in a virtual environment it creates
# (with ROS 2 Jazzy from PyPI and helicoid_msgs built into it, see setup_venv.sh; pytest runs
# with launch_scripts/ros_env.sh, so tests import rclpy and helicoid_msgs in-process),
# then a short bounded fuzz run of every libFuzzer target (FUZZ_SECONDS each,
# default 20; 0 skips it; launch_scripts/fuzz.sh runs longer ones).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
echo "== checks: rustfmt, clippy (warnings are errors), rustdoc (warnings are errors) =="
cargo fmt --all --check
cargo clippy --release --workspace --all-targets --locked -- -D warnings
RUSTDOCFLAGS="-D warnings" cargo doc --release --workspace --no-deps --locked
echo "== cargo test (release) =="
cargo test --release --workspace --locked
echo "== cross-process tests =="
EXTRA=()
[ -f "$ROOT/sim/requirements.txt" ] && EXTRA+=("$ROOT/sim/requirements.txt")
VENV="$("$ROOT/launch_scripts/setup_venv.sh" "${EXTRA[@]}")"
source "$ROOT/launch_scripts/ros_env.sh" "$VENV"
cargo build --release --locked --workspace --bins --examples
set +e
"$VENV/bin/python" -m pytest -q tests
rc=$?
set -e
# pytest exits 5 when it collects nothing: that is not a pass.
[ $rc -eq 0 ] || exit $rc
FUZZ_SECONDS="${FUZZ_SECONDS:-20}"
if [ "$FUZZ_SECONDS" != 0 ]; then
    echo "== fuzz (${FUZZ_SECONDS} s per target) =="
    FUZZ_SANITIZER="${FUZZ_SANITIZER:-none}" "$ROOT/launch_scripts/fuzz.sh" "$FUZZ_SECONDS"
fi
