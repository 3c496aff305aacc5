#include "groundfusion_sim/world_truth.h"

#include <octomap/OcTree.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <stdexcept>
#include <unordered_set>

#include "groundfusion_core/io/ply_writer.h"
#include "groundfusion_sim/materials.h"

namespace groundfusion {
namespace sim {
namespace {

// Uniform 2D grid over the footprints of the solids that hide the faces
// inside them (Solid::hides_surfaces), for the hidden-point test.
class SolidGrid {
 public:
  explicit SolidGrid(const std::vector<Solid>& all) {
    for (const Solid& s : all) {
      if (s.hides_surfaces) solids_.push_back(s);
    }
    const std::vector<Solid>& solids = solids_;
    lo_ = Eigen::Vector2d::Constant(1e18);
    hi_ = Eigen::Vector2d::Constant(-1e18);
    std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> boxes;
    for (const Solid& s : solids) {
      Eigen::Vector2d a, b;
      if (s.cylinder) {
        a = s.center.head<2>() - Eigen::Vector2d::Constant(s.radius);
        b = s.center.head<2>() + Eigen::Vector2d::Constant(s.radius);
      } else {
        const auto fp = s.footprint();
        a = b = fp.empty() ? s.center.head<2>() : fp[0];
        for (const auto& p : fp) {
          a = a.cwiseMin(p);
          b = b.cwiseMax(p);
        }
      }
      boxes.emplace_back(a, b);
      lo_ = lo_.cwiseMin(a);
      hi_ = hi_.cwiseMax(b);
    }
    if (solids.empty()) {
      lo_.setZero();
      hi_.setOnes();
    }
    nx_ = std::max(1, static_cast<int>(std::ceil((hi_.x() - lo_.x()) / kCell)));
    ny_ = std::max(1, static_cast<int>(std::ceil((hi_.y() - lo_.y()) / kCell)));
    cells_.resize(static_cast<size_t>(nx_) * ny_);
    for (size_t i = 0; i < boxes.size(); ++i) {
      const int x0 = cellX(boxes[i].first.x()), x1 = cellX(boxes[i].second.x());
      const int y0 = cellY(boxes[i].first.y()), y1 = cellY(boxes[i].second.y());
      for (int y = y0; y <= y1; ++y) {
        for (int x = x0; x <= x1; ++x) cells_[static_cast<size_t>(y) * nx_ + x].push_back(static_cast<int>(i));
      }
    }
  }

  bool inside(const Eigen::Vector3d& p) const {
    if (p.x() < lo_.x() || p.y() < lo_.y() || p.x() > hi_.x() || p.y() > hi_.y()) return false;
    for (int i : cells_[static_cast<size_t>(cellY(p.y())) * nx_ + cellX(p.x())]) {
      if (solids_[i].contains(p)) return true;
    }
    return false;
  }

