#include "groundfusion_core/motion/pattern_planner.h"

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <functional>
#include <limits>
#include <map>
#include <opencv2/imgproc.hpp>
#include <queue>
#include <stdexcept>
#include <unordered_map>
#include <utility>

namespace groundfusion {

namespace {

constexpr double kSqrt2 = 1.41421356237309504880;
constexpr double kEps = 1e-9;

[[noreturn]] void bad(const std::string& what) { throw std::invalid_argument(what); }

__attribute__((format(printf, 1, 2))) std::string strprintf(const char* fmt, ...) {
  char buf[512];
  va_list args;
  va_start(args, fmt);
  std::vsnprintf(buf, sizeof(buf), fmt, args);
  va_end(args);
  return buf;
}

void finite(double v, const char* name) {
  if (!std::isfinite(v)) bad(strprintf("%s must be finite, got %g", name, v));
}
void positive(double v, const char* name) {
  if (!(v > 0.0) || !std::isfinite(v)) bad(strprintf("%s must be > 0, got %g", name, v));
}
void nonNegative(double v, const char* name) {
  if (!(v >= 0.0) || !std::isfinite(v)) bad(strprintf("%s must be >= 0, got %g", name, v));
}
/// A requested speed or acceleration within the base's limit.
void withinBase(double v, const char* name, double limit, const char* limit_name) {
  positive(v, name);
  if (v > limit)
    bad(strprintf("pattern planner %s = %g exceeds the base's limit %s = %g", name, v, limit_name,
                  limit));
}

double wrap(double a) { return std::atan2(std::sin(a), std::cos(a)); }

/// Duration of an ideal trapezoidal (or triangular) profile over `d`.
double trapezoid(double d, double v, double a) {
  if (d <= 0.0) return 0.0;
  return d >= v * v / a ? d / v + v / a : 2.0 * std::sqrt(d / a);
}

/// Calls f(planning-frame point, segment index) along the segments chained
/// from `start`: the start (index -1), then every `step` or closer along each
/// forward, arc and goto leg up to its end. A turn or a wait stays on the
/// point where the leg before it ended (the round base sweeps only its disc).
void samplePath(const std::vector<DriveSegment>& segments, const DrivePose2& start, double step,
                const std::function<void(const Eigen::Vector2d&, int)>& f) {
  const std::vector<DrivePose2> poses = chainSegments(segments, start);
  f(Eigen::Vector2d(start.x, start.y), -1);
  DrivePose2 s = start;
  for (size_t k = 0; k < segments.size(); ++k) {
    const DriveSegment& seg = segments[k];
    const DrivePose2& g = poses[k];
    const int index = static_cast<int>(k);
    if (seg.type == DriveSegment::Type::kForward || seg.type == DriveSegment::Type::kGoto) {
      const Eigen::Vector2d a(s.x, s.y), b(g.x, g.y);
      const int n = std::max(1, static_cast<int>(std::ceil((b - a).norm() / step)));
      for (int m = 1; m <= n; ++m) f(a + (b - a) * (static_cast<double>(m) / n), index);
    } else if (seg.type == DriveSegment::Type::kArc) {
      const double side = seg.angle_rad < 0 ? -1.0 : 1.0;
      const Eigen::Vector2d c(s.x - side * seg.radius_m * std::sin(s.yaw),
                              s.y + side * seg.radius_m * std::cos(s.yaw));
      const double a0 = std::atan2(s.y - c.y(), s.x - c.x());
      const int n =
          std::max(1, static_cast<int>(std::ceil(std::abs(seg.radius_m * seg.angle_rad) / step)));
      for (int m = 1; m <= n; ++m) {
        const double a = a0 + seg.angle_rad * m / n;
        f(c + seg.radius_m * Eigen::Vector2d(std::cos(a), std::sin(a)), index);
      }
    }
    s = g;
  }
}

// The grid's free space in the grid's own axes ("local" coordinates, metres
// from cell (0, 0)'s corner): clearance lower bounds and the eroded cells.
class FreeSpace {
 public:
  FreeSpace(const PlanningGrid& grid, const PatternPlannerConfig& config)
      : grid_(grid),
        res_(grid.resolution_m),
        step_(0.5 * grid.resolution_m),
        required_(config.safety_margin_m + 0.25 * grid.resolution_m) {
    // Obstacles (0) and free cells (255), padded by a ring of obstacle: the
    // outside of the grid.
    cv::Mat free_padded(grid.height + 2, grid.width + 2, CV_8UC1, cv::Scalar(0));
    for (int j = 0; j < grid.height; ++j) {
      for (int i = 0; i < grid.width; ++i) {
        const int v = grid.data[static_cast<size_t>(j) * grid.width + i];
        if (v >= 0 && v < config.free_threshold) {
          free_padded.at<uint8_t>(j + 1, i + 1) = 255;
          ++free_cells_;
        }
      }
    }
    cv::distanceTransform(free_padded, dist_, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
    // Every point of an eroded cell is within half a diagonal of its centre.
    eroded_.assign(static_cast<size_t>(grid.width) * grid.height, 0);
    for (int j = 0; j < grid.height; ++j) {
      for (int i = 0; i < grid.width; ++i) {
        if ((dist_.at<float>(j + 1, i + 1) - kSqrt2) * res_ >= required_) {
          eroded_[static_cast<size_t>(j) * grid.width + i] = 1;
          ++eroded_cells_;
        }
      }
    }
  }

  int width() const { return grid_.width; }
  int height() const { return grid_.height; }
  double resolution() const { return res_; }
  /// Sampling step along a leg, and the clearance each sample needs so that
  /// every point between samples keeps the margin (1-Lipschitz).
  double step() const { return step_; }
  double required() const { return required_; }
  int freeCells() const { return free_cells_; }
  int erodedCells() const { return eroded_cells_; }

  Eigen::Vector2d toLocal(const Eigen::Vector2d& p) const {
    const double c = std::cos(grid_.origin_yaw_rad), s = std::sin(grid_.origin_yaw_rad);
    const Eigen::Vector2d d = p - Eigen::Vector2d(grid_.origin_x_m, grid_.origin_y_m);
    return Eigen::Vector2d(c * d.x() + s * d.y(), -s * d.x() + c * d.y());
  }
  Eigen::Vector2d toPlanning(const Eigen::Vector2d& q) const {
    const double c = std::cos(grid_.origin_yaw_rad), s = std::sin(grid_.origin_yaw_rad);
    return Eigen::Vector2d(grid_.origin_x_m + c * q.x() - s * q.y(),
                           grid_.origin_y_m + s * q.x() + c * q.y());
  }
  double yawOffset() const { return grid_.origin_yaw_rad; }

  /// A lower bound of the distance (m) from a local point to the nearest
  /// obstacle square: the centres' distance field is 1-Lipschitz, known
  /// exactly at the four nearest centres, and a square reaches half a
  /// diagonal past its centre. 0 outside the grid.
  double clearance(const Eigen::Vector2d& q) const {
    const double u = q.x() / res_ - 0.5, v = q.y() / res_ - 0.5;
    if (!(u >= -0.5 && u < grid_.width - 0.5 && v >= -0.5 && v < grid_.height - 0.5)) return 0.0;
    const int i0 = static_cast<int>(std::floor(u)), j0 = static_cast<int>(std::floor(v));
    double best = -std::numeric_limits<double>::infinity();
    for (int j = j0; j <= j0 + 1; ++j) {
      for (int i = i0; i <= i0 + 1; ++i) {
        // dist_ is padded: cell (i, j) at (j + 1, i + 1), the ring at -1 and width / height.
        const double d = dist_.at<float>(j + 1, i + 1);
        best = std::max(best, d - std::hypot(u - i, v - j));
      }
    }
    return (best - 0.5 * kSqrt2) * res_;
  }
  bool safe(const Eigen::Vector2d& q) const { return clearance(q) >= required_ - kEps; }
  /// Every sample of the straight leg a-b is safe.
  bool legSafe(const Eigen::Vector2d& a, const Eigen::Vector2d& b) const {
    const int n = std::max(1, static_cast<int>(std::ceil((b - a).norm() / step_)));
    for (int m = 0; m <= n; ++m) {
      if (!safe(a + (b - a) * (static_cast<double>(m) / n))) return false;
    }
    return true;
  }

  /// The cell of a local point, -1 outside the grid.
  int cellOf(const Eigen::Vector2d& q) const {
    const double u = q.x() / res_, v = q.y() / res_;
    if (!(u >= 0.0 && u < grid_.width && v >= 0.0 && v < grid_.height)) return -1;
    return static_cast<int>(v) * grid_.width + static_cast<int>(u);
  }
  Eigen::Vector2d centre(int cell) const {
    return Eigen::Vector2d((cell % grid_.width + 0.5) * res_, (cell / grid_.width + 0.5) * res_);
  }
  bool eroded(int cell) const { return cell >= 0 && eroded_[static_cast<size_t>(cell)] != 0; }
  bool free(int i, int j) const { return dist_.at<float>(j + 1, i + 1) > 0.0f; }

  /// The bounding box of the eroded cells' centres; false when there are none.
  bool erodedBounds(Eigen::Vector2d* lo, Eigen::Vector2d* hi) const {
    if (eroded_cells_ == 0) return false;
    *lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
    *hi = -*lo;
    for (int cell = 0; cell < grid_.width * grid_.height; ++cell) {
      if (!eroded(cell)) continue;
      *lo = lo->cwiseMin(centre(cell));
      *hi = hi->cwiseMax(centre(cell));
    }
    return true;
  }

 private:
  const PlanningGrid& grid_;
  double res_, step_, required_;
  cv::Mat dist_;  // CV_32F, padded: each centre's distance to the nearest obstacle centre, cells
  std::vector<uint8_t> eroded_;
  int free_cells_ = 0, eroded_cells_ = 0;
};

// Shortest 8-connected paths through the eroded cells (Dijkstra, metres).
class PathSearch {
 public:
  explicit PathSearch(const FreeSpace& space)
      : space_(space),
        dist_(static_cast<size_t>(space.width()) * space.height()),
        parent_(dist_.size()) {}

