// Reader for RGB-D sequences in the TUM RGB-D layout:
//
//   dir/rgb.txt          `timestamp path`            required
//   dir/depth.txt        `timestamp path`            required
//   dir/intrinsics.txt   `width height fx fy cx cy depth_scale [distortion...]`
//                        required unless TumDatasetConfig::require_intrinsics is false
//   dir/groundtruth.txt  `timestamp tx ty tz qx qy qz qw` (T_W_C)   optional
//   dir/odometry.txt     `timestamp x y yaw` (base in odom frame)    optional
//
// Each depth image is paired with a colour image within max_rgb_depth_dt_s,
// one-to-one and order-preserving by default (timestamp_association.h;
// TumDatasetConfig::association selects associate.py's greedy rule instead); the
// pair's timestamp is the depth timestamp and pairs are sorted by it. Ground
// truth for a pair is interpolated on SE(3) between the two bracketing samples
// when both lie within max_groundtruth_gap_s of the pair's time.
//
// All problems with the files throw DatasetError naming the file (and line).
// A TumDataset is immutable after load(): all const methods are thread-safe
// (loadFrame() only reads image files). Units: seconds, metres, radians.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "groundfusion_core/camera/pinhole_camera.h"
#include "groundfusion_core/camera/rgbd_frame.h"
#include "groundfusion_core/geometry/se3.h"
#include "groundfusion_core/io/dataset_error.h"
#include "groundfusion_core/io/trajectory_io.h"

namespace groundfusion {

/// Contents of intrinsics.txt.
struct CameraIntrinsics {
  PinholeCamera camera;
  /// Raw depth units per metre (5000 for TUM and ICL 16-bit PNGs).
  double depth_scale = 5000.0;
  /// Optional distortion coefficients of the colour camera, as listed (plumb bob
  /// k1 k2 p1 p2 k3 for TUM). Not applied by the loader; run_dataset
  /// --undistort rectifies the images with them (camera/undistorter.h).
  std::vector<double> distortion;
};

/// Reads intrinsics.txt: exactly one data line of at least 7 numbers; width and
/// height positive integers, fx and fy finite and non-zero (ICL's negative fy is
/// kept as is), depth_scale > 0.
CameraIntrinsics readIntrinsics(const std::string& path);

/// One line of rgb.txt / depth.txt: the path as written in the file.
struct TimestampedPath {
  double t = 0.0;  // seconds
  std::string path;
  int line_number = 0;  // 1-based line in the index file (for messages)
};

/// Reads rgb.txt / depth.txt (`timestamp path`, strictly increasing timestamps).
std::vector<TimestampedPath> readTimestampedPaths(const std::string& path);

/// One associated colour/depth pair.
struct FramePair {
  double timestamp_s = 0.0;  // = depth_timestamp_s
  double rgb_timestamp_s = 0.0;
  double depth_timestamp_s = 0.0;
  std::string rgb_path;    // absolute
  std::string depth_path;  // absolute
};

struct TumDatasetConfig {
  /// Largest |t_rgb - t_depth| for a colour/depth pair. Below one frame period
  /// of a 30 Hz sensor; TUM's fr1 colour lags depth by 12-20 ms.
  double max_rgb_depth_dt_s = 0.03;
  /// How colour and depth are paired:
  ///  kOrdered (default): one-to-one and order-preserving, the most pairs with
  ///    the least total time difference (associateTimestampsOrdered): each
  ///    depth image gets the colour image of its capture cycle (fr1/xyz first
  ///    37: 37 pairs);
  ///  kGreedy: one-to-one, greedy by smallest difference (TUM's associate.py);
  ///    where the lag is close to half a frame period it breaks chains (the
  ///    first 37 frames of fr1/xyz give 32 pairs at 0.02 s);
  ///  kNearest: each depth image takes its nearest colour image, which two
  ///    depth images may share.
  enum class Association { kOrdered, kGreedy, kNearest };
  Association association = Association::kOrdered;
  /// Largest distance in time from a pair to each bracketing ground-truth sample.
  double max_groundtruth_gap_s = 0.05;
  /// If false, a missing intrinsics.txt means the default PinholeCamera (TUM's
  /// 525/525/319.5/239.5 at 640x480) and depth_scale 5000.
  bool require_intrinsics = true;
  /// Check at load time that every associated image file exists.
  bool check_files_exist = true;
  /// Read groundtruth.txt / odometry.txt when present.
  bool load_groundtruth = true;
  bool load_odometry = true;
};

/// What TumDataset::loadFrame() could not read: the colour or depth image,
/// or an image whose size is not the intrinsics'.
class FrameLoadError : public DatasetError {
 public:
  enum class Kind { kColour, kDepth, kSize };
  FrameLoadError(Kind kind, const std::string& file, const std::string& what)
      : DatasetError(file, what), kind_(kind) {}
  Kind kind() const { return kind_; }

 private:
  Kind kind_;
};

class TumDataset {
 public:
  /// An empty dataset (size() == 0, default camera); see load().
  TumDataset() = default;

  /// Reads the index files of `dir`. Throws DatasetError (see file comment),
  /// including when no rgb/depth pair associates (the message gives both
  /// counts and the tolerance).
  static TumDataset load(const std::string& dir, const TumDatasetConfig& config = {});

  const std::string& directory() const { return directory_; }
  const TumDatasetConfig& config() const { return config_; }

  size_t size() const { return pairs_.size(); }
  /// Throws std::out_of_range for i >= size().
  const FramePair& pair(size_t i) const;
  const std::vector<FramePair>& pairs() const { return pairs_; }
  /// Entries in rgb.txt / depth.txt before association.
  size_t rgbEntryCount() const { return rgb_count_; }
  size_t depthEntryCount() const { return depth_count_; }

  /// Loads pair i as a frame (timestamp = depth timestamp, depth in metres).
  /// Throws FrameLoadError (a DatasetError) naming the image if it is
  /// unreadable or its size differs from the intrinsics.
  RgbdFrame loadFrame(size_t i) const;

  const PinholeCamera& camera() const { return intrinsics_.camera; }
  double depthScale() const { return intrinsics_.depth_scale; }
  const CameraIntrinsics& intrinsics() const { return intrinsics_; }

  /// True if groundtruth.txt was read (and had at least one pose).
  bool hasGroundTruthFile() const { return !groundtruth_.empty(); }
  /// True if pair i has an interpolated ground-truth pose.
  bool hasGroundTruth(size_t i) const;
  /// T_W_C of pair i; throws std::out_of_range if it has none.
  SE3 groundTruth(size_t i) const;
  /// Interpolated T_W_C at each pair that has one, stamped with the pair time.
  std::vector<StampedPose> groundTruthAtPairs() const;
  /// The raw samples of groundtruth.txt (empty if absent).
  const std::vector<StampedPose>& groundTruthTrajectory() const { return groundtruth_; }

  bool hasOdometry() const { return !odometry_.empty(); }
  /// The samples of odometry.txt (empty if absent).
  const std::vector<OdometrySample>& odometry() const { return odometry_; }

 private:
  std::string directory_;
  TumDatasetConfig config_;
  CameraIntrinsics intrinsics_;
  std::vector<FramePair> pairs_;
  std::vector<std::optional<SE3>> pair_groundtruth_;
  std::vector<StampedPose> groundtruth_;
  std::vector<OdometrySample> odometry_;
  size_t rgb_count_ = 0;
  size_t depth_count_ = 0;
};

}  // namespace groundfusion
