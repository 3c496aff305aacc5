// Simulator: camera mount frames, time stepping, the frame-drop schedule,
// pedestrians in the rendered depth.
#include "groundfusion_sim/simulator.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "sim_test_util.h"

namespace groundfusion {
namespace sim {
namespace {

using test::TempDir;

Scenario make(const TempDir& tmp, const std::string& extra, double x = 1.0, double y = 2.0,
              double yaw = 0.0, const std::string& world_extra = "") {
  tmp.write("worlds/w.yaml", test::simpleWorldYaml(world_extra));
  return loadScenario(tmp.write("scenarios/s.yaml",
                                test::simpleScenarioYaml("w.yaml", x, y, yaw, "duration_s: 10\n" + extra)));
}

TEST(SimulatorTest, CameraMountFrames) {
  TempDir tmp;
  Simulator sim(make(tmp, ""));
  const SE3 T_B_C = sim.nominalCameraToBase();
  EXPECT_NEAR((T_B_C.translation() - Eigen::Vector3d(0, 0, 1.6)).norm(), 0.0, 1e-12);
  const double p = 25.0 * M_PI / 180.0;
  // Optical z (forward) pitched 25 deg down, optical x to the base's right.
  EXPECT_NEAR((T_B_C.rotation().col(2) - Eigen::Vector3d(std::cos(p), 0, -std::sin(p))).norm(), 0, 1e-12);
  EXPECT_NEAR((T_B_C.rotation().col(0) - Eigen::Vector3d(0, -1, 0)).norm(), 0, 1e-12);
  EXPECT_NEAR(rotationDistance(T_B_C, sim.cameraToBase()), 0.0, 1e-12);  // no error set
  EXPECT_NEAR(translationDistance(sim.groundTruthCameraPose(), sim.groundTruthBasePose() * T_B_C), 0, 1e-12);
  EXPECT_NEAR(sim.groundTruthCameraPose().translation().x(), 1.0, 1e-12);

  TempDir tmp2;
  Simulator err(make(tmp2, "camera:\n  mount_error: {xyz_m: [0.01, 0, 0], rpy_deg: [0, 1.0, 0]}\n"));
  EXPECT_NEAR(rotationDistance(err.cameraToBase(), err.nominalCameraToBase()), M_PI / 180.0, 1e-9);
  EXPECT_NEAR(translationDistance(err.cameraToBase(), err.nominalCameraToBase()), 0.01, 1e-9);
}

TEST(SimulatorTest, StepRunsWholeTicks) {
  TempDir tmp;
  Simulator a(make(tmp, ""));
  for (int i = 0; i < 30; ++i) a.step(1.0 / 30.0);
  EXPECT_NEAR(a.timeS(), 1.0, 1e-9);
  Simulator b(make(tmp, ""));
  for (int i = 0; i < 1000; ++i) b.step(0.001);
  EXPECT_NEAR(b.timeS(), 1.0, 1e-9);
  EXPECT_THROW(b.step(-1.0), std::invalid_argument);
}

// A tiny camera keeps schedule tests cheap; the schedule does not depend on it.
void tinyCamera(Scenario* sc) {
  sc->camera.intrinsics.width = 16;
  sc->camera.intrinsics.height = 12;
  sc->camera.intrinsics.cx = 7.5;
  sc->camera.intrinsics.cy = 5.5;
  sc->camera.intrinsics.fx = sc->camera.intrinsics.fy = 13.0;
}

TEST(SimulatorTest, DropScheduleIsDeterministic) {
  TempDir tmp;
  Scenario sc = make(tmp, "frame_drops:\n  probability: 0.3\n  runs: [{start_s: 1.0, frames: 10}]\n");
  tinyCamera(&sc);
  Simulator a(sc), b(sc);
  int in_run = 0;
  for (int i = 0; i < 120; ++i) {
    const RenderedFrame fa = a.renderFrame();
    const RenderedFrame fb = b.renderFrame();
    EXPECT_EQ(fa.index, i);
    EXPECT_EQ(fa.dropped, fb.dropped);
    if (fa.dropped) {
      EXPECT_TRUE(fa.rgb.empty());
      EXPECT_TRUE(fa.depth_m.empty());
    } else {
      EXPECT_EQ(fa.rgb.size(), cv::Size(16, 12));
      EXPECT_EQ(fa.depth_m.type(), CV_32FC1);
      EXPECT_EQ(cv::norm(fa.rgb, fb.rgb, cv::NORM_INF), 0.0);
    }
    if (fa.t_s >= 1.0 - 1e-9 && fa.t_s < 1.0 + 10.0 / 30.0 - 1e-6) {
      EXPECT_TRUE(fa.dropped) << "frame at " << fa.t_s << " is in the explicit run";
      ++in_run;
    }
    a.step(1.0 / 30.0);
    b.step(1.0 / 30.0);
  }
  EXPECT_EQ(in_run, 10);
}

TEST(SimulatorTest, DropProbabilityIsRespected) {
  TempDir tmp;
  Scenario sc = make(tmp, "frame_drops:\n  probability: 0.25\n");
  tinyCamera(&sc);
  Simulator sim(sc);
  const int n = 4000;
  std::vector<bool> pattern;
  int dropped = 0;
  for (int i = 0; i < n; ++i) {
    pattern.push_back(sim.renderFrame().dropped);
    dropped += pattern.back();
  }
  EXPECT_NEAR(dropped / double(n), 0.25, 0.025);
  sc.seed += 1;
  Simulator other(sc);
  int differ = 0;
  for (int i = 0; i < 400; ++i) differ += other.renderFrame().dropped != pattern[i];
  EXPECT_GT(differ, 40);  // a different seed, a different schedule
}

TEST(SimulatorTest, PedestrianAppearsInDepth) {
  TempDir tmp;
  // Robot at (1, 2) facing +x; the camera looks down at 25 deg, so a person
  // standing 2 m ahead fills the image centre at about 2 m.
  const std::string people =
      "pedestrians:\n  - {name: p, path_m: [[3.0, 2.0], [3.0, 3.0]], start_time_s: 100}\n";
  Simulator with(make(tmp, "", 1.0, 2.0, 0.0, people));
  auto centerDepth = [](const cv::Mat& d) {  // median of the valid pixels near the centre
    std::vector<float> v;
    for (int y = 236; y <= 244; ++y) {
      for (int x = 316; x <= 324; ++x) {
        if (d.at<float>(y, x) > 0) v.push_back(d.at<float>(y, x));
      }
    }
    if (v.empty()) return 0.0f;
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  const float center = centerDepth(with.renderFrame().depth_m);
  EXPECT_GT(center, 1.5f);
  EXPECT_LT(center, 2.3f);
  TempDir tmp2;
  Simulator without(make(tmp2, "pedestrians: {use_world: false}\n", 1.0, 2.0, 0.0, people));
  const float wall = centerDepth(without.renderFrame().depth_m);
  EXPECT_GT(wall, 2.5f);
  ASSERT_EQ(with.pedestrians().size(), 1u);
  EXPECT_TRUE(without.pedestrians().empty());
}

// A lens (the TUM fr1 colour camera's published plumb_bob calibration): every
// raw pixel shows the pinhole rendering at the ideal pixel the lens images
// there, colour and depth alike, with the distortion in the outputs' camera
// model; a distortion of the wrong size is refused by name.
TEST(SimulatorTest, LensDistortionWarpsTheRawImages) {
  const std::string lens =
      "camera:\n  distortion: {model: plumb_bob, coefficients: [0.2624, -0.9531, -0.0054, 0.0026, 1.1633]}\n";
  TempDir tmp, tmp2;
  Simulator ideal(make(tmp, ""));
  Simulator raw(make(tmp2, lens));
  EXPECT_TRUE(ideal.distortion().isZero());
  ASSERT_EQ(raw.distortion().coefficients.size(), 5u);
  EXPECT_EQ(raw.distortion().model, "plumb_bob");
  const RenderedFrame fi = ideal.renderFrame(), fr = raw.renderFrame();
  ASSERT_EQ(fi.depth_m.size(), fr.depth_m.size());
  const PinholeCamera cam = raw.camera();
  int checked = 0, matched = 0, moved = 0;
  for (int vi = 40; vi < cam.height - 40; vi += 7) {
    for (int ui = 40; ui < cam.width - 40; ui += 7) {
      const Eigen::Vector2d p = distortPixel(cam, raw.distortion(), Eigen::Vector2d(ui, vi));
      const int ur = static_cast<int>(std::lround(p.x())), vr = static_cast<int>(std::lround(p.y()));
      if (ur < 0 || vr < 0 || ur >= cam.width || vr >= cam.height) continue;
      if (std::hypot(p.x() - ui, p.y() - vi) > 2.0) ++moved;
      // Nearest sampling: the raw pixel holds one of the ideal pixels next to (ui, vi).
      const float z = fr.depth_m.at<float>(vr, ur);
      bool found = false;
      for (int dv = -1; dv <= 1 && !found; ++dv) {
        for (int du = -1; du <= 1 && !found; ++du) found = fi.depth_m.at<float>(vi + dv, ui + du) == z;
      }
      ++checked;
      matched += found;
    }
  }
  EXPECT_GT(checked, 3000);
  EXPECT_GT(moved, checked / 4);  // the lens moves much of the image by more than 2 px
  EXPECT_GE(matched, 0.99 * checked) << matched << " of " << checked;

  TempDir tmp3;
  try {
    make(tmp3, "camera:\n  distortion: {model: plumb_bob, coefficients: [0.1, 0.0, 0.0]}\n");
    FAIL() << "three plumb_bob coefficients were accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("coefficients"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace sim
}  // namespace groundfusion
