#include "groundfusion_core/mapper/process_memory.h"

#include <stdexcept>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace groundfusion {

std::string FrameMemorySettings::describe() const {
  if (!applied) return "allocator left at its defaults (not glibc, or mallopt refused)";
  return "allocator keeps freed frame memory: blocks up to " + std::to_string(mmap_threshold >> 20) +
         " MiB from the heap, up to " + std::to_string(trim_threshold >> 20) + " MiB free kept per heap";
}

FrameMemorySettings retainFreedFrameMemory(std::size_t mmap_threshold_B, std::size_t trim_threshold_B) {
  if (mmap_threshold_B == 0 || trim_threshold_B == 0) {
    throw std::invalid_argument("retainFreedFrameMemory: mmap_threshold_B and trim_threshold_B must be > 0");
  }
  FrameMemorySettings s;
#if defined(__GLIBC__)
  constexpr std::size_t kIntMax = 0x7fffffff;  // mallopt takes an int
  if (mmap_threshold_B > kIntMax || trim_threshold_B > kIntMax) {
    throw std::invalid_argument("retainFreedFrameMemory: thresholds must be below 2 GiB");
  }
  // Setting either one also stops glibc's dynamic adjustment of both.
  s.applied = mallopt(M_MMAP_THRESHOLD, static_cast<int>(mmap_threshold_B)) == 1 &&
              mallopt(M_TRIM_THRESHOLD, static_cast<int>(trim_threshold_B)) == 1;
  if (s.applied) {
    s.mmap_threshold = mmap_threshold_B;
    s.trim_threshold = trim_threshold_B;
  }
#endif
  return s;
}

}  // namespace groundfusion
