#!/usr/bin/env bash
# Runs scenarios of the reference hexapod simulator (sim/) against the helicoid node.
#
#   launch_scripts/run_scenario.sh --scenario slope [--compare] [--mode realtime] ...
#   launch_scripts/run_scenario.sh --all --compare --out out/sim/all
#   launch_scripts/run_scenario.sh --list
#
# Builds the node (release) when needed, creates/updates the Python venv (.venv, with
# sim/requirements.txt and ROS 2 Jazzy rclpy + helicoid_msgs, see setup_venv.sh), then runs
# `python sim/run.py ARGS` (see `--help`) with the venv's python: every scenario gets its
# own node process, isolated (unique iceoryx2 prefix, loopback-only DDS on ROS_DOMAIN_ID or
# --domain-id), stopped at the end; the simulator reads /foot_forces as a ROS 2 node
# (rclpy, default QoS; --transport dds: Cyclone DDS, iceoryx2: the node's mirror).
# Exit status: the simulator's
# (0 ok, 1 a --check criterion failed, 2 the node could not be run or bad arguments).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
if [ "${HELICOID_SKIP_BUILD:-0}" != "1" ]; then
    echo "== building the node (cargo build --release -p helicoid-node) ==" >&2
    cargo build --release --locked -p helicoid-node >&2
fi
VENV="$("$ROOT/launch_scripts/setup_venv.sh" "$ROOT/sim/requirements.txt")"
source "$ROOT/launch_scripts/ros_env.sh" "$VENV"   # rclpy + helicoid_msgs (in the venv)
export MUJOCO_GL="${MUJOCO_GL:-egl}"   # headless; the simulator renders nothing
exec "$VENV/bin/python" "$ROOT/sim/run.py" "$@"
