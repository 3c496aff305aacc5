#include "groundfusion_core/eval/map_accuracy.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <numeric>
#include <sstream>
#include <stdexcept>

#include "groundfusion_core/io/dataset_error.h"

namespace groundfusion {
namespace {

enum class PlyType { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };

bool parsePlyType(const std::string& s, PlyType* t, int* bytes) {
  static const struct {
    const char* a;
    const char* b;
    PlyType t;
    int bytes;
  } kTypes[] = {{"char", "int8", PlyType::kInt8, 1},       {"uchar", "uint8", PlyType::kUint8, 1},
                {"short", "int16", PlyType::kInt16, 2},    {"ushort", "uint16", PlyType::kUint16, 2},
                {"int", "int32", PlyType::kInt32, 4},      {"uint", "uint32", PlyType::kUint32, 4},
                {"float", "float32", PlyType::kFloat32, 4}, {"double", "float64", PlyType::kFloat64, 8}};
  for (const auto& k : kTypes) {
    if (s == k.a || s == k.b) {
      *t = k.t;
      *bytes = k.bytes;
      return true;
    }
  }
  return false;
}

double readBinary(const char* p, PlyType t) {
  switch (t) {
    case PlyType::kInt8: { int8_t v; std::memcpy(&v, p, 1); return v; }
    case PlyType::kUint8: { uint8_t v; std::memcpy(&v, p, 1); return v; }
    case PlyType::kInt16: { int16_t v; std::memcpy(&v, p, 2); return v; }
    case PlyType::kUint16: { uint16_t v; std::memcpy(&v, p, 2); return v; }
    case PlyType::kInt32: { int32_t v; std::memcpy(&v, p, 4); return v; }
    case PlyType::kUint32: { uint32_t v; std::memcpy(&v, p, 4); return v; }
    case PlyType::kFloat32: { float v; std::memcpy(&v, p, 4); return v; }
    case PlyType::kFloat64: { double v; std::memcpy(&v, p, 8); return v; }
  }
  return 0.0;
}

double percentile(std::vector<double>* v, double q) {
  if (v->empty()) return 0.0;
  const size_t k = std::min(v->size() - 1, static_cast<size_t>(q * (v->size() - 1) + 0.5));
  std::nth_element(v->begin(), v->begin() + k, v->end());
  return (*v)[k];
}

}  // namespace

std::vector<Eigen::Vector3f> readPlyPoints(const std::string& path,
                                           std::vector<Eigen::Vector3f>* normals) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw DatasetError(path, "cannot open");
  std::string line;
  if (!std::getline(f, line) || line.rfind("ply", 0) != 0) {
    throw DatasetError(path, 1, "not a PLY file (first line is not 'ply')");
  }
  bool binary = false, ascii = false, in_vertex = false, seen_vertex = false;
  size_t count = 0;
  int stride = 0, line_no = 1;
  // x, y, z, nx, ny, nz
  int offset[6] = {-1, -1, -1, -1, -1, -1}, column[6] = {-1, -1, -1, -1, -1, -1};
  PlyType type[6] = {PlyType::kFloat32, PlyType::kFloat32, PlyType::kFloat32,
                     PlyType::kFloat32, PlyType::kFloat32, PlyType::kFloat32};
  int n_props = 0;
  bool after_vertex_element = false;
  while (std::getline(f, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream is(line);
    std::string word;
    is >> word;
    if (word == "end_header") break;
    if (word == "format") {
      std::string fmt;
      is >> fmt;
      binary = fmt == "binary_little_endian";
      ascii = fmt == "ascii";
      if (!binary && !ascii) {
        throw DatasetError(path, line_no, "unsupported PLY format '" + fmt +
                                              "' (need binary_little_endian or ascii)");
      }
    } else if (word == "element") {
      std::string name;
      is >> name;
      if (seen_vertex && !in_vertex) continue;
      in_vertex = name == "vertex";
      if (in_vertex) {
        if (!(is >> count)) throw DatasetError(path, line_no, "element vertex without a count");
        seen_vertex = true;
      } else if (!seen_vertex) {
        // Elements before the vertices are not supported (their data comes first).
        throw DatasetError(path, line_no, "element '" + name + "' before the vertices");
      } else {
        after_vertex_element = true;
      }
    } else if (word == "property" && in_vertex && !after_vertex_element) {
      std::string t, name;
      is >> t;
      if (t == "list") throw DatasetError(path, line_no, "list property in the vertex element");
      is >> name;
      PlyType pt;
      int bytes;
      if (!parsePlyType(t, &pt, &bytes)) {
        throw DatasetError(path, line_no, "unknown property type '" + t + "'");
      }
      const int axis = name == "x"    ? 0
                       : name == "y"  ? 1
                       : name == "z"  ? 2
                       : name == "nx" ? 3
                       : name == "ny" ? 4
                       : name == "nz" ? 5
                                      : -1;
      if (axis >= 0) {
        offset[axis] = stride;
        column[axis] = n_props;
        type[axis] = pt;
      }
      stride += bytes;
      ++n_props;
    }
  }
  if (!f) throw DatasetError(path, "no end_header");
  if (!binary && !ascii) throw DatasetError(path, "no format line");
  if (!seen_vertex) throw DatasetError(path, "no vertex element");
  if (offset[0] < 0 || offset[1] < 0 || offset[2] < 0) {
    throw DatasetError(path, "vertex element lacks x, y or z");
  }
  if (normals != nullptr && (offset[3] < 0 || offset[4] < 0 || offset[5] < 0)) {
    throw DatasetError(path, "vertex element lacks nx, ny or nz (normals needed)");
  }
  if (normals != nullptr) {
    normals->clear();
    normals->reserve(count);
  }
  std::vector<Eigen::Vector3f> pts;
  pts.reserve(count);
  if (binary) {
    std::vector<char> buf(static_cast<size_t>(stride) * count);
    f.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    if (static_cast<size_t>(f.gcount()) != buf.size()) {
      throw DatasetError(path, "truncated: " + std::to_string(count) + " vertices of " +
                                   std::to_string(stride) + " bytes announced, " +
                                   std::to_string(f.gcount()) + " bytes present");
    }
    for (size_t i = 0; i < count; ++i) {
      const char* rec = buf.data() + i * stride;
      pts.emplace_back(static_cast<float>(readBinary(rec + offset[0], type[0])),
                       static_cast<float>(readBinary(rec + offset[1], type[1])),
                       static_cast<float>(readBinary(rec + offset[2], type[2])));
      if (normals != nullptr) {
        normals->emplace_back(static_cast<float>(readBinary(rec + offset[3], type[3])),
                              static_cast<float>(readBinary(rec + offset[4], type[4])),
                              static_cast<float>(readBinary(rec + offset[5], type[5])));
      }
    }
  } else {
    std::vector<double> vals(n_props);
    for (size_t i = 0; i < count; ++i) {
      ++line_no;
      for (int k = 0; k < n_props; ++k) {
        if (!(f >> vals[k])) {
          throw DatasetError(path, line_no, "truncated or malformed vertex " + std::to_string(i));
        }
      }
      pts.emplace_back(static_cast<float>(vals[column[0]]), static_cast<float>(vals[column[1]]),
                       static_cast<float>(vals[column[2]]));
      if (normals != nullptr) {
        normals->emplace_back(static_cast<float>(vals[column[3]]),
                              static_cast<float>(vals[column[4]]),
                              static_cast<float>(vals[column[5]]));
      }
    }
  }
  return pts;
}

uint64_t NearestPointIndex::key(int x, int y, int z) {
  // 21 bits per axis (offset so negatives fit): +-1e6 cells.
  const uint64_t kOff = 1u << 20;
  return ((static_cast<uint64_t>(x + kOff) & 0x1fffff) << 42) |
         ((static_cast<uint64_t>(y + kOff) & 0x1fffff) << 21) |
         (static_cast<uint64_t>(z + kOff) & 0x1fffff);
}

NearestPointIndex::NearestPointIndex(const std::vector<Eigen::Vector3f>& points, float cell_m)
    : input_(points), input_size_(points.size()), cell_(cell_m), inv_cell_(1.0f / cell_m) {
  if (!(cell_m > 0.0f)) throw std::invalid_argument("NearestPointIndex: cell_m must be > 0");
  std::vector<std::pair<uint64_t, uint32_t>> keyed;
  keyed.reserve(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3f& p = points[i];
    if (!p.allFinite()) continue;
    keyed.emplace_back(key(static_cast<int>(std::floor(p.x() * inv_cell_)),
                           static_cast<int>(std::floor(p.y() * inv_cell_)),
                           static_cast<int>(std::floor(p.z() * inv_cell_))),
                       static_cast<uint32_t>(i));
  }
  std::sort(keyed.begin(), keyed.end());
  points_.reserve(keyed.size());
  original_.reserve(keyed.size());
  for (size_t i = 0; i < keyed.size(); ++i) {
    if (i == 0 || keyed[i].first != keyed[i - 1].first) {
      cells_[keyed[i].first] = {static_cast<uint32_t>(i), static_cast<uint32_t>(i)};
    }
    points_.push_back(points[keyed[i].second]);
    original_.push_back(keyed[i].second);
    ++cells_[keyed[i].first].second;
  }
}

float NearestPointIndex::nearestDistance(const Eigen::Vector3f& q) const {
  float d;
  nearest(q, &d);
  return d;
}

int64_t NearestPointIndex::nearest(const Eigen::Vector3f& q, float* distance) const {
  const int cx = static_cast<int>(std::floor(q.x() * inv_cell_));
  const int cy = static_cast<int>(std::floor(q.y() * inv_cell_));
  const int cz = static_cast<int>(std::floor(q.z() * inv_cell_));
  float best2 = cell_ * cell_;
  int64_t best = -1;
  for (int dx = -1; dx <= 1; ++dx) {
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dz = -1; dz <= 1; ++dz) {
        const auto it = cells_.find(key(cx + dx, cy + dy, cz + dz));
        if (it == cells_.end()) continue;
        for (uint32_t i = it->second.first; i < it->second.second; ++i) {
          const float d2 = (points_[i] - q).squaredNorm();
          if (d2 <= best2) {
            best2 = d2;
            best = original_[i];
          }
        }
      }
    }
  }
  *distance = best >= 0 ? std::sqrt(best2) : std::numeric_limits<float>::infinity();
  return best;
}

