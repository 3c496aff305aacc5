cmake_minimum_required(VERSION 3.10)
project(groundfusion_ros)

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
add_compile_options(-Wall -Wextra)

find_package(catkin REQUIRED COMPONENTS
  groundfusion_core roscpp nodelet pluginlib diagnostic_msgs std_msgs sensor_msgs
  geometry_msgs nav_msgs message_filters tf2_ros)

catkin_package(
  INCLUDE_DIRS include
  LIBRARIES groundfusion_ros_params groundfusion_slam_nodelet
  CATKIN_DEPENDS groundfusion_core roscpp nodelet pluginlib diagnostic_msgs std_msgs sensor_msgs
    geometry_msgs nav_msgs message_filters tf2_ros
)

include_directories(include ${catkin_INCLUDE_DIRS})

# Parameter loading (ROS params -> config structs), shared by nodelets and tests.
add_library(groundfusion_ros_params src/ros_params.cc src/conversions.cc)
target_link_libraries(groundfusion_ros_params ${catkin_LIBRARIES})

add_library(groundfusion_slam_nodelet src/slam_nodelet.cc)
target_link_libraries(groundfusion_slam_nodelet groundfusion_ros_params ${catkin_LIBRARIES})
# The core's module libraries are exported by its catkin package.
add_dependencies(groundfusion_slam_nodelet ${catkin_EXPORTED_TARGETS})

install(TARGETS groundfusion_ros_params groundfusion_slam_nodelet
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})
install(DIRECTORY include/${PROJECT_NAME}/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})
install(FILES nodelet_plugins.xml DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  # Parameter mapping: every shipped config loads; bad values are refused by name.
  add_rostest_gtest(ros_params_test test/ros_params.test test/ros_params_test.cc)
  target_link_libraries(ros_params_test groundfusion_ros_params ${catkin_LIBRARIES})
  catkin_add_gtest(conversions_test test/conversions_test.cc)
  target_link_libraries(conversions_test groundfusion_ros_params ${catkin_LIBRARIES} ${GTEST_MAIN_LIBRARIES})
  # The nodelet loads in a manager, reads config/slam.yaml and unloads cleanly.
  add_rostest(test/slam_nodelet_smoke.test)
  # The nodelet on the live simulator: map -> odom, pose within 5 cm of ground truth.
  add_rostest(test/slam_sim.test DEPENDENCIES groundfusion_slam_nodelet)
endif()
