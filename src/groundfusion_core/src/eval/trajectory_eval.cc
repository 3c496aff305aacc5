#include "groundfusion_core/eval/trajectory_eval.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>
#include <stdexcept>

#include "groundfusion_core/io/timestamp_association.h"

namespace groundfusion {
namespace {

constexpr double kRadToDeg = 180.0 / M_PI;

std::string num(double v) {
  std::ostringstream s;
  s.precision(9);
  s << v;
  return s.str();
}

std::vector<double> stamps(const std::vector<StampedPose>& poses) {
  std::vector<double> t(poses.size());
  for (size_t i = 0; i < poses.size(); ++i) t[i] = poses[i].t;
  return t;
}

// evo's sync.matching_time_indices for sorted stamps_2: for each stamp of the
// first list, the nearest of the second within max_diff (upper neighbour on
// strict preference, lower neighbour on ties).
std::vector<std::pair<size_t, size_t>> evoMatchingIndices(const std::vector<double>& stamps_1,
                                                          std::vector<double> stamps_2,
                                                          double max_diff, double offset_2) {
  std::vector<std::pair<size_t, size_t>> out;
  if (stamps_2.empty()) return out;
  for (double& s : stamps_2) s += offset_2;
  for (size_t i1 = 0; i1 < stamps_1.size(); ++i1) {
    const double s1 = stamps_1[i1];
    if (s1 < stamps_2.front() - max_diff || s1 > stamps_2.back() + max_diff) continue;
    size_t i2 = std::upper_bound(stamps_2.begin(), stamps_2.end(), s1) - stamps_2.begin();
    if (i2 >= stamps_2.size()) i2 = stamps_2.size() - 1;
    const double diff_ub = stamps_2[i2] - s1;
    const double diff_lb = i2 > 0 ? s1 - stamps_2[i2 - 1] : INFINITY;
    if (diff_ub <= max_diff && diff_ub < diff_lb) {
      out.emplace_back(i1, i2);
    } else if (diff_lb <= max_diff && diff_lb <= diff_ub) {
      out.emplace_back(i1, i2 - 1);
    }
  }
  return out;
}

void checkSameSize(const std::vector<StampedPose>& reference,
                   const std::vector<StampedPose>& estimate, const char* who) {
  if (reference.size() != estimate.size()) {
    throw std::invalid_argument(std::string(who) + ": reference has " +
                                std::to_string(reference.size()) + " poses but estimate has " +
                                std::to_string(estimate.size()) + " (associate them first)");
  }
}

}  // namespace

AssociatedTrajectories associateTrajectories(const std::vector<StampedPose>& reference,
                                             const std::vector<StampedPose>& estimate,
                                             const AssociationConfig& config) {
  if (!(config.max_dt_s >= 0.0) || !std::isfinite(config.max_dt_s)) {
    throw std::invalid_argument("associateTrajectories: max_dt_s must be finite and >= 0, got " +
                                num(config.max_dt_s));
  }
  const std::vector<double> ref_t = stamps(reference);
  const std::vector<double> est_t = stamps(estimate);
  std::vector<std::pair<size_t, size_t>> matches;  // (reference, estimate)
  if (config.one_to_one) {
    matches = associateTimestamps(ref_t, est_t, config.max_dt_s, config.offset_s);
  } else {
    if (!std::is_sorted(ref_t.begin(), ref_t.end()) ||
        !std::is_sorted(est_t.begin(), est_t.end())) {
      throw std::invalid_argument(
          "associateTrajectories: evo-style association needs time-sorted trajectories");
    }
    const bool estimate_longer = estimate.size() > reference.size();
    if (estimate_longer) {
      matches = evoMatchingIndices(ref_t, est_t, config.max_dt_s, config.offset_s);
    } else {
      for (const auto& [ie, ir] :
           evoMatchingIndices(est_t, ref_t, config.max_dt_s, -config.offset_s)) {
        matches.emplace_back(ir, ie);
      }
      std::stable_sort(matches.begin(), matches.end(),
                       [](const auto& a, const auto& b) { return a.first < b.first; });
    }
  }
  AssociatedTrajectories out;
  for (const auto& [ir, ie] : matches) {
    out.reference.push_back(reference[ir]);
    out.estimate.push_back(estimate[ie]);
    out.reference_index.push_back(ir);
    out.estimate_index.push_back(ie);
  }
  return out;
}

ErrorStatistics computeStatistics(const std::vector<double>& values) {
  if (values.empty()) throw std::invalid_argument("computeStatistics: no values");
  ErrorStatistics s;
  const double n = static_cast<double>(values.size());
  s.count = values.size();
  double sum = 0.0, sum_sq = 0.0;
  for (double v : values) {
    sum += v;
    sum_sq += v * v;
  }
  s.mean = sum / n;
  s.rmse = std::sqrt(sum_sq / n);
  double var = 0.0;
  for (double v : values) var += (v - s.mean) * (v - s.mean);
  s.stddev = std::sqrt(var / n);
  std::vector<double> sorted = values;
  std::sort(sorted.begin(), sorted.end());
  s.min = sorted.front();
  s.max = sorted.back();
  const size_t mid = sorted.size() / 2;
  s.median = sorted.size() % 2 ? sorted[mid] : 0.5 * (sorted[mid - 1] + sorted[mid]);
  return s;
}

std::string toString(AlignmentType type) {
  switch (type) {
    case AlignmentType::kNone:
      return "none";
    case AlignmentType::kSE3:
      return "se3";
    case AlignmentType::kSim3:
      return "sim3";
  }
  return "?";
}

std::vector<StampedPose> applyTransform(const Sim3Transform& transform,
                                        const std::vector<StampedPose>& poses) {
  std::vector<StampedPose> out;
  out.reserve(poses.size());
  for (const StampedPose& p : poses) out.push_back({p.t, transform.apply(p.T)});
  return out;
}

AteResult computeAte(const std::vector<StampedPose>& reference,
                     const std::vector<StampedPose>& estimate, const AteConfig& config) {
  checkSameSize(reference, estimate, "computeAte");
  if (reference.empty()) throw std::invalid_argument("computeAte: no associated poses");
  AteResult result;
  if (config.alignment != AlignmentType::kNone) {
    std::vector<Eigen::Vector3d> src, dst;
    src.reserve(estimate.size());
    dst.reserve(reference.size());
    for (size_t i = 0; i < estimate.size(); ++i) {
      src.push_back(estimate[i].T.translation());
      dst.push_back(reference[i].T.translation());
    }
    result.alignment = umeyamaAlignment(src, dst, config.alignment == AlignmentType::kSim3);
  }
  const size_t n = reference.size();
  result.translation_errors_m.resize(n);
  result.rotation_errors_deg.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const SE3 P = result.alignment.apply(estimate[i].T);
    const SE3& Q = reference[i].T;
    result.translation_errors_m[i] = (Q.translation() - P.translation()).norm();
    result.rotation_errors_deg[i] = rotationDistance(Q, P) * kRadToDeg;
  }
  result.translation_m = computeStatistics(result.translation_errors_m);
  result.rotation_deg = computeStatistics(result.rotation_errors_deg);
  return result;
}

