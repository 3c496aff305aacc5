gf_add_library(groundfusion_tracking
  dense_tracker.cc
  dense_tracker_config.cc)
target_link_libraries(groundfusion_tracking PUBLIC groundfusion_prediction groundfusion_camera
  groundfusion_geometry groundfusion_config)

gf_add_gtest(dense_tracker_test ${PROJECT_SOURCE_DIR}/test/dense_tracker_test.cc
  groundfusion_tracking groundfusion_mapping)
