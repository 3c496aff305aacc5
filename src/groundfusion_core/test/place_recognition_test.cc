// Tests of place recognition: the rigid fit, matching and verification on
// synthetic rooms (exact ground truth) and on TUM fr1/xyz (mocap ground truth).
#include "groundfusion_core/loop/place_recognition.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <fstream>
#include <iostream>
#include <sstream>
#include <random>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "groundfusion_core/camera/rgbd_frame.h"
#include "synthetic_scene.h"
#include "test_data.h"

namespace groundfusion {
namespace {

constexpr double kDeg = M_PI / 180.0;

// The room rendered with exact depth, its smooth colour multiplied by the
// patchwork texture (SyntheticScene::patchwork) when `patch` is set.
RgbdFrame renderRoom(const test::SyntheticScene& scene, const PinholeCamera& cam,
                     const SE3& T_W_C, bool patch) {
  return scene.withPatchwork(patch).render(cam, T_W_C, 0.0);
}

PlaceFeatures featuresOf(const RgbdFrame& f, const PinholeCamera& cam,
                         const PlaceRecognitionConfig& config = {}) {
  return extractPlaceFeatures(f.rgb, f.depth, cam, config);
}

double degrees(double rad) { return rad / kDeg; }

// The two overlapping views of the room: 20 cm and 10 degrees apart.
SE3 viewA() { return SE3(); }
SE3 viewB() {
  const Eigen::Vector3d t = Eigen::Vector3d(0.15, -0.05, 0.12).normalized() * 0.20;
  const Eigen::Vector3d w = Eigen::Vector3d(0.3, 1.0, 0.2).normalized() * (10.0 * kDeg);
  return test::poseFrom(t, w);
}
// From the origin towards the back wall (z = -1.5): nothing in common with viewA.
SE3 viewOpposite() { return test::poseFrom(Eigen::Vector3d(0.1, 0.0, 0.0), {0.0, M_PI, 0.0}); }

// ---------------------------------------------------------------- fitRigid

TEST(FitRigid, RecoversKnownTransformFromExactPoints) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  Vector6d xi;
  for (int k = 0; k < 6; ++k) xi(k) = u(rng);
  const SE3 truth = SE3::exp(xi);
  std::vector<Eigen::Vector3d> src, dst;
  for (int i = 0; i < 20; ++i) {
    src.emplace_back(u(rng), u(rng), u(rng) + 3.0);
    dst.push_back(truth * src.back());
  }
  SE3 T;
  ASSERT_TRUE(fitRigid(src, dst, &T));
  EXPECT_LT((T.inverse() * truth).log().norm(), 1e-9);
  EXPECT_LT((T.translation() - truth.translation()).norm(), 1e-9);
}

TEST(FitRigid, PlanarPointsAndMirroredDataGiveTheBestRotation) {
  const SE3 truth = test::poseFrom({0.3, -0.2, 1.0}, {0.4, -0.7, 0.2});
  // Exactly coplanar points: the third singular vector's sign is free.
  std::vector<Eigen::Vector3d> src, dst;
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 3; ++j) {
      src.emplace_back(0.5 * i, 0.4 * j + 0.1 * i, 0.0);
      dst.push_back(truth * src.back());
    }
  }
  SE3 T;
  ASSERT_TRUE(fitRigid(src, dst, &T));
  EXPECT_LT((T.inverse() * truth).log().norm(), 1e-9);

  // Nearly coplanar points whose small out-of-plane offsets are mirrored in
  // dst: a reflection would fit them exactly, the best rotation is the truth
  // (up to the offsets). Without the determinant fix Kabsch returns the
  // reflection.
  src.clear();
  dst.clear();
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 30; ++i) {
    const double x = u(rng), y = u(rng), z = 0.02 * u(rng);
    src.emplace_back(x, y, z);
    dst.push_back(truth * Eigen::Vector3d(x, y, -z));
  }
  ASSERT_TRUE(fitRigid(src, dst, &T));
  EXPECT_NEAR(T.rotation().determinant(), 1.0, 1e-12);
  EXPECT_LT(rotationDistance(T, truth), 0.01);
  EXPECT_LT(translationDistance(T, truth), 0.01);
}