  /// Settles the cells from `source` in order of distance, calling
  /// visit(cell, distance) on each until it returns true.
  void run(int source, const std::function<bool(int, double)>& visit) {
    std::fill(dist_.begin(), dist_.end(), std::numeric_limits<double>::infinity());
    std::fill(parent_.begin(), parent_.end(), -1);
    using Item = std::pair<double, int>;
    std::priority_queue<Item, std::vector<Item>, std::greater<Item>> open;
    dist_[static_cast<size_t>(source)] = 0.0;
    open.push({0.0, source});
    const int w = space_.width(), h = space_.height();
    const double res = space_.resolution();
    while (!open.empty()) {
      const auto [d, cell] = open.top();
      open.pop();
      if (d > dist_[static_cast<size_t>(cell)]) continue;
      if (visit(cell, d)) return;
      const int ci = cell % w, cj = cell / w;
      for (int dj = -1; dj <= 1; ++dj) {
        for (int di = -1; di <= 1; ++di) {
          const int ni = ci + di, nj = cj + dj;
          if ((di == 0 && dj == 0) || ni < 0 || nj < 0 || ni >= w || nj >= h) continue;
          const int next = nj * w + ni;
          if (!space_.eroded(next)) continue;
          const double nd = d + (di != 0 && dj != 0 ? kSqrt2 : 1.0) * res;
          if (nd < dist_[static_cast<size_t>(next)]) {
            dist_[static_cast<size_t>(next)] = nd;
            parent_[static_cast<size_t>(next)] = cell;
            open.push({nd, next});
          }
        }
      }
    }
  }

