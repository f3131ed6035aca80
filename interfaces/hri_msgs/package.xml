<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hri_msgs</name>
  <version>0.1.0</version>
  <description>
    IdsList and EngagementLevel of ROS4HRI's hri_msgs (REP-155), generated locally for
    machines where hri_msgs is not installed (ROS 2 from PyPI wheels). Same definitions and
    type hashes as the upstream package (ros4hri/hri_msgs 2.x), so a real ROS4HRI tracker
    plugs in; on a ROS install with hri_msgs the system's package is used and this one is
    not built. Built by scripts/build_interfaces.sh.
  </description>
  <maintainer email="maintainers@motion-graph.org">motion_graph maintainers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>std_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
