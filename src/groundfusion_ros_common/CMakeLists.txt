cmake_minimum_required(VERSION 3.10)
project(groundfusion_ros_common)

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
add_compile_options(-Wall -Wextra)

find_package(catkin REQUIRED COMPONENTS groundfusion_core roscpp sensor_msgs geometry_msgs tf2_ros cv_bridge)

catkin_package(
  INCLUDE_DIRS include
  LIBRARIES groundfusion_ros_common
  CATKIN_DEPENDS groundfusion_core roscpp sensor_msgs geometry_msgs tf2_ros cv_bridge
)

include_directories(include ${catkin_INCLUDE_DIRS})

# Parameters onto config structs, messages <-> core types, waiting TF lookups.
add_library(groundfusion_ros_common src/param_reader.cc src/conversions.cc src/tf_lookup.cc)
target_link_libraries(groundfusion_ros_common ${catkin_LIBRARIES})
add_dependencies(groundfusion_ros_common ${catkin_EXPORTED_TARGETS})

install(TARGETS groundfusion_ros_common
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})
install(DIRECTORY include/${PROJECT_NAME}/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  catkin_add_gtest(conversions_test test/conversions_test.cc)
  target_link_libraries(conversions_test groundfusion_ros_common ${catkin_LIBRARIES} ${GTEST_MAIN_LIBRARIES})
endif()
