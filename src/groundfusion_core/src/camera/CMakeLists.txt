gf_add_library(groundfusion_camera pinhole_camera.cc rgbd_frame.cc)
gf_add_gtest(pinhole_camera_test ${PROJECT_SOURCE_DIR}/test/pinhole_camera_test.cc groundfusion_camera)
gf_add_gtest(rgbd_frame_test ${PROJECT_SOURCE_DIR}/test/rgbd_frame_test.cc groundfusion_camera)