AteResult computeAte(const AssociatedTrajectories& associated, const AteConfig& config) {
  return computeAte(associated.reference, associated.estimate, config);
}

std::string toString(RpeDeltaUnit unit) {
  switch (unit) {
    case RpeDeltaUnit::kFrames:
      return "frames";
    case RpeDeltaUnit::kSeconds:
      return "seconds";
    case RpeDeltaUnit::kMeters:
      return "meters";
  }
  return "?";
}

RpeDeltaUnit parseRpeDeltaUnit(const std::string& text) {
  if (text == "frames" || text == "f") return RpeDeltaUnit::kFrames;
  if (text == "seconds" || text == "s") return RpeDeltaUnit::kSeconds;
  if (text == "meters" || text == "metres" || text == "m") return RpeDeltaUnit::kMeters;
  throw std::invalid_argument("unknown RPE delta unit '" + text +
                              "', expected frames, seconds or meters");
}

std::vector<double> accumulatedDistances(const std::vector<StampedPose>& poses) {
  std::vector<double> d(poses.size(), 0.0);
  for (size_t i = 1; i < poses.size(); ++i) {
    d[i] = d[i - 1] + (poses[i].T.translation() - poses[i - 1].T.translation()).norm();
  }
  return d;
}

std::vector<std::pair<size_t, size_t>> rpePairs(const std::vector<StampedPose>& poses,
                                                const RpeConfig& config) {
  const double delta = config.delta;
  if (!(delta > 0.0) || !std::isfinite(delta)) {
    throw std::invalid_argument("RPE delta must be finite and > 0, got " + num(delta));
  }
  if (!(config.rel_delta_tol >= 0.0)) {
    throw std::invalid_argument("RPE rel_delta_tol must be >= 0, got " + num(config.rel_delta_tol));
  }
  const size_t n = poses.size();
  std::vector<std::pair<size_t, size_t>> pairs;
  if (n < 2) return pairs;
  const double tol = delta * config.rel_delta_tol;

  switch (config.delta_unit) {
    case RpeDeltaUnit::kFrames: {
      if (delta != std::floor(delta)) {
        throw std::invalid_argument("RPE delta in frames must be an integer, got " + num(delta));
      }
      const size_t d = static_cast<size_t>(delta);
      if (config.all_pairs) {
        for (size_t i = 0; i + d < n; ++i) pairs.emplace_back(i, i + d);
      } else {
        for (size_t i = 0; i + d < n; i += d) pairs.emplace_back(i, i + d);
      }
      break;
    }
    case RpeDeltaUnit::kMeters: {
      const std::vector<double> dist = accumulatedDistances(poses);
      if (config.all_pairs) {
        for (size_t i = 0; i + 1 < n; ++i) {
          size_t best = i + 1;
          double best_err = std::abs(dist[i + 1] - dist[i] - delta);
          for (size_t j = i + 2; j < n; ++j) {
            const double err = std::abs(dist[j] - dist[i] - delta);
            if (err < best_err) {
              best_err = err;
              best = j;
            }
          }
          if (best_err <= tol) pairs.emplace_back(i, best);
        }
      } else {
        // As evo's filter_pairs_by_path: per-step sums, reset at each start.
        size_t start = 0;
        double path = 0.0;
        for (size_t i = 1; i < n; ++i) {
          path += (poses[i].T.translation() - poses[i - 1].T.translation()).norm();
          if (path >= delta) {
            pairs.emplace_back(start, i);
            start = i;
            path = 0.0;
          }
        }
      }
      break;
    }
    case RpeDeltaUnit::kSeconds: {
      const std::vector<double> t = stamps(poses);
      // The j > i nearest to t_i + delta (earlier one on ties), and the first
      // index at or after t_i + delta.
      auto nearest = [&](size_t i, size_t* first_after) {
        const double target = t[i] + delta;
        const size_t lb = std::lower_bound(t.begin() + i + 1, t.end(), target) - t.begin();
        *first_after = lb;
        size_t best = n;
        if (lb < n) best = lb;
        if (lb > i + 1 && (best == n || target - t[lb - 1] <= t[lb] - target)) best = lb - 1;
        return best;
      };
      if (config.all_pairs) {
        for (size_t i = 0; i + 1 < n; ++i) {
          size_t first_after = 0;
          const size_t j = nearest(i, &first_after);
          if (j < n && std::abs(t[j] - t[i] - delta) <= tol) pairs.emplace_back(i, j);
        }
      } else {
        size_t i = 0;
        while (i + 1 < n) {
          size_t first_after = 0;
          const size_t j = nearest(i, &first_after);
          if (j < n && std::abs(t[j] - t[i] - delta) <= tol) {
            pairs.emplace_back(i, j);
            i = j;
          } else {
            i = first_after;
          }
        }
      }
      break;
    }
  }
  return pairs;
}

