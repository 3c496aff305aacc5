#include "groundfusion_core/io/ply_writer.h"

#include <cstring>
#include <sstream>
#include <stdexcept>

#include "groundfusion_core/io/atomic_file.h"

namespace groundfusion {
namespace {

void checkLine(const std::string& text, const char* what) {
  if (text.find_first_of("\r\n") != std::string::npos) {
    throw std::invalid_argument(std::string("formatPly: the ") + what + " must be one line");
  }
}

void checkSize(size_t n, size_t expected, const std::string& what) {
  if (n != 0 && n != expected) {
    throw std::invalid_argument("formatPly: " + what + " has " + std::to_string(n) + " values for " +
                                std::to_string(expected) + " positions");
  }
}

template <typename T>
void put(char*& out, const T& v) {
  std::memcpy(out, &v, sizeof(T));
  out += sizeof(T);
}

}  // namespace

std::string formatPly(const PlyCloud& c) {
  const size_t n = c.positions.size();
  checkSize(c.normals.size(), n, "normals");
  checkSize(c.colours.size(), n, "colours");
  checkLine(c.comment, "comment");
  for (const auto& [name, values] : c.scalars) {
    checkLine(name, "property name");
    if (name.empty() || name.find(' ') != std::string::npos) {
      throw std::invalid_argument("formatPly: property name '" + name + "' must be one word");
    }
    if (values.size() != n) {
      throw std::invalid_argument("formatPly: property " + name + " has " + std::to_string(values.size()) +
                                  " values for " + std::to_string(n) + " positions");
    }
  }
  const bool normals = !c.normals.empty();
  const bool colours = !c.colours.empty();
  std::ostringstream header;
  header << "ply\nformat binary_little_endian 1.0\n";
  if (!c.comment.empty()) header << "comment " << c.comment << "\n";
  header << "element vertex " << n << "\n"
         << "property float x\nproperty float y\nproperty float z\n";
  if (normals) header << "property float nx\nproperty float ny\nproperty float nz\n";
  if (colours) header << "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  for (const auto& s : c.scalars) header << "property float " << s.first << "\n";
  header << "end_header\n";
  const size_t vertex_bytes =
      3 * sizeof(float) + (normals ? 3 * sizeof(float) : 0) + (colours ? 3 : 0) + c.scalars.size() * sizeof(float);
  std::string out = header.str();
  const size_t start = out.size();
  out.resize(start + n * vertex_bytes);
  char* p = &out[start];
  for (size_t i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) put(p, c.positions[i][k]);
    if (normals) {
      for (int k = 0; k < 3; ++k) put(p, c.normals[i][k]);
    }
    if (colours) {
      for (int k = 0; k < 3; ++k) put(p, c.colours[i][k]);
    }
    for (const auto& s : c.scalars) put(p, s.second[i]);
  }
  return out;
}

void writePly(const std::string& path, const PlyCloud& cloud) { writeFileAtomically(path, formatPly(cloud)); }

}  // namespace groundfusion
