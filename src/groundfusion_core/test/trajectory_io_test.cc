#include "groundfusion_core/io/trajectory_io.h"

#include <gtest/gtest.h>
#include <stdlib.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "groundfusion_core/io/atomic_file.h"

namespace groundfusion {
namespace {

namespace fs = std::filesystem;

class TrajectoryIoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string templ = (fs::temp_directory_path() / "gf_trajectory_io_test_XXXXXX").string();
    ASSERT_NE(mkdtemp(templ.data()), nullptr);
    dir_ = templ;
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string write(const std::string& name, const std::string& text) {
    const std::string path = (fs::path(dir_) / name).string();
    std::ofstream(path) << text;
    return path;
  }
  static std::string slurp(const std::string& path) {
    std::ifstream in(path);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }
  // The message of the DatasetError thrown by f (fails the test if none).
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

std::vector<std::string> dataLines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty() && line[0] != '#') lines.push_back(line);
  }
  return lines;
}

std::vector<StampedPose> randomTrajectory(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<StampedPose> poses;
  double t = 1305031102.160407;
  for (int i = 0; i < n; ++i) {
    Vector6d xi;
    for (int k = 0; k < 6; ++k) xi(k) = 2.0 * g(rng);
    t += 0.01 + 0.03 * std::abs(g(rng));
    poses.push_back({t, SE3::exp(xi)});
  }
  return poses;
}

TEST_F(TrajectoryIoTest, RoundTripIsLosslessToThePrintedPrecision) {
  const std::vector<StampedPose> poses = randomTrajectory(200, 7);
  const std::string path = (fs::path(dir_) / "traj.txt").string();
  writeTrajectoryTum(path, poses, "test trajectory\nsecond header line");
  const std::vector<StampedPose> back = readTrajectoryTum(path);
  ASSERT_EQ(back.size(), poses.size());
  for (size_t i = 0; i < poses.size(); ++i) {
    EXPECT_NEAR(back[i].t, poses[i].t, 5.1e-7) << i;  // %.6f
    const Eigen::Vector3d& a = poses[i].T.translation();
    const Eigen::Vector3d& b = back[i].T.translation();
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(b(k), a(k), 5e-9 * std::abs(a(k))) << i;
    EXPECT_LT(rotationDistance(back[i].T, poses[i].T), 1e-8) << i;
  }
  // What was read prints back to the same text: timestamps and translations
  // byte for byte; quaternions to within one unit of the 9th digit (they are
  // renormalised on reading).
  const std::vector<std::string> first = dataLines(slurp(path));
  const std::vector<std::string> second = dataLines(formatTrajectoryTum(back));
  ASSERT_EQ(first.size(), poses.size());
  ASSERT_EQ(second.size(), poses.size());
  for (size_t i = 0; i < first.size(); ++i) {
    std::istringstream fa(first[i]), fb(second[i]);
    std::string sa, sb;
    for (int k = 0; k < 8; ++k) {
      ASSERT_TRUE(fa >> sa);
      ASSERT_TRUE(fb >> sb);
      if (k < 4) {
        EXPECT_EQ(sa, sb) << "line " << i << " field " << k;
      } else {
        EXPECT_NEAR(std::stod(sa), std::stod(sb), 2e-9) << "line " << i << " field " << k;
      }
    }
  }
  const std::string text = slurp(path);
  EXPECT_EQ(
      text.rfind("# test trajectory\n# second header line\n# timestamp tx ty tz qx qy qz qw\n", 0),
      0u);
}

TEST_F(TrajectoryIoTest, WriterFormatAndCanonicalQuaternionSign) {
  // A rotation of 350 deg about z: Eigen may give qw < 0; the file has qw >= 0.
  const SE3 T(Eigen::Quaterniond(Eigen::AngleAxisd(-0.1, Eigen::Vector3d::UnitZ())),
              Eigen::Vector3d(1.5, -2.25, 0.125));
  const std::string text = formatTrajectoryTum({{12.5, T}});
  const std::string line = text.substr(text.find('\n') + 1);
  std::istringstream in(line);
  double v[8];
  for (double& x : v) in >> x;
  EXPECT_EQ(line.substr(0, 10), "12.500000 ");
  EXPECT_DOUBLE_EQ(v[1], 1.5);
  EXPECT_DOUBLE_EQ(v[3], 0.125);
  EXPECT_GE(v[7], 0.0);
  EXPECT_NEAR(v[6], -std::sin(0.05), 1e-9);
}

