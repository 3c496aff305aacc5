cmake_minimum_required(VERSION 3.10)
project(groundfusion_core)

# ROS-free core: catkin is used only to build, export and run gtests.
find_package(catkin REQUIRED)
find_package(Eigen3 REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs calib3d features2d)
find_package(OpenMP REQUIRED)

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
add_compile_options(-Wall -Wextra)

# -march=native (AVX2/FMA), Eigen alignment kept at 16 B: see the file.
include(cmake/groundfusion_native_arch.cmake)
gf_native_arch()
# sqrt/exp without errno: no library call in the inner loops (NaN/inf unchanged).
add_compile_options(-fno-math-errno)

# Each module is its own library, defined in src/<module>/CMakeLists.txt,
# with its gtests in test/. Add a module: one name here, one add_subdirectory below.
set(GF_CORE_LIBS
  groundfusion_geometry
  groundfusion_camera
  groundfusion_config
  groundfusion_io
  groundfusion_eval
  groundfusion_prediction
  groundfusion_tracking
  groundfusion_mapping
  groundfusion_pipeline
  groundfusion_odometry
  groundfusion_fusion
  groundfusion_navmap
  groundfusion_loop
  groundfusion_system
  groundfusion_calibration_core
  groundfusion_motion
  groundfusion_mapper
)

find_package(octomap REQUIRED)
catkin_package(
  INCLUDE_DIRS include ${EIGEN3_INCLUDE_DIR} ${OCTOMAP_INCLUDE_DIRS}
  LIBRARIES ${GF_CORE_LIBS}
  DEPENDS OpenCV OCTOMAP
  CFG_EXTRAS groundfusion_native_arch.cmake
)

# The real data lives in ../shared/data beside the repository (resolved through
# symlinks, so workspaces that link this package find it too).
get_filename_component(GF_CORE_REAL_DIR "${PROJECT_SOURCE_DIR}" REALPATH)
get_filename_component(GF_SHARED_DATA_DIR "${GF_CORE_REAL_DIR}/../../../shared/data" ABSOLUTE)

include_directories(include SYSTEM ${EIGEN3_INCLUDE_DIR} ${OpenCV_INCLUDE_DIRS})

# A module library with the common settings: gf_add_library(name SOURCES...)
function(gf_add_library name)
  add_library(${name} ${ARGN})
  target_link_libraries(${name} PUBLIC ${OpenCV_LIBS} OpenMP::OpenMP_CXX)
  set_target_properties(${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  install(TARGETS ${name}
    ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
    LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
    RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
endfunction()

# A gtest of the core: gf_add_gtest(name source LIBS...)
function(gf_add_gtest name source)
  if(CATKIN_ENABLE_TESTING)
    catkin_add_gtest(${name} ${source}
      WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
    if(TARGET ${name})
      target_link_libraries(${name} ${ARGN} ${GTEST_MAIN_LIBRARIES})
      target_compile_definitions(${name} PRIVATE
        GF_SHARED_DATA_DIR="${GF_SHARED_DATA_DIR}")
    endif()
  endif()
endfunction()

add_subdirectory(src/geometry)
add_subdirectory(src/camera)
add_subdirectory(src/config)
add_subdirectory(src/io)
add_subdirectory(src/eval)
add_subdirectory(src/prediction)
add_subdirectory(src/tracking)
add_subdirectory(src/mapping)
add_subdirectory(src/pipeline)
add_subdirectory(src/odometry)
add_subdirectory(src/fusion)
add_subdirectory(src/navmap)
add_subdirectory(src/loop)
add_subdirectory(src/system)
add_subdirectory(src/calibration)
add_subdirectory(src/motion)
add_subdirectory(src/mapper)

install(DIRECTORY include/${PROJECT_NAME}/
  DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})
