gf_add_library(groundfusion_system slam_system.cc slam_system_config.cc)
target_link_libraries(groundfusion_system PUBLIC groundfusion_pipeline groundfusion_fusion
  groundfusion_odometry groundfusion_config groundfusion_loop)
gf_add_gtest(slam_system_test ${PROJECT_SOURCE_DIR}/test/slam_system_test.cc groundfusion_system
  groundfusion_eval)
if(TARGET slam_system_test)
  target_compile_definitions(slam_system_test PRIVATE
    GF_CONFIG_DIR="${GF_CORE_REAL_DIR}/../../config")
endif()
# The offline runner (tools/run_dataset.cc, built in src/mapper) on a
# synthetic dataset written by the test.
gf_add_gtest(run_dataset_test ${PROJECT_SOURCE_DIR}/test/run_dataset_test.cc groundfusion_io
  groundfusion_odometry)
if(TARGET run_dataset_test)
  add_dependencies(run_dataset_test run_dataset)
  target_compile_definitions(run_dataset_test PRIVATE
    GF_RUN_DATASET_BIN="$<TARGET_FILE:run_dataset>")
endif()
