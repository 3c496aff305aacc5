// The fault suite of the mapping runtime: each fault and bad input that the
// robot meets (docs/reliability.md), injected into the Mapper that both the
// nodelet and run_dataset drive. For each: the frame is refused with a message
// naming the problem, the map keeps its surfels, a map saved before and after
// is the same file, and the next good frame is processed.
#include <gtest/gtest.h>
#include <stdlib.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>

#include "groundfusion_core/mapper/mapper.h"
#include "synthetic_drive.h"
#include "synthetic_scene.h"

namespace groundfusion {
namespace {

namespace fs = std::filesystem;
using test::basePose;
using test::extrinsic;
using test::groundTruthCamera;

std::string readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

class MapperFaultTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string t = (fs::temp_directory_path() / "mapper_fault_test.XXXXXX").string();
    ASSERT_NE(mkdtemp(t.data()), nullptr);
    dir_ = t;
  }
  void TearDown() override { fs::remove_all(dir_); }

  static MapperConfig config() {
    MapperConfig c;
    c.system.front_end.camera = test::halfKinectCamera();
    c.system.front_end.min_valid_pixels = 500;
    c.system.fusion.mode = FusionMode::kAdaptive;
    return c;
  }
  // A frame at t with the odometry at its stamp, as the nodelet feeds it (TF
  // looked up at the image stamp); `odometry_offset_x` moves the odometry.
  MapperInput liveFrame(Mapper& m, double t, double odometry_offset_x = 0.0, bool odometry = true) const {
    if (odometry) {
      const SE3 T = basePose(t);
      OdometrySample s;
      s.t = t;
      s.x = T.translation().x() + odometry_offset_x;
      s.y = T.translation().y();
      s.yaw = so3Log(T.rotation()).z();
      m.addOdometry(s);
    }
    MapperInput in;
    in.frame = room_.render(test::halfKinectCamera(), groundTruthCamera(t), t, 0.001, 0.0015,
                            static_cast<uint32_t>(1000 * t + 1));
    in.camera = test::halfKinectCamera();
    in.camera_frame = "camera";
    in.clock_s = t + 0.03;
    return in;
  }
  size_t surfels(const Mapper& m) const { return m.system()->map().active().size() + m.system()->map().inactive().size(); }

  test::SyntheticScene room_ = test::SyntheticScene::room();
  std::string dir_;
};

TEST_F(MapperFaultTest, BadInputIsRefusedByNameAndTheMapIsUntouched) {
  Mapper m(config());
  m.setExtrinsic(extrinsic());
  double t = 1.0;
  for (int i = 0; i < 6; ++i, t += 1 / 30.0) ASSERT_TRUE(m.process(liveFrame(m, t)).processed());
  const double last = t - 1 / 30.0;
  ASSERT_TRUE(m.save(dir_ + "/before").success);
  const size_t n = surfels(m);

  struct Case {
    const char* name;
    std::function<void(MapperInput*)> spoil;
    const char* named;  // a word of the message
  };
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const std::vector<Case> cases = {
      {"colour of the wrong type", [](MapperInput* in) { in->frame.rgb = cv::Mat(in->frame.depth.size(), CV_16UC1, cv::Scalar(1)); }, "colour"},
      {"depth of the wrong type", [](MapperInput* in) { in->frame.depth = cv::Mat(in->frame.depth.size(), CV_16UC1, cv::Scalar(1)); }, "depth"},
      {"depth of another size", [](MapperInput* in) { in->frame.depth = cv::Mat(10, 10, CV_32FC1, cv::Scalar(1.0f)); }, "depth"},
      {"empty colour", [](MapperInput* in) { in->frame.rgb = cv::Mat(); }, "colour"},
      {"all depth NaN", [nan](MapperInput* in) { in->frame.depth.setTo(nan); }, "valid depth"},
      {"all depth zero", [](MapperInput* in) { in->frame.depth.setTo(0.0f); }, "valid depth"},
      {"NaN in K", [](MapperInput* in) { in->camera.fx = std::numeric_limits<double>::quiet_NaN(); }, "fx"},
      {"K = 0", [](MapperInput* in) { in->camera.fx = in->camera.fy = 0.0; }, "fx"},
      {"principal point outside the image", [](MapperInput* in) { in->camera.cx = 1e4; }, "cx"},
      {"intrinsics changed", [](MapperInput* in) { in->camera.fx *= 1.1; }, "intrinsics changed"},
      {"camera changed size", [](MapperInput* in) { in->camera = in->camera.level(1); }, "changed size"},
      {"frame name changed", [](MapperInput* in) { in->camera_frame = "other"; }, "frame changed"},
      {"stamp NaN", [](MapperInput* in) { in->frame.timestamp_s = std::nan(""); }, "not a finite time"},
      {"stamp repeated", [last](MapperInput* in) { in->frame.timestamp_s = last; }, "not after the last"},
      {"stamp 5 s in the past", [last](MapperInput* in) { in->frame.timestamp_s = last - 5.0; }, "stale frame"},
      {"stamp 1000 s in the future", [](MapperInput* in) { in->frame.timestamp_s += 1000.0; }, "from the future"},
  };
  for (const Case& c : cases) {
    MapperInput in = liveFrame(m, t, 0.0, false);
    c.spoil(&in);
    const MapperFrameResult r = m.process(in);
    EXPECT_EQ(r.status, MapperFrameStatus::kRejected) << c.name;
    EXPECT_NE(r.problem.find(c.named), std::string::npos) << c.name << ": " << r.problem;
    EXPECT_FALSE(r.map_reset) << c.name;
    EXPECT_EQ(surfels(m), n) << c.name;
  }
  ASSERT_TRUE(m.save(dir_ + "/after").success);
  for (const char* f : {"map.ply", "map.bt", "map.pgm", "trajectory.txt"}) {
    EXPECT_EQ(readFile(dir_ + "/before/" + f), readFile(dir_ + "/after/" + f)) << f << " changed";
  }
  // Still up: the next good frame is processed.
  const MapperFrameResult r = m.process(liveFrame(m, t));
  EXPECT_TRUE(r.processed()) << r.problem;
  EXPECT_EQ(m.stats().frames_rejected, cases.size());
}

