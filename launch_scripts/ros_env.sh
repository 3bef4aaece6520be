# ROS 2 environment of helicoid for shell scripts (the shell side of python/helicoid_ros):
#
#   VENV="$(launch_scripts/setup_venv.sh ...)"
#   source launch_scripts/ros_env.sh "$VENV"      # then run "$VENV/bin/python" ...
#
# rclpy and helicoid_msgs are installed in the venv's own prefix (launch_scripts/setup_ros.sh),
# and the venv's python sets its own LD_LIBRARY_PATH when it starts (the ROS wheels'
# bootstrapper re-executes it once), so there is little to set here:
#   HELICOID_VENV      the venv (python/helicoid_ros finds it from this in other interpreters)
#   AMENT_PREFIX_PATH  led by the venv, for ament_index lookups (share folders, package list)
#   _ROS_WHEELS_BOOTSTRAP_COMPLETE unset unless LD_LIBRARY_PATH already has VENV/lib (a mark
#                      inherited from another venv's process would stop this venv's python
#                      from setting its library path)
# ROS_DOMAIN_ID and ROS_AUTOMATIC_DISCOVERY_RANGE are left to the caller. Returns non-zero,
# with a message, when the venv has no ROS or no built helicoid_msgs.
_helicoid_ros_venv="${1:-${HELICOID_VENV:-}}"
if [ -z "$_helicoid_ros_venv" ]; then
    _helicoid_ros_venv="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)/.venv"
fi
_helicoid_ros_venv="$(cd "$_helicoid_ros_venv" 2>/dev/null && pwd)" || _helicoid_ros_venv=""
if [ -z "$_helicoid_ros_venv" ] || [ ! -d "$_helicoid_ros_venv/share/rclpy" ] ||
    [ ! -f "$_helicoid_ros_venv/share/helicoid_msgs/msg/FootForces.json" ]; then
    echo "ros_env.sh: ERROR: no ROS 2 / helicoid_msgs in the venv '${1:-${HELICOID_VENV:-.venv}}': run launch_scripts/setup_venv.sh" >&2
    unset _helicoid_ros_venv _helicoid_ros_p
    return 1 2>/dev/null || exit 1
fi
export HELICOID_VENV="$_helicoid_ros_venv"
_helicoid_ros_p=":${AMENT_PREFIX_PATH:-}:"
_helicoid_ros_p="${_helicoid_ros_p//:$_helicoid_ros_venv:/:}"
_helicoid_ros_p="${_helicoid_ros_p#:}"
_helicoid_ros_p="${_helicoid_ros_p%:}"
export AMENT_PREFIX_PATH="$_helicoid_ros_venv${_helicoid_ros_p:+:$_helicoid_ros_p}"
case ":${LD_LIBRARY_PATH:-}:" in
    *":$_helicoid_ros_venv/lib:"*) ;;
    *) unset _ROS_WHEELS_BOOTSTRAP_COMPLETE ;;
esac
unset _helicoid_ros_venv _helicoid_ros_p
