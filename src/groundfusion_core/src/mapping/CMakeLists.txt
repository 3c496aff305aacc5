gf_add_library(groundfusion_mapping
  block_index.cc
  surfel_map.cc
  surfel_map_config.cc
  surfel_render.cc)
target_link_libraries(groundfusion_mapping PUBLIC groundfusion_prediction groundfusion_camera
  groundfusion_geometry groundfusion_config)
# FP exception flags are never read: lets predict()'s branch-free per-pixel
# loops (the colour blend's weights) vectorise; values are unchanged (no
# reassociation).
set_source_files_properties(surfel_render.cc PROPERTIES COMPILE_OPTIONS -fno-trapping-math)

# (The test also tracks against the map's predictions.)
gf_add_gtest(surfel_map_test ${PROJECT_SOURCE_DIR}/test/surfel_map_test.cc groundfusion_mapping
  groundfusion_tracking)
