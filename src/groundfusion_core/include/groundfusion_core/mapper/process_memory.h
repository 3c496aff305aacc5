#pragma once

#include <cstddef>
#include <string>

namespace groundfusion {

// What retainFreedFrameMemory() set, for the log.
struct FrameMemorySettings {
  bool applied = false;          // false: the C library is not glibc, or it refused
  std::size_t mmap_threshold = 0;  // B: blocks at least this large get their own mapping
  std::size_t trim_threshold = 0;  // B: free memory kept at the top of a heap before it is returned
  std::string describe() const;
};

// Keeps the memory that one frame's images free for the next frame, instead
// of handing it back to the kernel and faulting it in again.
//
// Each frame allocates and frees tens of megabytes of images (the pyramids,
// vertex and normal maps, the prediction). glibc serves blocks above its mmap
// threshold with a fresh mapping and unmaps them on free, and returns the
// free top of a heap past its trim threshold; every frame then zero-fills the
// same pages again in the kernel (page faults, seen in the perf profile of the
// nodelet beside the simulator). This raises the mmap threshold to
// mmap_threshold_B (glibc's largest, 32 MiB: blocks above it, rarer, still get
// their own mapping)
// and keeps up to trim_threshold_B of free memory in each heap, so the process's
// resident size stays at its peak working set instead of oscillating under it.
// The cost is memory: every thread's arena may hold up to trim_threshold_B of
// freed memory, and free chunks between live ones are never returned; on a
// long drive beside the simulator the resident size grew by hundreds of MB
// (bench/results/soak.md), so the SLAM nodelet calls it only when asked
// (~retain_freed_memory).
// Process-wide (every thread's arena); call once, early, from an executable or a
// nodelet's onInit. Without glibc it does nothing and says so.
FrameMemorySettings retainFreedFrameMemory(std::size_t mmap_threshold_B = std::size_t{32} << 20,
                                           std::size_t trim_threshold_B = std::size_t{256} << 20);

}  // namespace groundfusion
