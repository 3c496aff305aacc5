#include "groundfusion_core/io/trajectory_io.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "groundfusion_core/io/atomic_file.h"
#include "groundfusion_core/io/parse_number.h"
#include "text_table.h"

namespace groundfusion {

using io_internal::checkFieldCount;
using io_internal::checkIncreasing;
using io_internal::DataLine;
using io_internal::formatDouble;
using io_internal::parseDouble;
using io_internal::readDataLines;

namespace {

constexpr char kTrajectoryFormat[] = "timestamp tx ty tz qx qy qz qw";
constexpr char kOdometryFormat[] = "timestamp x y yaw";
// A quaternion shorter than this is treated as zero (no rotation can be read).
constexpr double kMinQuaternionNorm = 1e-6;

std::string headerLines(const std::string& header) {
  if (header.empty()) return "";
  std::string out;
  std::istringstream in(header);
  std::string line;
  while (std::getline(in, line)) out += "# " + line + "\n";
  return out;
}

// Formats a timestamp and checks that the printed value is finite and strictly
// after the previous printed value (so that the file reads back).
std::string formatStamp(double t, size_t index, double* previous_printed) {
  if (!std::isfinite(t)) {
    throw std::invalid_argument("pose " + std::to_string(index) + ": timestamp is not finite");
  }
  std::string s = formatDouble("%.6f", t);
  double printed = 0.0;
  parseDecimal(s.data(), s.data() + s.size(), &printed);
  if (index > 0 && !(printed > *previous_printed)) {
    throw std::invalid_argument("pose " + std::to_string(index) + ": timestamp " + s +
                                " is not after the previous one as printed with %.6f "
                                "(timestamps must be strictly increasing, >= 1 us apart)");
  }
  *previous_printed = printed;
  return s;
}

void checkFinite(double v, size_t index, const char* what) {
  if (!std::isfinite(v)) {
    throw std::invalid_argument("pose " + std::to_string(index) + ": " + what + " is not finite");
  }
}

}  // namespace

std::vector<StampedPose> readTrajectoryTum(const std::string& path) {
  const std::vector<DataLine> lines = readDataLines(path, "trajectory file");
  std::vector<StampedPose> poses;
  poses.reserve(lines.size());
  int previous_line = 0;
  for (const DataLine& line : lines) {
    checkFieldCount(path, line, 8, 8, kTrajectoryFormat);
    static const char* kNames[] = {"timestamp", "tx", "ty", "tz", "qx", "qy", "qz", "qw"};
    double v[8];
    for (size_t k = 0; k < 8; ++k) v[k] = parseDouble(path, line, k, kNames[k]);
    if (!poses.empty())
      checkIncreasing(path, previous_line, poses.back().t, line.line_number, v[0]);
    const Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);
    if (!(q.norm() > kMinQuaternionNorm)) {
      throw DatasetError(path, line.line_number,
                         "quaternion (qx qy qz qw) is zero, expected a unit quaternion");
    }
    StampedPose p;
    p.t = v[0];
    p.T = SE3(q.normalized(), Eigen::Vector3d(v[1], v[2], v[3]));
    poses.push_back(p);
    previous_line = line.line_number;
  }
  return poses;
}

std::string formatTrajectoryTum(const std::vector<StampedPose>& poses, const std::string& header) {
  std::string out = headerLines(header);
  out += "# timestamp tx ty tz qx qy qz qw\n";
  double previous = 0.0;
  for (size_t i = 0; i < poses.size(); ++i) {
    const std::string stamp = formatStamp(poses[i].t, i, &previous);
    const Eigen::Vector3d& t = poses[i].T.translation();
    Eigen::Quaterniond q = poses[i].T.quaternion();
    if (q.w() < 0.0) q.coeffs() = -q.coeffs();
    const double v[7] = {t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w()};
    out += stamp;
    for (double x : v) {
      checkFinite(x, i, "pose");
      out += ' ';
      out += formatDouble("%.9g", x);
    }
    out += '\n';
  }
  return out;
}

void writeTrajectoryTum(const std::string& path, const std::vector<StampedPose>& poses,
                        const std::string& header) {
  writeFileAtomically(path, formatTrajectoryTum(poses, header));
}

std::vector<OdometrySample> readOdometry(const std::string& path) {
  const std::vector<DataLine> lines = readDataLines(path, "odometry file");
  std::vector<OdometrySample> samples;
  samples.reserve(lines.size());
  int previous_line = 0;
  for (const DataLine& line : lines) {
    checkFieldCount(path, line, 4, 4, kOdometryFormat);
    OdometrySample s;
    s.t = parseDouble(path, line, 0, "timestamp");
    s.x = parseDouble(path, line, 1, "x");
    s.y = parseDouble(path, line, 2, "y");
    s.yaw = parseDouble(path, line, 3, "yaw");
    if (!samples.empty())
      checkIncreasing(path, previous_line, samples.back().t, line.line_number, s.t);
    samples.push_back(s);
    previous_line = line.line_number;
  }
  return samples;
}

std::string formatOdometry(const std::vector<OdometrySample>& samples, const std::string& header) {
  std::string out = headerLines(header);
  out += "# timestamp x y yaw\n";
  double previous = 0.0;
  for (size_t i = 0; i < samples.size(); ++i) {
    const OdometrySample& s = samples[i];
    out += formatStamp(s.t, i, &previous);
    for (double x : {s.x, s.y, s.yaw}) {
      checkFinite(x, i, "odometry value");
      out += ' ';
      out += formatDouble("%.9g", x);
    }
    out += '\n';
  }
  return out;
}

void writeOdometry(const std::string& path, const std::vector<OdometrySample>& samples,
                   const std::string& header) {
  writeFileAtomically(path, formatOdometry(samples, header));
}

std::vector<StampedPose> odometryToPoses(const std::vector<OdometrySample>& samples) {
  std::vector<StampedPose> poses;
  poses.reserve(samples.size());
  for (const OdometrySample& s : samples) poses.push_back({s.t, s.pose()});
  return poses;
}

std::optional<SE3> interpolatePose(const std::vector<StampedPose>& trajectory, double t,
                                   double max_gap_s) {
  if (trajectory.empty() || !std::isfinite(t)) return std::nullopt;
  // First sample strictly after t.
  const auto after =
      std::upper_bound(trajectory.begin(), trajectory.end(), t,
                       [](double value, const StampedPose& p) { return value < p.t; });
  if (after == trajectory.begin()) return std::nullopt;
  const StampedPose& a = *(after - 1);
  if (a.t == t) return a.T;
  if (after == trajectory.end()) return std::nullopt;
  const StampedPose& b = *after;
  if (t - a.t > max_gap_s || b.t - t > max_gap_s) return std::nullopt;
  const double alpha = (t - a.t) / (b.t - a.t);
  return interpolate(a.T, b.T, alpha);
}

}  // namespace groundfusion
