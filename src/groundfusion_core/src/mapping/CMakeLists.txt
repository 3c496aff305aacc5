gf_add_library(groundfusion_mapping
  surfel_map.cc
  surfel_render.cc)
target_link_libraries(groundfusion_mapping PUBLIC groundfusion_tracking groundfusion_camera
  groundfusion_geometry)

gf_add_gtest(surfel_map_test ${PROJECT_SOURCE_DIR}/test/surfel_map_test.cc groundfusion_mapping)
