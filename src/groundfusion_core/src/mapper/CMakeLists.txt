gf_add_library(groundfusion_mapper
  background_export.cc
  keyframe_store.cc
  map_export.cc
  map_snapshot.cc
  process_memory.cc
  mapper.cc)
target_link_libraries(groundfusion_mapper PUBLIC groundfusion_system groundfusion_navmap groundfusion_mapping
  groundfusion_io)

# Offline runner: the Mapper on a TUM-layout dataset; the robot's map files out.
add_executable(run_dataset ${PROJECT_SOURCE_DIR}/tools/run_dataset.cc)
target_link_libraries(run_dataset groundfusion_mapper groundfusion_pipeline groundfusion_io groundfusion_eval)
install(TARGETS run_dataset RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

gf_add_gtest(mapper_test ${PROJECT_SOURCE_DIR}/test/mapper_test.cc groundfusion_mapper)
gf_add_gtest(map_export_test ${PROJECT_SOURCE_DIR}/test/map_export_test.cc groundfusion_mapper
  groundfusion_eval)
# The fault suite (docs/reliability.md): each fault and bad input on the Mapper.
gf_add_gtest(mapper_fault_test ${PROJECT_SOURCE_DIR}/test/mapper_fault_test.cc groundfusion_mapper)
# The allocator settings the runtimes apply (a binary of its own: they are process-wide).
gf_add_gtest(process_memory_test ${PROJECT_SOURCE_DIR}/test/process_memory_test.cc groundfusion_mapper)
