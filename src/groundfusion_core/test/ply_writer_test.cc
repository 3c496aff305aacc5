// The PLY writer: a cloud written and read back (by the map evaluation's
// reader) is the same; the header lists what was written; bad input is named.
#include "groundfusion_core/io/ply_writer.h"

#include <gtest/gtest.h>
#include <stdlib.h>

#include <filesystem>

#include "groundfusion_core/eval/map_accuracy.h"

namespace groundfusion {
namespace {

namespace fs = std::filesystem;

PlyCloud cloud(size_t n) {
  PlyCloud c;
  c.comment = "test cloud";
  for (size_t i = 0; i < n; ++i) {
    c.positions.emplace_back(0.1f * i, -0.2f * i, 1.0f + i);
    c.normals.emplace_back(0.0f, 0.0f, 1.0f);
    c.colours.push_back({static_cast<uint8_t>(i), 2, 3});
  }
  c.scalars = {{"radius", std::vector<float>(n, 0.01f)}};
  return c;
}

TEST(PlyWriterTest, RoundTripAndHeader) {
  std::string dir = (fs::temp_directory_path() / "ply_writer_test.XXXXXX").string();
  ASSERT_NE(mkdtemp(dir.data()), nullptr);
  const PlyCloud c = cloud(5);
  writePly(dir + "/c.ply", c);
  const std::vector<Eigen::Vector3f> back = readPlyPoints(dir + "/c.ply");
  ASSERT_EQ(back.size(), 5u);
  for (size_t i = 0; i < 5; ++i) EXPECT_EQ(back[i], c.positions[i]);
  const std::string text = formatPly(c);
  for (const char* line : {"comment test cloud\n", "element vertex 5\n", "property float nx\n",
                           "property uchar red\n", "property float radius\nend_header\n"}) {
    EXPECT_NE(text.find(line), std::string::npos) << line;
  }
  // 5 vertices of 3 + 3 floats, 3 bytes and one float.
  EXPECT_EQ(text.size() - (text.find("end_header\n") + 11), 5u * (6 * 4 + 3 + 4));
  // Positions alone.
  PlyCloud bare;
  bare.positions = c.positions;
  EXPECT_EQ(formatPly(bare).find("property float nx"), std::string::npos);
  fs::remove_all(dir);
}

TEST(PlyWriterTest, BadInputIsNamed) {
  PlyCloud c = cloud(3);
  c.normals.pop_back();
  try {
    formatPly(c);
    FAIL() << "normals of the wrong length were written";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("normals"), std::string::npos) << e.what();
  }
  c = cloud(3);
  c.scalars[0].second.resize(2);
  EXPECT_THROW(formatPly(c), std::invalid_argument);
  c = cloud(3);
  c.comment = "two\nlines";
  EXPECT_THROW(formatPly(c), std::invalid_argument);
  EXPECT_THROW(writePly("/nonexistent_dir/c.ply", cloud(1)), std::runtime_error);
}

}  // namespace
}  // namespace groundfusion
