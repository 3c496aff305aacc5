#include "groundfusion_core/io/tum_dataset.h"

#include <gtest/gtest.h>
#include <stdlib.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "groundfusion_core/eval/trajectory_eval.h"
#include "test_data.h"

namespace groundfusion {
namespace {

namespace fs = std::filesystem;

// Builds small synthetic TUM folders in a fresh temporary directory.
class TumDatasetTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string templ = (fs::temp_directory_path() / "gf_tum_dataset_test_XXXXXX").string();
    ASSERT_NE(mkdtemp(templ.data()), nullptr);
    dir_ = templ;
    fs::create_directories(fs::path(dir_) / "rgb");
    fs::create_directories(fs::path(dir_) / "depth");
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string path(const std::string& name) const { return (fs::path(dir_) / name).string(); }
  void write(const std::string& name, const std::string& text) const {
    std::ofstream(path(name)) << text;
  }
  // A 4x3 colour image and a 16-bit depth image whose pixels are `raw_depth`.
  void writeImages(const std::string& rgb_name, const std::string& depth_name, int raw_depth,
                   int width = 4, int height = 3) const {
    cv::Mat bgr(height, width, CV_8UC3, cv::Scalar(10, 20, 30));
    ASSERT_TRUE(cv::imwrite(path(rgb_name), bgr));
    cv::Mat depth(height, width, CV_16UC1, cv::Scalar(raw_depth));
    ASSERT_TRUE(cv::imwrite(path(depth_name), depth));
  }
  // rgb.txt / depth.txt with one entry per stamp; images rgb/<k>.png, depth/<k>.png.
  void writeIndex(const std::string& name, const std::vector<double>& stamps,
                  const std::string& folder) const {
    std::ofstream out(path(name));
    out << "# " << folder << " images\n# timestamp filename\n";
    out.precision(17);
    for (size_t k = 0; k < stamps.size(); ++k) {
      out << stamps[k] << " " << folder << "/" << k << ".png\n";
    }
  }
  // A complete valid dataset: rgb stamps 1.000 + k/30 + 5 ms, depth stamps 1.000 + k/30.
  void writeValidDataset(int n) const {
    std::vector<double> rgb, depth;
    for (int k = 0; k < n; ++k) {
      depth.push_back(1.0 + k / 30.0);
      rgb.push_back(1.0 + k / 30.0 + 0.005);
      writeImages("rgb/" + std::to_string(k) + ".png", "depth/" + std::to_string(k) + ".png",
                  5000 + k);
    }
    writeIndex("rgb.txt", rgb, "rgb");
    writeIndex("depth.txt", depth, "depth");
    write("intrinsics.txt", "# width height fx fy cx cy depth_scale\n4 3 5.0 5.5 1.5 1.0 5000\n");
  }
  template <typename F>
  static std::string errorOf(F f) {
    try {
      f();
    } catch (const DatasetError& e) {
      return e.what();
    }
    ADD_FAILURE() << "no DatasetError thrown";
    return "";
  }

