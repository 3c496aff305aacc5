#include "groundfusion_core/loop/pose_graph.h"

#include <ceres/ceres.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace groundfusion {

namespace {

// The error twist of an edge (file comment of the header), for doubles and
// for Ceres' Jets: poses (q_i, t_i), (q_j, t_j) of the two nodes, and the
// measurement as the inverse rotation q_m_inv of T_ij and its translation t_m.
template <typename T>
Eigen::Matrix<T, 6, 1> errorTwist(const Eigen::Quaternion<T>& q_i, const Eigen::Matrix<T, 3, 1>& t_i,
                                  const Eigen::Quaternion<T>& q_j, const Eigen::Matrix<T, 3, 1>& t_j,
                                  const Eigen::Quaternion<T>& q_m_inv,
                                  const Eigen::Matrix<T, 3, 1>& t_m) {
  // T_i^-1 T_j = (q_i^-1 q_j, q_i^-1 (t_j - t_i)); E = T_ij^-1 (T_i^-1 T_j).
  const Eigen::Quaternion<T> q_i_inv = q_i.conjugate();
  const Eigen::Quaternion<T> q_rel = q_i_inv * q_j;
  const Eigen::Matrix<T, 3, 1> t_rel = q_i_inv * (t_j - t_i);
  const Eigen::Quaternion<T> q_e = q_m_inv * q_rel;
  Eigen::Matrix<T, 6, 1> r;
  r.template head<3>() = q_m_inv * (t_rel - t_m);
  const T two_sign = q_e.w() < T(0) ? T(-2) : T(2);  // the quaternion with w >= 0
  r.template tail<3>() = two_sign * q_e.vec();
  return r;
}

// Whitened edge residual: U * r with information = U^T U (U upper triangular).
// Parameter blocks: q_i (x, y, z, w), t_i, q_j, t_j.
struct EdgeResidual {
  EdgeResidual(const SE3& T_ij, const Matrix6d& sqrt_info)
      : q_m_inv(T_ij.quaternion().conjugate()), t_m(T_ij.translation()), U(sqrt_info) {}

  template <typename T>
  bool operator()(const T* qi, const T* ti, const T* qj, const T* tj, T* residual) const {
    using Vec3 = Eigen::Matrix<T, 3, 1>;
    const Eigen::Matrix<T, 6, 1> r = errorTwist<T>(
        Eigen::Map<const Eigen::Quaternion<T>>(qi), Eigen::Map<const Vec3>(ti),
        Eigen::Map<const Eigen::Quaternion<T>>(qj), Eigen::Map<const Vec3>(tj),
        q_m_inv.template cast<T>(), t_m.template cast<T>());
    Eigen::Map<Eigen::Matrix<T, 6, 1>> whitened(residual);
    whitened = U.template cast<T>() * r;
    return true;
  }

  Eigen::Quaterniond q_m_inv;
  Eigen::Vector3d t_m;
  Matrix6d U;
};

// Planar prior, height part: (n . t - h) / sigma. Parameter block: t.
struct HeightPrior {
  template <typename T>
  bool operator()(const T* t, T* residual) const {
    residual[0] = (T(n.x()) * t[0] + T(n.y()) * t[1] + T(n.z()) * t[2] - T(height)) * T(inv_sigma);
    return true;
  }
  Eigen::Vector3d n;
  double height;
  double inv_sigma;
};

// Planar prior, tilt part: (R^T n - m) / sigma. Parameter block: q (x, y, z, w).
struct TiltPrior {
  template <typename T>
  bool operator()(const T* q, T* residual) const {
    const Eigen::Matrix<T, 3, 1> n_N =
        Eigen::Map<const Eigen::Quaternion<T>>(q).conjugate() * n.template cast<T>();
    Eigen::Map<Eigen::Matrix<T, 3, 1>> r(residual);
    r = (n_N - m.template cast<T>()) * T(inv_sigma);
    return true;
  }
  Eigen::Vector3d n;
  Eigen::Vector3d m;
  double inv_sigma;
};

bool finitePose(const SE3& T) { return T.rotation().allFinite() && T.translation().allFinite(); }

// Upper Cholesky factor U (information = U^T U); false unless symmetric positive definite.
bool sqrtInformation(const Matrix6d& information, Matrix6d* U) {
  if (!information.allFinite()) return false;
  const double scale = std::max(1.0, information.cwiseAbs().maxCoeff());
  if ((information - information.transpose()).cwiseAbs().maxCoeff() > 1e-9 * scale) return false;
  const Eigen::LLT<Matrix6d> llt(information);
  if (llt.info() != Eigen::Success) return false;
  const Matrix6d u = llt.matrixU();
  if (!u.allFinite() || !(u.diagonal().minCoeff() > 0.0)) return false;
  *U = u;
  return true;
}

ceres::LinearSolverType pickLinearSolver() {
  for (const ceres::SparseLinearAlgebraLibraryType lib :
       {ceres::SUITE_SPARSE, ceres::ACCELERATE_SPARSE, ceres::EIGEN_SPARSE, ceres::CX_SPARSE}) {
    if (ceres::IsSparseLinearAlgebraLibraryTypeAvailable(lib)) return ceres::SPARSE_NORMAL_CHOLESKY;
  }
  return ceres::DENSE_QR;
}

}  // namespace

