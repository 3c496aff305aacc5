// The loop closer (loop/loop_closer.h) on the synthetic room with a
// patchwork texture: keyframes and their nodes, a loop closed under drift,
// relocalisation from a keyframe's own image, and the map corrections it
// drives (surfels moving with their nodes, inactive surfels reactivated).
#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "groundfusion_core/loop/loop_closer.h"
#include "groundfusion_core/pipeline/visual_front_end.h"
#include "groundfusion_core/system/slam_system.h"
#include "synthetic_scene.h"

namespace groundfusion {
namespace {

constexpr double kDeg = M_PI / 180.0;

const test::SyntheticScene& room() {
  static const test::SyntheticScene scene = test::SyntheticScene::room().withPatchwork();
  return scene;
}

// A square of side 1 m in the x-z plane, walked in 0.1 m steps with the
// camera looking along +z (and turning a little with the side), back to the
// start: 40 poses, the last one equal to the first.
std::vector<SE3> squarePath() {
  std::vector<SE3> poses;
  const Eigen::Vector3d corners[] = {{-0.5, 0.0, -0.5}, {0.5, 0.0, -0.5}, {0.5, 0.0, 0.5}, {-0.5, 0.0, 0.5}};
  for (int side = 0; side < 4; ++side) {
    for (int k = 0; k < 10; ++k) {
      const Eigen::Vector3d p = corners[side] + (corners[(side + 1) % 4] - corners[side]) * (k / 10.0);
      const double yaw = 0.1 * std::sin(0.5 * M_PI * (side + k / 10.0));
      poses.push_back(test::poseFrom(p, {0.0, yaw, 0.0}));
    }
  }
  poses.push_back(poses.front());
  return poses;
}

// The path as a drifting odometry would chain it: every step's yaw off by
// yaw_bias and its length scaled by 1 + scale_error.
std::vector<SE3> drifted(const std::vector<SE3>& truth, double yaw_bias, double scale_error) {
  std::vector<SE3> out = {truth.front()};
  for (size_t i = 1; i < truth.size(); ++i) {
    SE3 step = truth[i - 1].inverse() * truth[i];
    step = SE3(step.rotation(), step.translation() * (1.0 + scale_error));
    out.push_back(out.back() * step * test::poseFrom(Eigen::Vector3d::Zero(), {0.0, yaw_bias, 0.0}));
  }
  return out;
}

LoopClosureConfig testConfig(bool background) {
  LoopClosureConfig c;
  c.enabled = true;
  c.background = background;
  c.keyframe_distance_m = 0.25;
  c.min_travel_m = 2.0;
  return c;
}

TEST(LoopCloserTest, FramesBelongToTheLastKeyframeBeforeThem) {
  LoopClosureConfig c = testConfig(false);
  c.max_keyframes = 1;  // nodes without images: only the bookkeeping is under test
  LoopCloser lc(c, test::kinectCamera(), DenseTrackerConfig());
  const cv::Mat rgb(480, 640, CV_8UC3, cv::Scalar(0, 0, 0)), depth(480, 640, CV_32FC1, cv::Scalar(0));
  std::vector<int> nodes;
  for (int f = 0; f < 12; ++f) {
    const LoopFrameInfo info = lc.addFrame(f, 0.1 * f, SE3::fromTranslation({0.1 * f, 0.0, 0.0}), rgb, depth, nullptr);
    nodes.push_back(info.node);
    EXPECT_EQ(info.keyframe, f % 3 == 0) << "frame " << f;  // 0.1 m steps, 0.25 m keyframes
  }
  EXPECT_EQ(lc.nodeOf(-1), -1);
  for (int f = 0; f < 12; ++f) {
    EXPECT_EQ(lc.nodeOf(f), f / 3);
    EXPECT_EQ(nodes[f], f / 3);
  }
  LoopCorrection corr;
  corr.delta = {SE3::fromTranslation({1, 0, 0}), SE3::fromTranslation({2, 0, 0})};
  EXPECT_NEAR(lc.frameDelta(corr, 2).translation().x(), 1.0, 1e-12);
  EXPECT_NEAR(lc.frameDelta(corr, 3).translation().x(), 2.0, 1e-12);
  EXPECT_NEAR(lc.frameDelta(corr, 11).translation().x(), 2.0, 1e-12);  // nodes after the solve: the last delta
  EXPECT_EQ(lc.stats().keyframes, 4);
  EXPECT_EQ(lc.stats().keyframes_with_features, 1);
}

class LoopCloserDrift : public ::testing::TestWithParam<bool> {};

// The square walked with drifting poses (0.1 deg of yaw and 2 % of length
// per 0.1 m step, as the edges' drift model allows): on the way back to the start the loop is found, verified against
// the images (which are rendered at the true poses) and closed; the corrected
// keyframe poses are close to the truth.
TEST_P(LoopCloserDrift, ClosesTheLoopAndRemovesTheDrift) {
  const bool background = GetParam();
  const std::vector<SE3> truth = squarePath();
  const std::vector<SE3> est = drifted(truth, 0.1 * kDeg, 0.02);
  LoopCloser lc(testConfig(background), test::kinectCamera(), DenseTrackerConfig());
  std::vector<int> node_frames;
  for (size_t f = 0; f < truth.size(); ++f) {
    const RgbdFrame frame = room().render(test::kinectCamera(), truth[f], 0.1 * f);
    if (lc.addFrame(static_cast<int>(f), 0.1 * f, est[f], frame.rgb, frame.depth, nullptr).keyframe) {
      node_frames.push_back(static_cast<int>(f));
    }
  }
  lc.waitIdle();
  const LoopClosureStats st = lc.stats();
  if (st.loops_accepted < 1) {
    for (const LoopDetection& d : lc.detections()) {
      std::printf("candidate %d -> %d: %s (inliers %d, similarity %.2f)\n", d.match_frame, d.query_frame,
                  d.reason.c_str(), d.inliers, d.similarity);
    }
  }
  ASSERT_GE(st.loops_accepted, 1) << "candidates verified: " << st.candidates_verified;
  // Every accepted loop is a true one: its measured relative pose matches the truth.
  for (const LoopDetection& d : lc.detections()) {
    if (!d.accepted) continue;
    const SE3 rel = truth[d.match_frame].inverse() * truth[d.query_frame];
    EXPECT_LT(translationDistance(rel, d.T_match_query), 0.01) << d.match_frame << " -> " << d.query_frame;
    EXPECT_LT(rotationDistance(rel, d.T_match_query), 0.5 * kDeg);
  }
  LoopCorrection corr;
  ASSERT_TRUE(lc.takeCorrection(&corr));
  EXPECT_GE(corr.loop_edges, 1);
  // The end of the path against the truth, before and after the correction.
  const int last = static_cast<int>(truth.size()) - 1;
  const double before = (est[last].translation() - truth[last].translation()).norm();
  const SE3 after_pose = lc.frameDelta(corr, last) * est[last];
  const double after = (after_pose.translation() - truth[last].translation()).norm();
  std::printf("end-pose error: %.4f m drifted, %.4f m after the loop closure\n", before, after);
  EXPECT_GT(before, 0.04);
  EXPECT_LT(after, before / 4.0);
  // The keyframes, all of them, closer to the truth on average (a loop at the
  // start cannot undo the scale error of the first side).
  double sum_before = 0.0, sum_after = 0.0;
  for (const auto& np : lc.nodePoses()) {
    sum_before += (est[np.first].translation() - truth[np.first].translation()).norm();
    sum_after += (np.second.translation() - truth[np.first].translation()).norm();
  }
  EXPECT_LT(sum_after, 0.8 * sum_before);
}

INSTANTIATE_TEST_SUITE_P(InlineAndBackground, LoopCloserDrift, ::testing::Values(false, true));

// Orthonormality of a rotation: |R R^T - I|.
double orthoError(const SE3& T) {
  return (T.rotation() * T.rotation().transpose() - Eigen::Matrix3d::Identity()).norm();
}

// The square driven three times by a caller that does what SlamSystem does:
// its poses chain the drifting steps from its last (corrected) pose, and every
// correction it takes moves its trajectory. Many corrections and keyframes
// later, the caller's poses at the keyframes are still the graph's nodes, and
// the rotations the corrections produce stay rotations (the inverse of a
// composed pose is its transpose only while it is orthonormal: a correction
// computed from one that is not would scale the map, a little more at every
// correction).
TEST_P(LoopCloserDrift, RepeatedCorrectionsKeepTheCallerOnTheGraph) {
  const bool background = GetParam();
  std::vector<SE3> truth = squarePath();
  truth.pop_back();
  const size_t lap = truth.size();
  for (int l = 1; l < 3; ++l) {
    for (size_t i = 0; i < lap; ++i) truth.push_back(truth[i]);
  }
  truth.push_back(truth.front());
  LoopClosureConfig c = testConfig(background);
  c.min_keyframes_between_loops = 0;
  LoopCloser lc(c, test::kinectCamera(), DenseTrackerConfig());
  std::vector<SE3> traj;
  int corrections = 0;
  double worst_ortho = 0.0;
  const SE3 bias = test::poseFrom(Eigen::Vector3d::Zero(), {0.0, 0.1 * kDeg, 0.0});
  for (size_t f = 0; f < truth.size(); ++f) {
    LoopCorrection corr;
    while (lc.takeCorrection(&corr)) {
      ++corrections;
      for (const SE3& d : corr.delta) worst_ortho = std::max(worst_ortho, orthoError(d));
      for (size_t i = 0; i < traj.size(); ++i) traj[i] = lc.frameDelta(corr, static_cast<int>(i)) * traj[i];
    }
    if (f == 0) {
      traj.push_back(truth[0]);
    } else {
      SE3 step = truth[f - 1].inverse() * truth[f];
      step = SE3(step.rotation(), step.translation() * 1.02);
      traj.push_back(traj.back() * step * bias);
    }
    const RgbdFrame frame = room().render(test::kinectCamera(), truth[f], 0.1 * f);
    lc.addFrame(static_cast<int>(f), 0.1 * f, traj.back(), frame.rgb, frame.depth, nullptr);
    if (background && f % 8 == 0) lc.waitIdle();  // let corrections land while frames keep coming
  }
  lc.waitIdle();
  LoopCorrection corr;
  while (lc.takeCorrection(&corr)) {
    ++corrections;
    for (const SE3& d : corr.delta) worst_ortho = std::max(worst_ortho, orthoError(d));
    for (size_t i = 0; i < traj.size(); ++i) traj[i] = lc.frameDelta(corr, static_cast<int>(i)) * traj[i];
  }
  ASSERT_GE(corrections, 3) << "loops accepted: " << lc.stats().loops_accepted;
  EXPECT_LT(worst_ortho, 1e-9);
  double worst_m = 0.0, worst_rad = 0.0;
  for (const auto& np : lc.nodePoses()) {
    worst_m = std::max(worst_m, translationDistance(np.second, traj[np.first]));
    worst_rad = std::max(worst_rad, rotationDistance(np.second, traj[np.first]));
    EXPECT_LT(orthoError(np.second), 1e-9) << "node at frame " << np.first;
  }
  std::printf("%d corrections; caller vs graph: %.2e m, %.2e rad; delta orthonormality %.1e\n", corrections,
              worst_m, worst_rad, worst_ortho);
  EXPECT_LT(worst_m, 1e-6);
  EXPECT_LT(worst_rad, 1e-6);
  for (const SE3& T : traj) EXPECT_LT(orthoError(T), 1e-9);
}

TEST(LoopCloserTest, NoLoopWithoutTravel) {
  // Walking back and forth over 0.6 m never travels min_travel_m between two
  // keyframes that see the same place... until it has: before that, nothing.
  LoopClosureConfig c = testConfig(false);
  c.min_travel_m = 100.0;
  LoopCloser lc(c, test::kinectCamera(), DenseTrackerConfig());
  const std::vector<SE3> truth = squarePath();
  for (size_t f = 0; f < truth.size(); ++f) {
    const RgbdFrame frame = room().render(test::kinectCamera(), truth[f], 0.1 * f);
    lc.addFrame(static_cast<int>(f), 0.1 * f, truth[f], frame.rgb, frame.depth, nullptr);
  }
  EXPECT_EQ(lc.stats().candidates_verified, 0);
  LoopCorrection corr;
  EXPECT_FALSE(lc.takeCorrection(&corr));
}

TEST(LoopCloserTest, RelocalisesFromAKeyframesOwnImageAndNotElsewhere) {
  LoopCloser lc(testConfig(false), test::kinectCamera(), DenseTrackerConfig());
  const std::vector<SE3> truth = squarePath();
  std::vector<int> keyframes;
  for (size_t f = 0; f < 12; ++f) {
    const RgbdFrame frame = room().render(test::kinectCamera(), truth[f], 0.1 * f);
    if (lc.addFrame(static_cast<int>(f), 0.1 * f, truth[f], frame.rgb, frame.depth, nullptr).keyframe) {
      keyframes.push_back(static_cast<int>(f));
    }
  }
  ASSERT_GE(keyframes.size(), 3u);
  const int f = keyframes[2];
  const RgbdFrame own = room().render(test::kinectCamera(), truth[f], 5.0);
  SE3 T;
  LoopDetection d;
  ASSERT_TRUE(lc.relocalise(own.rgb, own.depth, 5.0, &T, &d)) << d.reason;
  EXPECT_LT(translationDistance(T, truth[f]), 0.01);
  EXPECT_LT(rotationDistance(T, truth[f]), 0.5 * kDeg);
  // Between two keyframes, 5 cm off the path: found too, at its own pose.
  const SE3 between = truth[f] * test::poseFrom({0.05, 0.0, 0.05}, {0.0, 2.0 * kDeg, 0.0});
  const RgbdFrame near = room().render(test::kinectCamera(), between, 6.0);
  ASSERT_TRUE(lc.relocalise(near.rgb, near.depth, 6.0, &T, &d)) << d.reason;
  EXPECT_LT(translationDistance(T, between), 0.02);
  // Facing the back wall, which no keyframe saw: not recognised.
  const SE3 away = test::poseFrom({0.0, 0.0, 0.0}, {0.0, M_PI, 0.0});
  const RgbdFrame unseen = room().render(test::kinectCamera(), away, 7.0);
  EXPECT_FALSE(lc.relocalise(unseen.rgb, unseen.depth, 7.0, &T, &d)) << "matched keyframe " << d.match_node;
  EXPECT_EQ(lc.stats().relocalisations, 2);
}

// Surfels move exactly with their anchor frame's node: a front end maps a few
// frames, a correction moves two nodes differently, and every surfel moves by
// the delta of the node its anchor frame belongs to.
TEST(LoopCloserTest, SurfelsMoveExactlyWithTheirNode) {
  VisualFrontEndConfig fc;
  fc.camera = test::halfKinectCamera();
  VisualFrontEnd fe(fc);
  const std::vector<SE3> truth = squarePath();
  for (int f = 0; f < 6; ++f) {
    const RgbdFrame frame = room().render(fc.camera, truth[f], 0.1 * f);
    const SE3 guess = truth[f];
    ASSERT_TRUE(fe.process(frame, &guess).ok());
  }
  const SurfelArray before = fe.map().active();
  const std::vector<TrajectoryEntry> trajectory = fe.trajectory();
  const SE3 reference = fe.lastPrediction().T_W_C;
  ASSERT_GT(before.size(), 1000u);
  ASSERT_EQ(fe.map().inactive().size(), 0u);
  // Nodes at frames 0 and 3: frames 0-2 are node 0's, 3-5 node 1's.
  const SE3 d0 = test::poseFrom({0.01, -0.02, 0.03}, {0.01, 0.02, -0.01});
  const SE3 d1 = test::poseFrom({-0.05, 0.0, 0.02}, {0.0, -0.03, 0.0});
  auto delta = [&](int frame) { return frame < 3 ? d0 : d1; };
  fe.applyCorrection(delta);
  const SurfelArray& after = fe.map().active();
  EXPECT_EQ(fe.map().correctionPending(), 0u);  // nothing inactive to follow
  ASSERT_EQ(after.size(), before.size());
  int anchored[2] = {0, 0};
  for (size_t i = 0; i < before.size(); ++i) {
    const SE3 d = delta(before.anchor_frame[i]);
    ++anchored[before.anchor_frame[i] < 3 ? 0 : 1];
    const Eigen::Vector3d p = d * Eigen::Vector3d(before.px[i], before.py[i], before.pz[i]);
    const Eigen::Vector3d n = d.rotation() * Eigen::Vector3d(before.nx[i], before.ny[i], before.nz[i]);
    ASSERT_LT((p - Eigen::Vector3d(after.px[i], after.py[i], after.pz[i])).norm(), 1e-5) << i;
    ASSERT_LT((n - Eigen::Vector3d(after.nx[i], after.ny[i], after.nz[i])).norm(), 1e-5) << i;
  }
  EXPECT_GT(anchored[0], 0);
  EXPECT_GT(anchored[1], 0);
  // The trajectory and the reference moved with their frames.
  EXPECT_LT(translationDistance(fe.trajectory()[1].T_W_C, d0 * trajectory[1].T_W_C), 1e-9);
  EXPECT_LT(translationDistance(fe.trajectory()[5].T_W_C, d1 * trajectory[5].T_W_C), 1e-9);
  EXPECT_LT(translationDistance(fe.lastPrediction().T_W_C, d1 * reference), 1e-9);
  EXPECT_FALSE(fe.lastPrediction().empty());
}

// Surfels that left the active window come back when the camera looks at
// them again (reactivate), and only those it sees.
TEST(LoopCloserTest, ReactivatesTheInactiveSurfelsInView) {
  SurfelMapConfig mc;
  mc.active_window_frames = 3;
  mc.unstable_timeout_frames = 1000;
  SurfelMap map(mc);
  const PinholeCamera cam = test::halfKinectCamera();
  const SE3 front = SE3(), back = test::poseFrom({0, 0, 0}, {0.0, M_PI, 0.0});
  auto fuseAt = [&](const SE3& T, int frame) {
    const RgbdFrame f = room().render(cam, T, 0.1 * frame);
    const cv::Mat v = depthToVertexMap(f.depth, cam);
    map.fuse(v, vertexToNormalMap(v), f.rgb, cam, T, 0.1 * frame, frame, nullptr);
  };
  fuseAt(front, 0);
  const size_t front_surfels = map.stats().active;
  for (int f = 1; f <= 6; ++f) fuseAt(back, f);
  const SurfelMapStats s0 = map.stats();
  ASSERT_GE(s0.inactive, front_surfels / 2) << "the front view's surfels should have left the window";
  EXPECT_EQ(map.reactivate(cam, test::poseFrom({0, 0, 0}, {M_PI / 2, 0.0, 0.0})), 0u)
      << "looking at the ceiling (y up), which no frame saw";
  const size_t moved = map.reactivate(cam, front);
  EXPECT_GE(moved, s0.inactive / 2);
  const SurfelMapStats s1 = map.stats();
  EXPECT_EQ(s1.active, s0.active + moved);
  EXPECT_EQ(s1.inactive, s0.inactive - moved);
  EXPECT_EQ(map.blockIndex().surfelCount(), s1.active);
  EXPECT_GT(map.predict(cam, front).valid_pixels, cam.width * cam.height / 2);
  // They stay active through the next frame's upkeep (counted as seen now).
  fuseAt(back, 7);
  EXPECT_GE(map.stats().active, s1.active);
}

// A correction deferred for the inactive surfels (moved a chunk per fused
// frame) ends where an immediate one does, and reads corrected meanwhile.
TEST(LoopCloserTest, DeferredCorrectionMatchesTheImmediateOne) {
  SurfelMapConfig mc;
  mc.active_window_frames = 2;
  mc.unstable_timeout_frames = 1000;
  mc.inactive_correction_chunk = 5000;
  SurfelMap deferred(mc), immediate(mc);
  const PinholeCamera cam = test::halfKinectCamera();
  const SE3 front = SE3(), back = test::poseFrom({0, 0, 0}, {0.0, M_PI, 0.0});
  auto fuseAt = [&](SurfelMap& map, const SE3& T, int frame) {
    const RgbdFrame f = room().render(cam, T, 0.1 * frame);
    const cv::Mat v = depthToVertexMap(f.depth, cam);
    map.fuse(v, vertexToNormalMap(v), f.rgb, cam, T, 0.1 * frame, frame, nullptr);
  };
  for (SurfelMap* m : {&deferred, &immediate}) {
    fuseAt(*m, front, 0);
    for (int f = 1; f <= 4; ++f) fuseAt(*m, back, f);
  }
  ASSERT_GT(deferred.inactive().size(), 20000u);
  std::map<int, SE3> corrected;
  const SE3 d = test::poseFrom({0.03, -0.01, 0.02}, {0.0, 0.02, 0.01});
  for (const auto& kv : deferred.framePoses()) corrected[kv.first] = d * kv.second;
  deferred.correctPoses(corrected, true);
  immediate.correctPoses(corrected, false);
  EXPECT_EQ(immediate.correctionPending(), 0u);
  ASSERT_EQ(deferred.correctionPending(), deferred.inactive().size());
  auto same = [&](const char* when) {
    ASSERT_EQ(deferred.inactive().size(), immediate.inactive().size()) << when;
    for (size_t i = 0; i < deferred.inactive().size(); i += 97) {
      Eigen::Vector3f p, n, q, m;
      deferred.inactiveSurfel(i, &p, &n);
      immediate.inactiveSurfel(i, &q, &m);
      ASSERT_LT((p - q).norm(), 1e-6) << when << ", surfel " << i;
      ASSERT_LT((n - m).norm(), 1e-6) << when << ", surfel " << i;
    }
  };
  same("before any frame");
  fuseAt(deferred, back, 5);
  fuseAt(immediate, back, 5);
  EXPECT_GT(deferred.correctionPending(), 0u);
  EXPECT_LT(deferred.correctionPending(), deferred.inactive().size());
  same("half way");
  for (int f = 6; deferred.correctionPending() > 0 && f < 40; ++f) {
    fuseAt(deferred, back, f);
    fuseAt(immediate, back, f);
  }
  EXPECT_EQ(deferred.correctionPending(), 0u);
  same("done");
  const SurfelArray& a = deferred.inactive();
  const SurfelArray& b = immediate.inactive();
  for (size_t i = 0; i < a.size(); i += 101) ASSERT_FLOAT_EQ(a.px[i], b.px[i]) << i;
}

TEST(LoopCloserTest, ConfigIsValidatedAndTheShippedFileHasTheDefaults) {
  LoopClosureConfig c;
  EXPECT_NO_THROW(c.validate());
  auto rejects = [](auto change, const char* field) {
    LoopClosureConfig bad;
    change(bad);
    try {
      bad.validate();
      ADD_FAILURE() << field << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  rejects([](LoopClosureConfig& b) { b.gate_radius_m = 0.0; }, "gate_radius_m");
  rejects([](LoopClosureConfig& b) { b.keyframe_distance_m = -1.0; }, "keyframe_distance_m");
  rejects([](LoopClosureConfig& b) { b.dense_min_inlier_ratio = 1.5; }, "dense_min_inlier_ratio");
  rejects([](LoopClosureConfig& b) { b.loop_sigma_m = std::nan(""); }, "loop_sigma_m");
  rejects([](LoopClosureConfig& b) { b.max_candidates = 0; }, "max_candidates");
  SlamSystemConfig shipped;
  loadFusionConfig(std::string(GF_CONFIG_DIR) + "/fusion.yaml", &shipped);
  const LoopClosureConfig d;
  EXPECT_EQ(shipped.loop.enabled, d.enabled);
  EXPECT_EQ(shipped.loop.background, d.background);
  EXPECT_EQ(shipped.loop.keyframe_distance_m, d.keyframe_distance_m);
  EXPECT_EQ(shipped.loop.gate_radius_m, d.gate_radius_m);
  EXPECT_EQ(shipped.loop.gate_drift, d.gate_drift);
  EXPECT_EQ(shipped.loop.edge_drift_deg_per_m, d.edge_drift_deg_per_m);
  EXPECT_EQ(shipped.loop.loop_sigma_deg, d.loop_sigma_deg);
  EXPECT_EQ(shipped.loop.graph.outlier_chi2, d.graph.outlier_chi2);
  EXPECT_EQ(shipped.loop.place.orb_features, d.place.orb_features);
  EXPECT_EQ(shipped.loop.place.min_inliers, d.place.min_inliers);
  EXPECT_EQ(shipped.relocalise_every_frames, SlamSystemConfig().relocalise_every_frames);
}

}  // namespace
}  // namespace groundfusion