  std::string dir_;
};

TEST(TumDatasetRealDataTest, TumFr1XyzFirst37) {
  std::string dir;
  GF_REQUIRE_SHARED_DATA("tum_fr1_xyz_first37", dir);
  // Colour lags depth by 12-20 ms at a 33 ms period. The default ordered
  // one-to-one association pairs every depth image with the colour image of
  // its capture cycle: 37 pairs, each with ground truth, no colour image used
  // twice. associate.py's greedy rule at its 0.02 s default breaks chains and
  // leaves 5 depth images without a partner (checked against a direct Python
  // transcription of associate.py).
  const TumDataset all = TumDataset::load(dir);
  ASSERT_EQ(all.size(), 37u);
  for (size_t i = 0; i < all.size(); ++i) {
    EXPECT_TRUE(all.hasGroundTruth(i)) << i;
    EXPECT_LT(std::abs(all.pair(i).rgb_timestamp_s - all.pair(i).depth_timestamp_s), 0.021) << i;
    if (i > 0) {
      EXPECT_GT(all.pair(i).rgb_timestamp_s, all.pair(i - 1).rgb_timestamp_s) << i;
    }
  }
  TumDatasetConfig greedy_config;
  greedy_config.association = TumDatasetConfig::Association::kGreedy;
  greedy_config.max_rgb_depth_dt_s = 0.02;
  EXPECT_EQ(TumDataset::load(dir, greedy_config).size(), 32u);
  const TumDataset& ds = all;
  EXPECT_EQ(ds.rgbEntryCount(), 37u);
  EXPECT_EQ(ds.depthEntryCount(), 37u);
  const PinholeCamera& cam = ds.camera();
  EXPECT_EQ(cam.width, 640);
  EXPECT_EQ(cam.height, 480);
  EXPECT_DOUBLE_EQ(cam.fx, 517.3);
  EXPECT_DOUBLE_EQ(cam.fy, 516.5);
  EXPECT_DOUBLE_EQ(cam.cx, 318.6);
  EXPECT_DOUBLE_EQ(cam.cy, 255.3);
  EXPECT_DOUBLE_EQ(ds.depthScale(), 5000.0);
  ASSERT_EQ(ds.intrinsics().distortion.size(), 5u);
  EXPECT_DOUBLE_EQ(ds.intrinsics().distortion[0], 0.2624);
  EXPECT_DOUBLE_EQ(ds.intrinsics().distortion[4], 1.1633);

  // The first lines of depth.txt / rgb.txt.
  EXPECT_DOUBLE_EQ(ds.pair(0).timestamp_s, 1305031102.160407);
  EXPECT_DOUBLE_EQ(ds.pair(0).depth_timestamp_s, 1305031102.160407);
  EXPECT_DOUBLE_EQ(ds.pair(0).rgb_timestamp_s, 1305031102.175304);
  EXPECT_EQ(ds.pair(0).depth_path,
            (fs::absolute(dir) / "depth/1305031102.160407.png").lexically_normal().string());
  EXPECT_TRUE(fs::path(ds.pair(0).rgb_path).is_absolute());

  ASSERT_TRUE(ds.hasGroundTruthFile());
  EXPECT_EQ(ds.groundTruthTrajectory().size(), 3000u);
  const std::vector<StampedPose>& gt = ds.groundTruthTrajectory();
  for (size_t i = 0; i < ds.size(); ++i) {
    const FramePair& p = ds.pair(i);
    EXPECT_LE(std::abs(p.rgb_timestamp_s - p.depth_timestamp_s), 0.03) << i;
    if (i > 0) {
      EXPECT_GT(p.timestamp_s, ds.pair(i - 1).timestamp_s);
    }
    ASSERT_TRUE(ds.hasGroundTruth(i)) << i;
    // The interpolated pose lies between its two bracketing mocap samples.
    size_t k = 0;
    while (k + 1 < gt.size() && gt[k + 1].t <= p.timestamp_s) ++k;
    ASSERT_LT(k + 1, gt.size());
    const double alpha = (p.timestamp_s - gt[k].t) / (gt[k + 1].t - gt[k].t);
    const Eigen::Vector3d lerp =
        (1.0 - alpha) * gt[k].T.translation() + alpha * gt[k + 1].T.translation();
    EXPECT_LT((ds.groundTruth(i).translation() - lerp).norm(), 1e-4) << i;
    EXPECT_LE(rotationDistance(ds.groundTruth(i), gt[k].T),
              rotationDistance(gt[k].T, gt[k + 1].T) + 1e-12);
  }
  EXPECT_EQ(ds.groundTruthAtPairs().size(), 37u);
  EXPECT_FALSE(ds.hasOdometry());

  const RgbdFrame f = ds.loadFrame(0);
  EXPECT_EQ(f.width(), 640);
  EXPECT_EQ(f.height(), 480);
  EXPECT_DOUBLE_EQ(f.timestamp_s, 1305031102.160407);
  EXPECT_GT(f.validDepthCount(), 640 * 480 / 2);
}

TEST(TumDatasetRealDataTest, IclLivingRoomHasNegativeFy) {
  std::string dir;
  GF_REQUIRE_SHARED_DATA("icl_livingroom_5", dir);
  const TumDataset ds = TumDataset::load(dir);
  ASSERT_EQ(ds.size(), 5u);
  EXPECT_DOUBLE_EQ(ds.camera().fx, 481.2);
  EXPECT_DOUBLE_EQ(ds.camera().fy, -480.0);
  EXPECT_DOUBLE_EQ(ds.camera().cx, 319.5);
  EXPECT_TRUE(ds.intrinsics().distortion.empty());
  // Ground truth is sampled at the frame times: taken as is, not interpolated.
  for (size_t i = 0; i < ds.size(); ++i) {
    ASSERT_TRUE(ds.hasGroundTruth(i));
    EXPECT_LT(translationDistance(ds.groundTruth(i), ds.groundTruthTrajectory()[i].T), 1e-15);
  }
  EXPECT_NEAR(ds.groundTruth(0).translation().z(), -2.24935, 1e-12);
  const RgbdFrame f = ds.loadFrame(4);
  EXPECT_EQ(f.width(), 640);
  EXPECT_GT(f.validDepthCount(), 0);
}

TEST_F(TumDatasetTest, LoadsSyntheticDatasetAndFrames) {
  writeValidDataset(5);
  const TumDataset ds = TumDataset::load(dir_);
  ASSERT_EQ(ds.size(), 5u);
  EXPECT_FALSE(ds.hasGroundTruthFile());
  EXPECT_FALSE(ds.hasGroundTruth(0));
  EXPECT_THROW(ds.groundTruth(0), std::out_of_range);
  EXPECT_THROW(ds.pair(5), std::out_of_range);
  EXPECT_DOUBLE_EQ(ds.camera().fy, 5.5);
  const RgbdFrame f = ds.loadFrame(2);
  EXPECT_DOUBLE_EQ(f.timestamp_s, 1.0 + 2 / 30.0);
  EXPECT_NEAR(f.depth.at<float>(1, 1), 5002.0 / 5000.0, 1e-6);
  EXPECT_EQ(f.rgb.at<cv::Vec3b>(0, 0), cv::Vec3b(30, 20, 10));  // BGR file -> RGB
}

TEST_F(TumDatasetTest, AssociatesEachDepthWithNearestColourOneToOne) {
  // depth 1.000 pairs with rgb 1.004; depth 1.010 would prefer 1.004 too (6 ms)
  // but it is taken, so it gets 1.025 (15 ms); depth 2.0 has no colour image.
  writeImages("rgb/0.png", "depth/0.png", 1000);
  writeImages("rgb/1.png", "depth/1.png", 1000);
  writeImages("rgb/2.png", "depth/2.png", 1000);
  writeIndex("rgb.txt", {1.004, 1.025, 3.0}, "rgb");
  writeIndex("depth.txt", {1.000, 1.010, 2.0}, "depth");
  write("intrinsics.txt", "4 3 5 5 1.5 1 5000\n");
  const TumDataset ds = TumDataset::load(dir_);
  ASSERT_EQ(ds.size(), 2u);
  EXPECT_DOUBLE_EQ(ds.pair(0).rgb_timestamp_s, 1.004);
  EXPECT_DOUBLE_EQ(ds.pair(1).timestamp_s, 1.010);
  EXPECT_DOUBLE_EQ(ds.pair(1).rgb_timestamp_s, 1.025);
  TumDatasetConfig tight;
  tight.max_rgb_depth_dt_s = 0.01;
  EXPECT_EQ(TumDataset::load(dir_, tight).size(), 1u);
  // Nearest per depth image: both take 1.004.
  TumDatasetConfig nearest;
  nearest.association = TumDatasetConfig::Association::kNearest;
  const TumDataset shared = TumDataset::load(dir_, nearest);
  ASSERT_EQ(shared.size(), 2u);
  EXPECT_DOUBLE_EQ(shared.pair(1).rgb_timestamp_s, 1.004);
}

TEST_F(TumDatasetTest, GroundTruthInterpolatedWithinTheGap) {
  writeValidDataset(4);  // pairs at 1.0, 1.0333, 1.0667, 1.1
  write("groundtruth.txt",
        "# timestamp tx ty tz qx qy qz qw\n"
        "0.99 0 0 0 0 0 0 1\n"
        "1.03 0.4 0 0 0 0 0 1\n"
        "1.05 0.6 0 0 0 0 0.0499791693 0.998750260\n"  // yaw 0.1 rad
        "1.20 0.6 0 0 0 0 0 1\n");
  const TumDataset ds = TumDataset::load(dir_);
  ASSERT_TRUE(ds.hasGroundTruth(0));
  EXPECT_NEAR(ds.groundTruth(0).translation().x(), 0.1, 1e-12);  // 1/4 of 0.99 -> 1.03
  ASSERT_TRUE(ds.hasGroundTruth(1));
  EXPECT_NEAR(ds.groundTruth(1).angle(), 0.1 * (1.0 + 1 / 30.0 - 1.03) / 0.02, 1e-8);
  // 1.0667 is 17 ms after 1.05 but 133 ms before 1.20; 1.1 is 100 ms before 1.20.
  EXPECT_FALSE(ds.hasGroundTruth(2));
  EXPECT_FALSE(ds.hasGroundTruth(3));
  EXPECT_EQ(ds.groundTruthAtPairs().size(), 2u);
  EXPECT_DOUBLE_EQ(ds.groundTruthAtPairs()[1].t, 1.0 + 1 / 30.0);
  EXPECT_THROW(ds.groundTruth(2), std::out_of_range);
  TumDatasetConfig config;
  config.max_groundtruth_gap_s = 0.15;
  const TumDataset wide = TumDataset::load(dir_, config);
  ASSERT_TRUE(wide.hasGroundTruth(3));
  EXPECT_NEAR(wide.groundTruth(3).translation().x(), 0.6, 1e-12);
  EXPECT_NEAR(wide.groundTruth(3).angle(), 0.1 * (1.20 - 1.1) / 0.15, 1e-8);
  EXPECT_EQ(wide.groundTruthAtPairs().size(), 4u);
}

TEST_F(TumDatasetTest, MalformedLinesNameFileAndLine) {
  writeValidDataset(3);
  // Line 5 of depth.txt (two header lines, then entries 0, 1, 2).
  write("depth.txt", "# d\n# timestamp filename\n1.0 depth/0.png\n1.0333 depth/1.png\n1.0667\n");
  std::string msg = errorOf([&] { TumDataset::load(dir_); });
  EXPECT_NE(msg.find(path("depth.txt") + ":5: expected 2 fields 'timestamp path', got 1"),
            std::string::npos)
      << msg;
  write("depth.txt", "1.0 depth/0.png\n1.0x33 depth/1.png\n");
  msg = errorOf([&] { TumDataset::load(dir_); });
  EXPECT_NE(msg.find("depth.txt:2: field 1 (timestamp) is '1.0x33', expected a number"),
            std::string::npos)
      << msg;
  write("depth.txt", "1.0 depth/0.png\ninf depth/1.png\n");
  msg = errorOf([&] { TumDataset::load(dir_); });
  EXPECT_NE(msg.find("depth.txt:2:"), std::string::npos) << msg;
  EXPECT_NE(msg.find("finite"), std::string::npos) << msg;

  writeValidDataset(3);
  write("groundtruth.txt", "1.0 0 0 0 0 0 0 1\n1.1 0 0 0 0 0 0 0\n");
  msg = errorOf([&] { TumDataset::load(dir_); });
  EXPECT_NE(msg.find("groundtruth.txt:2: quaternion (qx qy qz qw) is zero"), std::string::npos)
      << msg;
}

TEST_F(TumDatasetTest, UnsortedTimestampsNameBothLines) {
  writeValidDataset(3);
  write("rgb.txt", "# c\n1.005 rgb/0.png\n\n1.072 rgb/2.png\n1.038 rgb/1.png\n");
  const std::string msg = errorOf([&] { TumDataset::load(dir_); });
  EXPECT_NE(msg.find(path("rgb.txt") + ":5: timestamp 1.038000 is not after 1.072000 on line 4"),
            std::string::npos)
      << msg;
}

TEST_F(TumDatasetTest, MissingFilesAreNamed) {
  writeValidDataset(2);
  fs::remove(path("rgb.txt"));
  std::string msg = errorOf([&] { TumDataset::load(dir_); });
  EXPECT_NE(msg.find(path("rgb.txt")), std::string::npos) << msg;
  EXPECT_NE(msg.find("required file is missing"), std::string::npos) << msg;

  writeValidDataset(2);
  fs::remove(path("intrinsics.txt"));
  msg = errorOf([&] { TumDataset::load(dir_); });
  EXPECT_NE(msg.find(path("intrinsics.txt") + ": required file is missing"), std::string::npos)
      << msg;
  TumDatasetConfig config;
  config.require_intrinsics = false;
  config.check_files_exist = true;
  const TumDataset ds = TumDataset::load(dir_, config);
  EXPECT_DOUBLE_EQ(ds.camera().fx, PinholeCamera().fx);
  EXPECT_DOUBLE_EQ(ds.depthScale(), 5000.0);

  writeValidDataset(2);
  fs::remove(path("rgb/1.png"));
  msg = errorOf([&] { TumDataset::load(dir_); });
  EXPECT_NE(msg.find(path("rgb.txt") + ":4: colour image 'rgb/1.png' not found"), std::string::npos)
      << msg;
  config.check_files_exist = false;
  config.require_intrinsics = true;
  const TumDataset unchecked = TumDataset::load(dir_, config);
  msg = errorOf([&] { unchecked.loadFrame(1); });
  EXPECT_NE(msg.find(path("rgb/1.png")), std::string::npos) << msg;

  msg = errorOf([&] { TumDataset::load(path("no_such_folder")); });
  EXPECT_NE(msg.find("no_such_folder: not a directory"), std::string::npos) << msg;
}

TEST_F(TumDatasetTest, EmptyAssociationSaysWhy) {
  writeImages("rgb/0.png", "depth/0.png", 1);
  writeIndex("rgb.txt", {1.0, 2.0, 3.0}, "rgb");
  writeIndex("depth.txt", {1.5, 2.5}, "depth");
  write("intrinsics.txt", "4 3 5 5 1.5 1 5000\n");
  const std::string msg = errorOf([&] { TumDataset::load(dir_); });
  EXPECT_NE(msg.find("empty sequence"), std::string::npos) << msg;
  EXPECT_NE(msg.find("within 0.03 s"), std::string::npos) << msg;
  EXPECT_NE(msg.find("rgb.txt has 3 entries, depth.txt has 2"), std::string::npos) << msg;

  writeIndex("depth.txt", {}, "depth");
  EXPECT_NE(errorOf([&] { TumDataset::load(dir_); }).find("depth.txt has 0"), std::string::npos);
}

TEST_F(TumDatasetTest, ReadsOdometry) {
  writeValidDataset(2);
  write("odometry.txt",
        "# timestamp x y yaw\n"
        "0.98 0 0 0\n"
        "1.01 0.002 -0.001 0.004\n"
        "1.04 0.004 -0.002 -0.008\n");
  const TumDataset ds = TumDataset::load(dir_);
  ASSERT_TRUE(ds.hasOdometry());
  ASSERT_EQ(ds.odometry().size(), 3u);
  EXPECT_DOUBLE_EQ(ds.odometry()[1].t, 1.01);
  EXPECT_DOUBLE_EQ(ds.odometry()[1].x, 0.002);
  EXPECT_DOUBLE_EQ(ds.odometry()[1].y, -0.001);
  EXPECT_DOUBLE_EQ(ds.odometry()[2].yaw, -0.008);
  EXPECT_NEAR(ds.odometry()[2].pose().angle(), 0.008, 1e-15);

  write("odometry.txt", "0.98 0 0 0\n0.97 0 0 0\n");
  const std::string msg = errorOf([&] { TumDataset::load(dir_); });
  EXPECT_NE(msg.find("odometry.txt:2: timestamp 0.970000 is not after 0.980000 on line 1"),
            std::string::npos)
      << msg;
  TumDatasetConfig config;
  config.load_odometry = false;
  EXPECT_FALSE(TumDataset::load(dir_, config).hasOdometry());
}

TEST_F(TumDatasetTest, IntrinsicsErrors) {
  auto msgFor = [&](const std::string& text) {
    write("intrinsics.txt", text);
    return errorOf([&] { readIntrinsics(path("intrinsics.txt")); });
  };
  EXPECT_NE(msgFor("# only a comment\n").find("no data line"), std::string::npos);
  EXPECT_NE(msgFor("640 480 525 525 319.5 239.5\n")
                .find("intrinsics.txt:1: expected at least 7 fields "
                      "'width height fx fy cx cy depth_scale [distortion...]', got 6"),
            std::string::npos);
  EXPECT_NE(msgFor("#\n640.5 480 525 525 319.5 239.5 5000\n")
                .find(":2: width is '640.5', expected a positive integer"),
            std::string::npos);
  EXPECT_NE(
      msgFor("640 480 525 525 319.5 239.5 0\n").find("depth_scale is '0', expected a number > 0"),
      std::string::npos);
  EXPECT_NE(msgFor("640 480 0 525 319.5 239.5 5000\n").find("fx and fy must be non-zero"),
            std::string::npos);
  EXPECT_NE(msgFor("640 480 525 525 319.5 239.5 5000\n640 480 525 525 319.5 239.5 5000\n")
                .find(":2: second data line (the first is line 1)"),
            std::string::npos);
  EXPECT_NE(msgFor("640 480 525 525 319.5 239.5 5000 0.1 k2\n").find("(distortion 2) is 'k2'"),
            std::string::npos);
}

TEST_F(TumDatasetTest, FrameSizeMustMatchIntrinsics) {
  writeValidDataset(2);
  write("intrinsics.txt", "640 480 525 525 319.5 239.5 5000\n");
  const TumDataset ds = TumDataset::load(dir_);
  const std::string msg = errorOf([&] { ds.loadFrame(0); });
  EXPECT_NE(msg.find("image is 4x3 but the intrinsics say 640x480"), std::string::npos) << msg;
}

}  // namespace
}  // namespace groundfusion

