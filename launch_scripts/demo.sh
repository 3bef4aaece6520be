#!/usr/bin/env bash
# The demo a new user runs: builds the node in release, creates the simulator's Python
# environment on first use (.venv + sim/requirements.txt: MuJoCo, Cyclone DDS, iceoryx2,
# matplotlib; and ROS 2 Jazzy rclpy with helicoid_msgs, see setup_venv.sh), then runs the
# reference hexapod headless against the node started with config/hexapod.yaml:
#
#   1. tripod walk on flat ground, 20 s, with load transfer (each foot's normal-force range
#      ramps over 0.2 s around touchdown and lift-off) and the legs' joint-torque limits
#      (payload version 2);
#   2. ripple walk across a 20 deg slope (mu 0.45), with the friction-cone stage and, for
#      comparison, with the equilibrating forces alone;
#   3. standing with a 20 kg payload on a wide stance, the legs' torque limits sent: the
#      equilibrating forces would ask the hip motors for more than their 5 N m.
#
# Lockstep: the simulator is a ROS 2 node (rclpy, Fast DDS, node helicoid_sim) subscribed
# to /foot_forces with the default QoS, and advances when the node's answer to its current
# state arrives; it publishes its simulated time on /clock and the node runs with
# use_sim_time (its stamps are the simulator's time, and its input timeout, hold and ramp
# run on it: a slow step is no timeout); loopback-only DDS on ROS_DOMAIN_ID (default 0). HELICOID_SIM_TRANSPORT=dds
# reads /foot_forces with Cyclone DDS instead (no ROS), =iceoryx2 the node's iceoryx2
# mirror. Prints the summary tables; plots and logs go to out/demo/ (or $1). Stops
# everything it started; exits non-zero when a run fails its checks (a fall, a missed
# answer, slip or force tracking beyond the thresholds of sim/helicoid_sim/checks.py) or
# cannot run.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
OUT="${1:-$ROOT/out/demo}"
cd "$ROOT"
echo "== building the node (release) ==" >&2
cargo build --release --locked -p helicoid-node >&2
VENV="$("$ROOT/launch_scripts/setup_venv.sh" "$ROOT/sim/requirements.txt")"
source "$ROOT/launch_scripts/ros_env.sh" "$VENV"   # rclpy + helicoid_msgs (in the venv)
export MUJOCO_GL="${MUJOCO_GL:-egl}"
PY="$VENV/bin/python"   # the venv's python: rclpy and helicoid_msgs load in it
TRANSPORT="${HELICOID_SIM_TRANSPORT:-ros2}"
rc=0
echo "== demo 1/3: tripod walk on flat ground, load transfer and torque limits (forces over $TRANSPORT) ==" >&2
"$PY" "$ROOT/sim/run.py" --scenario walk_flat --ramp-s 0.2 --torque-limits on --transport "$TRANSPORT" --check --out "$OUT/walk_flat" || rc=$?
echo "== demo 2/3: walking across the slope, friction cones vs equilibrating forces only ==" >&2
"$PY" "$ROOT/sim/run.py" --scenario walk_slope --compare --transport "$TRANSPORT" --check --out "$OUT/walk_slope" || rc=$?
echo "== demo 3/3: a 20 kg payload on a wide stance within the motors' torque limits ==" >&2
"$PY" "$ROOT/sim/run.py" --scenario heavy_wide --torque-limits on --transport "$TRANSPORT" --check --out "$OUT/heavy_wide" || rc=$?
if [ "$rc" -eq 0 ]; then
    echo "demo: passed; plots and logs in $OUT/" >&2
else
    echo "demo: FAILED (exit $rc); logs in $OUT/" >&2
fi
exit "$rc"
