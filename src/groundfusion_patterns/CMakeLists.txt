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
  std_msgs std_srvs actionlib actionlib_msgs tf2_ros)

catkin_package(
  INCLUDE_DIRS include
  LIBRARIES groundfusion_patterns_request
  CATKIN_DEPENDS groundfusion_core groundfusion_msgs groundfusion_ros_common roscpp sensor_msgs nav_msgs
    geometry_msgs std_msgs std_srvs actionlib actionlib_msgs tf2_ros
)

include_directories(include ${catkin_INCLUDE_DIRS})

# ROS-free: a request (the node's parameters or an action goal) checked and
# turned into drive segments, fixed or planned over an area; what is left of
# a plan being driven.
add_library(groundfusion_patterns_request src/pattern_request.cc)
target_link_libraries(groundfusion_patterns_request ${groundfusion_core_LIBRARIES})

# Thin: parameters and goals to the core's pattern and executor configs,
# odometry / bumper / cliff / depth messages in, the velocity command, the
# progress and the action's feedback and result out
# (groundfusion_core/motion has the patterns, the planner, the follower and
# the safety logic).
add_executable(pattern_executor src/pattern_executor.cc)
target_link_libraries(pattern_executor groundfusion_patterns_request ${catkin_LIBRARIES})
add_dependencies(pattern_executor ${catkin_EXPORTED_TARGETS})

install(TARGETS groundfusion_patterns_request pattern_executor
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(DIRECTORY include/${PROJECT_NAME}/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  # Requests checked and planned, refusals naming why, the progress estimate.
  catkin_add_gtest(pattern_request_test test/pattern_request_test.cc)
  target_link_libraries(pattern_request_test groundfusion_patterns_request ${groundfusion_core_LIBRARIES}
    ${GTEST_MAIN_LIBRARIES})

  find_package(rostest REQUIRED)
  # Pattern 1 on the live simulator (ground truth ends on the plan), the limits
  # on the published commands, the bumper and a cliff stop it, resume goes on.
  add_rostest(test/patterns_sim.test DEPENDENCIES pattern_executor)
  # The ~execute action on the live simulator: a small Pattern 2 to completion
  # (the true path on the plan), preemption brakes to a stand within 0.5 s,
  # malformed goals refused with the reason, the base not moving.
  add_rostest(test/patterns_action.test DEPENDENCIES pattern_executor)
endif()
