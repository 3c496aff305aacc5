#include "groundfusion_core/io/tum_dataset.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <stdexcept>

#include "groundfusion_core/io/timestamp_association.h"
#include "text_table.h"

namespace groundfusion {

namespace fs = std::filesystem;
using io_internal::checkFieldCount;
using io_internal::checkIncreasing;
using io_internal::DataLine;
using io_internal::formatDouble;
using io_internal::parseDouble;
using io_internal::readDataLines;

namespace {

constexpr char kIntrinsicsFormat[] = "width height fx fy cx cy depth_scale [distortion...]";

int parsePositiveInt(const std::string& path, const DataLine& line, size_t index,
                     const std::string& name) {
  const double v = parseDouble(path, line, index, name);
  if (v < 1.0 || v > 1e6 || v != std::floor(v)) {
    throw DatasetError(path, line.line_number,
                       name + " is '" + line.fields[index] + "', expected a positive integer");
  }
  return static_cast<int>(v);
}

std::string joinPath(const fs::path& dir, const std::string& p) {
  const fs::path path(p);
  return (path.is_absolute() ? path : dir / path).lexically_normal().string();
}

bool fileExists(const std::string& path) {
  std::error_code ec;
  return fs::is_regular_file(path, ec);
}

// For each a[i], the nearest b[j] within max_dt (the earlier one on a tie);
// b may be used more than once. Both lists sorted.
std::vector<std::pair<size_t, size_t>> nearestTimestamps(const std::vector<double>& a,
                                                         const std::vector<double>& b,
                                                         double max_dt) {
  std::vector<std::pair<size_t, size_t>> out;
  for (size_t i = 0; i < a.size(); ++i) {
    const size_t hi = std::lower_bound(b.begin(), b.end(), a[i]) - b.begin();
    size_t best = b.size();
    if (hi < b.size()) best = hi;
    if (hi > 0 && (best == b.size() || a[i] - b[hi - 1] <= b[hi] - a[i])) best = hi - 1;
    if (best < b.size() && std::abs(a[i] - b[best]) <= max_dt) out.emplace_back(i, best);
  }
  return out;
}

}  // namespace

CameraIntrinsics readIntrinsics(const std::string& path) {
  const std::vector<DataLine> lines = readDataLines(path, "intrinsics file");
  if (lines.empty()) {
    throw DatasetError(path,
                       "no data line, expected one line '" + std::string(kIntrinsicsFormat) + "'");
  }
  if (lines.size() > 1) {
    throw DatasetError(path, lines[1].line_number,
                       "second data line (the first is line " +
                           std::to_string(lines[0].line_number) + "), expected exactly one line '" +
                           kIntrinsicsFormat + "'");
  }
  const DataLine& line = lines[0];
  checkFieldCount(path, line, 7, static_cast<size_t>(-1), kIntrinsicsFormat);
  CameraIntrinsics intr;
  intr.camera.width = parsePositiveInt(path, line, 0, "width");
  intr.camera.height = parsePositiveInt(path, line, 1, "height");
  intr.camera.fx = parseDouble(path, line, 2, "fx");
  intr.camera.fy = parseDouble(path, line, 3, "fy");
  intr.camera.cx = parseDouble(path, line, 4, "cx");
  intr.camera.cy = parseDouble(path, line, 5, "cy");
  intr.depth_scale = parseDouble(path, line, 6, "depth_scale");
  for (size_t k = 7; k < line.fields.size(); ++k) {
    intr.distortion.push_back(parseDouble(path, line, k, "distortion " + std::to_string(k - 6)));
  }
  if (intr.camera.fx == 0.0 || intr.camera.fy == 0.0) {
    throw DatasetError(path, line.line_number, "fx and fy must be non-zero");
  }
  if (!(intr.depth_scale > 0.0)) {
    throw DatasetError(path, line.line_number,
                       "depth_scale is '" + line.fields[6] + "', expected a number > 0");
  }
  try {
    intr.camera.validate();
  } catch (const std::invalid_argument& e) {
    throw DatasetError(path, line.line_number, e.what());
  }
  return intr;
}

std::vector<TimestampedPath> readTimestampedPaths(const std::string& path) {
  const std::vector<DataLine> lines = readDataLines(path, "image index file");
  std::vector<TimestampedPath> entries;
  entries.reserve(lines.size());
  for (const DataLine& line : lines) {
    checkFieldCount(path, line, 2, 2, "timestamp path");
    TimestampedPath e;
    e.t = parseDouble(path, line, 0, "timestamp");
    e.path = line.fields[1];
    e.line_number = line.line_number;
    if (!entries.empty()) {
      checkIncreasing(path, entries.back().line_number, entries.back().t, line.line_number, e.t);
    }
    entries.push_back(std::move(e));
  }
  return entries;
}

TumDataset TumDataset::load(const std::string& dir, const TumDatasetConfig& config) {
  if (!(config.max_rgb_depth_dt_s >= 0.0) || !std::isfinite(config.max_rgb_depth_dt_s)) {
    throw std::invalid_argument(
        "TumDatasetConfig: max_rgb_depth_dt_s must be finite and >= 0, got " +
        std::to_string(config.max_rgb_depth_dt_s));
  }
  if (!(config.max_groundtruth_gap_s >= 0.0) || !std::isfinite(config.max_groundtruth_gap_s)) {
    throw std::invalid_argument(
        "TumDatasetConfig: max_groundtruth_gap_s must be finite and >= 0, got " +
        std::to_string(config.max_groundtruth_gap_s));
  }
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    throw DatasetError(dir, "not a directory (expected a TUM RGB-D folder)");
  const fs::path root = fs::absolute(fs::path(dir), ec).lexically_normal();

  TumDataset ds;
  ds.directory_ = root.string();
  ds.config_ = config;

  const std::string rgb_file = (root / "rgb.txt").string();
  const std::string depth_file = (root / "depth.txt").string();
  for (const std::string& f : {rgb_file, depth_file}) {
    if (!fileExists(f))
      throw DatasetError(f, "required file is missing ('timestamp path' per line)");
  }
  const std::vector<TimestampedPath> rgb = readTimestampedPaths(rgb_file);
  const std::vector<TimestampedPath> depth = readTimestampedPaths(depth_file);
  ds.rgb_count_ = rgb.size();
  ds.depth_count_ = depth.size();

  const std::string intrinsics_file = (root / "intrinsics.txt").string();
  if (fileExists(intrinsics_file)) {
    ds.intrinsics_ = readIntrinsics(intrinsics_file);
  } else if (config.require_intrinsics) {
    throw DatasetError(intrinsics_file, std::string("required file is missing (one line '") +
                                            kIntrinsicsFormat + "')");
  }

  // Associate each depth image with a colour image (see TumDatasetConfig::association).
  std::vector<double> depth_t(depth.size()), rgb_t(rgb.size());
  for (size_t i = 0; i < depth.size(); ++i) depth_t[i] = depth[i].t;
  for (size_t j = 0; j < rgb.size(); ++j) rgb_t[j] = rgb[j].t;
  using Association = TumDatasetConfig::Association;
  const auto matches =
      config.association == Association::kOrdered
          ? associateTimestampsOrdered(depth_t, rgb_t, config.max_rgb_depth_dt_s)
          : config.association == Association::kGreedy
                ? associateTimestamps(depth_t, rgb_t, config.max_rgb_depth_dt_s)
                : nearestTimestamps(depth_t, rgb_t, config.max_rgb_depth_dt_s);
  if (matches.empty()) {
    throw DatasetError(ds.directory_, "empty sequence: no depth image has a colour image within " +
                                          formatDouble("%g", config.max_rgb_depth_dt_s) +
                                          " s (rgb.txt has " + std::to_string(rgb.size()) +
                                          " entries, depth.txt has " +
                                          std::to_string(depth.size()) + ")");
  }
  ds.pairs_.reserve(matches.size());
  for (const auto& [i, j] : matches) {
    FramePair p;
    p.timestamp_s = p.depth_timestamp_s = depth[i].t;
    p.rgb_timestamp_s = rgb[j].t;
    p.depth_path = joinPath(root, depth[i].path);
    p.rgb_path = joinPath(root, rgb[j].path);
    if (config.check_files_exist) {
      if (!fileExists(p.depth_path)) {
        throw DatasetError(depth_file, depth[i].line_number,
                           "depth image '" + depth[i].path + "' not found at " + p.depth_path);
      }
      if (!fileExists(p.rgb_path)) {
        throw DatasetError(rgb_file, rgb[j].line_number,
                           "colour image '" + rgb[j].path + "' not found at " + p.rgb_path);
      }
    }
    ds.pairs_.push_back(std::move(p));
  }

  const std::string gt_file = (root / "groundtruth.txt").string();
  if (config.load_groundtruth && fileExists(gt_file)) ds.groundtruth_ = readTrajectoryTum(gt_file);
  ds.pair_groundtruth_.resize(ds.pairs_.size());
  if (!ds.groundtruth_.empty()) {
    for (size_t k = 0; k < ds.pairs_.size(); ++k) {
      ds.pair_groundtruth_[k] =
          interpolatePose(ds.groundtruth_, ds.pairs_[k].timestamp_s, config.max_groundtruth_gap_s);
    }
  }

  const std::string odom_file = (root / "odometry.txt").string();
  if (config.load_odometry && fileExists(odom_file)) ds.odometry_ = readOdometry(odom_file);
  return ds;
}

const FramePair& TumDataset::pair(size_t i) const {
  if (i >= pairs_.size()) {
    throw std::out_of_range("TumDataset::pair: index " + std::to_string(i) + " >= size " +
                            std::to_string(pairs_.size()));
  }
  return pairs_[i];
}

RgbdFrame TumDataset::loadFrame(size_t i) const {
  const FramePair& p = pair(i);
  cv::Mat rgb, depth;
  try {
    rgb = loadRgb(p.rgb_path);
  } catch (const std::exception& e) {
    throw FrameLoadError(FrameLoadError::Kind::kColour, p.rgb_path,
                         std::string("cannot load colour image (") + e.what() + ")");
  }
  try {
    depth = loadDepthPng(p.depth_path, intrinsics_.depth_scale);
  } catch (const std::exception& e) {
    throw FrameLoadError(FrameLoadError::Kind::kDepth, p.depth_path,
                         std::string("cannot load depth image (") + e.what() + ")");
  }
  const PinholeCamera& cam = intrinsics_.camera;
  auto check_size = [&](const cv::Mat& image, const std::string& path) {
    if (image.cols != cam.width || image.rows != cam.height) {
      throw FrameLoadError(FrameLoadError::Kind::kSize, path,
                           "image is " + std::to_string(image.cols) + "x" + std::to_string(image.rows) +
                               " but the intrinsics say " + std::to_string(cam.width) + "x" +
                               std::to_string(cam.height));
    }
  };
  check_size(rgb, p.rgb_path);
  check_size(depth, p.depth_path);
  return makeFrame(p.timestamp_s, rgb, depth);
}

bool TumDataset::hasGroundTruth(size_t i) const {
  return i < pair_groundtruth_.size() && pair_groundtruth_[i].has_value();
}

SE3 TumDataset::groundTruth(size_t i) const {
  if (!hasGroundTruth(i)) {
    throw std::out_of_range("TumDataset::groundTruth: pair " + std::to_string(i) +
                            (i < pairs_.size()
                                 ? " has no ground-truth pose within " +
                                       formatDouble("%g", config_.max_groundtruth_gap_s) + " s"
                                 : " is out of range"));
  }
  return *pair_groundtruth_[i];
}

std::vector<StampedPose> TumDataset::groundTruthAtPairs() const {
  std::vector<StampedPose> out;
  for (size_t i = 0; i < pairs_.size(); ++i) {
    if (pair_groundtruth_[i]) out.push_back({pairs_[i].timestamp_s, *pair_groundtruth_[i]});
  }
  return out;
}

}  // namespace groundfusion
