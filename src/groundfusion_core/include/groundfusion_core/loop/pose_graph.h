// A 3D pose graph for loop closure, optimised with Ceres.
//
// Nodes are poses T_W_N (node frame into the world). Edges are measured
// relative poses T_from_to (the pose of node `to` in node `from`'s frame) with
// a 6x6 information matrix. Sequential edges (odometry between consecutive
// nodes) enter the cost as plain least squares; loop edges (place
// recognition, often wrong) enter through a Cauchy loss and, after the solve,
// pass an outlier test: the worst enabled loop edge whose whitened squared
// residual exceeds `outlier_chi2` is disabled, and the graph is solved again
// from the poses it had when optimize() was called, until no enabled loop
// edge fails the test. A disabled edge stays in edges() for reporting and is
// ignored by later solves (setEdgeEnabled() brings it back).
//
// Error of an edge (i, j, T_ij) at poses T_i, T_j: E = T_ij^-1 * T_i^-1 * T_j,
// error twist r = (translation of E, 2 * vector part of E's unit quaternion
// taken with w >= 0), ordered (v, w) like SE3::log() and equal to it to first
// order. Its chi2 is r^T * information * r; the Ceres cost is half the sum of
// the (robustified) chi2 values plus the planar prior's.
//
// Optional planar prior of a ground robot (setPlanarPrior()): every node keeps
// the height along the floor normal and the tilt of the normal in its own
// frame that the reference node had when the prior was set.
//
// Gauge: node 0 is fixed when added; every connected part of the graph needs a
// fixed node (an unanchored part drifts freely along its null space). Nodes
// that no edge and no prior touch are left as they are.
//
// Units: metres and radians. Not thread-safe; PoseGraph is a value type, so a
// background thread may optimise a copy while the owner keeps adding nodes,
// then read the copy's poses back.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <string>
#include <vector>

#include "groundfusion_core/geometry/se3.h"

namespace groundfusion {

struct PoseGraphConfig {
  double loop_loss_scale = 3.0;   // Cauchy loss scale of loop edges, in whitened (sigma) units (> 0)
  // After optimising, an enabled loop edge whose chi2 (whitened squared
  // residual) exceeds this is disabled and the graph re-optimised, the worst
  // edge first, until none exceeds it. <= 0 disables the test.
  double outlier_chi2 = 16.0;
  int max_iterations = 100;       // Ceres iterations per solve (>= 1)
  int num_threads = 1;            // Ceres threads (>= 1)
  double planar_sigma_m = 0.01;   // planar prior: sigma of the height along the floor normal (> 0)
  double planar_sigma_rad = 0.01; // planar prior: sigma of the floor normal's tilt in the node frame (> 0)

  /// Throws std::invalid_argument naming the first bad field.
  void validate() const;
};

enum class EdgeKind { kSequential, kLoop };

struct PoseGraphEdge {
  int from = 0, to = 0;
  SE3 T_from_to;                                // measured pose of node `to` in node `from`'s frame
  Matrix6d information = Matrix6d::Identity();  // of the error twist (v, w), symmetric positive definite
  EdgeKind kind = EdgeKind::kSequential;
  bool enabled = true;                          // false: rejected by the outlier test (kept for reporting)
};

struct PoseGraphSummary {
  bool ok = false;             // every solve gave a usable solution (else the poses are unchanged)
  std::string message;         // Ceres' brief report of the last solve, and the rejections
  int iterations = 0;          // Ceres iterations, summed over the solves
  double initial_cost = 0;     // cost at the poses on entry (first solve, all enabled edges)
  double final_cost = 0;       // cost after the last solve (the edges left enabled)
  int loop_edges = 0;          // loop edges enabled after the solve
  int loop_edges_rejected = 0; // loop edges disabled by this call's outlier test
  int solves = 0;              // Ceres solves run (1 + rejections, unless one failed)
  double solve_ms = 0;         // wall time of the whole call
};

class PoseGraph {
 public:
  /// Throws std::invalid_argument if the config is invalid.
  explicit PoseGraph(const PoseGraphConfig& config = PoseGraphConfig());