void PoseGraphConfig::validate() const {
  auto fail = [](const std::string& what) {
    throw std::invalid_argument("PoseGraphConfig: " + what);
  };
  if (!(loop_loss_scale > 0.0) || !std::isfinite(loop_loss_scale)) {
    fail("loop_loss_scale must be finite and > 0 (got " + std::to_string(loop_loss_scale) + ")");
  }
  if (std::isnan(outlier_chi2)) fail("outlier_chi2 must not be NaN (<= 0 disables the test)");
  if (max_iterations < 1) {
    fail("max_iterations must be >= 1 (got " + std::to_string(max_iterations) + ")");
  }
  if (num_threads < 1) fail("num_threads must be >= 1 (got " + std::to_string(num_threads) + ")");
  if (!(planar_sigma_m > 0.0) || !std::isfinite(planar_sigma_m)) {
    fail("planar_sigma_m must be finite and > 0 (got " + std::to_string(planar_sigma_m) + ")");
  }
  if (!(planar_sigma_rad > 0.0) || !std::isfinite(planar_sigma_rad)) {
    fail("planar_sigma_rad must be finite and > 0 (got " + std::to_string(planar_sigma_rad) + ")");
  }
}

PoseGraph::PoseGraph(const PoseGraphConfig& config) : config_(config) { config_.validate(); }

void PoseGraph::checkNode(int id, const char* function) const {
  if (id < 0 || static_cast<size_t>(id) >= poses_.size()) {
    throw std::out_of_range(std::string("PoseGraph::") + function + ": unknown node " +
                            std::to_string(id) + " (" + std::to_string(poses_.size()) + " nodes)");
  }
}

int PoseGraph::addNode(const SE3& T_W_N) {
  if (!finitePose(T_W_N)) throw std::invalid_argument("PoseGraph::addNode: non-finite pose");
  poses_.push_back(T_W_N);
  fixed_.push_back(poses_.size() == 1 ? 1 : 0);
  return static_cast<int>(poses_.size() - 1);
}

int PoseGraph::addEdge(int from, int to, const SE3& T_from_to, const Matrix6d& information,
                       EdgeKind kind) {
  const int n = static_cast<int>(poses_.size());
  if (from < 0 || from >= n || to < 0 || to >= n) {
    throw std::invalid_argument("PoseGraph::addEdge: unknown node (from " + std::to_string(from) +
                                ", to " + std::to_string(to) + ", " + std::to_string(n) + " nodes)");
  }
  if (from == to) {
    throw std::invalid_argument("PoseGraph::addEdge: from == to (" + std::to_string(from) + ")");
  }
  if (!finitePose(T_from_to)) {
    throw std::invalid_argument("PoseGraph::addEdge: non-finite measurement T_from_to");
  }
  Matrix6d U;
  if (!sqrtInformation(information, &U)) {
    throw std::invalid_argument(
        "PoseGraph::addEdge: information must be finite, symmetric and positive definite");
  }
  PoseGraphEdge e;
  e.from = from;
  e.to = to;
  e.T_from_to = T_from_to;
  e.information = information;
  e.kind = kind;
  edges_.push_back(e);
  return static_cast<int>(edges_.size() - 1);
}

void PoseGraph::setFixed(int id, bool fixed) {
  checkNode(id, "setFixed");
  fixed_[id] = fixed ? 1 : 0;
}

bool PoseGraph::isFixed(int id) const {
  checkNode(id, "isFixed");
  return fixed_[id] != 0;
}

void PoseGraph::setEdgeEnabled(size_t edge_index, bool enabled) {
  if (edge_index >= edges_.size()) {
    throw std::out_of_range("PoseGraph::setEdgeEnabled: unknown edge " + std::to_string(edge_index));
  }
  edges_[edge_index].enabled = enabled;
}