  /// The cells from the last run's source to a settled cell.
  std::vector<int> path(int target) const {
    std::vector<int> cells;
    for (int c = target; c >= 0; c = parent_[static_cast<size_t>(c)]) cells.push_back(c);
    std::reverse(cells.begin(), cells.end());
    return cells;
  }

 private:
  const FreeSpace& space_;
  std::vector<double> dist_;
  std::vector<int> parent_;
};

/// Drops the vertices of a safe polyline that a straight safe leg can skip.
std::vector<Eigen::Vector2d> shortcut(const FreeSpace& space,
                                      const std::vector<Eigen::Vector2d>& pts) {
  std::vector<Eigen::Vector2d> out{pts.front()};
  size_t i = 0;
  while (i + 1 < pts.size()) {
    size_t j = i + 1;
    while (j + 1 < pts.size() && space.legSafe(pts[i], pts[j + 1])) ++j;
    out.push_back(pts[j]);
    i = j;
  }
  return out;
}

// Spots or loops on a lattice centred in a box: element (i, j) at
// first + (i, j) .* stride, `size` the element's extent.
struct Lattice {
  int nx = 0, ny = 0;
  Eigen::Vector2d first{0.0, 0.0}, stride{0.0, 0.0}, size{0.0, 0.0};
  bool flip_x = false, flip_y = false;  // the boustrophedon starts at the corner nearest the start

  /// As many elements as fit in [lo, hi] (which must hold one), centred.
  Lattice(const Eigen::Vector2d& lo, const Eigen::Vector2d& hi, const Eigen::Vector2d& element_size,
          const Eigen::Vector2d& element_stride, const Eigen::Vector2d& start)
      : stride(element_stride), size(element_size) {
    const Eigen::Vector2d span = hi - lo;
    nx = static_cast<int>(std::floor((span.x() - size.x()) / stride.x() + kEps)) + 1;
    ny = static_cast<int>(std::floor((span.y() - size.y()) / stride.y() + kEps)) + 1;
    const Eigen::Vector2d used =
        size + Eigen::Vector2d((nx - 1) * stride.x(), (ny - 1) * stride.y());
    first = lo + 0.5 * (span - used);
    const Eigen::Vector2d middle = first + 0.5 * used;
    flip_x = start.x() > middle.x();
    flip_y = start.y() > middle.y();
  }
  Eigen::Vector2d at(int i, int j) const {
    return first + Eigen::Vector2d(i * stride.x(), j * stride.y());
  }
  /// Rows along x, every other one reversed.
  int rank(int i, int j) const {
    const int ii = flip_x ? nx - 1 - i : i, jj = flip_y ? ny - 1 - j : j;
    return jj * nx + (jj % 2 == 0 ? ii : nx - 1 - ii);
  }
};

struct Candidate {
  int i = 0, j = 0, rank = 0;
  /// Where it can be entered (local): the spot, or the loop's corners
  /// counter-clockwise from its lower-left one.
  std::vector<Eigen::Vector2d> entries;
  bool done = false;
};

// The segments as they are planned, with the nominal pose (local).
struct Builder {
  const PatternPlannerConfig& config;
  Eigen::Vector2d pos;
  double yaw;
  std::vector<DriveSegment> segments;
  std::vector<Eigen::Vector2d> waypoints;  // local
  std::vector<PlannedStop> stops;          // local