TEST(FitRigid, RejectsTooFewAndCollinearPoints) {
  const SE3 truth = test::poseFrom({1.0, 2.0, 3.0}, {0.1, 0.2, 0.3});
  SE3 T = test::poseFrom({9.0, 9.0, 9.0}, {0.0, 0.0, 0.5});
  const SE3 before = T;
  std::vector<Eigen::Vector3d> src = {{0, 0, 1}, {1, 0, 2}};
  std::vector<Eigen::Vector3d> dst = {truth * src[0], truth * src[1]};
  EXPECT_FALSE(fitRigid(src, dst, &T));

  src.clear();
  dst.clear();
  for (int i = 0; i < 10; ++i) {
    src.push_back(Eigen::Vector3d(0.1, -0.2, 1.0) + 0.37 * i * Eigen::Vector3d(1.0, 2.0, -0.5));
    dst.push_back(truth * src.back());
  }
  EXPECT_FALSE(fitRigid(src, dst, &T));
  // Coincident points.
  EXPECT_FALSE(fitRigid(std::vector<Eigen::Vector3d>(5, {1, 1, 1}),
                        std::vector<Eigen::Vector3d>(5, {2, 2, 2}), &T));
  // Sizes differ.
  src.resize(5);
  EXPECT_FALSE(fitRigid(src, dst, &T));
  EXPECT_EQ(T.matrix(), before.matrix());

  // One point off the line makes it well posed.
  src.resize(10);
  src.push_back({0.5, 0.5, 2.0});
  dst.push_back(truth * src.back());
  ASSERT_TRUE(fitRigid(src, dst, &T));
  EXPECT_LT((T.inverse() * truth).log().norm(), 1e-9);
}

// ------------------------------------------------------- synthetic scenes

class SyntheticPlaces : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const test::SyntheticScene room = test::SyntheticScene::room();
    const PinholeCamera cam = test::kinectCamera();
    frame_a_ = new RgbdFrame(renderRoom(room, cam, viewA(), true));
    features_a_ = new PlaceFeatures(featuresOf(*frame_a_, cam));
    features_b_ = new PlaceFeatures(featuresOf(renderRoom(room, cam, viewB(), true), cam));
    features_opposite_ =
        new PlaceFeatures(featuresOf(renderRoom(room, cam, viewOpposite(), true), cam));
  }
  static void TearDownTestSuite() {
    delete frame_a_;
    delete features_a_;
    delete features_b_;
    delete features_opposite_;
  }
  static RgbdFrame* frame_a_;
  static PlaceFeatures* features_a_;
  static PlaceFeatures* features_b_;
  static PlaceFeatures* features_opposite_;
};
RgbdFrame* SyntheticPlaces::frame_a_ = nullptr;
PlaceFeatures* SyntheticPlaces::features_a_ = nullptr;
PlaceFeatures* SyntheticPlaces::features_b_ = nullptr;
PlaceFeatures* SyntheticPlaces::features_opposite_ = nullptr;

TEST_F(SyntheticPlaces, SmoothSceneColourAloneGivesFewOrbCorners) {
  // The scene's own colour is deliberately smooth (periods of a metre or
  // more), which is why the other tests add the patchwork texture. This
  // records the yields so a change of either is noticed.
  const PinholeCamera cam = test::kinectCamera();
  const PlaceFeatures smooth =
      featuresOf(renderRoom(test::SyntheticScene::room(), cam, viewA(), false), cam);
  std::cout << "[ info ] ORB keypoints at viewA: smooth colour " << smooth.keypoints.size()
            << " (" << smooth.pointCount() << " with depth), patchwork "
            << features_a_->keypoints.size() << " (" << features_a_->pointCount()
            << " with depth)\n";
  EXPECT_GE(features_a_->keypoints.size(), 400u);
  EXPECT_GE(features_a_->pointCount(), 300);
  EXPECT_GT(features_a_->keypoints.size(), 2 * smooth.keypoints.size());
}

