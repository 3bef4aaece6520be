<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>helicoid</name>
  <version>0.1.0</version>
  <description>
    helicoid, a real-time force-allocation node for walking robots (Rust): the node's
    executable (lib/helicoid/helicoid, built by cargo from the repository's cargo workspace),
    its configuration (share/helicoid/config) and launch files (share/helicoid/launch).
    It reads the contact state over iceoryx2 and publishes helicoid_msgs/msg/FootForces,
    diagnostics and markers over ROS 2 (ros2-client on RustDDS: no rclcpp, no rclpy).
  </description>
  <maintainer email="helicoid@example.com">helicoid maintainers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <!-- rosdep keys of the Rust toolchain; the build runs `cargo build` (see CMakeLists.txt) -->
  <buildtool_depend>cargo</buildtool_depend>

  <!-- The executable links no ROS library: it speaks these interfaces on the wire (its own
       serde twins of the messages), so they are run-time dependencies only. -->
  <exec_depend>helicoid_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>type_description_interfaces</exec_depend>

  <!-- the launch files (share/helicoid/launch) -->
  <exec_depend>ros2launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>ament_index_python</exec_depend>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
