cmake_minimum_required(VERSION 3.10)
project(groundfusion_patterns)

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
add_compile_options(-Wall -Wextra)

find_package(catkin REQUIRED COMPONENTS
  groundfusion_core groundfusion_msgs groundfusion_ros_common roscpp sensor_msgs nav_msgs geometry_msgs
  std_msgs std_srvs)

catkin_package(
  CATKIN_DEPENDS groundfusion_core groundfusion_msgs groundfusion_ros_common roscpp sensor_msgs nav_msgs
    geometry_msgs std_msgs std_srvs
)

include_directories(${catkin_INCLUDE_DIRS})

# Thin: parameters to the core's pattern and executor configs, odometry /
# bumper / cliff / depth messages in, the velocity command out
# (groundfusion_core/motion has the patterns, the follower and the safety logic).
add_executable(pattern_executor src/pattern_executor.cc)
target_link_libraries(pattern_executor ${catkin_LIBRARIES})
add_dependencies(pattern_executor ${catkin_EXPORTED_TARGETS})

install(TARGETS pattern_executor RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  # Pattern 1 on the live simulator (ground truth ends on the plan), the limits
  # on the published commands, the bumper and a cliff stop it, resume goes on.
  add_rostest(test/patterns_sim.test DEPENDENCIES pattern_executor)
endif()