  /// Adds a node at T_W_N and returns its id (0, 1, ...). Node 0 is fixed.
  /// Throws std::invalid_argument on a non-finite pose.
  int addNode(const SE3& T_W_N);
  /// Adds an edge and returns its index in edges(). Throws
  /// std::invalid_argument on unknown ids, from == to, a non-finite
  /// measurement, or an information matrix that is non-finite, not
  /// symmetric or not positive definite.
  int addEdge(int from, int to, const SE3& T_from_to, const Matrix6d& information, EdgeKind kind);
  /// A fixed node keeps its pose in optimize(). Node 0 is fixed by default.
  void setFixed(int id, bool fixed = true);
  bool isFixed(int id) const;
  /// Re-enables (or disables by hand) an edge, e.g. one the outlier test rejected.
  void setEdgeEnabled(size_t edge_index, bool enabled);

  /// Planar prior of a ground robot: every non-fixed node keeps the height
  /// along the floor normal n_W (world; normalised here) and the tilt (n
  /// expressed in the node frame) that `reference_node`'s pose has at the
  /// time of this call. Residuals per node:
  ///   (n . t_i - n . t_ref) / planar_sigma_m            (1 component)
  ///   (R_i^T n - R_ref^T n) / planar_sigma_rad           (3 components)
  /// Applies to nodes added later too. Replaces a previous prior. Throws
  /// std::invalid_argument on an unknown node or a zero / non-finite normal.
  void setPlanarPrior(const Eigen::Vector3d& n_W, int reference_node);
  void clearPlanarPrior();
  bool hasPlanarPrior() const { return planar_enabled_; }

  /// Optimises the poses of the non-fixed nodes, then runs the outlier test
  /// (see the file comment). Linear solver: SPARSE_NORMAL_CHOLESKY when a
  /// sparse library is available, else DENSE_QR. If a solve fails, the poses
  /// are left as they were on entry and the summary is not ok.
  PoseGraphSummary optimize();

  /// Accessors by node id / edge index throw std::out_of_range when unknown.
  const SE3& pose(int id) const;
  void setPose(int id, const SE3& T_W_N);
  size_t numNodes() const { return poses_.size(); }
  const std::vector<PoseGraphEdge>& edges() const { return edges_; }
  /// r^T * information * r of the edge at the current poses (whether or not
  /// it is enabled).
  double edgeChi2(size_t edge_index) const;
  /// The error twist r of the edge at the current poses (file comment).
  Vector6d edgeError(size_t edge_index) const;
  const PoseGraphConfig& config() const { return config_; }

 private:
  void checkNode(int id, const char* function) const;

  PoseGraphConfig config_;
  std::vector<SE3> poses_;
  std::vector<char> fixed_;
  std::vector<PoseGraphEdge> edges_;
  bool planar_enabled_ = false;
  Eigen::Vector3d planar_n_W_ = Eigen::Vector3d::UnitZ();
  double planar_height_ = 0.0;                             // n . t_ref
  Eigen::Vector3d planar_tilt_ = Eigen::Vector3d::UnitZ(); // R_ref^T n
};

/// Information of a relative motion T (between consecutive nodes) from a
/// drift model:
///   translation sigma = sigma_t_m + drift_t * |t|
///   rotation sigma    = sigma_r_rad + drift_r_per_rad * angle(T) + drift_r_per_m * |t|
/// Diagonal, (v, w) order: 1 / sigma^2. Throws std::invalid_argument unless
/// sigma_t_m, sigma_r_rad > 0 and the drifts >= 0 (all finite).
Matrix6d driftInformation(const SE3& T, double sigma_t_m, double drift_t, double sigma_r_rad,
                          double drift_r_per_rad, double drift_r_per_m);

}  // namespace groundfusion
