"""Example ROS 2 launch file: two namespaced helicoid nodes beside one simulator (installed by
the colcon package to share/helicoid/launch; docs/ros.md, "The colcon package").

    ros2 launch helicoid two_robots.launch.py
    ros2 launch helicoid two_robots.launch.py simulator:='ros2 run my_sim sim --robots hex1 hex2'

Two robots on one ROS domain: ``/hex1/helicoid`` and ``/hex2/helicoid``, each publishing its
own ``foot_forces`` (``/hex1/foot_forces``, ``/hex2/foot_forces``) and serving its parameters
in its namespace, from one configuration file. Each node reads its contact state from its own
iceoryx2 prefix (``ipc.prefix``: ``hex1_``, ``hex2_``), so the simulator writes robot 1's
state with prefix ``hex1_`` and robot 2's with ``hex2_``. Both follow the simulator's
``/clock`` (``use_sim_time``, default true; ``/clock``, ``/diagnostics`` and ``/rosout`` stay
absolute, shared by both robots).

Arguments: ``config`` (default: the installed share/helicoid/config/hexapod.yaml),
``use_sim_time`` (``true``), ``log_level`` (``info``), ``simulator`` (a command line started
beside the nodes through a shell; empty, the default: none is started).
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, NotEqualsSubstitution
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue

ROBOTS = ("hex1", "hex2")


def robot(namespace):
    """The helicoid node of one robot: /NAMESPACE/helicoid on iceoryx2 prefix NAMESPACE_."""
    return Node(
        package="helicoid",
        executable="helicoid",
        name="helicoid",
        namespace=namespace,
        arguments=["run", "--config", LaunchConfiguration("config")],
        parameters=[{
            "ipc.prefix": namespace + "_",
            "use_sim_time": ParameterValue(LaunchConfiguration("use_sim_time"), value_type=bool),
        }],
        ros_arguments=["--log-level", LaunchConfiguration("log_level")],
        output="screen",
        sigterm_timeout="5",
        sigkill_timeout="5",
    )


def generate_launch_description():
    default_config = os.path.join(get_package_share_directory("helicoid"), "config", "hexapod.yaml")
    simulator = LaunchConfiguration("simulator")
    return LaunchDescription([
        DeclareLaunchArgument("config", default_value=default_config,
                              description="node configuration (YAML) of both robots"),
        DeclareLaunchArgument("use_sim_time", default_value="true",
                              description="follow the simulator's /clock"),
        DeclareLaunchArgument("log_level", default_value="info",
                              description="log level: debug, info, warn, error or fatal"),
        DeclareLaunchArgument("simulator", default_value="",
                              description="command line of the simulator (empty: none started)"),
        ExecuteProcess(
            cmd=[simulator], shell=True, name="simulator", output="screen",
            condition=IfCondition(NotEqualsSubstitution(simulator, ""))),
        *[robot(ns) for ns in ROBOTS],
    ])
