#!/usr/bin/env bash
# The demo a new user runs: builds the node in release, creates the simulator's Python
# environment on first use (.venv + sim/requirements.txt: MuJoCo, Cyclone DDS, iceoryx2,
# matplotlib), then runs the reference hexapod headless against the node started with
# config/hexapod.yaml:
#
#   1. tripod walk on flat ground, 20 s;
#   2. ripple walk across a 20 deg slope (mu 0.45), with the friction-cone stage and, for
#      comparison, with the equilibrating forces alone.
#
# Lockstep (the simulator advances when the node's answer to its current state arrives
# over ROS 2 /foot_forces), loopback-only DDS on ROS_DOMAIN_ID (default 0). Prints the
# summary tables; plots and logs go to out/demo/ (or $1). Stops everything it started;
# exits non-zero when a run fails its checks (a fall, a missed answer, slip or force
# tracking beyond the thresholds of sim/helicoid_sim/checks.py) or cannot run.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
OUT="${1:-$ROOT/out/demo}"
cd "$ROOT"
echo "== building the node (release) ==" >&2
cargo build --release --locked -p helicoid-node >&2
VENV="$("$ROOT/launch_scripts/setup_venv.sh" "$ROOT/sim/requirements.txt")"
export MUJOCO_GL="${MUJOCO_GL:-egl}"
PY="$VENV/bin/python"
rc=0
echo "== demo 1/2: tripod walk on flat ground ==" >&2
"$PY" "$ROOT/sim/run.py" --scenario walk_flat --check --out "$OUT/walk_flat" || rc=$?
echo "== demo 2/2: walking across the slope, friction cones vs equilibrating forces only ==" >&2
"$PY" "$ROOT/sim/run.py" --scenario walk_slope --compare --check --out "$OUT/walk_slope" || rc=$?
if [ "$rc" -eq 0 ]; then
    echo "demo: passed; plots and logs in $OUT/" >&2
else
    echo "demo: FAILED (exit $rc); logs in $OUT/" >&2
fi
exit "$rc"
