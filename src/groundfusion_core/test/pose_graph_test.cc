#include "groundfusion_core/loop/pose_graph.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

namespace groundfusion {
namespace {

constexpr double kDeg = M_PI / 180.0;

// A 4 x 4 m square driven counter-clockwise in 0.4 m steps: nodes 0..40, ten
// steps a side, the step into a corner node also turning 90 deg; node 40 is
// back at node 0. Odometry = the true step, then a yaw bias, then noise.
struct SquareDrive {
  std::vector<SE3> truth;    // T_W_N of each node
  std::vector<SE3> measured; // measured[k]: node k+1 in node k
  std::vector<SE3> chained;  // node poses chained from the measurements (from truth[0])
};

SE3 noisy(const SE3& T, std::mt19937* rng, double sigma_t, double sigma_r) {
  std::normal_distribution<double> g(0.0, 1.0);
  Vector6d xi;
  for (int k = 0; k < 3; ++k) xi(k) = sigma_t * g(*rng);
  for (int k = 3; k < 6; ++k) xi(k) = sigma_r * g(*rng);
  return T * SE3::exp(xi);
}

SquareDrive squareDrive(double yaw_bias_rad, unsigned seed, double noise_t = 0.002,
                        double noise_r = 0.05 * kDeg) {
  SquareDrive d;
  const double side = 4.0, step = 0.4;
  const int per_side = 10;
  const double corner[4][2] = {{0, 0}, {side, 0}, {side, side}, {0, side}};
  const double dir[4][2] = {{1, 0}, {0, 1}, {-1, 0}, {0, -1}};
  for (int k = 0; k <= 4 * per_side; ++k) {
    const int s = (k / per_side) % 4, o = k % per_side;
    d.truth.push_back(SE3::fromXYYaw(corner[s][0] + dir[s][0] * o * step,
                                     corner[s][1] + dir[s][1] * o * step, s * M_PI / 2));
  }
  std::mt19937 rng(seed);
  d.chained.push_back(d.truth[0]);
  for (size_t k = 0; k + 1 < d.truth.size(); ++k) {
    const SE3 step_true = d.truth[k].inverse() * d.truth[k + 1];
    d.measured.push_back(noisy(step_true * SE3::fromXYYaw(0, 0, yaw_bias_rad), &rng, noise_t, noise_r));
    d.chained.push_back(d.chained.back() * d.measured.back());
  }
  return d;
}

// Odometry information of a step: 1 cm + 2 % in translation, 0.6 deg + 2 %
// of the turn + 1 deg per metre in rotation (covers the 0.2 deg bias).
Matrix6d odometryInformation(const SE3& step) {
  return driftInformation(step, 0.01, 0.02, 0.6 * kDeg, 0.02, 1.0 * kDeg);
}

// Information of a loop closure: 2 cm, 1 deg.
Matrix6d loopInformation() {
  Vector6d d;
  d << Eigen::Vector3d::Constant(1.0 / (0.02 * 0.02)), Eigen::Vector3d::Constant(1.0 / std::pow(1.0 * kDeg, 2));
  return d.asDiagonal();
}

// The graph of the drive: chained poses, sequential odometry edges.
PoseGraph graphOf(const SquareDrive& d, const PoseGraphConfig& config = PoseGraphConfig()) {
  PoseGraph g(config);
  for (const SE3& T : d.chained) g.addNode(T);
  for (size_t k = 0; k < d.measured.size(); ++k) {
    g.addEdge(static_cast<int>(k), static_cast<int>(k + 1), d.measured[k],
              odometryInformation(d.measured[k]), EdgeKind::kSequential);
  }
  return g;
}

double endError(const PoseGraph& g, const SquareDrive& d) {
  const int last = static_cast<int>(g.numNodes()) - 1;
  return translationDistance(g.pose(last), d.truth[last]);
}

constexpr double kYawBias = 0.2 * kDeg;  // per step: 8 deg over the square

TEST(PoseGraphTest, SquareLoopCloses) {
  const SquareDrive d = squareDrive(kYawBias, 1);
  PoseGraph g = graphOf(d);
  const int last = static_cast<int>(g.numNodes()) - 1;
  g.addEdge(last, 0, d.truth[last].inverse() * d.truth[0], loopInformation(), EdgeKind::kLoop);
  const double before = endError(g, d);
  const PoseGraphSummary s = g.optimize();
  const double after = endError(g, d);
  std::printf("square loop: end error %.4f m -> %.4f m (%d iterations, cost %.3g -> %.3g, %.1f ms)\n",
              before, after, s.iterations, s.initial_cost, s.final_cost, s.solve_ms);
  ASSERT_TRUE(s.ok) << s.message;
  EXPECT_GT(before, 0.2);  // the bias makes a real drift to close
  EXPECT_LT(after * 10.0, before);
  EXPECT_EQ(s.loop_edges, 1);
  EXPECT_EQ(s.loop_edges_rejected, 0);
  EXPECT_TRUE(g.edges().back().enabled);
  EXPECT_LT(s.final_cost, s.initial_cost);
  // Every node, not only the end, is closer to the truth.
  double worst_before = 0, worst_after = 0;
  for (size_t k = 0; k < g.numNodes(); ++k) {
    worst_before = std::max(worst_before, translationDistance(d.chained[k], d.truth[k]));
    worst_after = std::max(worst_after, translationDistance(g.pose(static_cast<int>(k)), d.truth[k]));
  }
  std::printf("square loop: worst node error %.4f m -> %.4f m\n", worst_before, worst_after);
  EXPECT_LT(worst_after * 4.0, worst_before);
}

// A false loop: nodes 5 and 25, (2, 0) and (2, 4), claimed to coincide.
int addFalseLoop(PoseGraph* g) { return g->addEdge(5, 25, SE3(), loopInformation(), EdgeKind::kLoop); }

double maxNodeMotion(const PoseGraph& g, const std::vector<SE3>& before) {
  double m = 0;
  for (size_t k = 0; k < g.numNodes(); ++k) {
    m = std::max(m, translationDistance(g.pose(static_cast<int>(k)), before[k]));
  }
  return m;
}

TEST(PoseGraphTest, FalseLoopIsRejectedAndMovesNothing) {
  const SquareDrive d = squareDrive(0.0, 2);  // no bias: chained poses are consistent
  PoseGraph g = graphOf(d);
  const int bad = addFalseLoop(&g);
  const PoseGraphSummary s = g.optimize();
  const double moved = maxNodeMotion(g, d.chained);
  std::printf("false loop: largest node motion %.2e m, rejected %d, %s\n", moved,
              s.loop_edges_rejected, s.message.c_str());
  ASSERT_TRUE(s.ok) << s.message;
  EXPECT_LT(moved, 0.05);
  EXPECT_GE(s.loop_edges_rejected, 1);
  EXPECT_FALSE(g.edges()[bad].enabled);
  EXPECT_EQ(s.loop_edges, 0);
  EXPECT_GT(g.edgeChi2(bad), 16.0);  // still reported with its (large) error

  // The Cauchy loss alone (no outlier test), at a scale of 1 sigma, also
  // keeps the false edge from pulling the graph apart (at the default 3
  // sigma, which lets true loops with more drift close, the outlier test is
  // what keeps it out) ...
  PoseGraphConfig no_test;
  no_test.outlier_chi2 = 0.0;
  no_test.loop_loss_scale = 1.0;
  PoseGraph g2 = graphOf(d, no_test);
  const int bad2 = addFalseLoop(&g2);
  const PoseGraphSummary s2 = g2.optimize();
  ASSERT_TRUE(s2.ok) << s2.message;
  EXPECT_LT(maxNodeMotion(g2, d.chained), 0.05);
  EXPECT_TRUE(g2.edges()[bad2].enabled);
  EXPECT_EQ(s2.loop_edges_rejected, 0);

  // ... which as a plain least-squares edge it does.
  PoseGraph g3 = graphOf(d, no_test);
  g3.addEdge(5, 25, SE3(), loopInformation(), EdgeKind::kSequential);
  ASSERT_TRUE(g3.optimize().ok);
  const double moved3 = maxNodeMotion(g3, d.chained);
  std::printf("false loop without loss: largest node motion %.3f m\n", moved3);
  EXPECT_GT(moved3, 0.5);
}

TEST(PoseGraphTest, TrueLoopClosesDespiteFalseLoop) {
  const SquareDrive d = squareDrive(kYawBias, 3);
  PoseGraph g = graphOf(d);
  const int last = static_cast<int>(g.numNodes()) - 1;
  const int good =
      g.addEdge(last, 0, d.truth[last].inverse() * d.truth[0], loopInformation(), EdgeKind::kLoop);
  const int bad = addFalseLoop(&g);
  const double before = endError(g, d);
  const PoseGraphSummary s = g.optimize();
  const double after = endError(g, d);
  std::printf("true + false loop: end error %.4f m -> %.4f m, %d solves, %s\n", before, after,
              s.solves, s.message.c_str());
  ASSERT_TRUE(s.ok) << s.message;
  EXPECT_LT(after * 10.0, before);
  EXPECT_TRUE(g.edges()[good].enabled);
  EXPECT_FALSE(g.edges()[bad].enabled);
  EXPECT_EQ(s.loop_edges, 1);
  EXPECT_EQ(s.loop_edges_rejected, 1);
  EXPECT_LT(g.edgeChi2(good), g.config().outlier_chi2);
}

// Heights along n and tilts of n in the node frames relative to the plane of
// node 0 (n_W: the floor normal in the world).
void planarErrors(const PoseGraph& g, const Eigen::Vector3d& n_W, double* max_height,
                  double* max_tilt) {
  const double h0 = n_W.dot(g.pose(0).translation());
  const Eigen::Vector3d m0 = g.pose(0).rotation().transpose() * n_W;
  *max_height = *max_tilt = 0;
  for (size_t k = 1; k < g.numNodes(); ++k) {
    const SE3& T = g.pose(static_cast<int>(k));
    *max_height = std::max(*max_height, std::abs(n_W.dot(T.translation()) - h0));
    const double c = std::min(1.0, (T.rotation().transpose() * n_W).dot(m0));
    *max_tilt = std::max(*max_tilt, std::acos(c));
  }
}

TEST(PoseGraphTest, PlanarPriorPullsNodesBackOntoTheFloor) {
  // A 30-node arc on a floor tilted in the world; the odometry has height
  // and roll / pitch noise, so the chained poses leave the floor.
  const SE3 G(so3Exp(Eigen::Vector3d(0.1, -0.15, 0.05)), Eigen::Vector3d(0.3, -0.2, 0.5));
  const Eigen::Vector3d n_W = G.rotation() * Eigen::Vector3d::UnitZ();
  std::vector<SE3> truth;
  for (int k = 0; k < 30; ++k) {
    const double a = 0.05 * k;
    truth.push_back(G * SE3::fromXYYaw(3.0 * std::sin(a), 3.0 * (1 - std::cos(a)), a));
  }
  std::normal_distribution<double> g01(0.0, 1.0);
  PoseGraphConfig config;
  config.planar_sigma_m = 0.001;
  config.planar_sigma_rad = 0.001;
  auto build = [&](bool prior) {
    PoseGraph g(config);
    g.addNode(truth[0]);
    if (prior) g.setPlanarPrior(2.0 * n_W, 0);  // before the other nodes: applies to them too
    std::mt19937 r(5);
    SE3 T = truth[0];
    for (size_t k = 1; k < truth.size(); ++k) {
      Vector6d xi;
      xi << 0.001 * g01(r), 0.001 * g01(r), 0.003 * g01(r),  // x, y, z
          0.3 * kDeg * g01(r), 0.3 * kDeg * g01(r), 0.05 * kDeg * g01(r);
      const SE3 step = truth[k - 1].inverse() * truth[k] * SE3::exp(xi);
      T = T * step;
      g.addNode(T);
      g.addEdge(static_cast<int>(k - 1), static_cast<int>(k), step, odometryInformation(step),
                EdgeKind::kSequential);
    }
    return g;
  };

  PoseGraph without = build(false);
  double h_init, tilt_init;
  planarErrors(without, n_W, &h_init, &tilt_init);
  ASSERT_TRUE(without.optimize().ok);
  double h_without, tilt_without;
  planarErrors(without, n_W, &h_without, &tilt_without);

  PoseGraph with = build(true);
  ASSERT_TRUE(with.hasPlanarPrior());
  const PoseGraphSummary s = with.optimize();
  ASSERT_TRUE(s.ok) << s.message;
  double h_with, tilt_with;
  planarErrors(with, n_W, &h_with, &tilt_with);
  std::printf("planar prior: height %.4f m, tilt %.3f deg initially; without prior %.4f m, %.3f deg; "
              "with %.5f m, %.4f deg\n",
              h_init, tilt_init / kDeg, h_without, tilt_without / kDeg, h_with, tilt_with / kDeg);
  EXPECT_GT(h_without, 0.01);
  EXPECT_GT(tilt_without, 0.5 * kDeg);
  EXPECT_LT(h_with, 0.002);
  EXPECT_LT(tilt_with, 0.2 * kDeg);
  // The in-plane trajectory still follows the odometry (the prior does not
  // bend it): the last node is within a few centimetres of the truth.
  EXPECT_LT(translationDistance(with.pose(29), truth[29]), 0.05);

  // Cleared, the prior no longer acts: the chained poses are optimal again.
  PoseGraph cleared = build(true);
  cleared.clearPlanarPrior();
  ASSERT_TRUE(cleared.optimize().ok);
  double h_cleared, tilt_cleared;
  planarErrors(cleared, n_W, &h_cleared, &tilt_cleared);
  EXPECT_NEAR(h_cleared, h_init, 1e-6);
}

TEST(PoseGraphTest, EdgeChi2MatchesAnalyticValues) {
  const SE3 T0 = SE3(so3Exp(Eigen::Vector3d(0.2, -0.1, 0.7)), Eigen::Vector3d(1.0, 2.0, -0.5));
  const SE3 T01 = SE3(so3Exp(Eigen::Vector3d(-0.05, 0.1, 0.4)), Eigen::Vector3d(0.4, 0.1, 0.02));
  PoseGraph g;
  g.addNode(T0);
  g.addNode(T0 * T01);
  const Matrix6d info_t = Vector6d(1e4, 1e4, 1e4, 1, 1, 1).asDiagonal();
  const Matrix6d info_r = Vector6d(1, 1, 1, 1e4, 1e4, 1e4).asDiagonal();

  const size_t perfect = g.addEdge(0, 1, T01, info_t, EdgeKind::kSequential);
  EXPECT_LT(g.edgeChi2(perfect), 1e-20);

  // 1 cm of translation error, sigma 1 cm: chi2 = 1.
  const Eigen::Vector3d d = 0.01 * Eigen::Vector3d(1, -2, 2).normalized();
  const size_t moved = g.addEdge(0, 1, T01 * SE3::fromTranslation(d), info_t, EdgeKind::kSequential);
  EXPECT_NEAR(g.edgeChi2(moved), 1.0, 1e-6);

  // 0.01 rad of rotation error, sigma 0.01 rad: chi2 = (2 sin(0.005) / 0.01)^2.
  const Eigen::Vector3d w = 0.01 * Eigen::Vector3d(0.3, 1, -0.2).normalized();
  const size_t turned =
      g.addEdge(0, 1, T01 * SE3(so3Exp(w), Eigen::Vector3d::Zero()), info_r, EdgeKind::kSequential);
  EXPECT_NEAR(g.edgeChi2(turned), std::pow(2.0 * std::sin(0.005) / 0.01, 2), 1e-9);
  EXPECT_GT(std::abs(g.edgeChi2(turned) - 1.0), 1e-6);  // the (v, w) = 2 q.vec convention, not log

  // A general perturbation D and a full information matrix: E = D^-1, so
  // r = (-R_D^T t_D, -2 q_D.vec).
  Vector6d xi;
  xi << 0.02, -0.01, 0.03, 0.01, 0.02, -0.015;
  const SE3 D = SE3::exp(xi);
  Eigen::Matrix<double, 6, 6> A;
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < 6; ++c) A(r, c) = std::sin(1.0 + r * 6 + c);
  const Matrix6d info = A * A.transpose() + 10.0 * Matrix6d::Identity();
  const size_t general = g.addEdge(0, 1, T01 * D, info, EdgeKind::kLoop);
  Eigen::Quaterniond qD = D.quaternion();
  if (qD.w() < 0) qD.coeffs() = -qD.coeffs();
  const Eigen::Vector3d t_back = D.rotation().transpose() * D.translation();
  Vector6d r;
  r.head<3>() = -t_back;
  r.tail<3>() = -2.0 * qD.vec();
  EXPECT_NEAR(g.edgeChi2(general), r.dot(info * r), 1e-9 * r.dot(info * r));
  EXPECT_LT((g.edgeError(general) - r).norm(), 1e-12);
}

TEST(PoseGraphTest, CeresCostIsHalfTheSumOfEdgeChi2) {
  // Full information matrices: checks the whitening (a wrong Cholesky factor
  // would give another cost).
  const SquareDrive d = squareDrive(kYawBias, 6);
  PoseGraph g;
  for (const SE3& T : d.truth) g.addNode(T);  // the truth: inconsistent with the biased odometry
  for (size_t k = 0; k < d.measured.size(); ++k) {
    Matrix6d info = odometryInformation(d.measured[k]);
    info(0, 5) = info(5, 0) = 0.3 * std::sqrt(info(0, 0) * info(5, 5));
    info(1, 3) = info(3, 1) = -0.4 * std::sqrt(info(1, 1) * info(3, 3));
    g.addEdge(static_cast<int>(k), static_cast<int>(k + 1), d.measured[k], info,
              EdgeKind::kSequential);
  }
  auto halfChi2 = [&] {
    double c = 0;
    for (size_t k = 0; k < g.edges().size(); ++k) c += 0.5 * g.edgeChi2(k);
    return c;
  };
  const double before = halfChi2();
  const PoseGraphSummary s = g.optimize();
  ASSERT_TRUE(s.ok) << s.message;
  EXPECT_GT(before, 1.0);
  EXPECT_NEAR(s.initial_cost, before, 1e-9 * before);
  EXPECT_NEAR(s.final_cost, halfChi2(), 1e-9 * before + 1e-12);
  EXPECT_LT(s.final_cost, 1e-6 * before);  // a tree: every edge can be satisfied
}

TEST(PoseGraphTest, RejectsBadInput) {
  PoseGraph g;
  g.addNode(SE3());
  g.addNode(SE3::fromXYYaw(1, 0, 0));
  const Matrix6d I = Matrix6d::Identity();
  EXPECT_THROW(g.addEdge(0, 2, SE3(), I, EdgeKind::kSequential), std::invalid_argument);
  EXPECT_THROW(g.addEdge(-1, 1, SE3(), I, EdgeKind::kLoop), std::invalid_argument);
  EXPECT_THROW(g.addEdge(1, 1, SE3(), I, EdgeKind::kSequential), std::invalid_argument);
  Matrix6d indefinite = I;
  indefinite(4, 4) = -1.0;
  EXPECT_THROW(g.addEdge(0, 1, SE3(), indefinite, EdgeKind::kSequential), std::invalid_argument);
  Matrix6d singular = I;
  singular(2, 2) = 0.0;
  EXPECT_THROW(g.addEdge(0, 1, SE3(), singular, EdgeKind::kSequential), std::invalid_argument);
  Matrix6d asymmetric = I;
  asymmetric(0, 3) = 0.5;
  EXPECT_THROW(g.addEdge(0, 1, SE3(), asymmetric, EdgeKind::kSequential), std::invalid_argument);
  Matrix6d nan = I;
  nan(1, 1) = std::nan("");
  EXPECT_THROW(g.addEdge(0, 1, SE3(), nan, EdgeKind::kSequential), std::invalid_argument);
  EXPECT_TRUE(g.edges().empty());
  EXPECT_EQ(g.addEdge(0, 1, SE3(), I, EdgeKind::kSequential), 0);  // a good one is accepted

  EXPECT_THROW(g.pose(2), std::out_of_range);
  EXPECT_THROW(g.setFixed(-1), std::out_of_range);
  EXPECT_THROW(g.edgeChi2(1), std::out_of_range);
  EXPECT_THROW(g.setPlanarPrior(Eigen::Vector3d::Zero(), 0), std::invalid_argument);
  EXPECT_THROW(g.setPlanarPrior(Eigen::Vector3d::UnitZ(), 5), std::invalid_argument);

  auto expectFieldRejected = [](const char* field, auto mutate) {
    PoseGraphConfig c;
    EXPECT_NO_THROW(c.validate());
    mutate(&c);
    try {
      c.validate();
      ADD_FAILURE() << field << ": not rejected";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
    EXPECT_THROW(PoseGraph{c}, std::invalid_argument);
  };
  expectFieldRejected("planar_sigma_m", [](PoseGraphConfig* c) { c->planar_sigma_m = -0.01; });
  expectFieldRejected("planar_sigma_rad", [](PoseGraphConfig* c) { c->planar_sigma_rad = -0.01; });
  expectFieldRejected("max_iterations", [](PoseGraphConfig* c) { c->max_iterations = -1; });
  expectFieldRejected("max_iterations", [](PoseGraphConfig* c) { c->max_iterations = 0; });
  expectFieldRejected("num_threads", [](PoseGraphConfig* c) { c->num_threads = 0; });
  expectFieldRejected("loop_loss_scale", [](PoseGraphConfig* c) { c->loop_loss_scale = 0.0; });
  expectFieldRejected("outlier_chi2", [](PoseGraphConfig* c) { c->outlier_chi2 = std::nan(""); });

  EXPECT_THROW(driftInformation(SE3(), -0.01, 0, 0.01, 0, 0), std::invalid_argument);
  EXPECT_THROW(driftInformation(SE3(), 0.01, 0, 0.0, 0, 0), std::invalid_argument);
  EXPECT_THROW(driftInformation(SE3(), 0.01, -1, 0.01, 0, 0), std::invalid_argument);
}

TEST(PoseGraphTest, DriftInformationFollowsTheModel) {
  const SE3 T(so3Exp(Eigen::Vector3d(0, 0, 0.5)), Eigen::Vector3d(0.3, 0.4, 0));  // 0.5 m, 0.5 rad
  const Matrix6d info = driftInformation(T, 0.01, 0.1, 0.02, 0.1, 0.2);
  const double st = 0.01 + 0.1 * 0.5, sr = 0.02 + 0.1 * 0.5 + 0.2 * 0.5;
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(info(k, k), 1.0 / (st * st), 1e-9 / (st * st));
  for (int k = 3; k < 6; ++k) EXPECT_NEAR(info(k, k), 1.0 / (sr * sr), 1e-9 / (sr * sr));
  EXPECT_EQ((info - Matrix6d(info.diagonal().asDiagonal())).norm(), 0.0);
}

TEST(PoseGraphTest, OptimisingACopyLeavesTheOriginal) {
  const SquareDrive d = squareDrive(kYawBias, 7);
  PoseGraph original = graphOf(d);
  const int last = static_cast<int>(original.numNodes()) - 1;
  original.addEdge(last, 0, d.truth[last].inverse() * d.truth[0], loopInformation(), EdgeKind::kLoop);
  const int bad = addFalseLoop(&original);

  PoseGraph copy = original;
  const PoseGraphSummary s = copy.optimize();
  ASSERT_TRUE(s.ok) << s.message;
  EXPECT_GT(translationDistance(copy.pose(last), original.pose(last)), 0.1);  // the copy moved
  EXPECT_FALSE(copy.edges()[bad].enabled);

  ASSERT_EQ(original.numNodes(), d.chained.size());
  for (size_t k = 0; k < d.chained.size(); ++k) {
    EXPECT_EQ(original.pose(static_cast<int>(k)).matrix(), d.chained[k].matrix()) << k;
  }
  EXPECT_TRUE(original.edges()[bad].enabled);

  // A fixed node keeps its pose; setPose moves it only in that graph.
  PoseGraph fixed = original;
  fixed.setFixed(last);
  ASSERT_TRUE(fixed.optimize().ok);
  EXPECT_EQ(fixed.pose(last).matrix(), d.chained[last].matrix());
  EXPECT_TRUE(fixed.isFixed(0));
  fixed.setPose(3, SE3());
  EXPECT_EQ(original.pose(3).matrix(), d.chained[3].matrix());
}

}  // namespace
}  // namespace groundfusion
