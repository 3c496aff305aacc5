#include "groundfusion_camera/camera_params.h"

#include <gtest/gtest.h>
#include <ros/ros.h>

#include "groundfusion_ros_common/param_reader.h"

namespace groundfusion_camera {
namespace {

// Each test uses its own private namespace on the parameter server.
ros::NodeHandle freshNamespace(const std::string& name) {
  ros::NodeHandle nh("~" + name);
  nh.deleteParam("");
  return nh;
}

std::string errorOf(const ros::NodeHandle& nh) {
  try {
    loadCameraNodeConfig(nh);
  } catch (const groundfusion_ros::ParameterError& e) {
    return e.what();
  }
  return "";
}

TEST(CameraParamsTest, TheShippedConfigStatesTheDefaults) {
  ros::NodeHandle nh("shipped");
  ASSERT_TRUE(nh.hasParam("backend")) << "config/camera.yaml was not loaded by the .test file";
  const CameraNodeConfig c = loadCameraNodeConfig(nh);
  EXPECT_TRUE(c.unknown.empty()) << "config/camera.yaml has a key the loader ignores: " << c.unknown.front();
  const CameraNodeConfig defaults = loadCameraNodeConfig(freshNamespace("defaults"));
  ASSERT_EQ(c.effective.size(), defaults.effective.size());
  for (size_t i = 0; i < c.effective.size(); ++i) {
    EXPECT_EQ(c.effective[i], defaults.effective[i])
        << "config/camera.yaml's " << c.effective[i].first << " differs from the default";
  }
  // Every parameter the loader reads is in the file (documented there).
  for (const auto& [key, value] : defaults.effective) {
    if (key.rfind("synthetic_", 0) == 0) continue;  // the test source's, in docs/nodes/camera_nodelet.md
    EXPECT_TRUE(nh.hasParam(key)) << key << " is missing from config/camera.yaml";
  }
  EXPECT_EQ(c.ros.backend, "openni2");
  EXPECT_EQ(c.source.width, 640);
  EXPECT_EQ(c.publisher.width, 640);  // one size for the source and the publisher
  EXPECT_EQ(c.publisher.frames.rgb_optical, "camera_rgb_optical_frame");
}

TEST(CameraParamsTest, ValuesReachTheStructs) {
  ros::NodeHandle nh = freshNamespace("values");
  std::string data_dir;
  ASSERT_TRUE(ros::NodeHandle("~").getParam("data_dir", data_dir));
  nh.setParam("backend", "synthetic");
  nh.setParam("width", 320);
  nh.setParam("height", 240);
  nh.setParam("fps", 15);
  nh.setParam("retry_period_s", 0.5);
  nh.setParam("synthetic_bayer", true);
  nh.setParam("depth_calibration_file", data_dir + "/small_calibration.yaml");
  const CameraNodeConfig c = loadCameraNodeConfig(nh);
  EXPECT_EQ(c.ros.backend, "synthetic");
  EXPECT_EQ(c.source.width, 320);
  EXPECT_EQ(c.publisher.height, 240);
  EXPECT_EQ(c.publisher.fps, 15);
  EXPECT_DOUBLE_EQ(c.supervisor.retry_period_s, 0.5);
  EXPECT_TRUE(c.synthetic.bayer);
}

TEST(CameraParamsTest, BadValuesAreRefusedByName) {
  struct Case {
    const char* name;
    XmlRpc::XmlRpcValue value;
    const char* expect;
  };
  const Case cases[] = {
      {"backend", XmlRpc::XmlRpcValue("kinect2"), "backend"},
      {"width", XmlRpc::XmlRpcValue(-1), "width"},
      {"fps", XmlRpc::XmlRpcValue(0), "fps"},
      {"colour_format", XmlRpc::XmlRpcValue("yuv"), "colour_format"},
      {"stamp_source", XmlRpc::XmlRpcValue("gps"), "stamp_source"},
      {"debayer", XmlRpc::XmlRpcValue("vng"), "debayer"},
      {"retry_period_s", XmlRpc::XmlRpcValue(0.0), "retry_period_s"},
      {"no_frame_timeout_s", XmlRpc::XmlRpcValue(0.1), "no_frame_timeout_s"},
      {"rgb_optical_frame", XmlRpc::XmlRpcValue("camera_depth_optical_frame"), "rgb_optical_frame"},
      {"synthetic_drop_every", XmlRpc::XmlRpcValue(1), "synthetic_drop_every"},
      {"rgb_calibration_file", XmlRpc::XmlRpcValue("/nonexistent/rgb.yaml"), "/nonexistent/rgb.yaml"},
      {"width", XmlRpc::XmlRpcValue("wide"), "width"},  // wrong type
      {"queue_size", XmlRpc::XmlRpcValue(0), "queue_size"},
  };
  int i = 0;
  for (const Case& c : cases) {
    ros::NodeHandle nh = freshNamespace("bad" + std::to_string(i++));
    XmlRpc::XmlRpcValue v = c.value;
    nh.setParam(c.name, v);
    const std::string e = errorOf(nh);
    EXPECT_NE(e.find(c.expect), std::string::npos) << c.name << ": " << e;
  }
  // A calibration for another size than the stream's.
  std::string data_dir;
  ASSERT_TRUE(ros::NodeHandle("~").getParam("data_dir", data_dir));
  ros::NodeHandle nh = freshNamespace("size");
  nh.setParam("rgb_calibration_file", data_dir + "/small_calibration.yaml");
  const std::string e = errorOf(nh);
  EXPECT_NE(e.find("320x240"), std::string::npos) << e;
  EXPECT_NE(e.find("640x480"), std::string::npos) << e;
}

TEST(CameraParamsTest, MisspeltParametersAreReported) {
  ros::NodeHandle nh = freshNamespace("typo");
  nh.setParam("retry_period", 1.0);
  const CameraNodeConfig c = loadCameraNodeConfig(nh);
  ASSERT_EQ(c.unknown.size(), 1u);
  EXPECT_EQ(c.unknown[0], "retry_period");
}

}  // namespace
}  // namespace groundfusion_camera

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "camera_params_test");
  ros::NodeHandle nh;
  return RUN_ALL_TESTS();
}
