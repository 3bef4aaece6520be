"""ROS 2 launch file for the helicoid node (for users with a ROS 2 installation).

    ros2 launch launch_scripts/helicoid.launch.py
    ros2 launch launch_scripts/helicoid.launch.py config:=/path/to/robot.yaml
    ros2 launch launch_scripts/helicoid.launch.py helicoid:=/path/to/helicoid duration:=30 log_level:=debug

Starts ``helicoid run --config CONFIG`` (build it first: ``cargo build --release -p
helicoid-node``). The node is not a colcon package: it is started as a plain process, reads
its contact state from iceoryx2 (``ipc.*`` in the config) and publishes ``/foot_forces``
(helicoid_msgs/msg/FootForces), ``/diagnostics``, ``/helicoid/markers`` and ``/rosout`` over
DDS. It reads ROS_DOMAIN_ID (unless the config sets ``ros.domain_id``) and
ROS_LOCALHOST_ONLY / ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST like any ROS 2 node, and serves
the standard parameter services (``ros2 param list /helicoid``; live fields are writable). To
echo the messages with ``ros2 topic echo /foot_forces``, build and source ``ros/helicoid_msgs``
(colcon) first. The ``launch`` packages have no PyPI wheels, so this file is not run by the
tests (they only check that it compiles and starts ``helicoid run --config``). Stopping the launch (Ctrl-C) sends SIGINT: the node finishes its tick,
publishes a last time and exits.
"""

import os

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess, LogInfo
from launch.conditions import IfCondition, UnlessCondition
from launch.substitutions import LaunchConfiguration, PythonExpression

_ROOT = os.path.dirname(os.path.dirname(os.path.realpath(__file__)))


def generate_launch_description():
    config = LaunchConfiguration("config")
    binary = LaunchConfiguration("helicoid")
    duration = LaunchConfiguration("duration")
    log_level = LaunchConfiguration("log_level")
    has_duration = PythonExpression(["'", duration, "' != ''"])
    env = {"RUST_LOG": log_level}
    return LaunchDescription([
        DeclareLaunchArgument("config", default_value=os.path.join(_ROOT, "config", "hexapod.yaml"),
                              description="node configuration (YAML), watched for live changes"),
        DeclareLaunchArgument("helicoid", default_value=os.path.join(_ROOT, "target", "release", "helicoid"),
                              description="the helicoid binary"),
        DeclareLaunchArgument("duration", default_value="",
                              description="stop after this many seconds (empty: run until stopped)"),
        DeclareLaunchArgument("log_level", default_value="info",
                              description="RUST_LOG filter of the node, e.g. info or debug"),
        LogInfo(msg=["helicoid: starting ", binary, " run --config ", config]),
        ExecuteProcess(
            cmd=[binary, "run", "--config", config],
            name="helicoid", output="screen", additional_env=env,
            sigterm_timeout="5", sigkill_timeout="5",
            condition=UnlessCondition(has_duration)),
        ExecuteProcess(
            cmd=[binary, "run", "--config", config, "--duration", duration],
            name="helicoid", output="screen", additional_env=env,
            sigterm_timeout="5", sigkill_timeout="5",
            condition=IfCondition(has_duration)),
    ])
