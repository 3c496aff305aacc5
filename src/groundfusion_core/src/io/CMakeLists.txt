gf_add_library(groundfusion_io
  atomic_file.cc
  command_line.cc
  json_writer.cc
  parse_number.cc
  ply_writer.cc
  text_table.cc
  timestamp_association.cc
  trajectory_io.cc
  tum_dataset.cc)
target_link_libraries(groundfusion_io PUBLIC groundfusion_camera groundfusion_geometry)

gf_add_gtest(tum_dataset_test ${PROJECT_SOURCE_DIR}/test/tum_dataset_test.cc groundfusion_io
  groundfusion_eval)
gf_add_gtest(trajectory_io_test ${PROJECT_SOURCE_DIR}/test/trajectory_io_test.cc groundfusion_io)
gf_add_gtest(timestamp_association_test ${PROJECT_SOURCE_DIR}/test/timestamp_association_test.cc
  groundfusion_io)
gf_add_gtest(ply_writer_test ${PROJECT_SOURCE_DIR}/test/ply_writer_test.cc groundfusion_io groundfusion_eval)
gf_add_gtest(command_line_test ${PROJECT_SOURCE_DIR}/test/command_line_test.cc groundfusion_io)
