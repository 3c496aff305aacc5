// config/fusion.yaml: the fusion, odometry, recovery and sources blocks, each read by
// its component's reader, and the file-level loadFusionConfig().
#include "groundfusion_core/config/config_reader.h"
#include "groundfusion_core/system/slam_system.h"

namespace groundfusion {

void readRecoveryConfig(ConfigReader& r, SlamSystemConfig* c) {
  if (r.get("recover_after_frames", &c->recover_after_frames) && c->recover_after_frames < 1) {
    r.fail("recover_after_frames", "an integer >= 1", r.describe("recover_after_frames"));
  }
  if (r.get("extend_below_coverage", &c->extend_below_coverage) &&
      !(c->extend_below_coverage >= 0.0 && c->extend_below_coverage <= 1.0)) {
    r.fail("extend_below_coverage", "a number in [0, 1]", r.describe("extend_below_coverage"));
  }
  if (r.get("extend_confidence", &c->extend_confidence) &&
      !(c->extend_confidence > 0.0 && c->extend_confidence <= 1.0)) {
    r.fail("extend_confidence", "a number in (0, 1]", r.describe("extend_confidence"));
  }
  if (r.get("relocalise_every_frames", &c->relocalise_every_frames) && c->relocalise_every_frames < 1) {
    r.fail("relocalise_every_frames", "an integer >= 1", r.describe("relocalise_every_frames"));
  }
}

void readSlamSystemConfig(ConfigReader& r, SlamSystemConfig* c) {
  ConfigReader fusion = r.section("fusion");
  readFusionConfig(fusion, &c->fusion);
  ConfigReader odometry = r.section("odometry");
  readOdometryBufferConfig(odometry, &c->odometry);
  ConfigReader recovery = r.section("recovery");
  readRecoveryConfig(recovery, c);
  ConfigReader sources = r.section("sources");
  readSourceMonitorConfig(sources, &c->sources);
  ConfigReader loop = r.section("loop_closure");
  readLoopClosureConfig(loop, &c->loop);
}

void loadFusionConfig(const std::string& path, SlamSystemConfig* config) {
  // All or nothing: a file that fails half-way leaves the config as it was.
  SlamSystemConfig loaded = *config;
  ConfigReader r = ConfigReader::fromFile(path);
  readSlamSystemConfig(r, &loaded);
  r.finish();
  *config = loaded;
}

}  // namespace groundfusion
