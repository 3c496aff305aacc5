// compare_octomaps: how two OctoMaps (.bt) of one resolution agree, voxel by
// voxel (navmap/octomap_export.h, compareOctoMaps): e.g. the map of a run on
// the robot against run_dataset's of the same input, or two versions' maps.
//
//   compare_octomaps A.bt B.bt
//
// Prints the counts, one `name value` a line, and `identical yes|no` last.
// Exit status: 0 compared, 1 unreadable or incomparable maps, 2 bad usage.
#include <cstdio>
#include <string>
#include <vector>

#include "groundfusion_core/io/command_line.h"
#include "groundfusion_core/navmap/octomap_export.h"

namespace {

constexpr char kUsage[] =
    "usage: compare_octomaps A.bt B.bt\n"
    "  A.bt, B.bt   binary OctoMaps of one resolution; prints the counts of voxels\n"
    "               occupied / free / unknown in each and in both, one `name value` a line\n";

int run(const std::string& path_a, const std::string& path_b) {
  const auto a = groundfusion::readOctoMapBinary(path_a);
  const auto b = groundfusion::readOctoMapBinary(path_b);
  const groundfusion::OctoMapComparison c = groundfusion::compareOctoMaps(*a, *b);
  std::printf("known_a %zu\nknown_b %zu\noccupied_a %zu\noccupied_b %zu\noccupied_both %zu\nfree_both %zu\n"
              "occupied_a_free_b %zu\nfree_a_occupied_b %zu\nknown_a_unknown_b %zu\nunknown_a_known_b %zu\n"
              "occupied_a_far_from_b %zu\noccupied_b_far_from_a %zu\nidentical %s\n",
              c.known_a, c.known_b, c.occupied_a, c.occupied_b, c.occupied_both, c.free_both,
              c.occupied_a_free_b, c.free_a_occupied_b, c.known_a_unknown_b, c.unknown_a_known_b,
              c.occupied_a_far_from_b, c.occupied_b_far_from_a, c.identical() ? "yes" : "no");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return groundfusion::runTool("compare_octomaps", kUsage, [&] {
    std::vector<std::string> files;
    groundfusion::CommandLine cli("compare_octomaps", kUsage);
    cli.positionals(&files, 2, 2, "A.bt and B.bt");
    cli.parse(argc, argv);
    return run(files[0], files[1]);
  });
}