TEST_F(TrajectoryIoTest, WriterRejectsBadInput) {
  const SE3 I;
  EXPECT_THROW(formatTrajectoryTum({{1.0, I}, {1.0, I}}), std::invalid_argument);
  EXPECT_THROW(formatTrajectoryTum({{1.0, I}, {1.0000001, I}}), std::invalid_argument);
  EXPECT_THROW(formatTrajectoryTum({{NAN, I}}), std::invalid_argument);
  EXPECT_THROW(formatTrajectoryTum({{1.0, SE3::fromTranslation(Eigen::Vector3d(INFINITY, 0, 0))}}),
               std::invalid_argument);
  EXPECT_THROW(formatOdometry({{1.0, 0.0, NAN, 0.0}}), std::invalid_argument);
}

TEST_F(TrajectoryIoTest, WritesAtomicallyAndOverwrites) {
  const std::string path = (fs::path(dir_) / "out.txt").string();
  writeFileAtomically(path, "old\n");
  writeTrajectoryTum(path, randomTrajectory(3, 1));
  EXPECT_EQ(readTrajectoryTum(path).size(), 3u);
  size_t files = 0;
  for (const auto& entry : fs::directory_iterator(dir_)) {
    ++files;
    EXPECT_EQ(entry.path().filename(), "out.txt");  // no temporary left behind
  }
  EXPECT_EQ(files, 1u);
  const std::string bad = (fs::path(dir_) / "no_such_dir" / "x.txt").string();
  try {
    writeTrajectoryTum(bad, randomTrajectory(3, 1));
    FAIL() << "expected an error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
  }
}

TEST_F(TrajectoryIoTest, ReaderSkipsCommentsBlankLinesAndCarriageReturns) {
  const std::string path = write("t.txt",
                                 "# comment\n\n   \n  # indented comment\r\n"
                                 "1.0 1 2 3 0 0 0 1\r\n"
                                 "\t2.0\t4 5 6 0 0 0 2\n");  // non-unit quaternion: normalised
  const std::vector<StampedPose> p = readTrajectoryTum(path);
  ASSERT_EQ(p.size(), 2u);
  EXPECT_DOUBLE_EQ(p[1].t, 2.0);
  EXPECT_DOUBLE_EQ(p[1].T.translation().y(), 5.0);
  EXPECT_LT(p[1].T.angle(), 1e-12);
  EXPECT_TRUE(readTrajectoryTum(write("empty.txt", "# nothing\n")).empty());
}

TEST_F(TrajectoryIoTest, ReaderErrorsNameFileLineAndProblem) {
  auto check = [&](const std::string& body, const std::string& expected_part, int line) {
    const std::string path = write("bad.txt", "# header\n1.0 0 0 0 0 0 0 1\n" + body);
    const std::string msg = errorOf([&] { readTrajectoryTum(path); });
    EXPECT_NE(msg.find(path + ":" + std::to_string(line) + ":"), std::string::npos) << msg;
    EXPECT_NE(msg.find(expected_part), std::string::npos) << msg;
  };
  check("2.0 0 0 0 0 0 1\n", "expected 8 fields 'timestamp tx ty tz qx qy qz qw', got 7", 3);
  check("2.0 0 0 0 0 0 0 1 9\n", "got 9", 3);
  check("2.0 0 x 0 0 0 0 1\n", "field 3 (ty) is 'x', expected a number", 3);
  check("2.0 0 0 0 0 0 0 1e\n", "(qw) is '1e'", 3);
  check("2.0 0 0 nan 0 0 0 1\n", "(tz) is 'nan', expected a finite number", 3);
  check("2.0 0 0 0 0 0 0 inf\n", "expected a finite number", 3);
  check("2.0 0 0 0 0 0 0 0\n", "quaternion (qx qy qz qw) is zero", 3);
  check("\n# gap\n0.5 0 0 0 0 0 0 1\n", "is not after 1.000000 on line 2", 5);
  check("1.0 0 0 0 0 0 0 1\n", "strictly increasing", 3);
  const std::string missing = (fs::path(dir_) / "nope.txt").string();
  const std::string msg = errorOf([&] { readTrajectoryTum(missing); });
  EXPECT_NE(msg.find(missing), std::string::npos) << msg;
  EXPECT_NE(msg.find("missing"), std::string::npos) << msg;
}

