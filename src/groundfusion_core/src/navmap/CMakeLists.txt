find_package(octomap REQUIRED)
gf_add_library(groundfusion_navmap octomap_export.cc)
target_include_directories(groundfusion_navmap SYSTEM PUBLIC ${OCTOMAP_INCLUDE_DIRS})
target_link_libraries(groundfusion_navmap PUBLIC groundfusion_camera groundfusion_geometry
  groundfusion_io ${OCTOMAP_LIBRARIES})
gf_add_gtest(octomap_export_test ${PROJECT_SOURCE_DIR}/test/octomap_export_test.cc groundfusion_navmap)
