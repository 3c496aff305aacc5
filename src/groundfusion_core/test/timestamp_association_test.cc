#include "groundfusion_core/io/timestamp_association.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>
#include <tuple>

namespace groundfusion {
namespace {

using Matches = std::vector<std::pair<size_t, size_t>>;

// The O(n m) reference: associate.py's rule written out directly.
Matches bruteForce(const std::vector<double>& a, const std::vector<double>& b, double max_dt) {
  std::vector<std::tuple<double, size_t, size_t>> c;
  for (size_t i = 0; i < a.size(); ++i) {
    for (size_t j = 0; j < b.size(); ++j) {
      const double d = std::abs(a[i] - b[j]);
      if (d <= max_dt) c.emplace_back(d, i, j);
    }
  }
  std::sort(c.begin(), c.end());
  std::vector<bool> ua(a.size()), ub(b.size());
  Matches m;
  for (const auto& [d, i, j] : c) {
    if (ua[i] || ub[j]) continue;
    ua[i] = ub[j] = true;
    m.emplace_back(i, j);
  }
  std::sort(m.begin(), m.end(),
            [&](const auto& x, const auto& y) { return a[x.first] < a[y.first]; });
  return m;
}

TEST(TimestampAssociationTest, ExactAndWithinTolerance) {
  const std::vector<double> a = {1.0, 2.0, 3.0};
  const std::vector<double> b = {1.0, 2.015, 3.03};
  const Matches m = associateTimestamps(a, b, 0.02);
  ASSERT_EQ(m.size(), 2u);
  EXPECT_EQ(m[0], std::make_pair(size_t{0}, size_t{0}));
  EXPECT_EQ(m[1], std::make_pair(size_t{1}, size_t{1}));
}

TEST(TimestampAssociationTest, OneToOneTakesTheSmallestDifferenceFirst) {
  // b[0] is 6 ms from a[0] and 4 ms from a[1]: a[1] gets it, a[0] stays unmatched
  // (a nearest-neighbour rule would give it to both).
  const Matches m = associateTimestamps({0.0, 0.010}, {0.006}, 0.02);
  ASSERT_EQ(m.size(), 1u);
  EXPECT_EQ(m[0].first, 1u);
  EXPECT_EQ(m[0].second, 0u);
  // With a second candidate a[0] takes the remaining one.
  const Matches m2 = associateTimestamps({0.0, 0.010}, {0.006, -0.015}, 0.02);
  ASSERT_EQ(m2.size(), 2u);
  EXPECT_EQ(m2[0], std::make_pair(size_t{0}, size_t{1}));
  EXPECT_EQ(m2[1], std::make_pair(size_t{1}, size_t{0}));
}

TEST(TimestampAssociationTest, OffsetShiftsTheSecondList) {
  const Matches none = associateTimestamps({10.0, 11.0}, {0.0, 1.0}, 0.01);
  EXPECT_TRUE(none.empty());
  const Matches m = associateTimestamps({10.0, 11.0}, {0.0, 1.0}, 0.01, 10.0);
  ASSERT_EQ(m.size(), 2u);
  EXPECT_EQ(m[1], std::make_pair(size_t{1}, size_t{1}));
}

TEST(TimestampAssociationTest, UnsortedInputGivesResultSortedByFirstList) {
  const Matches m = associateTimestamps({3.0, 1.0, 2.0}, {2.001, 0.999, 3.002}, 0.01);
  ASSERT_EQ(m.size(), 3u);
  EXPECT_EQ(m[0], std::make_pair(size_t{1}, size_t{1}));
  EXPECT_EQ(m[1], std::make_pair(size_t{2}, size_t{0}));
  EXPECT_EQ(m[2], std::make_pair(size_t{0}, size_t{2}));
}

TEST(TimestampAssociationTest, EmptyInputsAndBadTolerance) {
  EXPECT_TRUE(associateTimestamps({}, {1.0}, 0.1).empty());
  EXPECT_TRUE(associateTimestamps({1.0}, {}, 0.1).empty());
  EXPECT_THROW(associateTimestamps({1.0}, {1.0}, -0.1), std::invalid_argument);
  EXPECT_THROW(associateTimestamps({1.0}, {1.0}, NAN), std::invalid_argument);
  EXPECT_THROW(associateTimestamps({NAN}, {1.0}, 0.1), std::invalid_argument);
}

TEST(TimestampAssociationTest, MatchesBruteForceOnRandomStreams) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> jitter(-0.012, 0.012);
  std::bernoulli_distribution drop(0.15);
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<double> a, b;
    for (int k = 0; k < 300; ++k) {
      if (!drop(rng)) a.push_back(k / 30.0);
      if (!drop(rng)) b.push_back(k / 30.0 + 0.004 + jitter(rng));
    }
    std::sort(b.begin(), b.end());
    const double tol = 0.01 + 0.002 * trial;
    EXPECT_EQ(associateTimestamps(a, b, tol), bruteForce(a, b, tol)) << "trial " << trial;
  }
}