TEST_F(SyntheticPlaces, FeaturesAreConsistent) {
  const PlaceFeatures& f = *features_a_;
  ASSERT_EQ(f.points.size(), f.keypoints.size());
  ASSERT_EQ(static_cast<size_t>(f.descriptors.rows), f.keypoints.size());
  EXPECT_EQ(f.descriptors.type(), CV_8UC1);
  EXPECT_EQ(f.global.size(), 32u * 24u);
  double sum = 0.0, sq = 0.0;
  for (float g : f.global) {
    sum += g;
    sq += g * g;
  }
  EXPECT_NEAR(sum, 0.0, 1e-3);
  EXPECT_NEAR(sq, 1.0, 1e-4);
  // Every 3D point re-projects onto its keypoint, at the depth rendered there.
  const PinholeCamera cam = test::kinectCamera();
  int checked = 0;
  for (size_t i = 0; i < f.points.size(); ++i) {
    if (!f.points[i].allFinite()) continue;
    const Eigen::Vector2d uv = cam.project(f.points[i].cast<double>());
    EXPECT_NEAR(uv.x(), f.keypoints[i].pt.x, 1e-3);
    EXPECT_NEAR(uv.y(), f.keypoints[i].pt.y, 1e-3);
    const float z = frame_a_->depth.at<float>(static_cast<int>(std::lround(f.keypoints[i].pt.y)),
                                              static_cast<int>(std::lround(f.keypoints[i].pt.x)));
    EXPECT_NEAR(f.points[i].z(), z, 0.03f);
    ++checked;
  }
  EXPECT_GT(checked, 0);
  EXPECT_GT(f.bytes(), f.keypoints.size() * (sizeof(cv::KeyPoint) + 32 + sizeof(Eigen::Vector3f)));
}

TEST_F(SyntheticPlaces, RecoversRelativePoseOfOverlappingViews) {
  const PlaceMatch m = matchPlaces(*features_a_, *features_b_, PlaceRecognitionConfig());
  const SE3 truth = viewA().inverse() * viewB();
  const SE3 err = truth.inverse() * m.T_a_b;
  std::cout << "[ info ] overlapping views: matches " << m.matches << ", inliers " << m.inliers
            << ", rmse " << m.rmse_m * 1000 << " mm, spread " << m.spread_m
            << " m; error " << err.translation().norm() * 1000 << " mm, "
            << degrees(err.angle()) << " deg\n";
  ASSERT_TRUE(m.ok) << m.message;
  EXPECT_TRUE(m.message.empty());
  EXPECT_LT(translationDistance(m.T_a_b, truth), 0.01);
  EXPECT_LT(degrees(rotationDistance(m.T_a_b, truth)), 0.5);
  EXPECT_GE(m.inliers, PlaceRecognitionConfig().min_inliers);
  EXPECT_LE(m.inliers, m.matches);
  EXPECT_NEAR(m.inlier_ratio, static_cast<double>(m.inliers) / m.matches, 1e-12);
  EXPECT_GT(m.rmse_m, 0.0);
  EXPECT_LT(m.rmse_m, 0.02);
  EXPECT_GE(m.spread_m, PlaceRecognitionConfig().min_spread_m);

  // The reverse direction gives the inverse pose.
  const PlaceMatch r = matchPlaces(*features_b_, *features_a_, PlaceRecognitionConfig());
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_LT(translationDistance(r.T_a_b, truth.inverse()), 0.01);
}

TEST_F(SyntheticPlaces, StricterRatioTestKeepsFewerMatches) {
  PlaceRecognitionConfig loose, strict;
  loose.ratio_test = 1.0;
  strict.ratio_test = 0.6;
  const PlaceMatch l = matchPlaces(*features_a_, *features_b_, loose);
  const PlaceMatch s = matchPlaces(*features_a_, *features_b_, strict);
  EXPECT_LT(s.matches, l.matches);
  EXPECT_GT(s.inlier_ratio, l.inlier_ratio);
}

TEST_F(SyntheticPlaces, IsDeterministicForASeed) {
  const PlaceRecognitionConfig config;
  const PlaceMatch m1 = matchPlaces(*features_a_, *features_b_, config, 5);
  const PlaceMatch m2 = matchPlaces(*features_a_, *features_b_, config, 5);
  EXPECT_EQ(m1.inliers, m2.inliers);
  EXPECT_EQ(m1.T_a_b.matrix(), m2.T_a_b.matrix());
}

TEST_F(SyntheticPlaces, ImageMatchedWithItselfGivesIdentity) {
  const PlaceMatch m = matchPlaces(*features_a_, *features_a_, PlaceRecognitionConfig());
  ASSERT_TRUE(m.ok) << m.message;
  EXPECT_LT(m.T_a_b.translation().norm(), 0.001);
  EXPECT_LT(degrees(m.T_a_b.angle()), 0.05);
  EXPECT_EQ(m.inliers, m.matches);
  EXPECT_GT(m.matches, 200);
  EXPECT_NEAR(globalSimilarity(*features_a_, *features_a_), 1.0f, 1e-5f);
}

