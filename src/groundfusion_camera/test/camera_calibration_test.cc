#include "groundfusion_camera/camera_calibration.h"

#include <gtest/gtest.h>

#include <cctype>
#include <cmath>

#include "groundfusion_core/config/config_reader.h"
#include "test_util.h"

namespace groundfusion_camera {
namespace {

using testing::dataFile;
using testing::TempDir;

const char* kGood = R"(image_width: 640
image_height: 480
camera_name: rgb
camera_matrix:
  rows: 3
  cols: 3
  data: [525, 0, 319.5, 0, 525, 239.5, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [0.1, 0, 0, 0, 0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [525, 0, 319.5, 0, 0, 525, 239.5, 0, 0, 0, 1, 0]
)";

std::string replaced(const std::string& text, const std::string& from, const std::string& to) {
  std::string s = text;
  const size_t at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return s.replace(at, from.size(), to);
}

// The error reading `text` (empty when it reads).
std::string errorOf(const std::string& text) {
  TempDir dir;
  try {
    readCameraCalibrationYaml(dir.write("c.yaml", text));
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

TEST(CameraCalibrationTest, ReadsTheCameraCalibrationToolsFormat) {
  const CameraCalibration c = readCameraCalibrationYaml(dataFile("rgb_calibration.yaml"));
  EXPECT_EQ(c.width, 640);
  EXPECT_EQ(c.height, 480);
  EXPECT_EQ(c.camera_name, "rgb_A00362A12345");
  EXPECT_DOUBLE_EQ(c.fx(), 517.3);
  EXPECT_DOUBLE_EQ(c.fy(), 516.5);
  EXPECT_DOUBLE_EQ(c.cx(), 318.6);
  EXPECT_DOUBLE_EQ(c.cy(), 255.3);
  EXPECT_EQ(c.distortion_model, "plumb_bob");
  ASSERT_EQ(c.D.size(), 5u);
  EXPECT_DOUBLE_EQ(c.D[0], 0.2624);
  EXPECT_DOUBLE_EQ(c.D[4], 1.1633);
  EXPECT_DOUBLE_EQ(c.R[4], 1.0);
  EXPECT_DOUBLE_EQ(c.P[0], 517.3);
  EXPECT_DOUBLE_EQ(c.P[6], 255.3);
}

TEST(CameraCalibrationTest, AcceptsAFileUrlAsCameraInfoManagerDoes) {
  const CameraCalibration c = readCameraCalibrationYaml("file://" + dataFile("depth_calibration.yaml"));
  EXPECT_DOUBLE_EQ(c.fx(), 580.5);
}

TEST(CameraCalibrationTest, WritesWhatItReads) {
  TempDir dir;
  CameraCalibration c = readCameraCalibrationYaml(dataFile("rgb_calibration.yaml"));
  writeCameraCalibrationYaml(c, dir.file("out.yaml"));
  const CameraCalibration back = readCameraCalibrationYaml(dir.file("out.yaml"));
  EXPECT_EQ(back.camera_name, c.camera_name);
  EXPECT_EQ(back.K, c.K);
  EXPECT_EQ(back.D, c.D);
  EXPECT_EQ(back.R, c.R);
  EXPECT_EQ(back.P, c.P);
}

TEST(CameraCalibrationTest, MalformedFilesAreNamedWithTheKeyAndLine) {
  ASSERT_EQ(errorOf(kGood), "");
  struct Case {
    std::string text, expect;
  } cases[] = {
      {replaced(kGood, "image_width: 640\n", ""), "image_width"},
      {replaced(kGood, "  data: [525, 0, 319.5, 0, 525, 239.5, 0, 0, 1]", "  data: [525, 0, 319.5]"), "data"},
      {replaced(kGood, "  rows: 3\n  cols: 4", "  rows: 4\n  cols: 4"), "rows"},
      {replaced(kGood, "data: [525, 0, 319.5, 0, 525,", "data: [-525, 0, 319.5, 0, 525,"), "camera_matrix"},
      {replaced(kGood, "  cols: 5\n  data: [0.1, 0, 0, 0, 0]", "  cols: 4\n  data: [0.1, 0, 0, 0]"),
       "distortion_coefficients"},
      {replaced(kGood, "camera_name: rgb", "camera_name: rgb\ncamera_nmae: typo"), "camera_nmae"},
      {replaced(kGood, "projection_matrix:", "projection:"), "projection_matrix"},
  };
  for (const Case& c : cases) {
    const std::string e = errorOf(c.text);
    EXPECT_NE(e.find(c.expect), std::string::npos) << "expected '" << c.expect << "' in: " << e;
    EXPECT_NE(e.find("c.yaml"), std::string::npos) << "the file is not named: " << e;
  }
  // The line of the bad value: "<file>:<line>: ...".
  const std::string e = errorOf(replaced(kGood, "data: [525, 0, 319.5, 0, 525,", "data: [-525, 0, 319.5, 0, 525,"));
  const size_t at = e.find("c.yaml:");
  ASSERT_NE(at, std::string::npos) << e;
  EXPECT_TRUE(std::isdigit(static_cast<unsigned char>(e[at + 7]))) << "no line number: " << e;
  try {
    readCameraCalibrationYaml("/nonexistent/rgb.yaml");
    FAIL();
  } catch (const groundfusion::ConfigError& err) {
    EXPECT_NE(std::string(err.what()).find("/nonexistent/rgb.yaml"), std::string::npos) << err.what();
  }
}

TEST(CameraCalibrationTest, FromTheFieldOfViewAsOpenni2CameraDoes) {
  const double hfov = 2.0 * std::atan(320.0 / 570.3);
  const CameraCalibration c = calibrationFromFieldOfView(640, 480, hfov, "rgb");
  EXPECT_NEAR(c.fx(), 570.3, 1e-9);
  EXPECT_NEAR(c.fy(), 570.3, 1e-9);
  EXPECT_DOUBLE_EQ(c.cx(), 319.5);
  EXPECT_DOUBLE_EQ(c.cy(), 239.5);
  EXPECT_NEAR(c.P[0], 570.3, 1e-9);
  EXPECT_EQ(c.D, std::vector<double>(5, 0.0));
  EXPECT_NO_THROW(c.validate());
  // Unknown field of view: the Kinect's nominal 525 px at 640 px, scaled.
  const CameraCalibration small = calibrationFromFieldOfView(320, 240, 0.0);
  EXPECT_DOUBLE_EQ(small.fx(), 262.5);
  EXPECT_DOUBLE_EQ(small.cx(), 159.5);
}

}  // namespace
}  // namespace groundfusion_camera
