gf_add_library(groundfusion_tracking
  dense_tracker.cc
  dense_tracker_config.cc)
target_link_libraries(groundfusion_tracking PUBLIC groundfusion_prediction groundfusion_camera
  groundfusion_geometry groundfusion_config)
# FP exception flags are never read: lets branch-free per-pixel loops (the
# photometric edge mask) vectorise; values unchanged (no reassociation).
set_source_files_properties(dense_tracker.cc PROPERTIES COMPILE_OPTIONS -fno-trapping-math)

gf_add_gtest(dense_tracker_test ${PROJECT_SOURCE_DIR}/test/dense_tracker_test.cc
  groundfusion_tracking groundfusion_mapping)