  Builder(const PatternPlannerConfig& c, const Eigen::Vector2d& p, double y)
      : config(c), pos(p), yaw(y) {
    waypoints.push_back(p);
  }
  void turn(double a) {
    if (std::abs(a) < kEps) return;
    DriveSegment s;
    s.type = DriveSegment::Type::kTurn;
    s.angle_rad = a;
    s.speed = config.angular_speed_radps;
    segments.push_back(s);
    yaw += a;
  }
  void forward(double d) {
    if (d < kEps) return;
    DriveSegment s;
    s.type = DriveSegment::Type::kForward;
    s.distance_m = d;
    s.speed = config.linear_speed_mps;
    segments.push_back(s);
    pos += d * Eigen::Vector2d(std::cos(yaw), std::sin(yaw));
    waypoints.push_back(pos);
  }
  void wait(double t) {
    if (t <= 0.0) return;
    DriveSegment s;
    s.type = DriveSegment::Type::kWait;
    s.duration_s = t;
    segments.push_back(s);
  }
  void face(double heading) { turn(wrap(heading - yaw)); }
  /// Turn and drive straight to each further vertex.
  void driveThrough(const std::vector<Eigen::Vector2d>& polyline) {
    for (size_t k = 1; k < polyline.size(); ++k) {
      const Eigen::Vector2d d = polyline[k] - pos;
      if (d.norm() < kEps) continue;
      face(std::atan2(d.y(), d.x()));
      forward(d.norm());
    }
  }
  void beginStop(const Candidate& c) {
    PlannedStop s;
    s.position_m = pos;
    s.yaw_rad = yaw;
    s.first_segment = static_cast<int>(segments.size());
    s.lattice_i = c.i;
    s.lattice_j = c.j;
    stops.push_back(s);
  }
  void endStop() {
    stops.back().segment_count = static_cast<int>(segments.size()) - stops.back().first_segment;
  }
};

/// Drives to the candidates nearest first (path length through the eroded
/// cells), calling emit(builder, candidate, entry) at each; stops when none
/// is reachable. Within two cells of the nearest: first one whose lattice
/// neighbours are all visited (left now, it would be stranded), then the
/// lowest boustrophedon rank.
void visitNearestFirst(const FreeSpace& space, std::vector<Candidate>* candidates, Builder* b,
                       const std::function<void(Builder*, const Candidate&, int)>& emit) {
  std::unordered_map<int, std::vector<std::pair<int, int>>> targets;  // cell -> (candidate, entry)
  std::map<std::pair<int, int>, int> on_lattice;                      // (i, j) -> candidate
  for (size_t c = 0; c < candidates->size(); ++c) {
    const Candidate& cand = (*candidates)[c];
    on_lattice[{cand.i, cand.j}] = static_cast<int>(c);
    for (size_t e = 0; e < cand.entries.size(); ++e) {
      targets[space.cellOf(cand.entries[e])].push_back({static_cast<int>(c), static_cast<int>(e)});
    }
  }
  auto hasOpenNeighbour = [&](const Candidate& cand) {
    for (const auto& [di, dj] :
         {std::pair{1, 0}, std::pair{-1, 0}, std::pair{0, 1}, std::pair{0, -1}}) {
      const auto it = on_lattice.find({cand.i + di, cand.j + dj});
      if (it != on_lattice.end() && !(*candidates)[static_cast<size_t>(it->second)].done)
        return true;
    }
    return false;
  };
  const double tie_m = 2.0 * space.resolution();
  PathSearch search(space);
  int here = space.cellOf(b->pos);
  for (;;) {
    double best_m = -1.0;
    int chosen = -1, entry = -1, cell = -1;
    std::pair<bool, int> chosen_key;  // (has an unvisited neighbour, rank)
    search.run(here, [&](int at, double d) {
      if (best_m >= 0.0 && d > best_m + tie_m) return true;
      const auto it = targets.find(at);
      if (it == targets.end()) return false;
      for (const auto& [c, e] : it->second) {
        const Candidate& cand = (*candidates)[static_cast<size_t>(c)];
        if (cand.done) continue;
        if (best_m < 0.0) best_m = d;
        // The first entry settled of a candidate is its nearest.
        const std::pair<bool, int> key{hasOpenNeighbour(cand), cand.rank};
        if (chosen < 0 || key < chosen_key) {
          chosen_key = key;
          chosen = c;
          entry = e;
          cell = at;
        }
      }
      return false;
    });
    if (chosen < 0) return;
    Candidate& cand = (*candidates)[static_cast<size_t>(chosen)];
    std::vector<Eigen::Vector2d> polyline{b->pos};
    for (int c : search.path(cell)) polyline.push_back(space.centre(c));
    polyline.push_back(cand.entries[static_cast<size_t>(entry)]);
    b->driveThrough(shortcut(space, polyline));
    emit(b, cand, entry);
    cand.done = true;
    here = cell;  // where the stop ends (a loop closes on its entry)
  }
}

/// checkPlan on a built free space.
PlanCheck checkIn(const FreeSpace& space, const std::vector<DriveSegment>& segments,
                  const DrivePose2& start, double margin_m) {
  PlanCheck r;
  r.min_clearance_m = std::numeric_limits<double>::infinity();
  Eigen::Vector2d where(0.0, 0.0);
  bool failed = false;
  samplePath(segments, start, space.step(), [&](const Eigen::Vector2d& p, int segment) {
    const double c = space.clearance(space.toLocal(p));
    r.min_clearance_m = std::min(r.min_clearance_m, c);
    if (!failed && c < space.required() - kEps) {
      failed = true;
      r.segment = segment;
      where = p;
    }
  });
  r.ok = !failed;
  if (failed) {
    r.message = r.segment < 0 ? strprintf("the start (%.2f, %.2f) is", where.x(), where.y())
                              : strprintf("segment %d comes to (%.2f, %.2f),", r.segment, where.x(),
                                          where.y());
    r.message += strprintf(
        " closer than the safety margin %.2f m (+ %.3f m sampling slack) to an obstacle or the "
        "area's edge",
        margin_m, space.required() - margin_m);
  }
  return r;
}

PatternPlan refused(const std::string& why) {
  PatternPlan plan;
  plan.message = why;
  return plan;
}

/// Share of the free cells within `range_m` of the sampled path.
double coverageOf(const FreeSpace& space, const std::vector<Eigen::Vector2d>& samples_local,
                  double range_m) {
  cv::Mat not_path(space.height(), space.width(), CV_8UC1, cv::Scalar(255));
  for (const Eigen::Vector2d& q : samples_local) {
    const int cell = space.cellOf(q);
    if (cell >= 0) not_path.at<uint8_t>(cell / space.width(), cell % space.width()) = 0;
  }
  cv::Mat dist;
  cv::distanceTransform(not_path, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
  int covered = 0;
  for (int j = 0; j < space.height(); ++j) {
    for (int i = 0; i < space.width(); ++i) {
      if (space.free(i, j) && dist.at<float>(j, i) * space.resolution() <= range_m) ++covered;
    }
  }
  return space.freeCells() > 0 ? static_cast<double>(covered) / space.freeCells() : 0.0;
}

/// Pattern 2: the share of length / width that lattice neighbours among the
/// planned loops have in common, from their chained corners (local).
void measureOverlap(const FreeSpace& space, const PatternPlan& plan, const DrivePose2& start,
                    PatternPlanReport* report) {
  const std::vector<DrivePose2> poses = chainSegments(plan.segments, start);
  auto positionBefore = [&](int segment) {
    return segment == 0 ? Eigen::Vector2d(start.x, start.y)
                        : Eigen::Vector2d(poses[segment - 1].x, poses[segment - 1].y);
  };
  struct Box {
    Eigen::Vector2d lo, hi;
  };
  std::map<std::pair<int, int>, Box> boxes;
  for (const PlannedStop& stop : plan.stops) {
    Box box{space.toLocal(positionBefore(stop.first_segment)),
            space.toLocal(positionBefore(stop.first_segment))};
    for (int k = stop.first_segment; k < stop.first_segment + stop.segment_count; ++k) {
      const Eigen::Vector2d q = space.toLocal(Eigen::Vector2d(poses[k].x, poses[k].y));
      box.lo = box.lo.cwiseMin(q);
      box.hi = box.hi.cwiseMax(q);
    }
    boxes[{stop.lattice_i, stop.lattice_j}] = box;
  }
  report->adjacent_pairs = 0;
  for (const auto& [ij, a] : boxes) {
    for (int axis = 0; axis < 2; ++axis) {
      const auto it = boxes.find({ij.first + (axis == 0), ij.second + (axis == 1)});
      if (it == boxes.end()) continue;
      const Box& b = it->second;
      const double shared = (std::min(a.hi[axis], b.hi[axis]) - std::max(a.lo[axis], b.lo[axis])) /
                            (a.hi[axis] - a.lo[axis]);
      report->overlap_min =
          report->adjacent_pairs == 0 ? shared : std::min(report->overlap_min, shared);
      report->overlap_max =
          report->adjacent_pairs == 0 ? shared : std::max(report->overlap_max, shared);
      ++report->adjacent_pairs;
    }
  }
}

enum class Pattern { k1, k2 };

PatternPlan plan(const PlanningGrid& grid, const DrivePose2& start,
                 const PatternPlannerConfig& config, Pattern pattern) {
  config.validate();
  grid.validate();
  const char* name = pattern == Pattern::k1 ? "Pattern 1" : "Pattern 2";
  const char* what = pattern == Pattern::k1 ? "spot" : "loop";
  FreeSpace space(grid, config);
  const double slack_m = space.required() + kSqrt2 * space.resolution() - config.safety_margin_m;
  if (space.freeCells() == 0) {
    return refused(strprintf("%s: the area has no free cell (free: 0 <= value < %d)", name,
                             config.free_threshold));
  }
  Eigen::Vector2d lo, hi;
  if (!space.erodedBounds(&lo, &hi)) {
    return refused(
        strprintf("%s: the area is too small: no free point keeps the safety margin %.2f m "
                  "(+ %.3f m grid slack) from the obstacles and the area's edge",
                  name, config.safety_margin_m, slack_m));
  }
  const Eigen::Vector2d start_local = space.toLocal(Eigen::Vector2d(start.x, start.y));
  if (!space.eroded(space.cellOf(start_local))) {
    return refused(
        strprintf("%s: the start pose (%.2f, %.2f) is not in the free space eroded by the safety "
                  "margin: its clearance is %.2f m, it needs %.2f m + %.3f m grid slack",
                  name, start.x, start.y, std::max(0.0, space.clearance(start_local)),
                  config.safety_margin_m, slack_m));
  }

  // The candidates on the lattice that fit.
  std::vector<Candidate> candidates;
  const Eigen::Vector2d loop(config.loop_length_m, config.loop_width_m);
  if (pattern == Pattern::k1) {
    const Lattice lattice(lo, hi, Eigen::Vector2d::Zero(),
                          Eigen::Vector2d::Constant(config.spot_spacing_m), start_local);
    for (int j = 0; j < lattice.ny; ++j) {
      for (int i = 0; i < lattice.nx; ++i) {
        const Eigen::Vector2d p = lattice.at(i, j);
        if (space.eroded(space.cellOf(p)))
          candidates.push_back({i, j, lattice.rank(i, j), {p}, false});
      }
    }
    if (candidates.empty()) {
      return refused(
          strprintf("%s: no spot of the %.2f m lattice lies in the eroded free space "
                    "(the area is too small or too cluttered)",
                    name, config.spot_spacing_m));
    }
  } else {
    const Eigen::Vector2d span = hi - lo;
    if (span.x() < loop.x() - kEps || span.y() < loop.y() - kEps) {
      return refused(
          strprintf("%s: the area is too small for one %.2f x %.2f m loop: its eroded free space "
                    "spans %.2f x %.2f m",
                    name, loop.x(), loop.y(), span.x(), span.y()));
    }
    const Lattice lattice(lo, hi, loop, (1.0 - config.overlap) * loop, start_local);
    for (int j = 0; j < lattice.ny; ++j) {
      for (int i = 0; i < lattice.nx; ++i) {
        const Eigen::Vector2d p = lattice.at(i, j);
        const std::vector<Eigen::Vector2d> corners{p, p + Eigen::Vector2d(loop.x(), 0.0), p + loop,
                                                   p + Eigen::Vector2d(0.0, loop.y())};
        bool fits = true;
        for (size_t k = 0; k < 4 && fits; ++k) {
          fits = space.eroded(space.cellOf(corners[k])) &&
                 space.legSafe(corners[k], corners[(k + 1) % 4]);
        }
        if (fits) candidates.push_back({i, j, lattice.rank(i, j), corners, false});
      }
    }
    if (candidates.empty()) {
      return refused(strprintf(
          "%s: no %.2f x %.2f m loop fits: on every place of the lattice a side or a "
          "corner comes too close to an obstacle (the area is too small or too cluttered)",
          name, loop.x(), loop.y()));
    }
  }

  // Drive to them, nearest first.
  Builder b(config, start_local, start.yaw - space.yawOffset());
  const double quarter = (config.clockwise ? -0.5 : 0.5) * M_PI;
  visitNearestFirst(space, &candidates, &b, [&](Builder* bb, const Candidate& c, int entry) {
    if (pattern == Pattern::k1) {
      bb->beginStop(c);
      bb->turn(config.circle_rad);
      bb->wait(config.spot_settle_s);
    } else {
      const int dir = config.clockwise ? -1 : 1;
      auto corner = [&](int k) {
        return c.entries[static_cast<size_t>(((entry + dir * k) % 4 + 4) % 4)];
      };
      const Eigen::Vector2d first_side = corner(1) - corner(0);
      bb->face(std::atan2(first_side.y(), first_side.x()));
      bb->beginStop(c);
      for (int k = 0; k < 4; ++k) {
        bb->forward((corner(k + 1) - corner(k)).norm());
        bb->turn(quarter);
      }
      bb->wait(config.loop_settle_s);
    }
    bb->endStop();
  });
  const int unreachable = static_cast<int>(std::count_if(
      candidates.begin(), candidates.end(), [](const Candidate& c) { return !c.done; }));
  if (b.stops.empty()) {
    return refused(strprintf(
        "%s: none of the %d %ss that fit can be reached from the start through the eroded "
        "free space",
        name, unreachable, what));
  }

  PatternPlan out;
  out.segments = b.segments;
  for (const Eigen::Vector2d& q : b.waypoints) out.waypoints_m.push_back(space.toPlanning(q));
  for (PlannedStop s : b.stops) {
    s.position_m = space.toPlanning(s.position_m);
    s.yaw_rad += space.yawOffset();
    out.stops.push_back(s);
  }

  // Verify the whole path, and sample it for the coverage.
  const PlanCheck check = checkIn(space, out.segments, start, config.safety_margin_m);
  if (!check.ok)
    return refused(
        strprintf("%s: the planned path fails its check: %s", name, check.message.c_str()));
  std::vector<Eigen::Vector2d> samples;
  samplePath(out.segments, start, space.step(),
             [&](const Eigen::Vector2d& p, int) { samples.push_back(space.toLocal(p)); });

  PatternPlanReport& r = out.report;
  r.stops = static_cast<int>(out.stops.size());
  r.unreachable = unreachable;
  const PlanEstimate estimate = estimatePlan(out.segments, start,
                                             {config.linear_speed_mps, config.angular_speed_radps,
                                              config.accel_mps2, config.alpha_radps2});
  r.path_length_m = estimate.length_m;
  r.turned_rad = estimate.turned_rad;
  r.duration_s = estimate.duration_s;
  r.min_clearance_m = check.min_clearance_m;
  const double cell_m2 = space.resolution() * space.resolution();
  r.free_area_m2 = space.freeCells() * cell_m2;
  r.eroded_area_m2 = space.erodedCells() * cell_m2;
  r.coverage = coverageOf(space, samples, config.coverage_range_m);
  if (pattern == Pattern::k2) measureOverlap(space, out, start, &r);

  out.ok = true;
  out.message = strprintf(
      "%s: %d %ss, %.1f m, about %.0f s, %.0f %% of the free area within %.1f m of the path", name,
      r.stops, what, r.path_length_m, r.duration_s, 100.0 * r.coverage, config.coverage_range_m);
  if (unreachable > 0) {
    out.message += strprintf("; %d %ss that fit cannot be reached from the start and are left out",
                             unreachable, what);
  }
  return out;
}

/// The rectangle's grid, or a refusal when it holds no cell.
PatternPlan planRectangle(const PlanningRectangle& area, const DrivePose2& start,
                          const PatternPlannerConfig& config, Pattern pattern) {
  config.validate();
  const PlanningGrid grid = rasterise(area, config.rectangle_resolution_m);
  if (grid.width < 1 || grid.height < 1) {
    return refused(
        strprintf("Pattern %d: the area is too small: %.3f x %.3f m holds no %.3f m cell",
                  pattern == Pattern::k1 ? 1 : 2, area.size_x_m, area.size_y_m,
                  config.rectangle_resolution_m));
  }
  return plan(grid, start, config, pattern);
}

}  // namespace

void PlanningGrid::validate() const {
  if (width < 1) bad(strprintf("grid width must be >= 1, got %d", width));
  if (height < 1) bad(strprintf("grid height must be >= 1, got %d", height));
  positive(resolution_m, "grid resolution_m");
  finite(origin_x_m, "grid origin_x_m");
  finite(origin_y_m, "grid origin_y_m");
  finite(origin_yaw_rad, "grid origin_yaw_rad");
  if (data.size() != static_cast<size_t>(width) * height) {
    bad(strprintf("grid data has %zu values, width x height = %d x %d", data.size(), width,
                  height));
  }
}

void PlanningRectangle::validate() const {
  finite(origin_x_m, "rectangle origin_x_m");
  finite(origin_y_m, "rectangle origin_y_m");
  finite(yaw_rad, "rectangle yaw_rad");
  positive(size_x_m, "rectangle size_x_m");
  positive(size_y_m, "rectangle size_y_m");
}

PlanningGrid rasterise(const PlanningRectangle& rectangle, double resolution_m) {
  rectangle.validate();
  positive(resolution_m, "resolution_m");
  PlanningGrid g;
  g.resolution_m = resolution_m;
  g.width = static_cast<int>(std::floor(rectangle.size_x_m / resolution_m + kEps));
  g.height = static_cast<int>(std::floor(rectangle.size_y_m / resolution_m + kEps));
  g.origin_x_m = rectangle.origin_x_m;
  g.origin_y_m = rectangle.origin_y_m;
  g.origin_yaw_rad = rectangle.yaw_rad;
  g.data.assign(static_cast<size_t>(g.width) * g.height, 0);
  return g;
}

void PatternPlannerConfig::validate() const {
  positive(base_radius_m, "pattern planner base_radius_m");
  positive(safety_margin_m, "pattern planner safety_margin_m");
  if (safety_margin_m < base_radius_m) {
    bad(strprintf("pattern planner safety_margin_m = %g must be >= base_radius_m = %g",
                  safety_margin_m, base_radius_m));
  }
  if (free_threshold < 1 || free_threshold > 100) {
    bad(strprintf("pattern planner free_threshold must be in 1..100, got %d", free_threshold));
  }
  positive(rectangle_resolution_m, "pattern planner rectangle_resolution_m");
  positive(base_max_v_mps, "pattern planner base_max_v_mps");
  positive(base_max_w_radps, "pattern planner base_max_w_radps");
  positive(base_max_accel_mps2, "pattern planner base_max_accel_mps2");
  positive(base_max_alpha_radps2, "pattern planner base_max_alpha_radps2");
  withinBase(linear_speed_mps, "linear_speed_mps", base_max_v_mps, "base_max_v_mps");
  withinBase(angular_speed_radps, "angular_speed_radps", base_max_w_radps, "base_max_w_radps");
  withinBase(accel_mps2, "accel_mps2", base_max_accel_mps2, "base_max_accel_mps2");
  withinBase(alpha_radps2, "alpha_radps2", base_max_alpha_radps2, "base_max_alpha_radps2");
  positive(spot_spacing_m, "pattern planner spot_spacing_m");
  if (!std::isfinite(circle_rad) || std::abs(circle_rad) < 1e-3) {
    bad(strprintf("pattern planner circle_rad must be non-zero, got %g", circle_rad));
  }
  nonNegative(spot_settle_s, "pattern planner spot_settle_s");
  positive(loop_length_m, "pattern planner loop_length_m");
  positive(loop_width_m, "pattern planner loop_width_m");
  if (!(overlap >= 0.0 && overlap < 1.0))
    bad(strprintf("pattern planner overlap must be in [0, 1), got %g", overlap));
  nonNegative(loop_settle_s, "pattern planner loop_settle_s");
  positive(coverage_range_m, "pattern planner coverage_range_m");
}

std::vector<DrivePose2> chainSegments(const std::vector<DriveSegment>& segments,
                                      const DrivePose2& start) {
  return DriveFollower(segments, DriveFollowerConfig(), start).plannedPoses();
}

PlanEstimate estimatePlan(const std::vector<DriveSegment>& segments, const DrivePose2& start,
                          const MotionLimits& limits) {
  positive(limits.linear_speed_mps, "limits linear_speed_mps");
  positive(limits.angular_speed_radps, "limits angular_speed_radps");
  positive(limits.accel_mps2, "limits accel_mps2");
  positive(limits.alpha_radps2, "limits alpha_radps2");
  auto capped = [](double speed, double limit) {
    return speed > 0.0 ? std::min(speed, limit) : limit;
  };
  const std::vector<DrivePose2> poses = chainSegments(segments, start);
  PlanEstimate e;
  DrivePose2 s = start;
  for (size_t k = 0; k < segments.size(); ++k) {
    const DriveSegment& seg = segments[k];
    const double v = capped(seg.speed, limits.linear_speed_mps);
    const double w = capped(seg.speed, limits.angular_speed_radps);
    switch (seg.type) {
      case DriveSegment::Type::kForward:
        e.length_m += std::abs(seg.distance_m);
        e.duration_s += trapezoid(std::abs(seg.distance_m), v, limits.accel_mps2);
        break;
      case DriveSegment::Type::kArc: {
        const double d = std::abs(seg.radius_m * seg.angle_rad);
        e.length_m += d;
        e.duration_s += trapezoid(d, v, limits.accel_mps2);
        break;
      }
      case DriveSegment::Type::kTurn:
        e.turned_rad += std::abs(seg.angle_rad);
        e.duration_s += trapezoid(std::abs(seg.angle_rad), w, limits.alpha_radps2);
        break;
      case DriveSegment::Type::kWait:
        e.duration_s += seg.duration_s;
        break;
      case DriveSegment::Type::kGoto: {
        const double turn = std::abs(poses[k].yaw - s.yaw);
        const double d = std::hypot(poses[k].x - s.x, poses[k].y - s.y);
        e.turned_rad += turn;
        e.length_m += d;
        e.duration_s += trapezoid(turn, limits.angular_speed_radps, limits.alpha_radps2) +
                        trapezoid(d, v, limits.accel_mps2);
        break;
      }
    }
    s = poses[k];
  }
  return e;
}

PlanCheck checkPlan(const std::vector<DriveSegment>& segments, const DrivePose2& start,
                    const PlanningGrid& grid, const PatternPlannerConfig& config) {
  config.validate();
  grid.validate();
  return checkIn(FreeSpace(grid, config), segments, start, config.safety_margin_m);
}

PatternPlan planPattern1(const PlanningGrid& area, const DrivePose2& start,
                         const PatternPlannerConfig& config) {
  return plan(area, start, config, Pattern::k1);
}
PatternPlan planPattern1(const PlanningRectangle& area, const DrivePose2& start,
                         const PatternPlannerConfig& config) {
  return planRectangle(area, start, config, Pattern::k1);
}
PatternPlan planPattern2(const PlanningGrid& area, const DrivePose2& start,
                         const PatternPlannerConfig& config) {
  return plan(area, start, config, Pattern::k2);
}
PatternPlan planPattern2(const PlanningRectangle& area, const DrivePose2& start,
                         const PatternPlannerConfig& config) {
  return planRectangle(area, start, config, Pattern::k2);
}

}  // namespace groundfusion
