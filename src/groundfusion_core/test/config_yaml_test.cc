#include "groundfusion_core/pipeline/config_yaml.h"

#include <gtest/gtest.h>

#include <string>

#include "groundfusion_core/config/config_reader.h"

namespace groundfusion {
namespace {

std::string errorOf(const std::string& yaml) {
  try {
    parseVisualFrontEndConfig(yaml, "test.yaml");
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

TEST(ConfigYamlTest, ShippedTrackingYamlLoadsAndMatchesDefaults) {
  const VisualFrontEndConfig c = loadVisualFrontEndConfig(std::string(GF_CONFIG_DIR) + "/tracking.yaml");
  const VisualFrontEndConfig d;
  EXPECT_EQ(c.tracker.num_levels, d.tracker.num_levels);
  EXPECT_EQ(c.tracker.iterations_per_level, d.tracker.iterations_per_level);
  EXPECT_EQ(c.tracker.level0_stride, d.tracker.level0_stride);
  EXPECT_EQ(c.tracker.level0_final_full, d.tracker.level0_final_full);
  EXPECT_EQ(c.tracker.level1_stride, d.tracker.level1_stride);
  EXPECT_DOUBLE_EQ(c.tracker.w_rgb, d.tracker.w_rgb);
  EXPECT_EQ(c.tracker.rgb_weighting, d.tracker.rgb_weighting);
  EXPECT_EQ(c.tracker.rgb_affine, d.tracker.rgb_affine);
  EXPECT_DOUBLE_EQ(c.tracker.rgb_consistency_chi2, d.tracker.rgb_consistency_chi2);
  EXPECT_DOUBLE_EQ(c.tracker.rgb_weak_direction_weight, d.tracker.rgb_weak_direction_weight);
  EXPECT_EQ(c.tracker.robust_kernel, RobustKernel::kHuber);
  EXPECT_DOUBLE_EQ(c.tracker.huber_icp_m, d.tracker.huber_icp_m);
  EXPECT_DOUBLE_EQ(c.tracker.min_inlier_ratio, d.tracker.min_inlier_ratio);
  EXPECT_EQ(c.map.max_surfels, d.map.max_surfels);
  EXPECT_FLOAT_EQ(c.map.confidence_stable, d.map.confidence_stable);
  EXPECT_EQ(c.map.unstable_timeout_frames, d.map.unstable_timeout_frames);
  EXPECT_FLOAT_EQ(c.map.free_space_min_margin_m, d.map.free_space_min_margin_m);
  EXPECT_EQ(c.map.render_unstable, d.map.render_unstable);
  EXPECT_EQ(c.map.max_splat_half_px, d.map.max_splat_half_px);
  EXPECT_EQ(c.map.hole_fill_half_px, d.map.hole_fill_half_px);
  EXPECT_EQ(c.map.association_second_round, d.map.association_second_round);
  EXPECT_FLOAT_EQ(c.map.noise_tail_sigmas, d.map.noise_tail_sigmas);
  EXPECT_FLOAT_EQ(c.map.association_centre_accept_score, d.map.association_centre_accept_score);
  EXPECT_FLOAT_EQ(c.map.render_surface_sigmas, d.map.render_surface_sigmas);
  EXPECT_EQ(c.map.blend_colour, d.map.blend_colour);
  EXPECT_FLOAT_EQ(c.map.min_splat_radius_px, d.map.min_splat_radius_px);
  EXPECT_FLOAT_EQ(c.map.block_size_m, d.map.block_size_m);
  EXPECT_FLOAT_EQ(c.map.render_max_depth_m, d.map.render_max_depth_m);
  EXPECT_EQ(c.bilateral_filter, d.bilateral_filter);
  EXPECT_EQ(c.normal_level, d.normal_level);
  EXPECT_EQ(c.fusion_level, d.fusion_level);
  EXPECT_EQ(c.tracker.icp_noise_weighting, d.tracker.icp_noise_weighting);
  EXPECT_DOUBLE_EQ(c.tracker.huber_rgb, d.tracker.huber_rgb);
  EXPECT_DOUBLE_EQ(c.tracker.max_rgb_residual, d.tracker.max_rgb_residual);
  EXPECT_DOUBLE_EQ(c.tracker.convergence_translation_m, d.tracker.convergence_translation_m);
  EXPECT_FLOAT_EQ(c.map.association_max_angle_deg, d.map.association_max_angle_deg);
  EXPECT_FLOAT_EQ(c.max_depth_m, d.max_depth_m);
}

// A default exists once, in the structs: every value the shipped file sets is
// the struct's own (the file documents the defaults).
TEST(ConfigYamlTest, EveryValueOfTheShippedTrackingYamlIsTheStructDefault) {
  ConfigReader r = ConfigReader::fromFile(std::string(GF_CONFIG_DIR) + "/tracking.yaml");
  VisualFrontEndConfig c;
  readVisualFrontEndConfig(r, &c);
  r.finish();
  EXPECT_EQ(r.changed(), std::vector<std::string>()) << "keys whose value is not the default";
}

TEST(ConfigYamlTest, ReadsValuesAndKeepsDefaultsForMissingKeys) {
  const VisualFrontEndConfig c = parseVisualFrontEndConfig(
      "tracker:\n  w_rgb: 0.0\n  robust_kernel: none\n  num_levels: 2\n"
      "  iterations_per_level: [3, 4]\n  level0_stride: 2\n  level1_stride: 3\nmap:\n  max_surfels: 1000\n"
      "  association_second_round: false\n  min_splat_radius_px: 2.0\n",
      "test.yaml");
  EXPECT_DOUBLE_EQ(c.tracker.w_rgb, 0.0);
  EXPECT_EQ(c.tracker.robust_kernel, RobustKernel::kNone);
  EXPECT_EQ(c.tracker.iterations_per_level, (std::vector<int>{3, 4}));
  EXPECT_EQ(c.tracker.level0_stride, 2);
  EXPECT_EQ(c.tracker.level1_stride, 3);
  EXPECT_EQ(c.map.max_surfels, 1000);
  EXPECT_FALSE(c.map.association_second_round);
  EXPECT_FLOAT_EQ(c.map.min_splat_radius_px, 2.0f);
  EXPECT_FLOAT_EQ(c.map.confidence_stable, SurfelMapConfig().confidence_stable);
}

TEST(ConfigYamlTest, ErrorsNameFileLineKeyAndExpectedType) {
  std::string e = errorOf("tracker:\n  w_rgb: lots\n");
  EXPECT_NE(e.find("test.yaml:2"), std::string::npos) << e;
  EXPECT_NE(e.find("tracker.w_rgb"), std::string::npos) << e;
  EXPECT_NE(e.find("a number"), std::string::npos) << e;

  e = errorOf("map:\n  max_surfels: 1.5\n");
  EXPECT_NE(e.find("map.max_surfels"), std::string::npos) << e;
  EXPECT_NE(e.find("an integer"), std::string::npos) << e;

  e = errorOf("tracker:\n  robust_kernel: cauchy\n");
  EXPECT_NE(e.find("one of huber, none, got 'cauchy'"), std::string::npos) << e;

  e = errorOf("tracker:\n  iterations_per_level: 5\n");
  EXPECT_NE(e.find("list of integers"), std::string::npos) << e;

  e = errorOf("map:\n  max_surfel: 10\n");
  EXPECT_NE(e.find("unknown key 'map.max_surfel'"), std::string::npos) << e;

  e = errorOf("trackr:\n  w_rgb: 1\n");
  EXPECT_NE(e.find("test.yaml:1: trackr: expected a known key (map, pipeline, tracker)"),
            std::string::npos) << e;

  e = errorOf("pipeline:\n  bilateral_filter: maybe\n");
  EXPECT_NE(e.find("true or false"), std::string::npos) << e;

  e = errorOf("tracker: [1, 2\n");
  EXPECT_NE(e.find("expected valid YAML, got a syntax error"), std::string::npos) << e;
}

TEST(ConfigYamlTest, ValuesRejectedByValidationNameTheField) {
  const std::string e = errorOf("tracker:\n  num_levels: 2\n");  // 3 iteration entries
  EXPECT_NE(e.find("iterations_per_level"), std::string::npos) << e;
  const std::string e1 = errorOf("tracker:\n  level0_stride: 0\n");
  EXPECT_NE(e1.find("level0_stride"), std::string::npos) << e1;
  const std::string e1b = errorOf("tracker:\n  level1_stride: 5\n");
  EXPECT_NE(e1b.find("level1_stride"), std::string::npos) << e1b;
  const std::string e2 = errorOf("map:\n  max_depth_m: 0.1\n");
  EXPECT_NE(e2.find("max_depth_m"), std::string::npos) << e2;
  EXPECT_THROW(loadVisualFrontEndConfig("/nonexistent/tracking.yaml"), std::runtime_error);
}

}  // namespace
}  // namespace groundfusion
