gf_add_library(groundfusion_odometry odometry_buffer.cc odometry_buffer_config.cc extrinsic_yaml.cc)
target_link_libraries(groundfusion_odometry PUBLIC groundfusion_geometry groundfusion_io
  groundfusion_config)
gf_add_gtest(odometry_buffer_test ${PROJECT_SOURCE_DIR}/test/odometry_buffer_test.cc groundfusion_odometry)
gf_add_gtest(camera_odometry_test ${PROJECT_SOURCE_DIR}/test/camera_odometry_test.cc groundfusion_odometry)
if(TARGET camera_odometry_test)
  target_compile_definitions(camera_odometry_test PRIVATE
    GF_CALIBRATION_DIR="${GF_CORE_REAL_DIR}/../../calibration")
endif()