void PoseGraph::setPlanarPrior(const Eigen::Vector3d& n_W, int reference_node) {
  if (reference_node < 0 || static_cast<size_t>(reference_node) >= poses_.size()) {
    throw std::invalid_argument("PoseGraph::setPlanarPrior: unknown reference node " +
                                std::to_string(reference_node));
  }
  const double norm = n_W.norm();
  if (!std::isfinite(norm) || !(norm > 1e-12)) {
    throw std::invalid_argument("PoseGraph::setPlanarPrior: the normal must be finite and non-zero");
  }
  const SE3& ref = poses_[reference_node];
  planar_n_W_ = n_W / norm;
  planar_height_ = planar_n_W_.dot(ref.translation());
  planar_tilt_ = ref.rotation().transpose() * planar_n_W_;
  planar_enabled_ = true;
}

void PoseGraph::clearPlanarPrior() { planar_enabled_ = false; }

const SE3& PoseGraph::pose(int id) const {
  checkNode(id, "pose");
  return poses_[id];
}

void PoseGraph::setPose(int id, const SE3& T_W_N) {
  checkNode(id, "setPose");
  if (!finitePose(T_W_N)) throw std::invalid_argument("PoseGraph::setPose: non-finite pose");
  poses_[id] = T_W_N;
}

Vector6d PoseGraph::edgeError(size_t edge_index) const {
  if (edge_index >= edges_.size()) {
    throw std::out_of_range("PoseGraph::edgeError: unknown edge " + std::to_string(edge_index));
  }
  const PoseGraphEdge& e = edges_[edge_index];
  const SE3& Ti = poses_[e.from];
  const SE3& Tj = poses_[e.to];
  return errorTwist<double>(Ti.quaternion(), Ti.translation(), Tj.quaternion(), Tj.translation(),
                            e.T_from_to.quaternion().conjugate(), e.T_from_to.translation());
}

double PoseGraph::edgeChi2(size_t edge_index) const {
  if (edge_index >= edges_.size()) {
    throw std::out_of_range("PoseGraph::edgeChi2: unknown edge " + std::to_string(edge_index));
  }
  const Vector6d r = edgeError(edge_index);
  return r.dot(edges_[edge_index].information * r);
}

