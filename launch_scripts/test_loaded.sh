#!/usr/bin/env bash
# The test command on a busy machine: RUNS fresh clones of this checkout's HEAD, one after
# another, each running `.ci/run` (the README's test command after the installs) while HOGS
# CPU hogs (busy loops at normal priority, like `stress --cpu HOGS`) share the machine. The
# hogs start before the first run and stop when this script exits, however it exits.
#
#   launch_scripts/test_loaded.sh [RUNS=3] [HOGS=2]
#
# Each run's log is target/loaded/runN.log; one line per run (exit code, minutes, load
# average at its end) goes to stdout and target/loaded/summary.txt. Exits with the first
# failing run's code (the runs after it still run: every one is a datum).
set -uo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
RUNS="${1:-3}"
HOGS="${2:-2}"
OUT="$ROOT/target/loaded"
mkdir -p "$OUT"
HOG_PIDS=()
WORK=
RUN_PID=
cleanup() {
    for p in "${HOG_PIDS[@]}"; do kill "$p" 2>/dev/null; done
    [ -z "$RUN_PID" ] || kill -- "-$RUN_PID" 2>/dev/null
    [ -z "$WORK" ] || rm -rf "$WORK"
}
trap cleanup EXIT
trap 'exit 130' INT TERM
for _ in $(seq "$HOGS"); do
    bash -c 'while :; do :; done' &
    HOG_PIDS+=($!)
done
echo "test_loaded: $RUNS runs of .ci/run from fresh clones of $(git -C "$ROOT" rev-parse --short HEAD), $HOGS CPU hogs (pids ${HOG_PIDS[*]})" | tee "$OUT/summary.txt"
first_fail=0
for n in $(seq "$RUNS"); do
    WORK="$(mktemp -d /tmp/helicoid-loaded.XXXXXX)"
    git clone -q "$ROOT" "$WORK/clone"
    start=$(date +%s)
    # A session of its own: stopping this script stops the run's every process.
    (cd "$WORK/clone" && CI=true exec setsid bash .ci/run) > "$OUT/run$n.log" 2>&1 &
    RUN_PID=$!
    wait "$RUN_PID"
    rc=$?
    RUN_PID=
    mins=$(awk -v s="$(( $(date +%s) - start ))" 'BEGIN { printf "%.1f", s / 60 }')
    echo "run $n: exit $rc in $mins min, load average at its end $(cut -d' ' -f1-3 /proc/loadavg) (log: target/loaded/run$n.log)" | tee -a "$OUT/summary.txt"
    [ $rc -eq 0 ] || [ $first_fail -ne 0 ] || first_fail=$rc
    rm -rf "$WORK"
    WORK=
done
exit $first_fail
