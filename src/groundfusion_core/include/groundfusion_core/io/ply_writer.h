// The one writer of point clouds as binary little-endian PLY: positions, and
// optionally unit normals, RGB colours and named float properties per vertex,
// in this order (x y z [nx ny nz] [red green blue] [scalars...]), which is
// what the map evaluation (eval/map_accuracy.h) and common viewers read.
// Pure functions; thread-safe.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace groundfusion {

struct PlyCloud {
  std::vector<Eigen::Vector3f> positions;
  std::vector<Eigen::Vector3f> normals;           // empty, or one per position
  std::vector<std::array<uint8_t, 3>> colours;    // empty, or one per position
  /// Extra float properties (name, one value per position), written after the colour.
  std::vector<std::pair<std::string, std::vector<float>>> scalars;
  std::string comment;                            // one line, may be empty
};

/// The PLY file contents. Throws std::invalid_argument when a per-vertex
/// array's length differs from the number of positions, or a name or the
/// comment holds a line break.
std::string formatPly(const PlyCloud& cloud);

/// formatPly() written atomically (io/atomic_file.h); throws std::runtime_error
/// naming the path when it cannot be written.
void writePly(const std::string& path, const PlyCloud& cloud);

}  // namespace groundfusion
