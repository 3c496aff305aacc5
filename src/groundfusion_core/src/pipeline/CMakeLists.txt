gf_add_library(groundfusion_pipeline
  config_yaml.cc
  dense_slam_pipeline.cc)
target_link_libraries(groundfusion_pipeline PUBLIC groundfusion_tracking groundfusion_mapping
  groundfusion_config)

# Offline runner: TUM-layout dataset in, trajectory, map and per-frame log out.
add_executable(run_dataset ${PROJECT_SOURCE_DIR}/tools/run_dataset.cc)
target_link_libraries(run_dataset groundfusion_pipeline groundfusion_io groundfusion_eval
  groundfusion_system)
install(TARGETS run_dataset RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

gf_add_gtest(dense_slam_pipeline_test ${PROJECT_SOURCE_DIR}/test/dense_slam_pipeline_test.cc
  groundfusion_pipeline groundfusion_io groundfusion_eval)
gf_add_gtest(config_yaml_test ${PROJECT_SOURCE_DIR}/test/config_yaml_test.cc
  groundfusion_pipeline)
target_compile_definitions(config_yaml_test PRIVATE
  GF_CONFIG_DIR="${GF_CORE_REAL_DIR}/../../config")