TEST_F(MapperFaultTest, OdometryTeleportsAndGapsOnTheLiveStream) {
  Mapper m(config());
  m.setExtrinsic(extrinsic());
  double offset = 0.0;
  int rejected_in_gap = 0;
  for (int i = 0; i < 40; ++i) {
    const double t = 1.0 + i / 30.0;
    if (i == 10) offset = 10.0;    // a teleport: the odometry jumps 10 m
    if (i == 20) offset = -3.0;    // and back, elsewhere
    const bool gap = i >= 28 && i < 32;  // no odometry for 4 frames
    const MapperFrameResult r = m.process(liveFrame(m, t, offset, !gap));
    // The first frame of the gap is within the buffer's extrapolation (50 ms).
    if (gap && i > 28) {
      EXPECT_EQ(r.status, MapperFrameStatus::kRejected) << i;
      EXPECT_NE(r.problem.find("no odometry"), std::string::npos) << r.problem;
      ++rejected_in_gap;
      continue;
    }
    ASSERT_TRUE(r.processed()) << i << ": " << r.problem;
    // The camera never moves with the odometry's jumps: against the truth,
    // both taken from the map's first frame.
    const SE3 truth = groundTruthCamera(1.0).inverse() * groundTruthCamera(t);
    const SE3 first = m.snapshot(false).trajectory_map.front().T;
    const double err = ((first.inverse() * r.T_map_C).translation() - truth.translation()).norm();
    EXPECT_LT(err, 0.05) << "frame " << i << " is " << err << " m off";
  }
  EXPECT_EQ(rejected_in_gap, 3);
  EXPECT_EQ(m.stats().map_resets, 0u);
  EXPECT_GE(m.system()->odometry().jumpCount(), 2);
}

TEST_F(MapperFaultTest, AFailedSaveOverAPreviousOneKeepsIt) {
  Mapper m(config());
  m.setExtrinsic(extrinsic());
  for (int i = 0; i < 8; ++i) ASSERT_TRUE(m.process(liveFrame(m, 1.0 + i / 30.0)).processed());
  const SaveResult first = m.save(dir_);
  ASSERT_TRUE(first.success) << first.message;
  const std::string ply = readFile(dir_ + "/map.ply"), bt = readFile(dir_ + "/map.bt");
  ASSERT_TRUE(m.process(liveFrame(m, 1.0 + 8 / 30.0)).processed());  // the map changes
  fs::remove(dir_ + "/trajectory.txt");
  fs::create_directory(dir_ + "/trajectory.txt");  // cannot be replaced
  const SaveResult r = m.save(dir_);
  EXPECT_FALSE(r.success);
  EXPECT_NE(r.message.find("trajectory.txt"), std::string::npos) << r.message;
  EXPECT_EQ(readFile(dir_ + "/map.ply"), ply);
  EXPECT_EQ(readFile(dir_ + "/map.bt"), bt);
}

}  // namespace
}  // namespace groundfusion
