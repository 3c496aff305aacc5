#include "groundfusion_core/eval/alignment.h"

#include <Eigen/SVD>
#include <cmath>
#include <stdexcept>
#include <string>

namespace groundfusion {

SE3 Sim3Transform::apply(const SE3& T) const {
  return SE3(R * T.rotation(), scale * (R * T.translation()) + t);
}

Sim3Transform umeyamaAlignment(const std::vector<Eigen::Vector3d>& source,
                               const std::vector<Eigen::Vector3d>& target, bool with_scale) {
  if (source.size() != target.size()) {
    throw std::invalid_argument("umeyamaAlignment: " + std::to_string(source.size()) +
                                " source points but " + std::to_string(target.size()) +
                                " target points");
  }
  const size_t n = source.size();
  if (n < 3) {
    throw std::invalid_argument("umeyamaAlignment: need at least 3 point pairs, got " +
                                std::to_string(n));
  }
  Eigen::Vector3d mean_s = Eigen::Vector3d::Zero(), mean_t = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < n; ++i) {
    if (!source[i].allFinite() || !target[i].allFinite()) {
      throw std::invalid_argument("umeyamaAlignment: point pair " + std::to_string(i) +
                                  " is not finite");
    }
    mean_s += source[i];
    mean_t += target[i];
  }
  mean_s /= static_cast<double>(n);
  mean_t /= static_cast<double>(n);

  // Covariance of the centred sets and the variance of the source.
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  double var_s = 0.0;
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d ds = source[i] - mean_s;
    cov += (target[i] - mean_t) * ds.transpose();
    var_s += ds.squaredNorm();
  }
  cov /= static_cast<double>(n);
  var_s /= static_cast<double>(n);

  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d S = Eigen::Matrix3d::Identity();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0.0) S(2, 2) = -1.0;

  Sim3Transform out;
  out.R = svd.matrixU() * S * svd.matrixV().transpose();
  if (with_scale) {
    if (!(var_s > 1e-18)) {
      throw std::invalid_argument(
          "umeyamaAlignment: the source points all coincide, the scale is undetermined");
    }
    out.scale = (svd.singularValues().asDiagonal() * S).trace() / var_s;
  }
  out.t = mean_t - out.scale * (out.R * mean_s);
  return out;
}

}  // namespace groundfusion
