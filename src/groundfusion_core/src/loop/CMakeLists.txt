# Loop closure: the pose graph (Ceres), place recognition (ORB, RANSAC) and
# the loop closer that runs them beside tracking.
find_package(Ceres REQUIRED)
gf_add_library(groundfusion_loop
  loop_closer.cc
  place_recognition.cc
  pose_graph.cc)
target_link_libraries(groundfusion_loop PUBLIC groundfusion_tracking groundfusion_prediction
  groundfusion_camera groundfusion_geometry groundfusion_config ${OpenCV_LIBS} Ceres::ceres)

gf_add_gtest(pose_graph_test ${PROJECT_SOURCE_DIR}/test/pose_graph_test.cc groundfusion_loop)
gf_add_gtest(place_recognition_test ${PROJECT_SOURCE_DIR}/test/place_recognition_test.cc
  groundfusion_loop)
gf_add_gtest(loop_closer_test ${PROJECT_SOURCE_DIR}/test/loop_closer_test.cc groundfusion_loop
  groundfusion_system groundfusion_eval)
if(TARGET loop_closer_test)
  target_compile_definitions(loop_closer_test PRIVATE
    GF_CONFIG_DIR="${GF_CORE_REAL_DIR}/../../config")
endif()
