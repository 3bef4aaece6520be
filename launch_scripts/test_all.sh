#!/usr/bin/env bash
# Runs every test of helicoid: rustfmt, clippy and rustdoc checks (a warning fails them), the
# Rust workspace (unit, property and integration tests, release profile) and the
# cross-process tests under tests/
# (Python: iceoryx2, Cyclone DDS and rclpy peers), in a virtual environment it creates
# (with ROS 2 Jazzy from PyPI and helicoid_msgs built into it, see setup_venv.sh; pytest runs
# with launch_scripts/ros_env.sh, so tests import rclpy and helicoid_msgs in-process),
# then a short bounded fuzz run of every libFuzzer target (FUZZ_SECONDS each,
# default 20; 0 skips it; launch_scripts/fuzz.sh runs longer ones).
#
# What runs beside what (docs/testing.md, "Where the time goes"): the venv is made in the
# background from the start (mostly downloads); the Python test files run on PYTEST_WORKERS
# pytest-xdist workers (default 3: most tests wait on events, and every test has its own DDS
# domain, iceoryx2 prefix and folder, helicoid_testing.dds_domain); the fuzz targets'
# instrumented build runs at idle priority (SCHED_IDLE, else nice 19) in the background from
# the start: it takes the CPU the other steps leave (downloads, links, tests waiting on events).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
FUZZ_SECONDS="${FUZZ_SECONDS:-20}"
export FUZZ_SANITIZER="${FUZZ_SANITIZER:-none}"
PYTEST_WORKERS="${PYTEST_WORKERS:-3}"
FUZZ_BUILD_PID=
VENV_PID=
FUZZ_BUILD_LOG="$ROOT/fuzz/build.log"
mkdir -p "$ROOT/target"
VENV_LOG="$ROOT/target/setup_venv.log"
# The background jobs are sessions of their own (setsid): on an early exit their groups stop.
trap 'for p in $FUZZ_BUILD_PID $VENV_PID; do kill -- "-$p" 2>/dev/null || true; done' EXIT
echo "== venv: launch_scripts/setup_venv.sh in the background (log: target/setup_venv.log) =="
EXTRA=()
[ -f "$ROOT/sim/requirements.txt" ] && EXTRA+=("$ROOT/sim/requirements.txt")
setsid "$ROOT/launch_scripts/setup_venv.sh" "${EXTRA[@]}" > "$VENV_LOG.path" 2> "$VENV_LOG" &
VENV_PID=$!
if [ "$FUZZ_SECONDS" != 0 ]; then
    echo "== fuzz build, at idle priority in the background (log: fuzz/build.log) =="
    # SCHED_IDLE where the machine allows it (it runs only on a CPU nothing else wants), else
    # nice 19.
    LOW=(nice -n 19)
    chrt --idle 0 true 2>/dev/null && LOW=(chrt --idle 0 nice -n 19)
    setsid "${LOW[@]}" "$ROOT/launch_scripts/fuzz.sh" --build > "$FUZZ_BUILD_LOG" 2>&1 &
    FUZZ_BUILD_PID=$!
fi
echo "== checks: rustfmt, clippy (warnings are errors), rustdoc (warnings are errors) =="
cargo fmt --all --check
cargo clippy --release --workspace --all-targets --locked -- -D warnings
RUSTDOCFLAGS="-D warnings" cargo doc --release --workspace --no-deps --locked
echo "== cargo test (release) =="
cargo test --release --workspace --locked --no-run
cargo test --release --workspace --locked
echo "== cross-process tests =="
set +e
wait "$VENV_PID"
rc=$?
set -e
VENV_PID=
if [ $rc -ne 0 ]; then
    cat "$VENV_LOG" >&2
    echo "venv setup FAILED (exit $rc; log: target/setup_venv.log)" >&2
    exit $rc
fi
VENV="$(cat "$VENV_LOG.path")"
source "$ROOT/launch_scripts/ros_env.sh" "$VENV"
cargo build --release --locked --workspace --bins --examples
set +e
"$VENV/bin/python" -m pytest -q -n "$PYTEST_WORKERS" --dist loadfile tests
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
