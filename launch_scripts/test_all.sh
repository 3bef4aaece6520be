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
T0=$SECONDS
# A step's heading with the minutes since the start (docs/testing.md: where the time goes).
step() { printf '== [%d:%02d] %s ==\n' $(((SECONDS - T0) / 60)) $(((SECONDS - T0) % 60)) "$*"; }
# Lifts the background job whose process group is $1 back to normal priority: the main line
# now waits for it, and at idle priority a machine busy with other work would starve it (a
# CPU hog at normal priority leaves SCHED_IDLE nothing). Twice, for the processes its cargo
# started meanwhile (they inherit cargo's lifted priority after that). Warns when refused.
normal_priority() {
    local p refused=0
    for _ in 1 2; do
        for p in $(pgrep -g "$1"); do
            chrt --other -p 0 "$p" 2>/dev/null || refused=1
            renice -n 0 -p "$p" >/dev/null 2>&1 || refused=1
        done
    done
    [ $refused = 0 ] || echo "test_all: the fuzz build's priority could not be lifted: it stays low" >&2
}
# Waits for the background job $1 (log $2, named $3); when it failed, shows the log's end and
# exits with its code.
await_job() {
    local rc=0
    wait "$1" || rc=$?
    if [ $rc -ne 0 ]; then
        tail -50 "$2" >&2
        echo "$3 FAILED (exit $rc; log: ${2#"$ROOT"/})" >&2
        exit $rc
    fi
}
FUZZ_BUILD_LOG="$ROOT/fuzz/build.log"
mkdir -p "$ROOT/target"
VENV_LOG="$ROOT/target/setup_venv.log"
# The background jobs are sessions of their own (setsid): on an early exit their groups stop.
trap 'for p in $FUZZ_BUILD_PID $VENV_PID; do kill -- "-$p" 2>/dev/null || true; done' EXIT
step "venv: launch_scripts/setup_venv.sh in the background (log: target/setup_venv.log)"
EXTRA=()
[ -f "$ROOT/sim/requirements.txt" ] && EXTRA+=("$ROOT/sim/requirements.txt")
setsid "$ROOT/launch_scripts/setup_venv.sh" "${EXTRA[@]}" > "$VENV_LOG.path" 2> "$VENV_LOG" &
VENV_PID=$!
if [ "$FUZZ_SECONDS" != 0 ]; then
    step "fuzz build, at idle priority in the background (log: fuzz/build.log)"
    # SCHED_IDLE where the machine allows it (it runs only on a CPU nothing else wants), else
    # nice 19.
    LOW=(nice -n 19)
    chrt --idle 0 true 2>/dev/null && LOW=(chrt --idle 0 nice -n 19)
    setsid "${LOW[@]}" "$ROOT/launch_scripts/fuzz.sh" --build > "$FUZZ_BUILD_LOG" 2>&1 &
    FUZZ_BUILD_PID=$!
fi
step "checks: rustfmt, clippy (warnings are errors), rustdoc (warnings are errors)"
cargo fmt --all --check
cargo clippy --release --workspace --all-targets --locked -- -D warnings
RUSTDOCFLAGS="-D warnings" cargo doc --release --workspace --no-deps --locked
step "cargo test (release): build"
cargo test --release --workspace --locked --no-run
step "cargo test (release): run"
cargo test --release --workspace --locked
step "cross-process tests: waiting for the venv"
await_job "$VENV_PID" "$VENV_LOG" "venv setup"
VENV_PID=
VENV="$(cat "$VENV_LOG.path")"
source "$ROOT/launch_scripts/ros_env.sh" "$VENV"
cargo build --release --locked --workspace --bins --examples
step "pytest on $PYTEST_WORKERS workers"
set +e
"$VENV/bin/python" -m pytest -q -n "$PYTEST_WORKERS" --dist loadfile tests
rc=$?
set -e
# pytest exits 5 when it collects nothing: that is not a pass.
[ $rc -eq 0 ] || exit $rc
if [ "$FUZZ_SECONDS" != 0 ]; then
    step "fuzz build: waiting for the background build (lifted to normal priority)"
    normal_priority "$FUZZ_BUILD_PID"
    await_job "$FUZZ_BUILD_PID" "$FUZZ_BUILD_LOG" "fuzz build"
    FUZZ_BUILD_PID=
    step "fuzz (${FUZZ_SECONDS} s per target)"
    "$ROOT/launch_scripts/fuzz.sh" "$FUZZ_SECONDS"
fi
step "all tests passed"
