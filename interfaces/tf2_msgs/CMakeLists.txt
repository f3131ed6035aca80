# tf2_msgs/TFMessage only, generated against the ROS 2 wheels in the project's venv.
# Built by scripts/build_interfaces.sh; see that script for how the result is found at run time.
cmake_minimum_required(VERSION 3.21)  # 3.21: DIRECTORY property IMPORTED_TARGETS
project(tf2_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)
# The interpreter is the venv's (passed in as Python3_EXECUTABLE); its headers and NumPy's
# replace the build-machine paths (wheel_include_dirs.cmake).
find_package(Python3 REQUIRED COMPONENTS Interpreter Development NumPy)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TFMessage.msg"
  DEPENDENCIES geometry_msgs
)

include(${CMAKE_CURRENT_LIST_DIR}/../cmake/wheel_include_dirs.cmake)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
