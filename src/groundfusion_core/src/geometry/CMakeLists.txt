gf_add_library(groundfusion_geometry se3.cc)
gf_add_gtest(se3_test ${PROJECT_SOURCE_DIR}/test/se3_test.cc groundfusion_geometry)
