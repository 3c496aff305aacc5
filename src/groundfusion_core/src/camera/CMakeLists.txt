gf_add_library(groundfusion_camera pinhole_camera.cc rgbd_frame.cc undistorter.cc)
gf_add_gtest(pinhole_camera_test ${PROJECT_SOURCE_DIR}/test/pinhole_camera_test.cc groundfusion_camera)
gf_add_gtest(rgbd_frame_test ${PROJECT_SOURCE_DIR}/test/rgbd_frame_test.cc groundfusion_camera)
# With the tracker (defined later): a rectified frame tracks as an undistorted one.
gf_add_gtest(undistorter_test ${PROJECT_SOURCE_DIR}/test/undistorter_test.cc groundfusion_camera
  groundfusion_tracking)
# FP exception flags are never read: lets the branch-free per-pixel loops
# (vertex maps) vectorise; values are unchanged (no reassociation).
target_compile_options(groundfusion_camera PRIVATE -fno-trapping-math)