namespace groundfusion {
namespace {

// The acceptance check of the foundation issue on the real ground truth: the
// 37 ground-truth poses against themselves, and against a rigidly moved copy.
TEST(TumDatasetRealDataTest, GroundTruthEvaluatesAgainstItselfAndAMovedCopy) {
  std::string dir;
  GF_REQUIRE_SHARED_DATA("tum_fr1_xyz_first37", dir);
  const TumDataset ds = TumDataset::load(dir);
  const std::vector<StampedPose> gt = ds.groundTruthAtPairs();
  ASSERT_EQ(gt.size(), 37u);
  EXPECT_LT(computeAte(gt, gt).translation_m.rmse, 1e-12);

  // A pure translation: ATE 0 after alignment, exactly its length without.
  const Eigen::Vector3d t(0.3, -0.4, 1.2);  // |t| = 1.3 m
  std::vector<StampedPose> shifted, moved;
  const SE3 G = SE3::exp((Vector6d() << 0.5, 0.2, -0.3, 0.1, -0.2, 0.4).finished());
  for (const StampedPose& p : gt) {
    shifted.push_back({p.t, SE3::fromTranslation(t) * p.T});
    moved.push_back({p.t, G * p.T});
  }
  AteConfig none;
  none.alignment = AlignmentType::kNone;
  const AteResult raw = computeAte(gt, shifted, none);
  EXPECT_NEAR(raw.translation_m.rmse, 1.3, 1e-9);
  EXPECT_NEAR(raw.translation_m.min, 1.3, 1e-9);
  EXPECT_LT(computeAte(gt, shifted).translation_m.rmse, 1e-9);
  // A general rigid transform: ATE 0 after alignment; without it, the RMS of
  // the distances each position is moved by.
  EXPECT_LT(computeAte(gt, moved).translation_m.rmse, 1e-9);
  double sum2 = 0.0;
  for (const StampedPose& p : gt) sum2 += (G * p.T.translation() - p.T.translation()).squaredNorm();
  EXPECT_NEAR(computeAte(gt, moved, none).translation_m.rmse, std::sqrt(sum2 / gt.size()), 1e-9);
}

}  // namespace
}  // namespace groundfusion