 private:
  static constexpr double kCell = 0.5;
  int cellX(double x) const { return std::clamp(static_cast<int>((x - lo_.x()) / kCell), 0, nx_ - 1); }
  int cellY(double y) const { return std::clamp(static_cast<int>((y - lo_.y()) / kCell), 0, ny_ - 1); }
  std::vector<Solid> solids_;
  Eigen::Vector2d lo_, hi_;
  int nx_, ny_;
  std::vector<std::vector<int>> cells_;
};

// Calls fn(point, normal, s, t, face) for the lattice points of each visible triangle.
template <typename Fn>
void forEachSample(const SceneMesh& mesh, double spacing, Fn&& fn) {
  const int n = mesh.static_triangles;
#pragma omp parallel for schedule(dynamic, 16)
  for (int i = 0; i < n; ++i) {
    const MeshTriangle& tri = mesh.triangles[i];
    const Face& face = mesh.faces[tri.face];
    if (!face.truth_visible || face.dynamic) continue;
    Eigen::Vector3d o, u, v;
    if (face.cylinder) {
      o = tri.v[0].cast<double>();
      u = (tri.v[1] - tri.v[0]).cast<double>().normalized();
      v = tri.normal.cast<double>().cross(u).normalized();
    } else {
      o = face.origin.cast<double>();
      u = face.u_axis.cast<double>();
      v = face.v_axis.cast<double>();
    }
    const Eigen::Vector3d nrm = tri.normal.cast<double>();
    // Triangle in (s, t).
    double s[3], t[3];
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d d = tri.v[k].cast<double>() - o;
      s[k] = d.dot(u);
      t[k] = d.dot(v);
    }
    const Eigen::Vector3d p0 = tri.v[0].cast<double>();
    const double plane_off = (p0 - o).dot(nrm);
    double area = (s[1] - s[0]) * (t[2] - t[0]) - (t[1] - t[0]) * (s[2] - s[0]);
    if (std::abs(area) < 1e-14) continue;
    const double sgn = area > 0 ? 1.0 : -1.0;
    const long i0 = static_cast<long>(std::floor(std::min({s[0], s[1], s[2]}) / spacing));
    const long i1 = static_cast<long>(std::ceil(std::max({s[0], s[1], s[2]}) / spacing));
    const long j0 = static_cast<long>(std::floor(std::min({t[0], t[1], t[2]}) / spacing));
    const long j1 = static_cast<long>(std::ceil(std::max({t[0], t[1], t[2]}) / spacing));
    for (long j = j0; j <= j1; ++j) {
      const double tt = (j + 0.5) * spacing;
      for (long ii = i0; ii <= i1; ++ii) {
        const double ss = (ii + 0.5) * spacing;
        bool in = true;
        for (int k = 0; k < 3 && in; ++k) {
          const int k1 = (k + 1) % 3;
          const double e = sgn * ((s[k1] - s[k]) * (tt - t[k]) - (t[k1] - t[k]) * (ss - s[k]));
          // Half-open rule so shared edges are sampled once.
          const double dy = sgn * (t[k1] - t[k]), dx = sgn * (s[k1] - s[k]);
          const bool inclusive = dy > 0 || (dy == 0 && dx < 0);
          in = inclusive ? e >= 0 : e > 0;
        }
        if (!in) continue;
        const Eigen::Vector3d p = o + ss * u + tt * v + plane_off * nrm;
        fn(p, nrm, ss, tt, face);
      }
    }
  }
}

}  // namespace

std::vector<SurfacePoint> sampleWorldSurface(const SceneMesh& mesh, double spacing_m) {
  if (!(spacing_m > 0.0)) throw std::invalid_argument("sampleWorldSurface: spacing_m must be > 0");
  const SolidGrid grid(mesh.solids);
  std::vector<std::vector<SurfacePoint>> per_thread(omp_get_max_threads());
  forEachSample(mesh, spacing_m, [&](const Eigen::Vector3d& p, const Eigen::Vector3d& n, double s,
                                     double t, const Face& face) {
    if (grid.inside(p + 0.003 * n)) return;
    SurfacePoint sp;
    sp.position_m = p.cast<float>();
    Eigen::Vector3d nn = n;
    if (face.cylinder) {
      nn = Eigen::Vector3d(p.x() - face.axis_xy.x(), p.y() - face.axis_xy.y(), 0).normalized();
    }
    sp.normal = nn.cast<float>();
    float alb[3];
    float ms = s, mt = t;
    if (face.cylinder) {
      ms = std::atan2(p.y() - face.axis_xy.y(), p.x() - face.axis_xy.x()) * face.radius;
      mt = p.z();
    }
    materialAlbedo(mesh.materials[face.material], ms, mt, 0.0f, alb);
    for (int c = 0; c < 3; ++c) sp.rgb[c] = static_cast<std::uint8_t>(std::lround(255.0f * std::pow(alb[c], 1.0f / 2.2f)));
    per_thread[omp_get_thread_num()].push_back(sp);
  });
  std::vector<SurfacePoint> all;
  for (auto& v : per_thread) all.insert(all.end(), v.begin(), v.end());
  // Deterministic order regardless of the thread schedule.
  std::sort(all.begin(), all.end(), [](const SurfacePoint& a, const SurfacePoint& b) {
    if (a.position_m.x() != b.position_m.x()) return a.position_m.x() < b.position_m.x();
    if (a.position_m.y() != b.position_m.y()) return a.position_m.y() < b.position_m.y();
    if (a.position_m.z() != b.position_m.z()) return a.position_m.z() < b.position_m.z();
    if (a.normal.x() != b.normal.x()) return a.normal.x() < b.normal.x();
    if (a.normal.y() != b.normal.y()) return a.normal.y() < b.normal.y();
    return a.normal.z() < b.normal.z();
  });
  return all;
}

void writePly(const std::string& path, const std::vector<SurfacePoint>& points) {
  PlyCloud c;
  c.comment = "groundfusion_sim world ground truth: visible static surfaces, world frame, metres";
  c.positions.reserve(points.size());
  c.normals.reserve(points.size());
  c.colours.reserve(points.size());
  for (const auto& p : points) {
    c.positions.push_back(p.position_m);
    c.normals.push_back(p.normal);
    c.colours.push_back({p.rgb[0], p.rgb[1], p.rgb[2]});
  }
  groundfusion::writePly(path, c);
}

octomap::OcTree* buildOccupancy(const SceneMesh& mesh, double resolution_m, size_t* occupied) {
  if (!(resolution_m > 0.0)) throw std::invalid_argument("buildOccupancy: resolution_m must be > 0");
  auto* tree = new octomap::OcTree(resolution_m);
  const SolidGrid grid(mesh.solids);
  struct KeyHash {
    size_t operator()(const octomap::OcTreeKey& k) const {
      return (static_cast<size_t>(k[0]) << 32) ^ (static_cast<size_t>(k[1]) << 16) ^ k[2];
    }
  };
  std::vector<std::unordered_set<octomap::OcTreeKey, KeyHash>> per_thread(omp_get_max_threads());
  forEachSample(mesh, resolution_m / 4.0, [&](const Eigen::Vector3d& p, const Eigen::Vector3d& n,
                                              double, double, const Face&) {
    if (grid.inside(p + 0.003 * n)) return;
    octomap::OcTreeKey key;
    if (tree->coordToKeyChecked(p.x(), p.y(), p.z(), key)) per_thread[omp_get_thread_num()].insert(key);
  });
  std::unordered_set<octomap::OcTreeKey, KeyHash> keys;
  for (auto& s : per_thread) keys.insert(s.begin(), s.end());
  std::vector<octomap::OcTreeKey> sorted(keys.begin(), keys.end());
  std::sort(sorted.begin(), sorted.end(), [](const octomap::OcTreeKey& a, const octomap::OcTreeKey& b) {
    return a[0] != b[0] ? a[0] < b[0] : (a[1] != b[1] ? a[1] < b[1] : a[2] < b[2]);
  });
  for (const auto& k : sorted) tree->updateNode(k, tree->getClampingThresMaxLog(), true);
  tree->updateInnerOccupancy();
  if (occupied) *occupied = sorted.size();
  return tree;
}

}  // namespace sim
}  // namespace groundfusion
