find_package(yaml-cpp REQUIRED)
gf_add_library(groundfusion_system slam_system.cc)
target_link_libraries(groundfusion_system PUBLIC groundfusion_pipeline groundfusion_fusion
  groundfusion_odometry yaml-cpp)
gf_add_gtest(slam_system_test ${PROJECT_SOURCE_DIR}/test/slam_system_test.cc groundfusion_system
  groundfusion_eval)
if(TARGET slam_system_test)
  target_compile_definitions(slam_system_test PRIVATE
    GF_CONFIG_DIR="${GF_CORE_REAL_DIR}/../../config")
endif()
