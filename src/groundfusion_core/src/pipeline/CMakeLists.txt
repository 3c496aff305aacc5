gf_add_library(groundfusion_pipeline
  config_yaml.cc
  visual_front_end.cc)
target_link_libraries(groundfusion_pipeline PUBLIC groundfusion_tracking groundfusion_mapping
  groundfusion_config)

gf_add_gtest(visual_front_end_test ${PROJECT_SOURCE_DIR}/test/visual_front_end_test.cc
  groundfusion_pipeline groundfusion_io groundfusion_eval)
gf_add_gtest(config_yaml_test ${PROJECT_SOURCE_DIR}/test/config_yaml_test.cc
  groundfusion_pipeline)
target_compile_definitions(config_yaml_test PRIVATE
  GF_CONFIG_DIR="${GF_CORE_REAL_DIR}/../../config")