TEST_F(SyntheticPlaces, RejectsUnrelatedViews) {
  const PlaceRecognitionConfig config;
  const float overlapping = globalSimilarity(*features_a_, *features_b_);

  const PlaceMatch opposite = matchPlaces(*features_a_, *features_opposite_, config);
  const float opposite_sim = globalSimilarity(*features_a_, *features_opposite_);

  // Uniform random colour on a wall 2 m away (so its keypoints have 3D points).
  const PinholeCamera cam = test::kinectCamera();
  cv::Mat rgb(cam.height, cam.width, CV_8UC3);
  const cv::Mat depth(cam.height, cam.width, CV_32FC1, cv::Scalar(2.0f));
  cv::RNG rng(11);
  rng.fill(rgb, cv::RNG::UNIFORM, cv::Scalar::all(0), cv::Scalar::all(256));
  const PlaceFeatures noise = extractPlaceFeatures(rgb, depth, cam, config);
  EXPECT_GT(noise.pointCount(), 300);
  const PlaceMatch noise_match = matchPlaces(*features_a_, noise, config);
  const float noise_sim = globalSimilarity(*features_a_, noise);

  std::cout << "[ info ] similarity: overlapping " << overlapping << ", opposite walls "
            << opposite_sim << ", noise " << noise_sim << "; opposite: " << opposite.message
            << "; noise: " << noise_match.message << " (" << noise.pointCount()
            << " keypoints with depth)\n";
  EXPECT_FALSE(opposite.ok) << "inliers " << opposite.inliers;
  EXPECT_FALSE(opposite.message.empty());
  EXPECT_FALSE(noise_match.ok) << "inliers " << noise_match.inliers;
  EXPECT_FALSE(noise_match.message.empty());
  EXPECT_LT(opposite_sim, overlapping);
  EXPECT_LT(noise_sim, overlapping);
  EXPECT_GT(overlapping, 0.2f);
}

TEST_F(SyntheticPlaces, RejectsADegenerateInlierSpread) {
  // The same views, but demanding an inlier spread larger than the room.
  PlaceRecognitionConfig config;
  config.min_spread_m = 20.0;
  const PlaceMatch m = matchPlaces(*features_a_, *features_b_, config);
  EXPECT_FALSE(m.ok);
  EXPECT_NE(m.message.find("spread"), std::string::npos) << m.message;
  EXPECT_GT(m.spread_m, 0.3);
}

// -------------------------------------------------------------- bad input

// A pure turn: the keypoints alone (no depth used) give the rotation through
// the infinite homography; the opposite view gives none.
TEST_F(SyntheticPlaces, RotationFromKeypointsOfATurn) {
  const PinholeCamera cam = test::kinectCamera();
  const SE3 turned = test::poseFrom({0.0, 0.0, 0.0}, {0.01, 6.0 * kDeg, 0.0});
  const PlaceFeatures f = featuresOf(renderRoom(test::SyntheticScene::room(), cam, turned, true), cam);
  Eigen::Matrix3d R;
  int inliers = 0;
  ASSERT_TRUE(rotationFromFarMatches(*features_a_, f, cam, PlaceRecognitionConfig(), &R, &inliers));
  const double err = rotationDistance(SE3(R, Eigen::Vector3d::Zero()), SE3(turned.rotation(), Eigen::Vector3d::Zero()));
  std::printf("rotation from keypoints: %d inliers, error %.3f deg\n", inliers, degrees(err));
  EXPECT_LT(degrees(err), 0.3);
  EXPECT_GE(inliers, 25);
  EXPECT_FALSE(rotationFromFarMatches(*features_a_, *features_opposite_, cam, PlaceRecognitionConfig(), &R, &inliers));
}