TEST_F(TrajectoryIoTest, OdometryRoundTripAndErrors) {
  std::vector<OdometrySample> s = {{0.0, 0.0, 0.0, 0.0},
                                   {0.033333, 0.0066666666, -0.0001, 0.0133333333},
                                   {0.066666, 0.0133333333, -0.0004, -3.14159265}};
  const std::string path = (fs::path(dir_) / "odometry.txt").string();
  writeOdometry(path, s, "odometry of the base");
  const std::vector<OdometrySample> back = readOdometry(path);
  ASSERT_EQ(back.size(), 3u);
  for (size_t i = 0; i < s.size(); ++i) {
    EXPECT_NEAR(back[i].t, s[i].t, 5e-7);
    EXPECT_NEAR(back[i].x, s[i].x, 1e-9 * std::abs(s[i].x));
    EXPECT_NEAR(back[i].y, s[i].y, 1e-9 * std::abs(s[i].y));
    EXPECT_NEAR(back[i].yaw, s[i].yaw, 1e-9 * std::abs(s[i].yaw));
  }
  EXPECT_EQ(formatOdometry(back, "odometry of the base"), slurp(path));

  const std::string bad = write("odo_bad.txt", "0.0 0 0 0\n0.1 1 2\n");
  std::string msg = errorOf([&] { readOdometry(bad); });
  EXPECT_NE(msg.find(bad + ":2: expected 4 fields 'timestamp x y yaw', got 3"), std::string::npos)
      << msg;
  const std::string bad2 = write("odo_bad2.txt", "0.0 0 0 0\n0.1 1 2 yaw\n");
  msg = errorOf([&] { readOdometry(bad2); });
  EXPECT_NE(msg.find(":2: field 4 (yaw) is 'yaw'"), std::string::npos) << msg;

  const std::vector<StampedPose> poses = odometryToPoses(back);
  EXPECT_NEAR(poses[2].T.translation().x(), back[2].x, 1e-15);
  EXPECT_NEAR(poses[2].T.angle(), 3.14159265, 1e-8);
}

TEST_F(TrajectoryIoTest, InterpolatePoseBetweenBracketingSamples) {
  const SE3 a = SE3::fromXYYaw(0.0, 0.0, 0.0);
  const SE3 b = SE3::fromXYYaw(0.0, 0.0, 0.2);
  const SE3 c = SE3::fromTranslation(Eigen::Vector3d(1.0, 0.0, 0.0));
  const std::vector<StampedPose> traj = {{1.0, a}, {1.04, b}, {2.0, c}};
  const auto mid = interpolatePose(traj, 1.01, 0.05);
  ASSERT_TRUE(mid.has_value());
  EXPECT_NEAR(mid->angle(), 0.05, 1e-12);
  const auto exact = interpolatePose(traj, 1.04, 0.0);
  ASSERT_TRUE(exact.has_value());
  EXPECT_NEAR(exact->angle(), 0.2, 1e-12);
  EXPECT_FALSE(interpolatePose(traj, 1.5, 0.05).has_value());  // 0.46 s from a sample
  EXPECT_TRUE(interpolatePose(traj, 1.5, 0.5).has_value());
  EXPECT_FALSE(interpolatePose(traj, 0.99, 0.05).has_value());  // before the first
  EXPECT_FALSE(interpolatePose(traj, 2.01, 0.05).has_value());  // after the last
  EXPECT_TRUE(interpolatePose(traj, 2.0, 0.05).has_value());
  EXPECT_FALSE(interpolatePose({}, 1.0, 1.0).has_value());
  // Translation along a pure translation segment is linear.
  const auto q = interpolatePose(traj, 1.04 + 0.96 * 0.25, 1.0);
  ASSERT_TRUE(q.has_value());
  const SE3 expected = interpolate(b, c, 0.25);
  EXPECT_LT(translationDistance(*q, expected), 1e-12);
  EXPECT_LT(rotationDistance(*q, expected), 1e-12);
}

}  // namespace
}  // namespace groundfusion
