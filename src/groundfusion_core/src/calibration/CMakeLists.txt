gf_add_library(groundfusion_calibration_core extrinsic_calibration.cc)
target_link_libraries(groundfusion_calibration_core PUBLIC groundfusion_geometry groundfusion_camera
  groundfusion_odometry groundfusion_fusion)
gf_add_gtest(extrinsic_calibration_test ${PROJECT_SOURCE_DIR}/test/extrinsic_calibration_test.cc
  groundfusion_calibration_core)

# The offline calibration on a recorded dataset (TUM layout + odometry.txt).
add_executable(calibrate_extrinsic ${PROJECT_SOURCE_DIR}/tools/calibrate_extrinsic.cc)
target_link_libraries(calibrate_extrinsic groundfusion_calibration_core groundfusion_io)
install(TARGETS calibrate_extrinsic RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
