<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>motion_graph</name>
  <version>0.1.0</version>
  <description>Target-graph and state-machine motion generation for interactive characters and robots: minimum-jerk trajectories, Jacobian IK on Pinocchio, MuJoCo, Dynamixel and ros2_control bodies.</description>
  <maintainer email="maintainers@motion-graph.org">motion_graph maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- One rosdep key per third-party module motion_graph/ imports, checked against
       ros/rosdistro (commit 8468e88c): rosdep/python.yaml and rosdep/base.yaml for the system
       and pip keys, kilted/distribution.yaml for the ROS packages. test/test_package_xml.py
       compares this list with the package's imports (its IMPORT_KEYS maps import names to
       keys). -->

  <!-- ROS 2. rclpy.lifecycle is part of rclpy; rcl_lifecycle is the C library under it
       (there is no rclpy_lifecycle key). -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_lifecycle</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>

  <!-- Kinematics and IK: Pinocchio (a ROS package; it brings eigenpy, which the package no
       longer imports itself since the IK step became one set of kernels). -->
  <exec_depend>pinocchio</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <!-- The compiled IK step. The key maps on debian and ubuntu for every release (python.yaml,
       commit above). Without numba the same IK kernels run as plain Python (about 100x slower). -->
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-jsonschema</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <!-- The MuJoCo body: a pip key (rosdep installs the PyPI package), debian and ubuntu. -->
  <exec_depend>python3-mujoco-pip</exec_depend>
  <!-- The Dynamixel body: the ROS package dynamixel_sdk installs the Python module too;
       python3-serial is pyserial, which dynamixel_sdk imports. -->
  <exec_depend>dynamixel_sdk</exec_depend>
  <exec_depend>python3-serial</exec_depend>
  <!-- MCAP recording (recorder, demo): a pip key; it brings the mcap library, imported as
       mcap, which has no key of its own. -->
  <exec_depend>mcap-ros2-support</exec_depend>

  <!-- The behaviour editor's server. uvicorn serves it; python3-websockets is uvicorn's
       WebSocket protocol. No rosdep key exists for starlette nor for anyio (starlette's
       async layer, which the editor imports too): pip install starlette, which brings anyio.
       The README's install path (./dev) installs both from requirements.txt. -->
  <exec_depend>python3-uvicorn</exec_depend>
  <exec_depend>python3-websockets</exec_depend>
  <!-- Saving edited behaviours with their comments kept (motion_graph/editor/roundtrip.py).
       In ros/rosdistro rosdep/python.yaml (commit 8468e88ccd) this key maps on ubuntu, fedora,
       rhel and debian buster/stretch only; elsewhere pip install ruamel.yaml. -->
  <exec_depend>python3-ruamel.yaml</exec_depend>

  <!-- Not needed: hri_msgs (ROS4HRI's IdsList and EngagementLevel, used when installed; the
       key exists for jazzy, not kilted; on machines with ROS from PyPI wheels
       scripts/build_interfaces.sh generates the two messages, with the upstream type hashes),
       and the benchmark extras pin-pink, daqp and pyinstrument (requirements-dev.txt). -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
