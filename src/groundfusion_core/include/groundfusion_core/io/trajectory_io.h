// Timestamped trajectories and base odometry in the TUM text formats.
//
//  - Trajectory (groundtruth.txt, estimates): `timestamp tx ty tz qx qy qz qw`,
//    one pose per line, T_W_C (camera-to-world) by convention, metres, Hamilton
//    quaternions. Written with %.6f timestamps and %.9g for the other fields.
//  - Odometry (odometry.txt): `timestamp x y yaw`, the planar pose of the robot
//    base in its odom frame, metres and radians. Written as %.6f and %.9g.
// Timestamps are seconds. Lines starting with '#' and blank lines are skipped.
// Readers require strictly increasing timestamps and throw DatasetError naming
// the file and the 1-based line for a missing file, a wrong field count, a
// non-numeric or non-finite number, a zero quaternion or a timestamp that does
// not increase (naming both lines). Writers are atomic (temp file + rename).
// All functions are thread-safe.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "groundfusion_core/geometry/se3.h"
#include "groundfusion_core/io/dataset_error.h"

namespace groundfusion {

/// A pose at a time: t in seconds, T usually T_W_C.
struct StampedPose {
  double t = 0.0;
  SE3 T;
};

/// Planar base pose from wheel odometry + gyro, in the odom frame.
struct OdometrySample {
  double t = 0.0;    // seconds
  double x = 0.0;    // metres
  double y = 0.0;    // metres
  double yaw = 0.0;  // radians, about +z
  /// T_O_B: translation (x, y, 0), rotation yaw about +z.
  SE3 pose() const { return SE3::fromXYYaw(x, y, yaw); }
};

/// Reads a TUM trajectory file. Quaternions are normalised (a zero one is an error).
std::vector<StampedPose> readTrajectoryTum(const std::string& path);

/// The text of a TUM trajectory file: an optional header (each of its lines is
/// prefixed with "# "), then one line per pose. Quaternions are written with
/// qw >= 0. Throws std::invalid_argument if a value is not finite or the printed
/// timestamps are not strictly increasing (naming the pose index).
std::string formatTrajectoryTum(const std::vector<StampedPose>& poses,
                                const std::string& header = "");
/// formatTrajectoryTum() written atomically to `path`.
void writeTrajectoryTum(const std::string& path, const std::vector<StampedPose>& poses,
                        const std::string& header = "");

/// Reads an odometry.txt file.
std::vector<OdometrySample> readOdometry(const std::string& path);
/// Odometry in the same way as the trajectory writers (header, checks, atomic).
std::string formatOdometry(const std::vector<OdometrySample>& samples,
                           const std::string& header = "");
void writeOdometry(const std::string& path, const std::vector<OdometrySample>& samples,
                   const std::string& header = "");

/// Odometry samples as 3D poses (T_O_B, z = 0, yaw about +z).
std::vector<StampedPose> odometryToPoses(const std::vector<OdometrySample>& samples);

/// The pose at time t by geodesic interpolation (se3.h `interpolate`) between
/// the two samples bracketing t, if each is within `max_gap_s` of t; a sample at
/// exactly t is returned as is. std::nullopt outside the trajectory or across a
/// larger gap. `trajectory` must be sorted by time (the readers guarantee it).
std::optional<SE3> interpolatePose(const std::vector<StampedPose>& trajectory, double t,
                                   double max_gap_s);

}  // namespace groundfusion
