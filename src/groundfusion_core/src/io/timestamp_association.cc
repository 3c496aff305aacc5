#include "groundfusion_core/io/timestamp_association.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <string>
#include <tuple>

namespace groundfusion {
namespace {

std::vector<size_t> sortedOrder(const std::vector<double>& v) {
  std::vector<size_t> order(v.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](size_t i, size_t j) { return v[i] < v[j]; });
  return order;
}

}  // namespace

std::vector<std::pair<size_t, size_t>> associateTimestamps(const std::vector<double>& a,
                                                           const std::vector<double>& b,
                                                           double max_dt_s, double offset_b_s) {
  if (!(max_dt_s >= 0.0) || !std::isfinite(max_dt_s)) {
    throw std::invalid_argument("associateTimestamps: max_dt_s must be finite and >= 0, got " +
                                std::to_string(max_dt_s));
  }
  if (!std::isfinite(offset_b_s)) {
    throw std::invalid_argument("associateTimestamps: offset_b_s is not finite");
  }
  for (size_t i = 0; i < a.size(); ++i) {
    if (!std::isfinite(a[i])) {
      throw std::invalid_argument("associateTimestamps: a[" + std::to_string(i) +
                                  "] is not finite");
    }
  }
  std::vector<double> b_shifted(b.size());
  for (size_t j = 0; j < b.size(); ++j) {
    if (!std::isfinite(b[j])) {
      throw std::invalid_argument("associateTimestamps: b[" + std::to_string(j) +
                                  "] is not finite");
    }
    b_shifted[j] = b[j] + offset_b_s;
  }
  const std::vector<size_t> order_a = sortedOrder(a);
  const std::vector<size_t> order_b = sortedOrder(b_shifted);

  // Candidates within the tolerance, by a sliding window over sorted b.
  struct Candidate {
    double dt;
    size_t i, j;
  };
  std::vector<Candidate> candidates;
  size_t window_begin = 0;
  for (size_t ia : order_a) {
    const double ta = a[ia];
    while (window_begin < order_b.size() && b_shifted[order_b[window_begin]] < ta - max_dt_s) {
      ++window_begin;
    }
    for (size_t k = window_begin; k < order_b.size(); ++k) {
      const size_t jb = order_b[k];
      const double dt = std::abs(ta - b_shifted[jb]);
      if (b_shifted[jb] > ta + max_dt_s) break;
      if (dt <= max_dt_s) candidates.push_back({dt, ia, jb});
    }
  }
  std::sort(candidates.begin(), candidates.end(), [](const Candidate& x, const Candidate& y) {
    return std::tie(x.dt, x.i, x.j) < std::tie(y.dt, y.i, y.j);
  });

  std::vector<char> used_a(a.size(), 0), used_b(b.size(), 0);
  std::vector<std::pair<size_t, size_t>> matches;
  for (const Candidate& c : candidates) {
    if (used_a[c.i] || used_b[c.j]) continue;
    used_a[c.i] = used_b[c.j] = 1;
    matches.emplace_back(c.i, c.j);
  }
  std::sort(matches.begin(), matches.end(),
            [&](const std::pair<size_t, size_t>& x, const std::pair<size_t, size_t>& y) {
              return std::tie(a[x.first], x.first) < std::tie(a[y.first], y.first);
            });
  return matches;
}

std::vector<std::pair<size_t, size_t>> associateTimestampsOrdered(const std::vector<double>& a,
                                                                  const std::vector<double>& b,
                                                                  double max_dt_s,
                                                                  double offset_b_s) {
  if (!(max_dt_s >= 0.0) || !std::isfinite(max_dt_s)) {
    throw std::invalid_argument("associateTimestampsOrdered: max_dt_s must be finite and >= 0");
  }
  std::vector<size_t> oa(a.size()), ob(b.size());
  for (size_t i = 0; i < oa.size(); ++i) oa[i] = i;
  for (size_t j = 0; j < ob.size(); ++j) ob[j] = j;
  std::stable_sort(oa.begin(), oa.end(), [&](size_t x, size_t y) { return a[x] < a[y]; });
  std::stable_sort(ob.begin(), ob.end(), [&](size_t x, size_t y) { return b[x] < b[y]; });

  // Score of a partial matching: more pairs first, then less total |dt|.
  struct Score {
    long count = 0;
    double cost = 0.0;
    bool betterThan(const Score& o) const {
      return count != o.count ? count > o.count : cost < o.cost - 1e-15;
    }
  };
  // Matches form a persistent linked list: node = (sorted i, sorted j, parent).
  struct Node {
    size_t i, j;
    long parent;
  };
  std::vector<Node> nodes;
  // Pareto front of states keyed by the last used sorted-b index: scores
  // strictly improve with the key, so the best state usable before b index k
  // is the one with the largest key < k.
  struct State {
    long last_j;
    Score score;
    long node;
  };
  std::vector<State> front{{-1, Score(), -1}};
  size_t window = 0;
  for (size_t ia = 0; ia < oa.size(); ++ia) {
    const double ta = a[oa[ia]];
    while (window < ob.size() && b[ob[window]] + offset_b_s < ta - max_dt_s) ++window;
    std::vector<State> added;
    for (size_t k = window; k < ob.size(); ++k) {
      const double tb = b[ob[k]] + offset_b_s;
      if (tb > ta + max_dt_s) break;
      // Best state with last_j < k (front is sorted by last_j).
      auto it = std::lower_bound(front.begin(), front.end(), static_cast<long>(k),
                                 [](const State& s, long key) { return s.last_j < key; });
      if (it == front.begin()) continue;
      const State& prev = *std::prev(it);
      Score sc = prev.score;
      sc.count += 1;
      sc.cost += std::abs(ta - tb);
      nodes.push_back({ia, k, prev.node});
      added.push_back({static_cast<long>(k), sc, static_cast<long>(nodes.size() - 1)});
    }
    if (added.empty()) continue;
    // Merge (skipping a[ia] keeps every old state), then keep the Pareto front.
    std::vector<State> merged;
    merged.reserve(front.size() + added.size());
    std::merge(front.begin(), front.end(), added.begin(), added.end(), std::back_inserter(merged),
               [](const State& x, const State& y) { return x.last_j < y.last_j; });
    front.clear();
    for (const State& s : merged) {
      if (!front.empty() && front.back().last_j == s.last_j) {
        if (s.score.betterThan(front.back().score)) front.back() = s;
        continue;
      }
      if (front.empty() || s.score.betterThan(front.back().score)) front.push_back(s);
    }
    // Removing dominated entries after a replacement keeps scores increasing.
    std::vector<State> clean;
    for (const State& s : front) {
      if (clean.empty() || s.score.betterThan(clean.back().score)) clean.push_back(s);
    }
    front.swap(clean);
  }
  std::vector<std::pair<size_t, size_t>> matches;
  for (long n = front.back().node; n >= 0; n = nodes[n].parent) {
    matches.emplace_back(oa[nodes[n].i], ob[nodes[n].j]);
  }
  std::reverse(matches.begin(), matches.end());
  return matches;
}

}  // namespace groundfusion