// Exhaustive reference for the ordered matching on small inputs: every
// order-preserving matching enumerated recursively.
void bestOrdered(const std::vector<double>& a, const std::vector<double>& b, double tol, size_t i,
                 size_t j0, long count, double cost, long* best_count, double* best_cost) {
  if (i == a.size()) {
    if (count > *best_count || (count == *best_count && cost < *best_cost - 1e-12)) {
      *best_count = count;
      *best_cost = cost;
    }
    return;
  }
  bestOrdered(a, b, tol, i + 1, j0, count, cost, best_count, best_cost);  // skip a[i]
  for (size_t j = j0; j < b.size(); ++j) {
    const double d = std::abs(a[i] - b[j]);
    if (d <= tol) bestOrdered(a, b, tol, i + 1, j + 1, count + 1, cost + d, best_count, best_cost);
  }
}

TEST(TimestampAssociationTest, OrderedKeepsCaptureCyclesTogether) {
  // Colour lagging depth by ~half a period: greedy steals partners, ordered
  // pairs frame i with frame i.
  std::vector<double> depth, rgb;
  for (int i = 0; i < 10; ++i) {
    depth.push_back(i / 30.0);
    rgb.push_back(i / 30.0 + (i % 2 ? 0.0165 : 0.0172));
  }
  const Matches m = associateTimestampsOrdered(depth, rgb, 0.02);
  ASSERT_EQ(m.size(), 10u);
  for (size_t k = 0; k < m.size(); ++k) EXPECT_EQ(m[k], std::make_pair(k, k));
  EXPECT_LT(associateTimestamps(depth, rgb, 0.02).size(), 10u);
}

TEST(TimestampAssociationTest, OrderedMatchesExhaustiveSearch) {
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int trial = 0; trial < 300; ++trial) {
    std::vector<double> a, b;
    const int na = 1 + trial % 7, nb = 1 + (trial / 7) % 7;
    for (int i = 0; i < na; ++i) a.push_back(0.1 * i + 0.03 * u(rng));
    for (int j = 0; j < nb; ++j) b.push_back(0.1 * j + 0.08 * u(rng));
    std::shuffle(b.begin(), b.end(), rng);  // unsorted input is allowed
    const double tol = 0.05;
    const Matches m = associateTimestampsOrdered(a, b, tol);
    std::vector<double> bs = b;
    std::sort(bs.begin(), bs.end());
    long best_count = -1;
    double best_cost = 0.0;
    bestOrdered(a, bs, tol, 0, 0, 0, 0.0, &best_count, &best_cost);
    ASSERT_EQ(static_cast<long>(m.size()), best_count) << "trial " << trial;
    double cost = 0.0;
    for (size_t k = 0; k < m.size(); ++k) {
      cost += std::abs(a[m[k].first] - b[m[k].second]);
      EXPECT_LE(std::abs(a[m[k].first] - b[m[k].second]), tol);
      if (k > 0) {
        EXPECT_LT(a[m[k - 1].first], a[m[k].first]);
        EXPECT_LT(b[m[k - 1].second], b[m[k].second]);
      }
    }
    EXPECT_NEAR(cost, best_cost, 1e-9) << "trial " << trial;
  }
  EXPECT_TRUE(associateTimestampsOrdered({}, {1.0}, 0.1).empty());
  EXPECT_THROW(associateTimestampsOrdered({1.0}, {1.0}, -1.0), std::invalid_argument);
}

}  // namespace
}  // namespace groundfusion
