// Helpers for the groundfusion_sim gtests: temp folders, small synthetic
// worlds and scenarios written to them, the shipped config folder.
#pragma once

#include <gtest/gtest.h>
#include <stdlib.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "groundfusion_sim/renderer.h"

#ifndef GF_SIM_CONFIG_DIR
#define GF_SIM_CONFIG_DIR "config"
#endif

namespace groundfusion {
namespace sim {
namespace test {

/// A renderer without colour or depth noise, dropouts, projector shadow or
/// grazing-angle loss (below 89 deg): what the renderer's and the colour
/// sensor's tests measure exact shifts and depths against.
inline Renderer::Config exactRendererConfig() {
  Renderer::Config c;
  c.depth_noise.sigma_a_m = 0.0;
  c.depth_noise.sigma_b_per_m = 0.0;
  c.depth_noise.angle_term = false;
  c.depth_noise.projector_shadow = false;
  c.depth_noise.edge_dropout_prob = 0.0;
  c.depth_noise.random_dropout_prob = 0.0;
  c.depth_noise.grazing_start_deg = 89.0;
  c.depth_noise.grazing_max_deg = 89.5;
  c.color_noise.enabled = false;
  return c;
}

/// A fresh temp folder, removed when the object goes out of scope.
class TempDir {
 public:
  TempDir() {
    char tmpl[] = "/tmp/gf_sim_test_XXXXXX";
    const char* d = mkdtemp(tmpl);
    if (!d) throw std::runtime_error("mkdtemp failed");
    path_ = d;
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  const std::string& path() const { return path_; }
  std::string file(const std::string& name) const { return path_ + "/" + name; }
  std::string write(const std::string& name, const std::string& text) const {
    const std::string p = file(name);
    std::filesystem::create_directories(std::filesystem::path(p).parent_path());
    std::ofstream f(p);
    f << text;
    return p;
  }

 private:
  std::string path_;
};

inline std::string configDir() { return GF_SIM_CONFIG_DIR; }

inline std::vector<std::string> yamlFilesIn(const std::string& dir) {
  std::vector<std::string> out;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    if (e.path().extension() == ".yaml") out.push_back(e.path().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

/// A one-room world: interior [0, 5] x [0, 4] x [0, 2.5], plain materials,
/// plus `extra` YAML appended at the top level.
inline std::string simpleWorldYaml(const std::string& extra = "") {
  return "name: test_room\n"
         "materials:\n"
         "  grey: {type: paint, color: [0.5, 0.5, 0.5], contrast: 0.0}\n"
         "  wood: {type: wood}\n"
         "rooms:\n"
         "  - name: room\n"
         "    min_m: [0.0, 0.0]\n"
         "    max_m: [5.0, 4.0]\n"
         "    height_m: 2.5\n"
         "    wall_thickness_m: 0.1\n"
         "    wall_material: grey\n"
         "    floor_material: grey\n" +
         extra;
}

/// A scenario in that world with the robot at (x, y, yaw_deg), no noise on
/// odometry, and `extra` YAML appended.
inline std::string simpleScenarioYaml(const std::string& world_file, double x, double y,
                                      double yaw_deg, const std::string& extra = "") {
  return "name: test_scenario\n"
         "world: " + world_file + "\n"
         "seed: 7\n"
         "robot:\n"
         "  start: {x_m: " + std::to_string(x) + ", y_m: " + std::to_string(y) +
         ", yaw_deg: " + std::to_string(yaw_deg) + "}\n" + extra;
}

}  // namespace test
}  // namespace sim
}  // namespace groundfusion
