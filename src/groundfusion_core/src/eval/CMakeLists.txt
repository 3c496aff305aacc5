gf_add_library(groundfusion_eval
  alignment.cc
  map_accuracy.cc
  trajectory_eval.cc)
target_link_libraries(groundfusion_eval PUBLIC groundfusion_geometry groundfusion_io)

add_executable(evaluate_trajectory ${PROJECT_SOURCE_DIR}/tools/evaluate_trajectory.cc)
target_link_libraries(evaluate_trajectory groundfusion_eval)
add_executable(evaluate_map ${PROJECT_SOURCE_DIR}/tools/evaluate_map.cc)
target_link_libraries(evaluate_map groundfusion_eval)
install(TARGETS evaluate_trajectory evaluate_map
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

gf_add_gtest(alignment_test ${PROJECT_SOURCE_DIR}/test/alignment_test.cc groundfusion_eval)
gf_add_gtest(trajectory_eval_test ${PROJECT_SOURCE_DIR}/test/trajectory_eval_test.cc
  groundfusion_eval)
gf_add_gtest(evaluate_trajectory_test ${PROJECT_SOURCE_DIR}/test/evaluate_trajectory_test.cc
  groundfusion_io)
if(TARGET evaluate_trajectory_test)
  add_dependencies(evaluate_trajectory_test evaluate_trajectory)
  target_compile_definitions(evaluate_trajectory_test PRIVATE
    GF_EVALUATE_TRAJECTORY_BIN="$<TARGET_FILE:evaluate_trajectory>")
endif()
gf_add_gtest(map_accuracy_test ${PROJECT_SOURCE_DIR}/test/map_accuracy_test.cc groundfusion_eval)