RpeResult computeRpe(const std::vector<StampedPose>& reference,
                     const std::vector<StampedPose>& estimate, const RpeConfig& config) {
  checkSameSize(reference, estimate, "computeRpe");
  RpeResult r;
  r.pairs = rpePairs(config.pairs_from_reference ? reference : estimate, config);
  if (r.pairs.empty()) {
    throw std::invalid_argument("RPE: delta = " + num(config.delta) + " " +
                                toString(config.delta_unit) + " gives no pose pair among " +
                                std::to_string(reference.size()) +
                                " poses; try a smaller delta or a larger tolerance");
  }
  const std::vector<double> ref_dist = accumulatedDistances(reference);
  std::vector<double> drift;
  for (const auto& [i, j] : r.pairs) {
    const SE3 Q_rel = reference[i].T.inverse() * reference[j].T;
    const SE3 P_rel = estimate[i].T.inverse() * estimate[j].T;
    const SE3 E = Q_rel.inverse() * P_rel;
    const double trans = E.translation().norm();
    const double path = ref_dist[j] - ref_dist[i];
    r.translation_errors_m.push_back(trans);
    r.rotation_errors_deg.push_back(E.angle() * kRadToDeg);
    r.path_lengths_m.push_back(path);
    if (path > 0.0) drift.push_back(100.0 * trans / path);
  }
  r.translation_m = computeStatistics(r.translation_errors_m);
  r.rotation_deg = computeStatistics(r.rotation_errors_deg);
  if (!drift.empty()) r.drift_percent = computeStatistics(drift);
  return r;
}

}  // namespace groundfusion
