"""ROS 2 launch file of the helicoid node (installed by the colcon package to
share/helicoid/launch; docs/ros.md, "The colcon package").

    ros2 launch helicoid helicoid.launch.py
    ros2 launch helicoid helicoid.launch.py config:=/path/to/robot.yaml namespace:=hex1
    ros2 launch helicoid helicoid.launch.py use_sim_time:=true log_level:=debug

Starts ``helicoid run --config CONFIG`` from the ``helicoid`` package (``lib/helicoid/helicoid``)
as a launch_ros ``Node``: launch_ros appends the ROS arguments (``--ros-args -r __node:=NAME
-r __ns:=/NS --params-file <its YAML of parameters=> -r foot_forces:=...`` and ``--log-level``).
The node reads its contact state from iceoryx2 (``ipc.*`` in the config) and publishes
``foot_forces`` (helicoid_msgs/msg/FootForces), ``/diagnostics``, its markers and ``/rosout``
over DDS; ROS_DOMAIN_ID and ROS_AUTOMATIC_DISCOVERY_RANGE as every ROS 2 node. Stopping the
launch (Ctrl-C) sends SIGINT: the node finishes its tick, publishes a last time and exits.

Arguments: ``config`` (default: the installed share/helicoid/config/hexapod.yaml),
``namespace`` (default: none), ``node_name`` (default ``helicoid``), ``use_sim_time``
(``false``), ``log_level`` (``info``), ``foot_forces`` (the output topic, remapped from
``foot_forces``). Two robots in two namespaces: two_robots.launch.py.

The ``launch`` packages have no PyPI wheels: the tests (tests/test_colcon.py) compile this file
and check its structure; it runs with a ROS 2 installation.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue


def generate_launch_description():
    default_config = os.path.join(get_package_share_directory("helicoid"), "config", "hexapod.yaml")
    return LaunchDescription([
        DeclareLaunchArgument("config", default_value=default_config,
                              description="node configuration (YAML), watched for live changes"),
        DeclareLaunchArgument("namespace", default_value="",
                              description="ROS namespace of the node (empty: none)"),
        DeclareLaunchArgument("node_name", default_value="helicoid",
                              description="ROS name of the node"),
        DeclareLaunchArgument("use_sim_time", default_value="false",
                              description="follow /clock (rosgraph_msgs/msg/Clock)"),
        DeclareLaunchArgument("log_level", default_value="info",
                              description="log level: debug, info, warn, error or fatal"),
        DeclareLaunchArgument("foot_forces", default_value="foot_forces",
                              description="topic of the FootForces output"),
        Node(
            package="helicoid",
            executable="helicoid",
            name=LaunchConfiguration("node_name"),
            namespace=LaunchConfiguration("namespace"),
            arguments=["run", "--config", LaunchConfiguration("config")],
            parameters=[{
                "use_sim_time": ParameterValue(LaunchConfiguration("use_sim_time"), value_type=bool),
            }],
            remappings=[("foot_forces", LaunchConfiguration("foot_forces"))],
            ros_arguments=["--log-level", LaunchConfiguration("log_level")],
            output="screen",
            sigterm_timeout="5",
            sigkill_timeout="5",
        ),
    ])
