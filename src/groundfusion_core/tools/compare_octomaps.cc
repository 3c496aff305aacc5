// compare_octomaps: how two OctoMaps (.bt) of one resolution agree, voxel by
// voxel (navmap/octomap_export.h, compareOctoMaps): e.g. the map of a run on
// the robot against run_dataset's of the same input, or two versions' maps.
//
//   compare_octomaps A.bt B.bt
//
// Prints the counts, one `name value` a line, and `identical yes|no` last.
// Exit status: 0 compared, 1 unreadable or incomparable maps, 2 bad usage.
#include <cstdio>
#include <cstring>
#include <exception>

#include "groundfusion_core/navmap/octomap_export.h"

int main(int argc, char** argv) {
  if (argc != 3 || std::strncmp(argv[1], "-", 1) == 0 || std::strncmp(argv[2], "-", 1) == 0) {
    std::fprintf(stderr, "usage: compare_octomaps A.bt B.bt\n");
    return argc == 2 && (std::strcmp(argv[1], "-h") == 0 || std::strcmp(argv[1], "--help") == 0) ? 0 : 2;
  }
  try {
    const auto a = groundfusion::readOctoMapBinary(argv[1]);
    const auto b = groundfusion::readOctoMapBinary(argv[2]);
    const groundfusion::OctoMapComparison c = groundfusion::compareOctoMaps(*a, *b);
    std::printf("known_a %zu\nknown_b %zu\noccupied_a %zu\noccupied_b %zu\noccupied_both %zu\nfree_both %zu\n"
                "occupied_a_free_b %zu\nfree_a_occupied_b %zu\nknown_a_unknown_b %zu\nunknown_a_known_b %zu\n"
                "occupied_a_far_from_b %zu\noccupied_b_far_from_a %zu\nidentical %s\n",
                c.known_a, c.known_b, c.occupied_a, c.occupied_b, c.occupied_both, c.free_both,
                c.occupied_a_free_b, c.free_a_occupied_b, c.known_a_unknown_b, c.unknown_a_known_b,
                c.occupied_a_far_from_b, c.occupied_b_far_from_a, c.identical() ? "yes" : "no");
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "compare_octomaps: %s\n", e.what());
    return 1;
  }
}
