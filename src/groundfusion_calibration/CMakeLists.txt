cmake_minimum_required(VERSION 3.10)
project(groundfusion_calibration)

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
add_compile_options(-Wall -Wextra)

find_package(catkin REQUIRED COMPONENTS
  groundfusion_core groundfusion_ros_common roscpp sensor_msgs nav_msgs std_msgs std_srvs geometry_msgs
  message_filters tf2_ros)

catkin_package(
  CATKIN_DEPENDS groundfusion_core groundfusion_ros_common roscpp sensor_msgs nav_msgs std_msgs std_srvs
    geometry_msgs message_filters tf2_ros
)

include_directories(${catkin_INCLUDE_DIRS})

# The node is thin: parameters to the core's config structs, messages to core
# types (groundfusion_ros_common's conversions), the result to a YAML file and TF.
add_executable(calibration_node src/calibration_node.cc)
target_link_libraries(calibration_node ${catkin_LIBRARIES})
add_dependencies(calibration_node ${catkin_EXPORTED_TARGETS})

install(TARGETS calibration_node RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  # On the live simulator's calibration drive: the YAML and the static transform
  # match the true mount; bad parameters stop the node with their names.
  add_rostest(test/calibration_sim.test DEPENDENCIES calibration_node)
endif()