MapAccuracy evaluateMapAccuracy(const std::vector<Eigen::Vector3f>& map_points,
                                const NearestPointIndex& truth, double max_distance_m,
                                const std::vector<Eigen::Vector3f>* truth_normals,
                                double spacing_m) {
  if (truth.size() == 0) throw std::invalid_argument("evaluateMapAccuracy: no true points");
  if (!(max_distance_m > 0.0)) {
    throw std::invalid_argument("evaluateMapAccuracy: max_distance_m must be > 0");
  }
  if (max_distance_m > truth.cellSize() + 1e-9) {
    throw std::invalid_argument("evaluateMapAccuracy: max_distance_m exceeds the index's cell");
  }
  const bool to_surface = truth_normals != nullptr;
  if (to_surface && truth_normals->size() != truth.inputSize()) {
    throw std::invalid_argument("evaluateMapAccuracy: " + std::to_string(truth_normals->size()) +
                                " normals for " + std::to_string(truth.inputSize()) +
                                " true points");
  }
  if (to_surface && !(spacing_m > 0.0)) {
    throw std::invalid_argument("evaluateMapAccuracy: spacing_m must be > 0 with normals");
  }
  const double max_lateral2 = 0.75 * spacing_m * 0.75 * spacing_m;
  std::vector<double> d(map_points.size());
#pragma omp parallel for schedule(static)
  for (size_t i = 0; i < map_points.size(); ++i) {
    float dist;
    const int64_t q = truth.nearest(map_points[i], &dist);
    d[i] = dist;
    if (!to_surface || q < 0) continue;
    const Eigen::Vector3f& n = (*truth_normals)[q];
    const float nn = n.norm();
    if (!(nn > 0.5f)) continue;  // no usable normal: the point distance
    const double along = std::abs(n.dot(map_points[i] - truth.point(q)) / nn);
    const double lateral2 = double(dist) * dist - along * along;
    if (lateral2 <= max_lateral2) d[i] = along;
  }
  MapAccuracy r;
  r.points = map_points.size();
  r.max_distance_m = max_distance_m;
  std::vector<double> in;
  in.reserve(d.size());
  for (double x : d) {
    if (x <= max_distance_m) {
      in.push_back(x);
    } else {
      ++r.beyond;
    }
  }
  if (in.empty()) return r;
  double sum = 0.0, sq = 0.0;
  for (double x : in) {
    sum += x;
    sq += x * x;
  }
  r.mean_m = sum / in.size();
  r.rms_m = std::sqrt(sq / in.size());
  r.median_m = percentile(&in, 0.5);
  r.p90_m = percentile(&in, 0.9);
  return r;
}

