#!/usr/bin/env bash
# Runs every test of helicoid: rustfmt, clippy and rustdoc checks (a warning fails them), the
# Rust workspace (unit, property and integration tests, release profile) and the
# cross-process tests under tests/
# (Python: iceoryx2, Cyclone DDS and rclpy peers), in a virtual environment it creates
# (with ROS 2 Jazzy from PyPI and helicoid_msgs built into it, see setup_venv.sh; pytest runs
# with launch_scripts/ros_env.sh, so tests import rclpy and helicoid_msgs in-process),
# then a short bounded fuzz run of every libFuzzer target (FUZZ_SECONDS each,
# default 20; 0 skips it; launch_scripts/fuzz.sh runs longer ones). The fuzz targets'
# instrumented build runs at idle priority (SCHED_IDLE, else nice 19) in the background while
# the Rust and Python tests run (they mostly wait on events: the build takes the idle CPU,
# the tests keep theirs).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
FUZZ_SECONDS="${FUZZ_SECONDS:-20}"
export FUZZ_SANITIZER="${FUZZ_SANITIZER:-none}"
FUZZ_BUILD_PID=
FUZZ_BUILD_LOG="$ROOT/fuzz/build.log"
# The background build is a session of its own (setsid): on an early exit its whole group stops.
trap '[ -z "$FUZZ_BUILD_PID" ] || kill -- "-$FUZZ_BUILD_PID" 2>/dev/null || true' EXIT
echo "== checks: rustfmt, clippy (warnings are errors), rustdoc (warnings are errors) =="
cargo fmt --all --check
cargo clippy --release --workspace --all-targets --locked -- -D warnings
RUSTDOCFLAGS="-D warnings" cargo doc --release --workspace --no-deps --locked
echo "== cargo test (release) =="
cargo test --release --workspace --locked --no-run
if [ "$FUZZ_SECONDS" != 0 ]; then
    echo "== fuzz build, at idle priority in the background (log: fuzz/build.log) =="
    # SCHED_IDLE where the machine allows it (it runs only on a CPU nothing else wants), else
    # nice 19.
    LOW=(nice -n 19)
    chrt --idle 0 true 2>/dev/null && LOW=(chrt --idle 0 nice -n 19)
    setsid "${LOW[@]}" "$ROOT/launch_scripts/fuzz.sh" --build > "$FUZZ_BUILD_LOG" 2>&1 &
    FUZZ_BUILD_PID=$!
fi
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
if [ "$FUZZ_SECONDS" != 0 ]; then
    echo "== fuzz build: waiting for the background build =="
    set +e
    wait "$FUZZ_BUILD_PID"
    rc=$?
    set -e
    FUZZ_BUILD_PID=
    if [ $rc -ne 0 ]; then
        tail -50 "$FUZZ_BUILD_LOG" >&2
        echo "fuzz build FAILED (exit $rc; log: fuzz/build.log)" >&2
        exit $rc
    fi
    echo "== fuzz (${FUZZ_SECONDS} s per target) =="
    "$ROOT/launch_scripts/fuzz.sh" "$FUZZ_SECONDS"
fi
