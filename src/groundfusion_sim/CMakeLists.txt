cmake_minimum_required(VERSION 3.10)
project(groundfusion_sim)

# ROS-free simulator core (worlds, scenarios, renderer, robot, dataset writer).
# The ROS node (groundfusion_sim/ros) is added in the section at the end.
find_package(catkin REQUIRED COMPONENTS groundfusion_core)
find_package(Eigen3 REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(OpenMP REQUIRED)
find_package(octomap REQUIRED)

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
add_compile_options(-Wall -Wextra)
# Calls inside the shared library bind locally (no PLT on the per-pixel paths).
add_compile_options(-fno-semantic-interposition)
# sqrt() etc. without the errno branch (results unchanged, deterministic).
add_compile_options(-fno-math-errno)
# For the build machine's CPU, as the core (groundfusion_core's CFG_EXTRAS).
gf_native_arch()

catkin_package(
  INCLUDE_DIRS include
  LIBRARIES groundfusion_sim_core
  CATKIN_DEPENDS groundfusion_core
  DEPENDS OpenCV OCTOMAP
)

# Shipped worlds and scenarios: <repo>/config (resolved through symlinks, so
# workspaces that link this package find them too).
get_filename_component(GF_SIM_REAL_DIR "${PROJECT_SOURCE_DIR}" REALPATH)
get_filename_component(GF_SIM_CONFIG_DIR "${GF_SIM_REAL_DIR}/../../config" ABSOLUTE)

include_directories(include ${catkin_INCLUDE_DIRS})
include_directories(SYSTEM ${EIGEN3_INCLUDE_DIR} ${OpenCV_INCLUDE_DIRS} ${OCTOMAP_INCLUDE_DIRS})

add_library(groundfusion_sim_core
  src/world.cc
  src/scenario.cc
  src/materials.cc
  src/scene_mesh.cc
  src/kinect_model.cc
  src/renderer.cc
  src/robot.cc
  src/drive_script.cc
  src/simulator.cc
  src/world_truth.cc
  src/dataset_writer.cc
)
target_link_libraries(groundfusion_sim_core PUBLIC
  ${catkin_LIBRARIES} ${OpenCV_LIBS} ${OCTOMAP_LIBRARIES} OpenMP::OpenMP_CXX)
target_compile_definitions(groundfusion_sim_core PRIVATE
  GF_SIM_CONFIG_DIR="${GF_SIM_CONFIG_DIR}")
set_target_properties(groundfusion_sim_core PROPERTIES POSITION_INDEPENDENT_CODE ON)

add_executable(simulate_dataset tools/simulate_dataset.cc)
target_link_libraries(simulate_dataset groundfusion_sim_core)
add_executable(render_benchmark tools/render_benchmark.cc)
target_link_libraries(render_benchmark groundfusion_sim_core)
add_executable(octomap_benchmark tools/octomap_benchmark.cc)
target_link_libraries(octomap_benchmark groundfusion_sim_core)
add_executable(plan_pattern_scenario tools/plan_pattern_scenario.cc)
target_link_libraries(plan_pattern_scenario groundfusion_sim_core)

install(TARGETS groundfusion_sim_core simulate_dataset render_benchmark octomap_benchmark plan_pattern_scenario
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(DIRECTORY include/${PROJECT_NAME}/
  DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  foreach(t world_test scenario_test materials_test scene_mesh_test kinect_model_test
            renderer_test robot_test drive_script_test simulator_test world_truth_test
            dataset_writer_test calibration_scenario_test colour_sensor_test plan_pattern_scenario_test)
    catkin_add_gtest(${t} test/${t}.cc WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
    if(TARGET ${t})
      target_link_libraries(${t} groundfusion_sim_core ${GTEST_MAIN_LIBRARIES})
      target_compile_definitions(${t} PRIVATE
        GF_SIM_CONFIG_DIR="${GF_SIM_CONFIG_DIR}"
        GF_SIMULATE_DATASET_BIN="$<TARGET_FILE:simulate_dataset>"
        GF_PLAN_PATTERN_BIN="$<TARGET_FILE:plan_pattern_scenario>")
    endif()
  endforeach()
  if(TARGET dataset_writer_test)
    add_dependencies(dataset_writer_test simulate_dataset)
  endif()
  if(TARGET plan_pattern_scenario_test)
    add_dependencies(plan_pattern_scenario_test plan_pattern_scenario)
  endif()
endif()

# ---- ROS node (groundfusion_sim/ros) ----
# The live simulator node: thin over Simulator, speaking the Kobuki and OpenNI2
# topics. Finding catkin again with the ROS components only affects what follows.
find_package(catkin REQUIRED COMPONENTS
  groundfusion_core groundfusion_msgs groundfusion_ros_common roscpp nav_msgs sensor_msgs geometry_msgs
  rosgraph_msgs tf2_ros visualization_msgs std_msgs)
add_executable(sim_node ros/sim_node.cc)
target_include_directories(sim_node PRIVATE ${catkin_INCLUDE_DIRS})
target_link_libraries(sim_node groundfusion_sim_core ${catkin_LIBRARIES})
add_dependencies(sim_node ${catkin_EXPORTED_TARGETS})
install(TARGETS sim_node RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  # Drives the live node with velocity commands; checks rates, TF and motion.
  add_rostest(test/ros/sim_node.test)
  # Bad parameters (max_lag_s, realtime_factor, ...) refused at start-up, named.
  add_rostest(test/ros/sim_node_bad_params.test)
endif()
# ---- end ROS node ----