TableThickness tableTopThickness(const std::vector<Eigen::Vector3f>& map_points,
                                 const TableTop& table, double margin_m, double band_m) {
  const double c = std::cos(table.yaw_rad), s = std::sin(table.yaw_rad);
  const double hx = 0.5 * table.size_m.x() - margin_m, hy = 0.5 * table.size_m.y() - margin_m;
  TableThickness r;
  if (hx <= 0.0 || hy <= 0.0) return r;
  std::vector<double> z;
  for (const Eigen::Vector3f& p : map_points) {
    const double dx = p.x() - table.center_m.x(), dy = p.y() - table.center_m.y();
    const double lx = c * dx + s * dy, ly = -s * dx + c * dy;  // in the table's frame
    if (std::fabs(lx) > hx || std::fabs(ly) > hy) continue;
    if (std::fabs(p.z() - table.height_m) > band_m) continue;
    z.push_back(p.z());
  }
  r.points = z.size();
  if (z.size() < 20) return r;
  const double mean = std::accumulate(z.begin(), z.end(), 0.0) / z.size();
  double var = 0.0;
  for (double v : z) var += (v - mean) * (v - mean);
  r.mean_z_m = mean;
  r.std_m = std::sqrt(var / z.size());
  const double p95 = percentile(&z, 0.95);
  const double p5 = percentile(&z, 0.05);
  r.spread_m = p95 - p5;
  return r;
}

}  // namespace groundfusion
