// One-to-one association of two lists of timestamps, as TUM's associate.py:
// every pair (i, j) with |a[i] - (b[j] + offset_b_s)| <= max_dt_s is a
// candidate; candidates are taken greedily by increasing time difference (ties
// by i, then j), skipping any whose i or j is already used. The result is
// sorted by a[i]. Candidates are found with a sliding window over the sorted
// lists, so the cost is O((n + m) log(n + m) + k log k) for k candidates.
// Inputs need not be sorted. Pure and thread-safe; seconds throughout.
#pragma once

#include <cstddef>
#include <utility>
#include <vector>

namespace groundfusion {

/// Index pairs (i into a, j into b), sorted by a[i].
/// Throws std::invalid_argument if max_dt_s is negative or not finite.
std::vector<std::pair<size_t, size_t>> associateTimestamps(const std::vector<double>& a,
                                                           const std::vector<double>& b,
                                                           double max_dt_s,
                                                           double offset_b_s = 0.0);

/// Order-preserving one-to-one association: among all matchings in which the
/// pairs keep the temporal order of both lists (i1 < i2 <=> j1 < j2) and every
/// |a[i] - (b[j] + offset_b_s)| <= max_dt_s, the one with the most pairs, ties
/// broken by the smallest sum of |dt|. This is the natural pairing of two
/// streams of one sensor (each colour frame with the depth frame of its
/// capture cycle) where the greedy rule above breaks chains whenever the lag is
/// close to half a frame period. Dynamic programming over the candidates,
/// O(k log k) for k candidates. Inputs need not be sorted; result sorted by a[i].
std::vector<std::pair<size_t, size_t>> associateTimestampsOrdered(const std::vector<double>& a,
                                                                  const std::vector<double>& b,
                                                                  double max_dt_s,
                                                                  double offset_b_s = 0.0);

}  // namespace groundfusion
