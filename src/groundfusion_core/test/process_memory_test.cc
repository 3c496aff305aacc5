#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <stdexcept>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include "groundfusion_core/mapper/process_memory.h"

namespace groundfusion {
namespace {

TEST(ProcessMemoryTest, RejectsZeroThresholds) {
  EXPECT_THROW(retainFreedFrameMemory(0, 1 << 20), std::invalid_argument);
  EXPECT_THROW(retainFreedFrameMemory(1 << 20, 0), std::invalid_argument);
}

#if defined(__GLIBC__)
// A frame-sized image (640x480 float x3) comes from the heap and its pages stay
// with the process once freed: the next frame's allocation maps nothing new.
TEST(ProcessMemoryTest, FrameSizedBlocksComeFromTheHeapAndStay) {
  const std::size_t kFrame = 640 * 480 * 3 * sizeof(float);
  const FrameMemorySettings s = retainFreedFrameMemory();
  ASSERT_TRUE(s.applied) << s.describe();
  EXPECT_EQ(s.mmap_threshold, std::size_t{32} << 20);
  EXPECT_NE(s.describe().find("32 MiB"), std::string::npos) << s.describe();

  const struct mallinfo2 before = mallinfo2();
  void* a = std::malloc(kFrame);
  ASSERT_NE(a, nullptr);
  std::memset(a, 1, kFrame);
  const struct mallinfo2 during = mallinfo2();
  EXPECT_EQ(during.hblkhd, before.hblkhd) << "the block got its own mapping";
  EXPECT_EQ(during.hblks, before.hblks);
  std::free(a);
  const struct mallinfo2 after = mallinfo2();
  // Freed, kept: the heap did not shrink by the block.
  EXPECT_GE(after.arena, during.arena);
  EXPECT_GE(after.fordblks, kFrame);
}
#endif

}  // namespace
}  // namespace groundfusion
