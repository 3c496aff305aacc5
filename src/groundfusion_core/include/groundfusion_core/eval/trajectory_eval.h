// Trajectory evaluation against a reference, with the metrics of the TUM RGB-D
// benchmark (Sturm et al. 2012) as computed by evo:
//  - association of the two trajectories by timestamp;
//  - ATE: after an optional SE(3) or Sim(3) Umeyama alignment of the estimate
//    onto the reference, the statistics of |t_ref_i - t_est_i| (and of the
//    rotation angle of Q_i^-1 P_i);
//  - RPE over pairs (i, j) a fixed delta apart (frames, seconds or metres of
//    reference path): E = (Q_i^-1 Q_j)^-1 (P_i^-1 P_j), translational error
//    |t(E)| and rotational error angle(R(E)), plus drift = |t(E)| / path length
//    of the reference between i and j, in percent.
// Q is the reference, P the estimate, both T_W_C. Units: seconds, metres,
// degrees for reported angles. All functions are pure and thread-safe.
#pragma once

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include "groundfusion_core/eval/alignment.h"
#include "groundfusion_core/io/trajectory_io.h"

namespace groundfusion {

struct AssociationConfig {
  /// Largest |t_ref - (t_est + offset_s)| of an associated pair.
  double max_dt_s = 0.01;
  /// Added to the estimate's timestamps before matching.
  double offset_s = 0.0;
  /// true: one-to-one, greedy by smallest difference (TUM associate.py).
  /// false: evo's sync.associate_trajectories exactly: each pose of the
  /// shorter trajectory takes its nearest neighbour in the longer one, which
  /// may then be used more than once.
  bool one_to_one = true;
};

/// Index-matched copies of the associated poses (reference[k] <-> estimate[k]),
/// sorted by the reference time, with their indices in the inputs.
struct AssociatedTrajectories {
  std::vector<StampedPose> reference;
  std::vector<StampedPose> estimate;
  std::vector<size_t> reference_index;
  std::vector<size_t> estimate_index;
  size_t size() const { return reference.size(); }
};

/// Associates by timestamp; the result may be empty (check size()).
/// Throws std::invalid_argument for a negative or non-finite max_dt_s.
AssociatedTrajectories associateTrajectories(const std::vector<StampedPose>& reference,
                                             const std::vector<StampedPose>& estimate,
                                             const AssociationConfig& config = {});

/// count, rmse, mean, median (mean of the two middle values for an even
/// count), population standard deviation (stddev), min and max of a list of errors.
struct ErrorStatistics {
  size_t count = 0;
  double rmse = 0.0;
  double mean = 0.0;
  double median = 0.0;
  double stddev = 0.0;
  double min = 0.0;
  double max = 0.0;
};
/// Throws std::invalid_argument for an empty list.
ErrorStatistics computeStatistics(const std::vector<double>& values);

enum class AlignmentType { kNone, kSE3, kSim3 };
/// "none", "se3", "sim3".
std::string toString(AlignmentType type);

struct AteConfig {
  AlignmentType alignment = AlignmentType::kSE3;
};

struct AteResult {
  /// The transform applied to the estimate (identity for kNone).
  Sim3Transform alignment;
  ErrorStatistics translation_m;
  ErrorStatistics rotation_deg;
  std::vector<double> translation_errors_m;
  std::vector<double> rotation_errors_deg;
};

/// ATE of index-matched trajectories (equal sizes, at least 1 pose; at least 3
/// when aligning). Throws std::invalid_argument otherwise.
AteResult computeAte(const std::vector<StampedPose>& reference,
                     const std::vector<StampedPose>& estimate, const AteConfig& config = {});
AteResult computeAte(const AssociatedTrajectories& associated, const AteConfig& config = {});

/// The poses with `transform` applied (Sim3Transform::apply), times unchanged.
std::vector<StampedPose> applyTransform(const Sim3Transform& transform,
                                        const std::vector<StampedPose>& poses);

enum class RpeDeltaUnit { kFrames, kSeconds, kMeters };
/// "frames", "seconds", "meters".
std::string toString(RpeDeltaUnit unit);
/// Parses "frames"/"f", "seconds"/"s", "meters"/"metres"/"m"; throws
/// std::invalid_argument naming the accepted values otherwise.
RpeDeltaUnit parseRpeDeltaUnit(const std::string& text);

struct RpeConfig {
  /// Distance between the poses of a pair, in delta_unit. Frames: a positive
  /// integer.
  double delta = 1.0;
  RpeDeltaUnit delta_unit = RpeDeltaUnit::kFrames;
  /// false: consecutive pairs (0, a), (a, b), ... each delta apart, as evo's
  /// default. true: a pair starting at every pose (TUM's evaluate_rpe.py).
  bool all_pairs = false;
  /// Seconds and metres: tolerance of a pair's distance, relative to delta
  /// (all-pairs metres and all seconds modes; see rpePairs()).
  double rel_delta_tol = 0.1;
  /// Metres: measure the travelled path on the reference (true) or on the
  /// estimate (false, evo's default unless --pairs_from_reference).
  bool pairs_from_reference = true;
};

/// Index pairs (i < j) of poses `delta` apart:
///  frames:  consecutive (0, d), (d, 2d), ...; all pairs (i, i + d).
///  metres:  consecutive: walk the path, start a new pair each time the path
///           travelled since the last pair start reaches delta (as evo); all
///           pairs: for each i the j whose path distance from i is closest to
///           delta, kept if within rel_delta_tol * delta (as evo).
///  seconds: for a start i, the j > i whose time is closest to t_i + delta,
///           kept if within rel_delta_tol * delta; consecutive pairs chain
///           from j (or, if none was kept, from the first pose at or after
///           t_i + delta), all pairs start at every i.
/// Throws std::invalid_argument for delta <= 0 or a non-integer frame delta.
std::vector<std::pair<size_t, size_t>> rpePairs(const std::vector<StampedPose>& poses,
                                                const RpeConfig& config);

/// Path length from the first pose to each pose (element 0 is 0), metres.
std::vector<double> accumulatedDistances(const std::vector<StampedPose>& poses);

struct RpeResult {
  std::vector<std::pair<size_t, size_t>> pairs;
  ErrorStatistics translation_m;
  ErrorStatistics rotation_deg;
  /// Over the pairs whose reference path length is > 0 (count may be 0; then
  /// all fields are 0).
  ErrorStatistics drift_percent;
  std::vector<double> translation_errors_m;
  std::vector<double> rotation_errors_deg;
  /// Reference path length between the poses of each pair.
  std::vector<double> path_lengths_m;
};

/// RPE of index-matched trajectories (equal sizes). Throws
/// std::invalid_argument if the sizes differ or no pair is `delta` apart (the
/// message names delta and the number of poses).
RpeResult computeRpe(const std::vector<StampedPose>& reference,
                     const std::vector<StampedPose>& estimate, const RpeConfig& config = {});

}  // namespace groundfusion
