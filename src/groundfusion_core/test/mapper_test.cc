// The mapping runtime on the synthetic room (synthetic_scene.h) along the
// base path of synthetic_drive.h: the map frame, keyframes and map -> odom;
// the start-up wait for odometry; time going back; bad input; track-only
// scheduling; reset; the frame queue.
#include "groundfusion_core/mapper/mapper.h"

#include <gtest/gtest.h>

#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>

#include "groundfusion_core/mapper/background_export.h"
#include "groundfusion_core/mapper/frame_queue.h"
#include "groundfusion_core/mapper/map_export.h"
#include "synthetic_drive.h"
#include "synthetic_scene.h"

namespace groundfusion {
namespace {

using test::basePose;
using test::extrinsic;
using test::groundTruthCamera;

OdometrySample sampleAt(double t) {
  const SE3 T = basePose(t);
  OdometrySample s;
  s.t = t;
  s.x = T.translation().x();
  s.y = T.translation().y();
  s.yaw = so3Log(T.rotation()).z();
  return s;
}

class MapperTest : public ::testing::Test {
 protected:
  static MapperConfig config(FusionMode mode) {
    MapperConfig c;
    c.system.front_end.camera = test::halfKinectCamera();
    c.system.front_end.min_valid_pixels = 500;
    c.system.fusion.mode = mode;
    return c;
  }
  MapperInput inputAt(double t) const {
    MapperInput in;
    in.frame = room_.render(test::halfKinectCamera(), groundTruthCamera(t), t, 0.001, 0.0015,
                            static_cast<uint32_t>(1000 * t + 1));
    in.camera = test::halfKinectCamera();
    in.camera_frame = "camera";
    return in;
  }
  // Odometry at 50 Hz up to t + 20 ms (as it arrives before the image).
  void feed(Mapper& m, double t) {
    while (next_odo_t_ <= t + 0.02 + 1e-9) {
      m.addOdometry(sampleAt(next_odo_t_));
      next_odo_t_ += 0.02;
    }
  }
  test::SyntheticScene room_ = test::SyntheticScene::room();
  double next_odo_t_ = 0.0;
};

TEST_F(MapperTest, MapFrameIsTheOdometryFrameAndKeyframesFollowTheMotion) {
  Mapper m(config(FusionMode::kAdaptive));
  m.setExtrinsic(extrinsic());
  for (int i = 0; i < 24; ++i) {
    const double t = 1.0 + i / 30.0;  // the base is already 0.3 m along at the first frame
    feed(m, t);
    const MapperFrameResult r = m.process(inputAt(t));
    ASSERT_TRUE(r.processed()) << r.problem;
    EXPECT_EQ(r.map_started, i == 0);
    ASSERT_TRUE(r.odometry_at_frame);
    // The camera in the map frame is where the base's odometry puts it.
    const SE3 T_truth = basePose(t) * extrinsic();
    EXPECT_LT(translationDistance(r.T_map_C, T_truth), 0.005) << "frame " << i;
    EXPECT_LT(rotationDistance(r.T_map_C, T_truth), 0.005) << "frame " << i;
    EXPECT_LT(r.T_map_odom.translation().norm(), 0.005);
  }
  // 0.77 s at 0.3 m/s, turning little: the first frame and one 0.2 m on.
  EXPECT_EQ(m.keyframes().size(), 2u);
  const MapSnapshot s = m.snapshot(true);
  EXPECT_TRUE(s.map_frame_is_level);
  EXPECT_EQ(s.trajectory_map.size(), 24u);
  EXPECT_GT(s.surfels.size(), 1000u);
  EXPECT_EQ(s.keyframes.size(), m.keyframes().size());
  EXPECT_LT(translationDistance(s.trajectory_map.back().T, basePose(s.trajectory_map.back().t) * extrinsic()),
            0.005);
  EXPECT_EQ(m.stats().frames_processed, 24u);
  JsonObject json;
  m.addSummary(&json);
  EXPECT_NE(json.str().find("\"frames_processed\": 24"), std::string::npos) << json.str();
}

TEST_F(MapperTest, WithoutAnExtrinsicTheMapFrameIsTheFirstCamera) {
  Mapper m(config(FusionMode::kVisual));
  EXPECT_EQ(m.process(inputAt(0.5)).status, MapperFrameStatus::kRejected);  // no extrinsic at all
  m.setExtrinsic(SE3(), false);
  for (int i = 0; i < 5; ++i) {
    const MapperFrameResult r = m.process(inputAt(0.5 + i / 30.0));
    ASSERT_TRUE(r.processed()) << r.problem;
    if (i == 0) {
      EXPECT_LT(r.T_map_C.translation().norm(), 1e-9);
    }
  }
  EXPECT_FALSE(m.snapshot(false).map_frame_is_level);
}

TEST_F(MapperTest, FirstFramesWaitForOdometryThenAreRefused) {
  MapperConfig c = config(FusionMode::kAdaptive);
  c.odometry_startup_wait_s = 0.11;
  Mapper m(c);
  m.setExtrinsic(extrinsic());
  // No odometry yet: a wait, for 0.11 s of image time, then refused.
  for (int i = 0; i < 6; ++i) {
    const MapperFrameResult r = m.process(inputAt(1.0 + i / 30.0));
    EXPECT_EQ(r.status, i <= 3 ? MapperFrameStatus::kWaitingForOdometry : MapperFrameStatus::kRejected) << i;
    EXPECT_NE(r.problem.find("no odometry"), std::string::npos) << r.problem;
  }
  EXPECT_EQ(m.stats().frames_waiting_for_odometry, 4u);
  EXPECT_EQ(m.stats().frames_rejected, 2u);
  // Odometry arrives: the map starts.
  next_odo_t_ = 1.1;
  feed(m, 1.2);
  const MapperFrameResult r = m.process(inputAt(1.2));
  EXPECT_TRUE(r.processed()) << r.problem;
  EXPECT_TRUE(r.map_started);
  // Without require_odometry nothing waits: the frame is tracked visually.
  c.require_odometry = false;
  Mapper visual(c);
  visual.setExtrinsic(extrinsic());
  EXPECT_TRUE(visual.process(inputAt(1.0)).processed());
}

TEST_F(MapperTest, StaleFramesAreRefusedAndOnlyARestartOfTimeResetsTheMap) {
  Mapper m(config(FusionMode::kAdaptive));
  m.setExtrinsic(extrinsic());
  for (int i = 0; i < 4; ++i) {
    feed(m, 2.0 + i / 30.0);
    ASSERT_TRUE(m.process(inputAt(2.0 + i / 30.0)).processed());
  }
  // A repeat and a small step back: refused, the map kept.
  MapperFrameResult r = m.process(inputAt(2.0 + 3 / 30.0));
  EXPECT_EQ(r.status, MapperFrameStatus::kRejected);
  EXPECT_NE(r.problem.find("not after the last processed"), std::string::npos) << r.problem;
  EXPECT_EQ(m.process(inputAt(1.9)).status, MapperFrameStatus::kRejected);
  const size_t surfels = m.system()->map().active().size();
  // One frame 1.6 s old, with a bad colour image: refused for its image, never a reset.
  MapperInput bad = inputAt(0.5);
  bad.frame.rgb = cv::Mat(bad.frame.depth.size(), CV_16UC1, cv::Scalar(0));
  r = m.process(bad);
  EXPECT_EQ(r.status, MapperFrameStatus::kRejected);
  EXPECT_NE(r.problem.find("colour"), std::string::npos) << r.problem;
  EXPECT_FALSE(r.map_reset);
  // One good stale frame: refused, the map kept.
  r = m.process(inputAt(0.5));
  EXPECT_EQ(r.status, MapperFrameStatus::kRejected);
  EXPECT_NE(r.problem.find("a stale frame, dropped"), std::string::npos) << r.problem;
  EXPECT_FALSE(r.map_reset);
  EXPECT_EQ(m.stats().map_resets, 0u);
  EXPECT_EQ(m.system()->map().active().size(), surfels);
  EXPECT_EQ(m.snapshot(false).trajectory_map.size(), 4u);
  // The next good frame goes on with the map.
  feed(m, 2.2);
  ASSERT_TRUE(m.process(inputAt(2.2)).processed());
  EXPECT_EQ(m.snapshot(false).trajectory_map.size(), 5u);

  // Time restarting (a looping bag): frames and odometry on the new time line.
  // Three frames in a row confirm it; the hook sees the map before the reset.
  int hook_calls = 0;
  size_t poses_seen_by_hook = 0;
  m.setBeforeTimeReset([&](const Mapper& mapper, const std::string& why) {
    ++hook_calls;
    poses_seen_by_hook = mapper.snapshot(false).trajectory_map.size();
    EXPECT_NE(why.find("3 frames in a row"), std::string::npos) << why;
  });
  next_odo_t_ = 0.4;
  for (int i = 0; i < 2; ++i) {
    feed(m, 0.5 + i / 30.0);
    r = m.process(inputAt(0.5 + i / 30.0));
    EXPECT_EQ(r.status, MapperFrameStatus::kRejected) << i;
    EXPECT_FALSE(r.map_reset) << i;
  }
  EXPECT_EQ(hook_calls, 0);
  feed(m, 0.5 + 2 / 30.0);
  r = m.process(inputAt(0.5 + 2 / 30.0));
  EXPECT_TRUE(r.map_reset);
  EXPECT_TRUE(r.processed()) << r.problem;
  EXPECT_TRUE(r.odometry_at_frame) << "the new time line's odometry was kept for the new map";
  EXPECT_TRUE(r.map_started);
  ASSERT_FALSE(r.events.empty());
  EXPECT_NE(r.events[0].text.find("time went backwards"), std::string::npos);
  EXPECT_EQ(hook_calls, 1);
  EXPECT_EQ(poses_seen_by_hook, 5u);
  EXPECT_EQ(m.snapshot(false).trajectory_map.size(), 1u);
  EXPECT_EQ(m.stats().map_resets, 1u);
}

TEST_F(MapperTest, AClockGoingBackWithTheFramesResetsAtOnce) {
  Mapper m(config(FusionMode::kVisual));
  m.setExtrinsic(extrinsic());
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(m.process(inputAt(5.0 + i / 30.0)).processed());
  // Stale against a clock that went on: refused.
  MapperInput in = inputAt(1.0);
  in.clock_s = 5.2;
  EXPECT_EQ(m.process(in).status, MapperFrameStatus::kRejected);
  // The clock went back with the frame (a restarted simulator): reset.
  in.clock_s = 1.02;
  const MapperFrameResult r = m.process(in);
  EXPECT_TRUE(r.map_reset);
  EXPECT_TRUE(r.processed()) << r.problem;
  ASSERT_FALSE(r.events.empty());
  EXPECT_NE(r.events[0].text.find("the clock too"), std::string::npos) << r.events[0].text;
}

TEST_F(MapperTest, BadInputIsRefusedAndTheMapKept) {
  Mapper m(config(FusionMode::kVisual));
  m.setExtrinsic(extrinsic());
  ASSERT_TRUE(m.process(inputAt(1.0)).processed());
  MapperInput in = inputAt(1.1);
  in.camera.width = 160;
  MapperFrameResult r = m.process(in);
  EXPECT_EQ(r.status, MapperFrameStatus::kRejected);
  EXPECT_NE(r.problem.find("changed size"), std::string::npos) << r.problem;
  in = inputAt(1.1);
  in.camera_frame = "other";
  r = m.process(in);
  EXPECT_NE(r.problem.find("frame changed"), std::string::npos) << r.problem;
  in = inputAt(1.1);
  in.frame.depth.setTo(0.0f);  // no valid depth: the pipeline refuses it
  r = m.process(in);
  EXPECT_EQ(r.status, MapperFrameStatus::kRejected);
  EXPECT_FALSE(r.problem.empty());
  in = inputAt(1.1);
  in.frame.timestamp_s = std::nan("");
  EXPECT_EQ(m.process(in).status, MapperFrameStatus::kRejected);
  EXPECT_EQ(m.stats().frames_rejected, 4u);
  EXPECT_TRUE(m.process(inputAt(1.1)).processed());
  EXPECT_EQ(m.snapshot(false).trajectory_map.size(), 2u);
  // Bad parameters are named.
  MapperConfig bad = config(FusionMode::kVisual);
  bad.scheduling.max_queued_frames = 0;
  EXPECT_THROW(Mapper{bad}, std::invalid_argument);
  FusionConfig f;
  f.weight_min = 0.9;
  f.weight_max = 0.5;
  EXPECT_THROW(m.setFusionConfig(f), std::invalid_argument);
}

TEST_F(MapperTest, TrackOnlyWhileBehindAtMostMaxTrackOnlyFrames) {
  MapperConfig c = config(FusionMode::kVisual);
  c.scheduling.track_only_backlog_s = 0.01;
  c.scheduling.max_track_only_frames = 2;
  Mapper m(c);
  m.setExtrinsic(extrinsic());
  EXPECT_TRUE(m.shouldUpdateMap(0.005));
  std::vector<bool> updates;
  for (int i = 0; i < 7; ++i) {
    MapperInput in = inputAt(1.0 + i / 30.0);
    in.update_map = m.shouldUpdateMap(0.05);  // always behind
    updates.push_back(in.update_map);
    ASSERT_TRUE(m.process(in).processed());
  }
  // The first frame updates the map whatever it was asked (it starts the map);
  // then two track-only frames, one update, two, one.
  EXPECT_EQ(updates, (std::vector<bool>{false, false, false, true, false, false, true}));
  EXPECT_EQ(m.stats().frames_track_only, 4u);  // the first frame updated the map anyway
  c.scheduling.track_only_backlog_s = 0.0;
  EXPECT_TRUE(Mapper(c).shouldUpdateMap(10.0));
}

TEST_F(MapperTest, ResetStartsANewMapAtTheCurrentCorrection) {
  Mapper m(config(FusionMode::kAdaptive));
  m.setExtrinsic(extrinsic());
  for (int i = 0; i < 3; ++i) {
    feed(m, 1.0 + i / 30.0);
    ASSERT_TRUE(m.process(inputAt(1.0 + i / 30.0)).processed());
  }
  m.reset();
  EXPECT_FALSE(m.running());
  EXPECT_EQ(m.snapshot(true).surfels.size(), 0u);
  EXPECT_EQ(m.keyframes().size(), 0u);
  feed(m, 1.5);
  const MapperFrameResult r = m.process(inputAt(1.5));
  ASSERT_TRUE(r.processed()) << r.problem;
  EXPECT_TRUE(r.map_started);
  EXPECT_LT(translationDistance(r.T_map_C, basePose(1.5) * extrinsic()), 0.005);
}

// The snapshot copies the map's surfels (all, or the stable ones) and the PLY
// lists exactly those, with normals, colours, radius and confidence.
TEST_F(MapperTest, SnapshotCopiesTheSurfelsAndThePlyListsThem) {
  Mapper m(config(FusionMode::kVisual));
  m.setExtrinsic(extrinsic());
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(m.process(inputAt(1.0 + i / 30.0)).processed());
  ASSERT_NE(m.system(), nullptr);
  const SurfelMap& map = m.system()->map();
  const MapSnapshot all = m.snapshot(true, false);
  const MapSnapshot stable = m.snapshot(true, true);
  EXPECT_EQ(all.surfels.size(), map.active().size() + map.inactive().size());
  EXPECT_EQ(all.surfels_total, all.surfels.size());
  EXPECT_LT(stable.surfels.size(), all.surfels.size());
  size_t reaching = 0;
  for (float c : all.surfels.confidences) reaching += c >= map.config().confidence_stable;
  EXPECT_EQ(stable.surfels.size(), reaching);
  for (float c : stable.surfels.confidences) EXPECT_GE(c, map.config().confidence_stable);

  const std::string ply = formatSurfelPly(all);
  const size_t end = ply.find("end_header\n");
  ASSERT_NE(end, std::string::npos);
  const std::string header = ply.substr(0, end);
  EXPECT_NE(header.find("element vertex " + std::to_string(all.surfels.size()) + "\n"), std::string::npos);
  EXPECT_NE(header.find("property float nx"), std::string::npos);
  EXPECT_NE(header.find("property uchar red"), std::string::npos);
  EXPECT_NE(header.find("property float confidence"), std::string::npos);
  EXPECT_NE(header.find("property float first_seen_s"), std::string::npos);
  EXPECT_EQ(ply.size() - end - 11, all.surfels.size() * (6 * 4 + 3 + 3 * 4));
  EXPECT_NE(formatSurfelPly(MapSnapshot()).find("element vertex 0\n"), std::string::npos);
}

TEST_F(MapperTest, BackgroundExportDeliversTheMapsOfTheSnapshot) {
  Mapper m(config(FusionMode::kVisual));
  m.setExtrinsic(extrinsic());
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(m.process(inputAt(1.0 + i / 30.0)).processed());
  std::mutex mutex;
  std::condition_variable cv;
  std::vector<NavigationMaps> delivered;
  std::vector<std::string> failures;
  BackgroundExporter::Callbacks cb;
  cb.snapshot = [&] { return m.snapshot(true); };
  cb.want_tree = [] { return true; };
  cb.deliver = [&](NavigationMaps&& maps) {
    std::lock_guard<std::mutex> lock(mutex);
    delivered.push_back(std::move(maps));
    cv.notify_all();
  };
  cb.failed = [&](const std::string& e) {
    std::lock_guard<std::mutex> lock(mutex);
    failures.push_back(e);
    cv.notify_all();
  };
  {
    BackgroundExporter exporter(m.config().exports, cb);
    exporter.request();
    std::unique_lock<std::mutex> lock(mutex);
    ASSERT_TRUE(cv.wait_for(lock, std::chrono::seconds(60), [&] { return !delivered.empty() || !failures.empty(); }));
  }  // the destructor stops the thread
  ASSERT_TRUE(failures.empty()) << failures.front();
  ASSERT_EQ(delivered.size(), 1u);
  ASSERT_NE(delivered[0].tree, nullptr);
  EXPECT_GT(delivered[0].stats.occupied_leaves, 100u);
  EXPECT_GT(delivered[0].grid.count(100), 0u);
}

TEST(FrameQueueTest, DropsTheOldestWhenFullAndStopWakesTheConsumer) {
  FrameQueue<int> q(2);
  EXPECT_EQ(q.push(1), 0u);
  EXPECT_EQ(q.push(2), 0u);
  EXPECT_EQ(q.push(3), 1u);  // 1 dropped
  int v = 0;
  ASSERT_TRUE(q.pop(&v));
  EXPECT_EQ(v, 2);
  ASSERT_TRUE(q.pop(&v));
  EXPECT_EQ(v, 3);
  bool popped = true;
  std::thread consumer([&] { popped = q.pop(&v); });
  q.stop();
  consumer.join();
  EXPECT_FALSE(popped);
  EXPECT_EQ(q.push(4), 0u);
  EXPECT_EQ(q.size(), 0u);
  EXPECT_THROW(FrameQueue<int>(0), std::invalid_argument);
}

}  // namespace
}  // namespace groundfusion
