#include "groundfusion_core/eval/alignment.h"

#include <gtest/gtest.h>

#include <random>
#include <stdexcept>

namespace groundfusion {
namespace {

std::vector<Eigen::Vector3d> randomPoints(int n, std::mt19937* rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<Eigen::Vector3d> p;
  for (int i = 0; i < n; ++i) p.emplace_back(g(*rng), g(*rng), 0.5 * g(*rng));
  return p;
}

double residual(const Sim3Transform& A, const std::vector<Eigen::Vector3d>& src,
                const std::vector<Eigen::Vector3d>& dst) {
  double r = 0.0;
  for (size_t i = 0; i < src.size(); ++i) r += (dst[i] - A.apply(src[i])).squaredNorm();
  return r;
}

TEST(AlignmentTest, RecoversRigidTransformExactly) {
  std::mt19937 rng(3);
  const std::vector<Eigen::Vector3d> src = randomPoints(50, &rng);
  const SE3 G = SE3::exp((Vector6d() << 1.0, -2.0, 0.5, 0.3, -1.2, 2.0).finished());
  std::vector<Eigen::Vector3d> dst;
  for (const auto& p : src) dst.push_back(G * p);
  const Sim3Transform A = umeyamaAlignment(src, dst, false);
  EXPECT_DOUBLE_EQ(A.scale, 1.0);
  EXPECT_LT((A.R - G.rotation()).norm(), 1e-12);
  EXPECT_LT((A.t - G.translation()).norm(), 1e-12);
  EXPECT_NEAR(A.R.determinant(), 1.0, 1e-12);
}

TEST(AlignmentTest, RecoversSimilarityWithScale) {
  std::mt19937 rng(4);
  const std::vector<Eigen::Vector3d> src = randomPoints(40, &rng);
  const SE3 G = SE3::exp((Vector6d() << -0.4, 0.1, 3.0, 2.5, 0.2, -0.7).finished());
  const double s = 0.37;
  std::vector<Eigen::Vector3d> dst;
  for (const auto& p : src) dst.push_back(s * (G.rotation() * p) + G.translation());
  const Sim3Transform A = umeyamaAlignment(src, dst, true);
  EXPECT_NEAR(A.scale, s, 1e-12);
  EXPECT_LT((A.R - G.rotation()).norm(), 1e-12);
  EXPECT_LT((A.t - G.translation()).norm(), 1e-12);
  // Without scale the fit is worse but still a proper rotation.
  const Sim3Transform B = umeyamaAlignment(src, dst, false);
  EXPECT_GT(residual(B, src, dst), 1e-3);
  EXPECT_NEAR(B.R.determinant(), 1.0, 1e-12);
}

TEST(AlignmentTest, PlanarPointsGiveAProperRotation) {
  // Coplanar points are where the reflection correction matters.
  std::vector<Eigen::Vector3d> src = {{0, 0, 0}, {1, 0, 0}, {0, 2, 0}, {1, 2, 0}, {3, 1, 0}};
  const SE3 G = SE3::exp((Vector6d() << 0.2, 0.3, -0.1, 0.0, 0.4, 1.0).finished());
  std::vector<Eigen::Vector3d> dst;
  for (const auto& p : src) dst.push_back(G * p);
  const Sim3Transform A = umeyamaAlignment(src, dst, false);
  EXPECT_NEAR(A.R.determinant(), 1.0, 1e-12);
  EXPECT_LT(residual(A, src, dst), 1e-20);
}

TEST(AlignmentTest, NoisyFitIsAtLeastAsGoodAsTheTruth) {
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 0.05);
  const std::vector<Eigen::Vector3d> src = randomPoints(100, &rng);
  const SE3 G = SE3::exp((Vector6d() << 0.5, 0.5, 0.5, -0.3, 0.3, 0.1).finished());
  std::vector<Eigen::Vector3d> dst;
  for (const auto& p : src)
    dst.push_back(G * p + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
  const Sim3Transform A = umeyamaAlignment(src, dst, false);
  Sim3Transform truth;
  truth.R = G.rotation();
  truth.t = G.translation();
  EXPECT_LE(residual(A, src, dst), residual(truth, src, dst));
  EXPECT_LT(rotationDistance(A.rigid(), G), 0.05);
  // Perturbing the optimum only makes it worse.
  for (int k = 0; k < 6; ++k) {
    Vector6d xi = Vector6d::Zero();
    xi(k) = 1e-4;
    const SE3 P = SE3::exp(xi) * A.rigid();
    Sim3Transform B;
    B.R = P.rotation();
    B.t = P.translation();
    EXPECT_GT(residual(B, src, dst), residual(A, src, dst)) << k;
  }
}

TEST(AlignmentTest, ApplyToPose) {
  Sim3Transform A;
  A.R = so3Exp(Eigen::Vector3d(0.0, 0.0, M_PI / 2));
  A.t = Eigen::Vector3d(1.0, 0.0, 0.0);
  A.scale = 2.0;
  const SE3 T = SE3::fromTranslation(Eigen::Vector3d(1.0, 0.0, 0.0));
  const SE3 out = A.apply(T);
  EXPECT_LT((out.translation() - Eigen::Vector3d(1.0, 2.0, 0.0)).norm(), 1e-15);
  EXPECT_NEAR(out.angle(), M_PI / 2, 1e-12);
}

TEST(AlignmentTest, RejectsBadInput) {
  const std::vector<Eigen::Vector3d> three = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  const std::vector<Eigen::Vector3d> two = {{0, 0, 0}, {1, 0, 0}};
  EXPECT_THROW(umeyamaAlignment(three, two, false), std::invalid_argument);
  EXPECT_THROW(umeyamaAlignment(two, two, false), std::invalid_argument);
  const std::vector<Eigen::Vector3d> same(5, Eigen::Vector3d(1, 2, 3));
  EXPECT_THROW(umeyamaAlignment(same, same, true), std::invalid_argument);
  EXPECT_NO_THROW(umeyamaAlignment(same, same, false));
  std::vector<Eigen::Vector3d> nan = three;
  nan[1].x() = NAN;
  EXPECT_THROW(umeyamaAlignment(nan, three, false), std::invalid_argument);
}

}  // namespace
}  // namespace groundfusion
