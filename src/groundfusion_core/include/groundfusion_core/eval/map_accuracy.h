// Map quality against ground-truth surfaces (the fusion study's, the paper's
// Fig. 2): the distance of each map point to the nearest true surface point,
// and the thickness of a planar table top.
//
// Units: metres. All functions are pure and thread-safe; the nearest-point
// index is immutable after construction and may be queried concurrently.
#pragma once

#include <Eigen/Core>
#include <string>
#include <unordered_map>
#include <vector>

namespace groundfusion {

/// Reads the x, y, z of every vertex of a PLY file (binary_little_endian or
/// ascii; vertex properties of any scalar type, x/y/z wherever they are in
/// the vertex record). Throws DatasetError naming the file and what was wrong
/// (not a PLY, no x/y/z, unsupported format or type, truncated data).
/// With `normals`, the vertices' nx, ny, nz are read into it too (an error
/// naming the file if the vertex element lacks them).
std::vector<Eigen::Vector3f> readPlyPoints(const std::string& path,
                                           std::vector<Eigen::Vector3f>* normals = nullptr);

/// Nearest-neighbour queries on a fixed point set through a uniform voxel
/// hash (cell size = the largest distance a query needs to answer exactly).
class NearestPointIndex {
 public:
  /// `cell_m` > 0: queries find the exact nearest point within `cell_m`;
  /// beyond it they report infinity.
  NearestPointIndex(const std::vector<Eigen::Vector3f>& points, float cell_m);
  /// Distance to the nearest indexed point, or +inf if none is within cell_m.
  float nearestDistance(const Eigen::Vector3f& q) const;
  /// Index (into the constructor's `points`) of the nearest point within
  /// cell_m, or -1; its distance in *distance (+inf when none).
  int64_t nearest(const Eigen::Vector3f& q, float* distance) const;
  size_t size() const { return points_.size(); }  // finite points indexed
  size_t inputSize() const { return input_size_; }  // points given (non-finite included)
  /// The constructor's points[i] (finite ones only; i from nearest()).
  const Eigen::Vector3f& point(int64_t i) const { return input_[static_cast<size_t>(i)]; }
  float cellSize() const { return cell_; }

 private:
  static uint64_t key(int x, int y, int z);
  std::vector<Eigen::Vector3f> points_;  // sorted by cell
  std::vector<uint32_t> original_;       // index of points_[i] in the input
  std::vector<Eigen::Vector3f> input_;   // the input, in its order
  size_t input_size_ = 0;
  std::unordered_map<uint64_t, std::pair<uint32_t, uint32_t>> cells_;  // [begin, end)
  float cell_;
  float inv_cell_;
};

struct MapAccuracy {
  size_t points = 0;          // map points evaluated
  size_t beyond = 0;          // farther than max_distance_m from every true point
  double mean_m = 0.0;        // over the points within max_distance_m
  double median_m = 0.0;
  double p90_m = 0.0;
  double rms_m = 0.0;
  double max_distance_m = 0.0;
  /// Fraction of the points beyond max_distance_m (outliers, or surfaces the
  /// ground truth lacks).
  double beyondFraction() const { return points ? double(beyond) / points : 0.0; }
};

/// Distance of each map point (already in the truth's frame) to the nearest
/// true surface point. Distances above max_distance_m count as `beyond` and
/// are left out of mean / median / p90 / rms (so that one far outlier cannot
/// dominate; the count says how many). Throws std::invalid_argument for an
/// empty truth or max_distance_m <= 0.
///
/// With the true points' normals (`truth_normals`, in the index's input order)
/// and their sampling spacing `spacing_m` > 0, the distance is to the true
/// surface rather than to its nearest sample: |n . (p - q)| for the nearest
/// sample q, when p's offset from q along the surface is at most
/// 0.75 spacing_m (p lies over the sampled surface: a lattice of spacing s
/// leaves no surface point farther than s / sqrt(2) from a sample); beyond
/// that (past a surface's edge) the distance to q. Without them, a map lying
/// exactly on the surface would measure ~0.4 spacing_m on average.
MapAccuracy evaluateMapAccuracy(const std::vector<Eigen::Vector3f>& map_points,
                                const NearestPointIndex& truth, double max_distance_m,
                                const std::vector<Eigen::Vector3f>* truth_normals = nullptr,
                                double spacing_m = 0.0);

/// A horizontal rectangular table top: centre (x, y), size along its own x
/// and y axes, yaw (rad, about the world z axis), and the height of its top
/// surface above the floor (z up).
struct TableTop {
  std::string name;
  Eigen::Vector2d center_m = Eigen::Vector2d::Zero();
  Eigen::Vector2d size_m = Eigen::Vector2d::Zero();
  double yaw_rad = 0.0;
  double height_m = 0.0;
};

struct TableThickness {
  size_t points = 0;        // map points on the top (inside the shrunk rectangle, in the band)
  double mean_z_m = 0.0;    // mean height of those points
  double std_m = 0.0;       // their height standard deviation
  double spread_m = 0.0;    // 95th minus 5th percentile of the height: the "thickness"
};

/// The thickness of the table top as mapped: the heights of the map points
/// inside the top's rectangle shrunk by `margin_m` on every side (no edges,
/// legs or chairs) and within `band_m` of the top's true height. With fewer
/// than 20 such points the result has points < 20 and zero statistics.
TableThickness tableTopThickness(const std::vector<Eigen::Vector3f>& map_points,
                                 const TableTop& table, double margin_m = 0.05,
                                 double band_m = 0.10);

}  // namespace groundfusion
