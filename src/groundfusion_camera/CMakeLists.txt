cmake_minimum_required(VERSION 3.10)
project(groundfusion_camera)

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
add_compile_options(-Wall -Wextra)

# ---- ROS-free core: frame sources, clock mapping, camera_info, publishing logic ----
# groundfusion_core only (its ConfigReader reads the camera_calibration YAML); the
# ROS components are found again for the nodelet below, as groundfusion_sim does.
find_package(catkin REQUIRED COMPONENTS groundfusion_core)
find_package(OpenCV REQUIRED COMPONENTS core imgproc)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(OPENNI2 REQUIRED libopenni2)
pkg_check_modules(FREENECT REQUIRED libfreenect)
set(GF_CAMERA_CORE_LIBRARIES ${catkin_LIBRARIES})
set(GF_CAMERA_CORE_INCLUDE_DIRS ${catkin_INCLUDE_DIRS})

# ---- The nodelet: parameters onto the core's configs, frames into messages ----
find_package(catkin REQUIRED COMPONENTS
  groundfusion_core groundfusion_ros_common roscpp nodelet pluginlib sensor_msgs geometry_msgs
  diagnostic_msgs image_transport tf2_ros)

catkin_package(
  INCLUDE_DIRS include
  LIBRARIES groundfusion_camera_driver groundfusion_camera_nodelet
  CATKIN_DEPENDS groundfusion_core groundfusion_ros_common roscpp nodelet pluginlib sensor_msgs
    geometry_msgs diagnostic_msgs image_transport tf2_ros
  DEPENDS OpenCV
)

# The library names avoid groundfusion_core's libgroundfusion_camera.so (the
# pinhole model), which shares the devel space's lib/.
add_library(groundfusion_camera_driver
  src/raw_frame.cc
  src/frame_source.cc
  src/frame_pairer.cc
  src/stamp_mapper.cc
  src/camera_calibration.cc
  src/synthetic_source.cc
  src/openni2_source.cc
  src/freenect_source.cc
  src/frame_source_factory.cc
  src/frame_publisher_logic.cc
  src/source_supervisor.cc
)
target_include_directories(groundfusion_camera_driver PUBLIC include ${GF_CAMERA_CORE_INCLUDE_DIRS})
target_include_directories(groundfusion_camera_driver SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
target_include_directories(groundfusion_camera_driver SYSTEM PRIVATE
  ${OPENNI2_INCLUDE_DIRS} ${FREENECT_INCLUDE_DIRS})
target_link_libraries(groundfusion_camera_driver PUBLIC ${GF_CAMERA_CORE_LIBRARIES} ${OpenCV_LIBS}
  Threads::Threads PRIVATE ${OPENNI2_LIBRARIES} ${FREENECT_LIBRARIES})
set_target_properties(groundfusion_camera_driver PROPERTIES POSITION_INDEPENDENT_CODE ON)

add_library(groundfusion_camera_nodelet src/camera_params.cc src/camera_nodelet.cc)
target_include_directories(groundfusion_camera_nodelet PRIVATE include ${catkin_INCLUDE_DIRS})
target_link_libraries(groundfusion_camera_nodelet groundfusion_camera_driver ${catkin_LIBRARIES})
add_dependencies(groundfusion_camera_nodelet ${catkin_EXPORTED_TARGETS})

install(TARGETS groundfusion_camera_driver groundfusion_camera_nodelet
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})
install(DIRECTORY include/${PROJECT_NAME}/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})
install(FILES nodelet_plugins.xml DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
install(DIRECTORY config launch DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  # Core gtests: no master, no device. The .oni writer makes recordings that
  # OpenNI2's file device plays back.
  add_library(groundfusion_camera_test_support STATIC EXCLUDE_FROM_ALL test/oni_writer.cc)
  target_link_libraries(groundfusion_camera_test_support groundfusion_camera_driver)
  foreach(t stamp_mapper_test frame_pairer_test camera_calibration_test synthetic_source_test
            frame_publisher_logic_test source_supervisor_test openni2_source_test freenect_source_test)
    catkin_add_gtest(${t} test/${t}.cc WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
    if(TARGET ${t})
      target_link_libraries(${t} groundfusion_camera_test_support groundfusion_camera_driver
        ${GTEST_MAIN_LIBRARIES})
      target_compile_definitions(${t} PRIVATE
        GF_CAMERA_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/test/data")
    endif()
  endforeach()

  find_package(rostest REQUIRED)
  # Parameters: config/camera.yaml states the defaults; bad values refused by name.
  add_rostest_gtest(camera_params_test test/camera_params.test test/camera_params_test.cc)
  target_include_directories(camera_params_test PRIVATE include ${catkin_INCLUDE_DIRS})
  target_link_libraries(camera_params_test groundfusion_camera_nodelet ${catkin_LIBRARIES})
  # No device here: the openni2 and freenect nodelets say so, retry, the manager stays up.
  add_rostest(test/camera_no_device.test DEPENDENCIES groundfusion_camera_nodelet)
  # The synthetic source: topics, encodings, camera_info from a YAML, TF, ~30 Hz.
  add_rostest(test/camera_synthetic.test DEPENDENCIES groundfusion_camera_nodelet)
endif()