TEST(PlaceRecognitionInput, WrongTypesAndSizesThrow) {
  const PinholeCamera cam = test::halfKinectCamera();
  const PlaceRecognitionConfig config;
  const cv::Mat rgb(cam.height, cam.width, CV_8UC3, cv::Scalar(10, 20, 30));
  const cv::Mat depth(cam.height, cam.width, CV_32FC1, cv::Scalar(1.0f));
  EXPECT_NO_THROW(extractPlaceFeatures(rgb, depth, cam, config));

  const cv::Mat grey(cam.height, cam.width, CV_8UC1, cv::Scalar(10));
  const cv::Mat depth16(cam.height, cam.width, CV_16UC1, cv::Scalar(5000));
  const cv::Mat small_rgb(cam.height / 2, cam.width / 2, CV_8UC3, cv::Scalar(1, 2, 3));
  const cv::Mat small_depth(cam.height / 2, cam.width / 2, CV_32FC1, cv::Scalar(1.0f));
  EXPECT_THROW(extractPlaceFeatures(grey, depth, cam, config), std::invalid_argument);
  EXPECT_THROW(extractPlaceFeatures(rgb, depth16, cam, config), std::invalid_argument);
  EXPECT_THROW(extractPlaceFeatures(small_rgb, depth, cam, config), std::invalid_argument);
  EXPECT_THROW(extractPlaceFeatures(rgb, small_depth, cam, config), std::invalid_argument);
  EXPECT_THROW(extractPlaceFeatures(small_rgb, small_depth, cam, config), std::invalid_argument);
  EXPECT_THROW(extractPlaceFeatures(cv::Mat(), depth, cam, config), std::invalid_argument);
  try {
    extractPlaceFeatures(rgb, depth16, cam, config);
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("CV_16UC1"), std::string::npos) << e.what();
  }

  PlaceRecognitionConfig bad;
  bad.orb_features = 0;
  EXPECT_THROW(extractPlaceFeatures(rgb, depth, cam, bad), std::invalid_argument);

  // Inconsistent features.
  PlaceFeatures f = extractPlaceFeatures(rgb, depth, cam, config);
  PlaceFeatures broken = f;
  broken.points.push_back(Eigen::Vector3f::Zero());
  EXPECT_THROW(matchPlaces(f, broken, config), std::invalid_argument);
}

TEST(PlaceRecognitionInput, GlobalSimilarityOfMismatchedDescriptors) {
  PlaceFeatures a, b;
  EXPECT_EQ(globalSimilarity(a, b), -1.0f);
  a.global = {1.0f, -1.0f, 0.0f};
  b.global = {1.0f, -1.0f};
  EXPECT_EQ(globalSimilarity(a, b), -1.0f);
  b.global = {-2.0f, 2.0f, 0.0f};
  EXPECT_NEAR(globalSimilarity(a, b), -1.0f, 1e-6f);
  b.global = {3.0f, 3.0f, 3.0f};
  EXPECT_EQ(globalSimilarity(a, b), 0.0f);
  // Featureless images: no match, a message, no exception.
  EXPECT_FALSE(matchPlaces(PlaceFeatures(), PlaceFeatures(), PlaceRecognitionConfig()).ok);
}

// Expects validate() to throw std::invalid_argument naming `field`.
template <typename Setter>
void expectRejected(const char* field, Setter set) {
  PlaceRecognitionConfig c;
  set(c);
  try {
    c.validate();
    ADD_FAILURE() << field << " accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
  }
}

TEST(PlaceRecognitionConfig, ValidateRejectsBadFields) {
  EXPECT_NO_THROW(PlaceRecognitionConfig().validate());
  expectRejected("orb_features", [](PlaceRecognitionConfig& c) { c.orb_features = 0; });
  expectRejected("orb_levels", [](PlaceRecognitionConfig& c) { c.orb_levels = -1; });
  expectRejected("orb_fast_threshold", [](PlaceRecognitionConfig& c) { c.orb_fast_threshold = 0; });
  expectRejected("orb_scale_factor", [](PlaceRecognitionConfig& c) { c.orb_scale_factor = 1.0; });
  expectRejected("ransac_iterations", [](PlaceRecognitionConfig& c) { c.ransac_iterations = 0; });
  expectRejected("min_inliers", [](PlaceRecognitionConfig& c) { c.min_inliers = 0; });
  expectRejected("descriptor_width", [](PlaceRecognitionConfig& c) { c.descriptor_width = 0; });
  expectRejected("descriptor_height", [](PlaceRecognitionConfig& c) { c.descriptor_height = -3; });
  expectRejected("descriptor_blur_px", [](PlaceRecognitionConfig& c) { c.descriptor_blur_px = -1; });
  expectRejected("ratio_test", [](PlaceRecognitionConfig& c) { c.ratio_test = 0.0; });
  expectRejected("ratio_test", [](PlaceRecognitionConfig& c) { c.ratio_test = 1.01; });
  expectRejected("ransac_inlier_m", [](PlaceRecognitionConfig& c) { c.ransac_inlier_m = 0.0; });
  expectRejected("min_inlier_ratio", [](PlaceRecognitionConfig& c) { c.min_inlier_ratio = 1.5; });
  expectRejected("max_depth_m", [](PlaceRecognitionConfig& c) { c.max_depth_m = 0.2f; });
  PlaceRecognitionConfig edge;
  edge.ratio_test = 1.0;
  EXPECT_NO_THROW(edge.validate());
}

// -------------------------------------------------------------- real data

