<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>helicoid_msgs</name>
  <version>0.2.0</version>
  <description>
    Messages of helicoid, a real-time force-allocation controller for walking robots:
    per-foot force setpoints (FootForces, ContactForce) with their decomposition into
    equilibrating and interaction parts and the screw axis of the equilibrating field,
    the joint torques they imply with their utilisation of the legs' limits, and which
    fallback answered. Version 0.2.0 changed both messages (see CHANGELOG.rst).
  </description>
  <maintainer email="helicoid@example.com">helicoid maintainers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>builtin_interfaces</depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
