find_package(octomap REQUIRED)
gf_add_library(groundfusion_navmap octomap_export.cc)
target_include_directories(groundfusion_navmap SYSTEM PUBLIC ${OCTOMAP_INCLUDE_DIRS})
target_link_libraries(groundfusion_navmap PUBLIC groundfusion_camera groundfusion_geometry
  groundfusion_io ${OCTOMAP_LIBRARIES})
gf_add_gtest(octomap_export_test ${PROJECT_SOURCE_DIR}/test/octomap_export_test.cc groundfusion_navmap)

# Two OctoMaps compared voxel by voxel.
add_executable(compare_octomaps ${PROJECT_SOURCE_DIR}/tools/compare_octomaps.cc)
target_link_libraries(compare_octomaps groundfusion_navmap groundfusion_io)
install(TARGETS compare_octomaps RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