// The data lines (not starting with '#') of a TUM index file, split on blanks.
std::vector<std::vector<std::string>> readTumLines(const std::string& path) {
  std::vector<std::vector<std::string>> lines;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    std::vector<std::string> f;
    for (std::string x; fields >> x;) f.push_back(x);
    if (!f.empty()) lines.push_back(f);
  }
  return lines;
}

// T_W_C at time t, interpolated between the two bracketing samples of
// groundtruth.txt (`t tx ty tz qx qy qz qw`); false outside the samples.
bool groundTruthAt(const std::vector<std::vector<std::string>>& gt, double t, SE3* T_W_C) {
  auto pose = [](const std::vector<std::string>& f) {
    const Eigen::Quaterniond q(std::stod(f[7]), std::stod(f[4]), std::stod(f[5]), std::stod(f[6]));
    return SE3(q, Eigen::Vector3d(std::stod(f[1]), std::stod(f[2]), std::stod(f[3])));
  };
  for (size_t k = 1; k < gt.size(); ++k) {
    const double t0 = std::stod(gt[k - 1][0]), t1 = std::stod(gt[k][0]);
    if (t0 <= t && t <= t1 && t1 - t0 < 0.05) {
      *T_W_C = interpolate(pose(gt[k - 1]), pose(gt[k]), (t - t0) / (t1 - t0));
      return true;
    }
  }
  return false;
}

TEST(PlaceRecognitionTum, Fr1XyzFrames0And30) {
  std::string dir;
  GF_REQUIRE_SHARED_DATA("tum_fr1_xyz_first37", dir);
  // The i-th depth image with the i-th colour image (fr1's colour lags depth
  // by 12-20 ms), the pose interpolated at the depth time.
  const auto depth_index = readTumLines(dir + "/depth.txt");
  const auto rgb_index = readTumLines(dir + "/rgb.txt");
  const auto gt = readTumLines(dir + "/groundtruth.txt");
  const auto intrinsics = readTumLines(dir + "/intrinsics.txt");
  ASSERT_EQ(intrinsics.size(), 1u);
  ASSERT_GE(intrinsics[0].size(), 7u);
  PinholeCamera camera;
  camera.width = std::stoi(intrinsics[0][0]);
  camera.height = std::stoi(intrinsics[0][1]);
  camera.fx = std::stod(intrinsics[0][2]);
  camera.fy = std::stod(intrinsics[0][3]);
  camera.cx = std::stod(intrinsics[0][4]);
  camera.cy = std::stod(intrinsics[0][5]);
  const double depth_scale = std::stod(intrinsics[0][6]);

  const PlaceRecognitionConfig config;
  const size_t frames[2] = {0, 30};
  PlaceFeatures features[2];
  SE3 T_W_C[2];
  for (int k = 0; k < 2; ++k) {
    const size_t i = frames[k];
    ASSERT_LT(i, std::min(depth_index.size(), rgb_index.size()));
    const double t = std::stod(depth_index[i][0]);
    ASSERT_LT(std::fabs(std::stod(rgb_index[i][0]) - t), 0.03) << "frame " << i;
    ASSERT_TRUE(groundTruthAt(gt, t, &T_W_C[k])) << "no ground truth at " << t;
    const cv::Mat rgb = loadRgb(dir + "/" + rgb_index[i][1]);
    const cv::Mat depth = loadDepthPng(dir + "/" + depth_index[i][1], depth_scale);
    features[k] = extractPlaceFeatures(rgb, depth, camera, config);
  }
  const PlaceFeatures& a = features[0];
  const PlaceFeatures& b = features[1];
  const PlaceMatch m = matchPlaces(a, b, config);
  const SE3 truth = T_W_C[0].inverse() * T_W_C[1];
  const double t_err = translationDistance(m.T_a_b, truth);
  const double r_err = degrees(rotationDistance(m.T_a_b, truth));
  std::cout << "[ info ] fr1/xyz 0-30: motion " << truth.translation().norm() * 100 << " cm, "
            << degrees(truth.angle()) << " deg; keypoints " << a.keypoints.size() << "/"
            << b.keypoints.size() << ", matches " << m.matches << ", inliers " << m.inliers
            << ", rmse " << m.rmse_m * 1000 << " mm; error " << t_err * 100 << " cm, " << r_err
            << " deg; similarity " << globalSimilarity(a, b) << "\n";
  ASSERT_TRUE(m.ok) << m.message;
  EXPECT_LT(t_err, 0.03);
  EXPECT_LT(r_err, 2.0);
}

}  // namespace
}  // namespace groundfusion
