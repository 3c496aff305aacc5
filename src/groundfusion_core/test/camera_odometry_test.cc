#include "groundfusion_core/odometry/camera_odometry.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>

#include "groundfusion_core/odometry/odometry_buffer.h"

namespace groundfusion {
namespace {

// The simulator's nominal mount: camera 1.6 m up, pitched 25 degrees down,
// optical frame (z forward, x right, y down).
SE3 nominalMount() {
  const double pitch = 25.0 * M_PI / 180.0;
  Eigen::Matrix3d R_link_opt;
  R_link_opt << 0, 0, 1, -1, 0, 0, 0, -1, 0;  // optical axes in camera_link
  const Eigen::Matrix3d R_B_link = Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()).toRotationMatrix();
  return SE3(R_B_link * R_link_opt, Eigen::Vector3d(0.05, -0.02, 1.6));
}

// A base path in the world: arcs and turns with varying (v, w).
SE3 basePathInWorld(double t) {
  const double yaw = 0.3 + 0.4 * std::sin(0.5 * t) + 0.2 * t;
  return SE3::fromXYYaw(1.0 + 0.8 * std::cos(0.3 * t) + 0.1 * t, -2.0 + 0.5 * std::sin(0.7 * t), yaw);
}

TEST(CameraOdometryTest, OdometryCameraPosesEqualGroundTruth) {
  const SE3 T_B_C = nominalMount();
  // The odom frame is the base's start pose: T_O_B(t) = T_Wr_B(0)^-1 T_Wr_B(t),
  // with Wr the world of the simulator. Ground truth in the first-camera frame:
  // T_W_C(t) = (T_Wr_B(0) T_B_C)^-1 (T_Wr_B(t) T_B_C).
  const SE3 T_Wr_O = basePathInWorld(0.0);
  CameraOdometry odo(T_B_C);
  odo.setOrigin(T_Wr_O.inverse() * basePathInWorld(0.0));
  double max_err = 0.0;
  SE3 prev_cam, prev_base;
  for (int i = 0; i <= 300; ++i) {
    const double t = i / 30.0;
    const SE3 T_O_B = T_Wr_O.inverse() * basePathInWorld(t);
    const SE3 gt = (basePathInWorld(0.0) * T_B_C).inverse() * (basePathInWorld(t) * T_B_C);
    const SE3 est = odo.cameraPose(T_O_B);
    max_err = std::max(max_err, (est.matrix() - gt.matrix()).cwiseAbs().maxCoeff());
    if (i > 0) {
      // The frame-to-frame camera motion equals the ground-truth relative motion.
      const SE3 motion = odo.cameraMotion(prev_base, T_O_B);
      const SE3 gt_motion = prev_cam.inverse() * gt;
      EXPECT_LT((motion.matrix() - gt_motion.matrix()).cwiseAbs().maxCoeff(), 1e-9);
    }
    // basePose() inverts cameraPose().
    EXPECT_LT((odo.basePose(est).matrix() - T_O_B.matrix()).cwiseAbs().maxCoeff(), 1e-9);
    prev_cam = gt;
    prev_base = T_O_B;
  }
  EXPECT_LT(max_err, 1e-9);
  EXPECT_LT((odo.cameraPose(T_Wr_O.inverse() * basePathInWorld(0.0)).matrix() -
             Eigen::Matrix4d::Identity()).norm(), 1e-12);
}

TEST(CameraOdometryTest, RotationIsAboutBaseZAxisInCamera) {
  // The paper's form: a pure yaw of the base rotates the camera about the base's
  // z axis expressed in camera coordinates (Rodrigues), by the same angle.
  const SE3 T_B_C = nominalMount();
  CameraOdometry odo(T_B_C);
  const double yaw = 0.4;
  const SE3 motion = odo.cameraMotion(SE3(), SE3::fromXYYaw(0, 0, yaw));
  const Eigen::Vector3d axis = odo.baseZAxisInCamera();
  EXPECT_LT((motion.rotation() - so3Exp(yaw * axis)).norm(), 1e-12);
  // The camera centre moves on a circle about the base's z axis.
  const Eigen::Vector3d c_B = T_B_C.translation();
  const Eigen::Vector3d c_B_moved = SE3::fromXYYaw(0, 0, yaw) * c_B;
  EXPECT_NEAR((c_B_moved - c_B).norm(), 2.0 * c_B.head<2>().norm() * std::sin(yaw / 2), 1e-12);
}

TEST(CameraOdometryTest, BufferInterpolationFeedsExactCameraPoses) {
  // Odometry at 50 Hz with jitter, images at 30 Hz: constant (v, w) motion is
  // reproduced exactly between samples (the SE(3) geodesic of a planar pose
  // pair is the arc a differential drive follows at constant v and w).
  const double v = 0.2, w = 0.4;
  auto base = [&](double t) {
    Vector6d xi;
    xi << v * t, 0, 0, 0, 0, w * t;
    return SE3::exp(xi);
  };
  OdometryBuffer buffer;
  for (int i = 0; i <= 250; ++i) {
    const double t = i * 0.02 + ((i * 7919) % 11 - 5) * 0.0008;  // +-4 ms jitter
    const SE3 T = base(t);
    OdometrySample s;
    s.t = t;
    s.x = T.translation().x();
    s.y = T.translation().y();
    s.yaw = so3Log(T.rotation()).z();
    ASSERT_EQ(buffer.insert(s).event, OdometryEvent::kNone) << i;
  }
  const SE3 T_B_C = nominalMount();
  CameraOdometry odo(T_B_C);
  odo.setOrigin(base(0.0));
  for (int k = 1; k < 140; ++k) {
    const double t = k / 30.0;
    const OdometryQuery q = buffer.poseAt(t);
    ASSERT_TRUE(q.ok()) << q.message;
    EXPECT_LT((q.T_O_B.matrix() - base(t).matrix()).cwiseAbs().maxCoeff(), 1e-9) << t;
    const SE3 gt = T_B_C.inverse() * base(t) * T_B_C;
    EXPECT_LT((odo.cameraPose(q.T_O_B).matrix() - gt.matrix()).cwiseAbs().maxCoeff(), 1e-9);
  }
}

TEST(CameraOdometryTest, ExtrinsicYamlRoundTripAndErrors) {
  const std::string path = "/tmp/gf_extrinsic_test_" + std::to_string(getpid()) + ".yaml";
  Extrinsic ex;
  ex.T_parent_child = nominalMount();
  ex.source = "test";
  writeExtrinsicYaml(path, ex);
  const Extrinsic back = readExtrinsicYaml(path);
  EXPECT_LT((back.T_parent_child.matrix() - ex.T_parent_child.matrix()).norm(), 1e-10);
  EXPECT_EQ(back.parent_frame, "base_footprint");
  EXPECT_EQ(back.source, "test");

  std::ofstream(path) << "translation_m: [0, 0]\nrotation_xyzw: [0, 0, 0, 1]\n";
  try {
    readExtrinsicYaml(path);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("translation_m"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
  std::ofstream(path) << "translation_m: [0, 0, 1]\nrotation_xyzw: [0, 0, 0, 2]\n";
  EXPECT_THROW(readExtrinsicYaml(path), std::runtime_error);
  std::ofstream(path) << "translation_m: [0, 0, 1]\n";
  EXPECT_THROW(readExtrinsicYaml(path), std::runtime_error);
  std::ofstream(path) << "{ not yaml";
  EXPECT_THROW(readExtrinsicYaml(path), std::runtime_error);
  std::remove(path.c_str());
  EXPECT_THROW(readExtrinsicYaml(path), std::runtime_error);
}

TEST(CameraOdometryTest, SimulatorExtrinsicBlocksLoad) {
  // The simulator's extrinsics.yaml: blocks with `quaternion_xyzw`.
  const std::string path = "/tmp/gf_extrinsic_sim_" + std::to_string(getpid()) + ".yaml";
  std::ofstream(path) << "true_T_B_C:\n  translation_m: [0.01, 0, 1.6]\n"
                         "  quaternion_xyzw: [0, 0, 0, 1]\n"
                         "nominal_T_B_C:\n  translation_m: [0, 0, 1.6]\n"
                         "  quaternion_xyzw: [0, 0, 0.7071067811865476, 0.7071067811865476]\n";
  const Extrinsic nominal = readExtrinsicYaml(path, "nominal_T_B_C");
  EXPECT_NEAR(nominal.T_parent_child.angle(), M_PI / 2, 1e-12);
  EXPECT_NEAR(readExtrinsicYaml(path, "true_T_B_C").T_parent_child.translation().x(), 0.01, 1e-15);
  try {
    readExtrinsicYaml(path, "no_such_block");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("no_such_block"), std::string::npos);
  }
  // "FILE:BLOCK", as the tools and nodes take it.
  EXPECT_NEAR(readExtrinsicSpec(path + ":true_T_B_C").T_parent_child.translation().x(), 0.01, 1e-15);
  EXPECT_NEAR(readExtrinsicSpec(path + ":nominal_T_B_C").T_parent_child.angle(), M_PI / 2, 1e-12);
  EXPECT_THROW(readExtrinsicSpec(path + ":no_such_block"), std::runtime_error);
  std::remove(path.c_str());
}

TEST(CameraOdometryTest, ShippedDefaultExtrinsicLoads) {
  const Extrinsic ex = readExtrinsicYaml(GF_CALIBRATION_DIR "/camera_to_base.yaml");
  EXPECT_NEAR(ex.T_parent_child.translation().z(), 1.6, 1e-9);
  // The optical axis points forward and 25 degrees down.
  const Eigen::Vector3d z_axis = ex.T_parent_child.rotation().col(2);
  EXPECT_NEAR(std::asin(-z_axis.z()) * 180.0 / M_PI, 25.0, 1e-6);
  EXPECT_GT(z_axis.x(), 0.0);
}

}  // namespace
}  // namespace groundfusion