PoseGraphSummary PoseGraph::optimize() {
  const auto start = std::chrono::steady_clock::now();
  PoseGraphSummary out;
  const size_t n = poses_.size();
  const std::vector<SE3> entry_poses = poses_;
  std::vector<char> entry_enabled(edges_.size());
  for (size_t k = 0; k < edges_.size(); ++k) entry_enabled[k] = edges_[k].enabled ? 1 : 0;

  // Square-root information of every edge (checked positive definite when
  // added; an edge whose public information was since made invalid fails here).
  std::vector<Matrix6d> sqrt_info(edges_.size());
  for (size_t k = 0; k < edges_.size(); ++k) {
    if (!sqrtInformation(edges_[k].information, &sqrt_info[k])) {
      out.message = "edge " + std::to_string(k) + ": information is not symmetric positive definite";
      return out;
    }
  }

  ceres::Solver::Options options;
  options.linear_solver_type = pickLinearSolver();
  options.max_num_iterations = config_.max_iterations;
  options.num_threads = config_.num_threads;
  options.logging_type = ceres::SILENT;
  options.minimizer_progress_to_stdout = false;
  std::string invalid;
  if (!options.IsValid(&invalid)) {
    options.linear_solver_type = ceres::DENSE_QR;
  }

  ceres::EigenQuaternionManifold quaternion_manifold;
  ceres::CauchyLoss cauchy(config_.loop_loss_scale);
  std::vector<std::array<double, 4>> q(n);
  std::vector<std::array<double, 3>> t(n);
  std::vector<std::string> rejections;

  for (;;) {
    // Every solve starts from the poses on entry.
    for (size_t i = 0; i < n; ++i) {
      Eigen::Map<Eigen::Quaterniond>(q[i].data()) = entry_poses[i].quaternion();
      Eigen::Map<Eigen::Vector3d>(t[i].data()) = entry_poses[i].translation();
    }
    ceres::Problem::Options problem_options;
    problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem problem(problem_options);
    std::vector<char> added(n, 0);
    auto addNodeBlocks = [&](size_t i) {
      if (added[i]) return;
      added[i] = 1;
      problem.AddParameterBlock(q[i].data(), 4, &quaternion_manifold);
      problem.AddParameterBlock(t[i].data(), 3);
      if (fixed_[i]) {
        problem.SetParameterBlockConstant(q[i].data());
        problem.SetParameterBlockConstant(t[i].data());
      }
    };
    for (size_t k = 0; k < edges_.size(); ++k) {
      const PoseGraphEdge& e = edges_[k];
      if (!e.enabled) continue;
      addNodeBlocks(e.from);
      addNodeBlocks(e.to);
      auto* cost = new ceres::AutoDiffCostFunction<EdgeResidual, 6, 4, 3, 4, 3>(
          new EdgeResidual(e.T_from_to, sqrt_info[k]));
      problem.AddResidualBlock(cost, e.kind == EdgeKind::kLoop ? &cauchy : nullptr,
                               q[e.from].data(), t[e.from].data(), q[e.to].data(), t[e.to].data());
    }
    if (planar_enabled_) {
      for (size_t i = 0; i < n; ++i) {
        if (fixed_[i]) continue;
        addNodeBlocks(i);
        problem.AddResidualBlock(new ceres::AutoDiffCostFunction<HeightPrior, 1, 3>(new HeightPrior{
                                     planar_n_W_, planar_height_, 1.0 / config_.planar_sigma_m}),
                                 nullptr, t[i].data());
        problem.AddResidualBlock(new ceres::AutoDiffCostFunction<TiltPrior, 3, 4>(new TiltPrior{
                                     planar_n_W_, planar_tilt_, 1.0 / config_.planar_sigma_rad}),
                                 nullptr, q[i].data());
      }
    }
    if (problem.NumResidualBlocks() == 0) {
      poses_ = entry_poses;  // an earlier solve may have used an edge rejected since
      out.ok = true;
      out.message = "nothing to optimise (no enabled edge, no planar prior)";
      break;
    }

    ceres::Solver::Summary summary;
    ceres::Solve(options, &problem, &summary);
    ++out.solves;
    out.iterations += static_cast<int>(summary.iterations.size());
    if (out.solves == 1) out.initial_cost = summary.initial_cost;
    out.final_cost = summary.final_cost;
    out.message = summary.BriefReport();
    if (!summary.IsSolutionUsable()) {
      poses_ = entry_poses;
      for (size_t k = 0; k < edges_.size(); ++k) edges_[k].enabled = entry_enabled[k] != 0;
      out.ok = false;
      rejections.clear();
      out.loop_edges_rejected = 0;
      break;
    }
    for (size_t i = 0; i < n; ++i) {
      if (!added[i] || fixed_[i]) continue;
      poses_[i] = SE3(Eigen::Map<const Eigen::Quaterniond>(q[i].data()),
                      Eigen::Map<const Eigen::Vector3d>(t[i].data()));
    }
    out.ok = true;

    // Outlier test: disable the worst offending loop edge, then solve again.
    if (!(config_.outlier_chi2 > 0.0)) break;
    double worst_chi2 = config_.outlier_chi2;
    size_t worst = edges_.size();
    for (size_t k = 0; k < edges_.size(); ++k) {
      if (!edges_[k].enabled || edges_[k].kind != EdgeKind::kLoop) continue;
      const double chi2 = edgeChi2(k);
      if (chi2 > worst_chi2 || !std::isfinite(chi2)) {
        worst_chi2 = chi2;
        worst = k;
        if (!std::isfinite(chi2)) break;
      }
    }
    if (worst == edges_.size()) break;
    edges_[worst].enabled = false;
    ++out.loop_edges_rejected;
    std::ostringstream s;
    s << worst << " (" << edges_[worst].from << "-" << edges_[worst].to << ", chi2 " << worst_chi2
      << ")";
    rejections.push_back(s.str());
  }

  for (const PoseGraphEdge& e : edges_) {
    if (e.enabled && e.kind == EdgeKind::kLoop) ++out.loop_edges;
  }
  if (!rejections.empty()) {
    out.message += "; rejected loop edges:";
    for (const std::string& r : rejections) out.message += " " + r;
  }
  out.solve_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return out;
}

Matrix6d driftInformation(const SE3& T, double sigma_t_m, double drift_t, double sigma_r_rad,
                          double drift_r_per_rad, double drift_r_per_m) {
  auto check = [](double v, bool strictly_positive, const char* name) {
    if (!std::isfinite(v) || (strictly_positive ? !(v > 0.0) : v < 0.0)) {
      throw std::invalid_argument(std::string("driftInformation: ") + name + " must be finite and " +
                                  (strictly_positive ? "> 0" : ">= 0") + " (got " +
                                  std::to_string(v) + ")");
    }
  };
  check(sigma_t_m, true, "sigma_t_m");
  check(drift_t, false, "drift_t");
  check(sigma_r_rad, true, "sigma_r_rad");
  check(drift_r_per_rad, false, "drift_r_per_rad");
  check(drift_r_per_m, false, "drift_r_per_m");
  if (!finitePose(T)) throw std::invalid_argument("driftInformation: non-finite motion");
  const double dist = T.translation().norm();
  const double sigma_t = sigma_t_m + drift_t * dist;
  const double sigma_r = sigma_r_rad + drift_r_per_rad * T.angle() + drift_r_per_m * dist;
  Vector6d d;
  d.head<3>().setConstant(1.0 / (sigma_t * sigma_t));
  d.tail<3>().setConstant(1.0 / (sigma_r * sigma_r));
  return d.asDiagonal();
}

}  // namespace groundfusion
