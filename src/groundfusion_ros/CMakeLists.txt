cmake_minimum_required(VERSION 3.10)
project(groundfusion_ros)

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
add_compile_options(-Wall -Wextra)

find_package(catkin REQUIRED COMPONENTS
  groundfusion_core groundfusion_msgs groundfusion_ros_common roscpp nodelet pluginlib diagnostic_msgs diagnostic_updater
  std_msgs std_srvs sensor_msgs geometry_msgs nav_msgs visualization_msgs message_filters image_transport tf2_ros
  dynamic_reconfigure)
find_package(octomap REQUIRED)

# The fusion parameters on dynamic_reconfigure (Python generator, Debian's
# python3-dynamic-reconfigure): generates groundfusion_ros/SlamFusionConfig.h.
# Its defaults are read from config/fusion.yaml: regenerate when that changes.
generate_dynamic_reconfigure_options(cfg/SlamFusion.cfg)
add_custom_command(OUTPUT ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_INCLUDE_DESTINATION}/SlamFusionConfig.h APPEND
  DEPENDS ${PROJECT_SOURCE_DIR}/../../config/fusion.yaml)

catkin_package(
  INCLUDE_DIRS include
  LIBRARIES groundfusion_ros_params groundfusion_map_outputs groundfusion_slam_nodelet
  CATKIN_DEPENDS groundfusion_core groundfusion_msgs groundfusion_ros_common roscpp nodelet pluginlib diagnostic_msgs
    diagnostic_updater std_msgs
    std_srvs sensor_msgs geometry_msgs nav_msgs visualization_msgs message_filters image_transport tf2_ros
    dynamic_reconfigure
)

include_directories(include ${catkin_INCLUDE_DIRS} ${OCTOMAP_INCLUDE_DIRS})

# The SLAM node's parameters (ROS params -> MapperConfig), its health and diagnostics.
add_library(groundfusion_ros_params src/ros_params.cc src/slam_status.cc)
target_link_libraries(groundfusion_ros_params ${catkin_LIBRARIES})
add_dependencies(groundfusion_ros_params ${catkin_EXPORTED_TARGETS} ${PROJECT_NAME}_gencfg)

# Map messages from a snapshot: cloud, markers, grid.
add_library(groundfusion_map_outputs src/map_outputs.cc)
target_link_libraries(groundfusion_map_outputs ${catkin_LIBRARIES} ${OCTOMAP_LIBRARIES})
add_dependencies(groundfusion_map_outputs ${catkin_EXPORTED_TARGETS})

add_library(groundfusion_slam_nodelet src/slam_nodelet.cc)
target_link_libraries(groundfusion_slam_nodelet groundfusion_ros_params groundfusion_map_outputs
  ${catkin_LIBRARIES} ${OCTOMAP_LIBRARIES})
# The core's module libraries, the messages and the dynamic_reconfigure header.
add_dependencies(groundfusion_slam_nodelet ${catkin_EXPORTED_TARGETS} ${PROJECT_NAME}_gencfg)

# The same nodelet as a standalone node (nodelet::Loader).
add_executable(slam_node src/slam_node.cc)
target_link_libraries(slam_node ${catkin_LIBRARIES})
add_dependencies(slam_node groundfusion_slam_nodelet)

# Offline evaluation of a saved OctoMap against the simulator's world occupancy.
add_executable(evaluate_octomap tools/evaluate_octomap.cc)
target_link_libraries(evaluate_octomap ${catkin_LIBRARIES} ${OCTOMAP_LIBRARIES})
add_dependencies(evaluate_octomap ${catkin_EXPORTED_TARGETS})

catkin_install_python(PROGRAMS scripts/tum_player.py scripts/demo_recorder.py scripts/grid_server.py
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

install(TARGETS groundfusion_ros_params groundfusion_map_outputs groundfusion_slam_nodelet
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})
install(TARGETS slam_node evaluate_octomap RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(DIRECTORY include/${PROJECT_NAME}/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})
install(FILES nodelet_plugins.xml DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
# The includable launch file: $(find groundfusion_ros)/launch/slam.launch.
install(DIRECTORY launch DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  # Parameter mapping: every shipped config loads; bad values are refused by name.
  add_rostest_gtest(ros_params_test test/ros_params.test test/ros_params_test.cc)
  target_link_libraries(ros_params_test groundfusion_ros_params ${catkin_LIBRARIES})
  # Cloud / markers / grid messages.
  catkin_add_gtest(map_outputs_test test/map_outputs_test.cc)
  target_link_libraries(map_outputs_test groundfusion_map_outputs ${catkin_LIBRARIES} ${GTEST_MAIN_LIBRARIES})
  # The nodelet loads in a manager, reads config/slam.yaml and unloads cleanly.
  add_rostest(test/slam_nodelet_smoke.test)
  # The nodelet on the live simulator: map -> odom, pose within 5 cm of ground
  # truth, map cloud, save service, OctoMap read back, /map.
  add_rostest(test/slam_sim.test DEPENDENCIES groundfusion_slam_nodelet evaluate_octomap)
  # map -> odom on its timer in every fusion mode, and held while no frame arrives.
  add_rostest(test/map_to_odom.test DEPENDENCIES groundfusion_slam_nodelet)
  # Bad input on every topic, services, dynamic_reconfigure, the standalone node.
  add_rostest(test/slam_bad_input.test DEPENDENCIES groundfusion_slam_nodelet slam_node)
  # The live fault suite: odometry teleports and gaps on TF, stale and future
  # stamps, malformed data, NaN in K, a failed save over a previous one.
  add_rostest(test/slam_fault.test DEPENDENCIES groundfusion_slam_nodelet)
  add_rostest(test/slam_fault_services.test DEPENDENCIES groundfusion_slam_nodelet slam_node)
  # run_dataset and the nodelet on the same frames: same trajectory, same OctoMap.
  add_rostest(test/mapper_equivalence.test DEPENDENCIES groundfusion_slam_nodelet)
  # launch/replay.launch with a rosbag written by tum_player.py --to-bag.
  add_rostest(test/replay_bag.test DEPENDENCIES groundfusion_slam_nodelet)
  # launch/robot.launch with the simulator standing in for the robot's drivers.
  add_rostest(test/robot_launch.test DEPENDENCIES groundfusion_slam_nodelet)
  # launch/slam.launch of the package, included from another launch file: in a
  # namespace, another manager name, the camera topics remapped.
  add_rostest(test/include_launch.test DEPENDENCIES groundfusion_slam_nodelet)
  # A simulator run recorded by launch/record.launch with the SLAM live, the bag
  # replayed by launch/replay.launch into a fresh SLAM: trajectories and maps compared.
  add_rostest(test/record_replay.test DEPENDENCIES groundfusion_slam_nodelet)
  # grid_server.py: a saved grid on /map and static_map; bad files named.
  add_rostest(test/grid_server.test)
  # The fusion study's report and claim checks (bench/study/run_study.py).
  add_rostest(test/bench_study.test)
  # The disagreement analysis (bench/study/disagreement.py) on known errors.
  add_rostest(test/bench_disagreement.test)
endif()
