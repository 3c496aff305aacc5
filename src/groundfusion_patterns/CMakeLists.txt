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
  LIBRARIES groundfusion_patterns_request groundfusion_patterns_cmd_vel_mux
  CATKIN_DEPENDS groundfusion_core groundfusion_msgs groundfusion_ros_common roscpp sensor_msgs nav_msgs
    geometry_msgs std_msgs std_srvs actionlib actionlib_msgs tf2_ros
)

include_directories(include ${catkin_INCLUDE_DIRS})

# ROS-free: a request (the node's parameters or an action goal) checked and
# turned into drive segments, fixed or planned over an area; what is left of
# a plan being driven.
add_library(groundfusion_patterns_request src/pattern_request.cc)
target_link_libraries(groundfusion_patterns_request ${groundfusion_core_LIBRARIES})

# ROS-free: the velocity multiplexer's logic (yocs_cmd_vel_mux's: priorities,
# timeouts, the owner of the output).
add_library(groundfusion_patterns_cmd_vel_mux src/cmd_vel_mux.cc)

# Thin: parameters and goals to the core's pattern and executor configs,
# odometry / bumper / cliff / depth messages in, the velocity command, the
# progress and the action's feedback and result out
# (groundfusion_core/motion has the patterns, the planner, the follower and
# the safety logic).
add_executable(pattern_executor src/pattern_executor.cc)
target_link_libraries(pattern_executor groundfusion_patterns_request ${catkin_LIBRARIES})
add_dependencies(pattern_executor ${catkin_EXPORTED_TARGETS})

# Thin: ~subscribers (the yocs format) onto the multiplexer, one Twist
# subscription per input, ~output and ~active out, a timer for the timeouts.
add_executable(cmd_vel_mux src/cmd_vel_mux_node.cc)
target_link_libraries(cmd_vel_mux groundfusion_patterns_cmd_vel_mux ${catkin_LIBRARIES})
add_dependencies(cmd_vel_mux ${catkin_EXPORTED_TARGETS})

install(TARGETS groundfusion_patterns_request groundfusion_patterns_cmd_vel_mux pattern_executor cmd_vel_mux
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(DIRECTORY include/${PROJECT_NAME}/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  # Requests checked and planned, refusals naming why, the progress estimate.
  catkin_add_gtest(pattern_request_test test/pattern_request_test.cc)
  target_link_libraries(pattern_request_test groundfusion_patterns_request ${groundfusion_core_LIBRARIES}
    ${GTEST_MAIN_LIBRARIES})

  # Priorities, timeouts, takeover and fallback, one zero on going idle, bad
  # configurations named.
  catkin_add_gtest(cmd_vel_mux_test test/cmd_vel_mux_test.cc)
  target_link_libraries(cmd_vel_mux_test groundfusion_patterns_cmd_vel_mux ${GTEST_MAIN_LIBRARIES})

  find_package(rostest REQUIRED)
  # Pattern 1 on the live simulator (ground truth ends on the plan), the limits
  # on the published commands, the bumper and a cliff stop it, resume goes on.
  add_rostest(test/patterns_sim.test DEPENDENCIES pattern_executor)
  # The ~execute action on the live simulator: a small Pattern 2 to completion
  # (the true path on the plan), preemption brakes to a stand within 0.5 s,
  # malformed goals refused with the reason, the base not moving.
  add_rostest(test/patterns_action.test DEPENDENCIES pattern_executor)
  # The node with two inputs: the output follows the higher one while it
  # publishes, falls back to the lower one after its timeout, ~active names
  # the owner, one zero when both stop; bad ~subscribers lists make it exit
  # non-zero naming the fault; the shipped config/cmd_vel_mux.yaml loads.
  add_rostest(test/cmd_vel_mux.test DEPENDENCIES cmd_vel_mux)
endif()
