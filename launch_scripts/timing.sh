#!/usr/bin/env bash
# Runs the cross-process tests that report throughput figures (rates, gaps, delivered
# fractions of the processes that are not real-time) with those bounds asserted too
# (HELICOID_TIMING=1; the test command reports them and asserts only order, counts and
# events). For a quiet machine: the figures in docs/reliability.md and docs/ros.md come from
# it. Usage: launch_scripts/timing.sh [pytest arguments, default: the files with bounds]
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
VENV="$("$ROOT/launch_scripts/setup_venv.sh" "$ROOT/sim/requirements.txt")"
source "$ROOT/launch_scripts/ros_env.sh" "$VENV"
cargo build --release --locked --workspace --bins --examples
ARGS=("$@")
[ ${#ARGS[@]} -gt 0 ] || ARGS=(tests/test_ros_rclpy.py)
HELICOID_TIMING=1 exec "$VENV/bin/python" -m pytest -q -s "${ARGS[@]}"
